"""Table I of the paper, reproduced and generalised: bound versus CRH, per scenario.

One row per scenario: the reward upper bound (exhaustive search under the step-probability model
by default), the CRH expected reward, the ES time lower bound (the least completion time over all
visiting sequences), the CRH completion time, their ratios, the bound's method and status, and
the solver's own stats. Written as Markdown, LaTeX (booktabs), CSV, JSON and a figure.
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from crh_opt.bounding import compute_bound
from crh_opt.fileio import atomic_write, atomic_write_text
from crh_opt.metrics import bound_ratios
from crh_opt.scenario import Scenario

COLUMNS = [
    ("scenario", "Case"),
    ("bound", "ES reward upper bound"),
    ("reward", "CRH reward"),
    ("reward_ratio", "CRH / bound"),
    ("time_lower_bound", "ES time lower bound"),
    ("completion_time", "CRH time"),
    ("time_ratio_to_min", "CRH time / min time"),
]


def table_row(
    scenario: Scenario,
    solver: str | None = None,
    solver_options: Mapping[str, Any] | None = None,
    formulation: str | None = None,
    bound_method: str = "exhaustive",
    seed: int = 0,
) -> dict[str, Any]:
    """Simulate one scenario and bound it: one row of the table.

    Parameters
    ----------
    scenario : Scenario
        The mission.
    solver : str
        P_k solver.
    solver_options : Mapping, optional
        Its options.
    formulation : str, optional
        CRH formulation (the scenario's by default).
    bound_method : str
        Registered bound method of the ``bounds`` package.
    seed : int
        The run's seed.

    Returns
    -------
    dict
        The row (see the module docstring).
    """
    from crh_opt.api import simulate

    result = simulate(scenario, solver, solver_options, formulation, seed)
    b = compute_bound(scenario, bound_method)
    reward, done = result.total_reward, result.completion_time
    return {
        "scenario": scenario.name,
        "bound": b.bound,
        "reward": reward,
        **bound_ratios(reward, done, b),
        "time_lower_bound": b.min_completion_time,
        "completion_time": done,
        "bound_completion_time": b.completion_time_of_best,
        "bound_method": bound_method,
        "bound_status": b.status,
        "bound_elapsed_s": b.elapsed_s,
        "all_visited": result.all_visited,
        "solver": result.solver,
        "formulation": result.formulation,
        "problems_solved": result.problems_solved,
        "solve_time_s": result.solve_time_s,
        "evaluations": sum(s.evaluations for s in result.steps),
    }


def _cell(value: Any, digits: int = 4) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.{digits}f}"
    return str(value)


def markdown(rows: Sequence[dict[str, Any]], command: str) -> str:
    """Table I as Markdown, the producing command at the top.

    Parameters
    ----------
    rows : sequence of dict
        Rows from `table_row`.
    command : str
        The command that made the table.

    Returns
    -------
    str
        Markdown text.
    """
    head = "| " + " | ".join(h for _, h in COLUMNS) + " | bound method | solver s |"
    lines = ["# Bound versus CRH (Table I)", "", f"Command: `{command}`", "", head,
             "|" + "---|" * (len(COLUMNS) + 2)]
    for r in rows:
        cells = [_cell(r[k]) for k, _ in COLUMNS]
        lines.append("| " + " | ".join(cells) + f" | {r['bound_method']} ({r['bound_status']}) | "
                     f"{r['solve_time_s']:.3f} |")
    lines += ["", "ES time lower bound: least completion time over all visiting sequences of the "
              "step model (the paper's). CRH time: time of the last capture. A ratio above 1 is "
              "possible: like the paper's, the bound is approximate, an optimum over the "
              "step-probability model with the helper flying straight, while the simulated "
              "capture uses the continuous g of (5), which still pays beyond d*, and the "
              "vehicles are not held to the model's straight flights.", ""]
    return "\n".join(lines) + "\n"


def latex(rows: Sequence[dict[str, Any]]) -> str:
    """Table I as a booktabs LaTeX table, ready to paste.

    Parameters
    ----------
    rows : sequence of dict
        Rows from `table_row`.

    Returns
    -------
    str
        LaTeX source.
    """
    lines = [r"\begin{table}[t]", r"\centering", r"\begin{tabular}{l" + "r" * 6 + "}",
             r"\toprule",
             r"Case & ES reward bound & CRH reward & ratio & ES time bound & CRH time & ratio \\",
             r"\midrule"]
    for r in rows:
        name = str(r["scenario"]).replace("_", r"\_")
        lines.append(f"{name} & " + " & ".join(_cell(r[k]) for k, _ in COLUMNS[1:]) + r" \\")
    lines += [r"\bottomrule", r"\end{tabular}",
              r"\caption{Comparison between the CRH controller and approximate bounds.}",
              r"\end{table}"]
    return "\n".join(lines) + "\n"


def write_table(rows: Sequence[dict[str, Any]], out: str | Path, command: str,
                stem: str = "table1") -> None:
    """Write ``STEM.md``, ``.tex``, ``.csv``, ``.json`` and ``.png`` into directory ``out``.

    Parameters
    ----------
    rows : sequence of dict
        Rows from `table_row`.
    out : str or Path
        Output directory (must exist).
    command : str
        The command that made the table.
    stem : str
        File name stem.
    """
    base = Path(out) / stem
    atomic_write_text(base.with_suffix(".md"), markdown(rows, command))
    atomic_write_text(base.with_suffix(".tex"), latex(rows))
    buf = io.StringIO()
    fields = [k for k in rows[0] if k != "solver"] if rows else []
    writer = csv.DictWriter(buf, fieldnames=fields, extrasaction="ignore")
    writer.writeheader()
    writer.writerows(rows)
    atomic_write_text(base.with_suffix(".csv"), buf.getvalue())
    atomic_write_text(base.with_suffix(".json"), json.dumps(
        {"format": "crh-table/1", "command": command, "rows": list(rows)}, indent=1,
        allow_nan=False) + "\n")
    _figure(rows, base.with_suffix(".png"))


def _figure(rows: Sequence[dict[str, Any]], path: Path) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 3.6), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    x = range(len(rows))
    ax.bar([i - 0.2 for i in x], [r["bound"] or 0 for r in rows], width=0.4, label="bound")
    ax.bar([i + 0.2 for i in x], [r["reward"] for r in rows], width=0.4, label="CRH reward")
    for i, r in enumerate(rows):
        if r["reward_ratio"] is not None:
            ax.annotate(f"{r['reward_ratio']:.2f}", (i + 0.2, r["reward"]), ha="center",
                        va="bottom", fontsize=7)
    ax.set_xticks(list(x), [str(r["scenario"]) for r in rows], rotation=20, fontsize=7)
    ax.set_ylabel("reward")
    ax.legend(fontsize=8)
    atomic_write(path, lambda fh: fig.savefig(fh, format="png", dpi=130))
