"""A sweep's summary written out: Markdown, JSON and a plot (`crh-opt sweep-report`).

The figures come from `crh_opt.workflow.sweep_report.summarize`; this module renders them.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from crh_opt.fileio import atomic_write, atomic_write_text
from crh_opt.workflow.sweep_report import group_rows, summarize


def _labels(summary: Sequence[dict[str, Any]]) -> list[str]:
    """What each group was run on: the family or the scenario file, and its hash if needed.

    The hash is shown only where one family name or one path has groups of different hashes
    (a family file or scenario file changed between runs of the sweep).
    """
    def base(g: dict[str, Any]) -> tuple[str, str | None]:
        if g.get("family") is not None or g.get("scenario_path") is None:
            return str(g.get("family")), g.get("family_hash")
        return str(g["scenario_path"]), g.get("scenario_hash")

    hashes: dict[str, set[Any]] = {}
    for g in summary:
        name, digest = base(g)
        hashes.setdefault(name, set()).add(digest)
    out = []
    for g in summary:
        name, digest = base(g)
        out.append(f"{name} @{str(digest)[:8]}" if len(hashes[name]) > 1 else name)
    return out


def _fmt(x: Any, digits: int = 3) -> str:
    if x is None:
        return "-"
    if isinstance(x, float):
        return f"{x:.{digits}f}"
    return str(x)


def markdown(summary: Sequence[dict[str, Any]], title: str, command: str,
             extra: Sequence[str] = ()) -> str:
    """The summary as a Markdown report, with the command that made it at the top.

    Parameters
    ----------
    summary : sequence of dict
        Output of `summarize`.
    title : str
        Report title.
    command : str
        Command that produced the sweep.
    extra : sequence of str
        More paragraphs appended after the table.

    Returns
    -------
    str
        Markdown text.
    """
    files = [g.get("family") is None and g.get("scenario_path") is not None for g in summary]
    first = ("scenario" if files and all(files) else "family / scenario" if any(files)
             else "family")
    lines = [f"# {title}", "", f"Command: `{command}`", "",
             f"| {first} | solver | formulation | policy | missions | reward mean | "
             "reward/bound mean | worst | std | < 0.85 | time ratio mean | max | all visited | "
             "reversals | dist/reward | solve ms/P_k |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for g, label in zip(summary, _labels(summary), strict=True):
        per = g["solve_time_per_problem_s"]
        # No bound, no ratio: a count of ratios below 0.85 would read as a finding.
        below = g["reward_ratio_below_0_85"] if g["reward_ratio"]["n"] else None
        lines.append(
            f"| {label} | {g['solver'] or '-'} | {g['formulation'] or '-'} | {g['policy']} | "
            f"{g['missions']} | {_fmt(g['reward']['mean'], 2)} | "
            f"{_fmt(g['reward_ratio']['mean'])} | "
            f"{_fmt(g['reward_ratio']['min'])} | {_fmt(g['reward_ratio']['std'])} | "
            f"{_fmt(below)} | {_fmt(g['time_ratio_to_best']['mean'])} | "
            f"{_fmt(g['time_ratio_to_best']['max'])} | {g['stationary_share']:.3f} | "
            f"{_fmt(g['reversals']['mean'], 1)} | {_fmt(g['distance_per_reward']['mean'])} | "
            f"{_fmt(None if per is None else 1e3 * per, 2)} |")
    lines += ["", "reward mean: the mean expected reward; reward/bound: CRH expected reward over "
              "the bound of the row's method (\"-\": the sweep computed no bound); time "
              "ratio: CRH completion time over the bound's best sequence's completion time; all "
              "visited: share of missions in which every target was visited (stationarity); "
              "reversals: heading changes over 90 degrees per mission; dist/reward: distance "
              "flown per unit of reward.", ""]
    lines += list(extra)
    return "\n".join(lines) + "\n"


def write_report(rows: Sequence[dict[str, Any]], prefix: str | Path, title: str, command: str,
                 extra: Sequence[str] = ()) -> list[dict[str, Any]]:
    """Write ``PREFIX.md``, ``PREFIX.json`` and ``PREFIX.png`` for a sweep.

    Parameters
    ----------
    rows : sequence of dict
        Sweep rows.
    prefix : str or Path
        Output path without suffix.
    title : str
        Report title.
    command : str
        The command that produced the sweep (written at the top).
    extra : sequence of str
        More Markdown paragraphs.

    Returns
    -------
    list of dict
        The summary written.
    """
    summary = summarize(rows)
    prefix = str(prefix)
    atomic_write_text(prefix + ".md", markdown(summary, title, command, extra))
    atomic_write_text(prefix + ".json", json.dumps(
        {"format": "crh-sweep-summary/1", "command": command, "groups": summary}, indent=1,
        allow_nan=False) + "\n")
    if any(r.get("reward_ratio") is not None for r in rows):
        _plot(rows, summary, Path(prefix + ".png"))
    return summary


def _plot(rows: Sequence[dict[str, Any]], summary: Sequence[dict[str, Any]], path: Path) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 5.0), layout="constrained")
    FigureCanvasAgg(fig)
    ax1, ax2 = fig.subplots(1, 2)
    labels, data = [], []
    for g, group, source in zip(summary, group_rows(rows), _labels(summary), strict=True):
        members = [r for r in group if r.get("reward_ratio") is not None]
        if not members:
            continue
        label = " ".join(x for x in (g["formulation"], g["policy"], source) if x)
        labels.append(label)
        data.append([r["reward_ratio"] for r in members])
        ax2.scatter([r["bound"] for r in members], [r["reward"] for r in members], s=8,
                    alpha=0.6, label=label)
    ax1.boxplot(data, tick_labels=labels)
    ax1.axhline(1.0, color="k", lw=0.8, ls=":")
    ax1.set_ylabel("CRH reward / bound")
    ax1.tick_params(axis="x", labelsize=6, labelrotation=35)
    for tick in ax1.get_xticklabels():
        tick.set_horizontalalignment("right")
    lim = max((r["bound"] for r in rows if r.get("bound")), default=1.0)
    ax2.plot([0, lim], [0, lim], "k:", lw=0.8)
    ax2.set_xlabel("bound")
    ax2.set_ylabel("CRH expected reward")
    ax2.legend(fontsize=6)
    atomic_write(path, lambda fh: fig.savefig(fh, format="png", dpi=120))
