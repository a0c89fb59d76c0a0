"""Mission-model features: CRH's team formulation against the baselines on the new families.

Writes ``reports/model_features.md`` and ``reports/model_features.json``: on the families of the
rest of the mission model (moving targets observed or known, teams of three, vanishing targets,
joining vehicles; ``crh_opt.workflow.families``) and on plain ``m4n16`` for reference, the team
formulation (the CRH controller with its default solver) against the ``routing`` and
``assignment`` baseline policies: mean reward, the ratio of paired means to the best baseline,
the worst paired ratio, wins, missions worth nothing, median mission seconds, and a sentence
per family composed from those figures.

Procedure (docs/benchmarks.md): one resumable sweep (``reports/sweeps/model_features.jsonl``,
keyed by code version, on a local Dask cluster). A policy that raises on a mission does not
stop the benchmark: the failing missions are found one by one and reported with their error.
Run it from the repository root as::

    python -m benchmarks.bench_model --workers 2   # full: 20 missions per family and method
    python -m benchmarks.bench_model --quick       # a smoke run: 3 missions per family
"""

from __future__ import annotations

import argparse
import platform
import statistics
import sys
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from benchmarks import common
from benchmarks.common import Report
from crh_opt.crh.formulations import get_formulation
from crh_opt.workflow.families import family_params, get_family
from crh_opt.workflow.family import MODEL_PARAMETERS
from crh_opt.workflow.sweep import code_version, read_rows, run_sweep
from crh_opt.workflow.tasks import Task, expand

ROOT = common.ROOT
# The families of the mission model, and plain m4n16 (the same geometry without the features)
# as the reference their ratios are read against.
FAMILIES = ("m4n16-moving", "m4n16-moving-known", "m6n16-b3", "m4n16-vanishing",
            "m4n16-joining")
REFERENCE = "m4n16"
TEAM = "team"
# The routing policy twice: pairs by distance, and the team formulation's searched grouping.
BASELINES = ("routing", "routing:grouping=search", "assignment")
METHODS = (TEAM, *BASELINES)
MISSIONS, QUICK_MISSIONS = 20, 3
# Ratios within this of 1 are reported as "level with".
LEVEL = 0.02
# A mission is "near zero" for a method when it earns under this share of the best method's
# reward on that mission (a sign of a feature the method does not handle).
NEAR_ZERO = 0.01


def tasks_for(family: str, method: str, missions: int) -> list[Task]:
    """The sweep tasks of one family and method (seeds 0 .. missions - 1).

    Parameters
    ----------
    family : str
        A registered family.
    method : str
        ``"team"`` (the CRH controller, default solver) or a baseline policy.
    missions : int
        How many missions.

    Returns
    -------
    list of Task
        The tasks.
    """
    seeds = range(missions)
    if method in BASELINES:
        return expand([family], seeds, formulations=["paper"], policies=[method])
    return expand([family], seeds, formulations=[method], policies=["crh"])


def _error_text(exc: BaseException) -> str:
    text = f"{type(exc).__name__}: {exc}".splitlines()[0]
    return text if len(text) <= 200 else text[:197] + "..."


def run(groups: dict[tuple[str, str], list[Task]], out: Path, workers: int,
        progress: bool) -> list[dict[str, Any]]:
    """Run (or resume) every group's tasks; return the missions that raised.

    All tasks go to one sweep first. If a task raises, every group is run on its own, and the
    tasks of a group that raises are run one at a time, so that each failing mission is found
    and every other one still runs.

    Parameters
    ----------
    groups : dict
        (family, method) -> tasks.
    out : Path
        The sweep file (JSONL, resumed).
    workers : int
        Local Dask workers; 0 runs in this process.
    progress : bool
        Show progress bars.

    Returns
    -------
    list of dict
        One entry per failing mission: family, method, seed, error.
    """
    client = cluster = None
    if workers > 0:
        from dask.distributed import Client, LocalCluster

        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=":0")
        client = Client(cluster)
    failures: list[dict[str, Any]] = []

    def sweep(tasks: Sequence[Task], show: bool) -> None:
        run_sweep(tasks, out, workers=workers, client=client, progress=show)

    try:
        try:
            sweep([t for ts in groups.values() for t in ts], progress)
            return failures
        except Exception as exc:  # a policy raised: narrow it down below
            print(f"a mission raised ({_error_text(exc)}); running group by group",
                  file=sys.stderr)
        for (family, method), tasks in groups.items():
            try:
                sweep(tasks, False)
                continue
            except Exception as exc:
                print(f"{method} on {family} raised ({_error_text(exc)}); "
                      "running its missions one at a time", file=sys.stderr)
            for task in tasks:
                try:
                    sweep([task], False)
                except Exception as exc:
                    failures.append({"family": family, "method": method, "seed": task.seed,
                                     "error": _error_text(exc)})
        return failures
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()


def collect(groups: dict[tuple[str, str], list[Task]], out: Path,
            versions: Sequence[str]) -> dict[tuple[str, str], dict[int, dict[str, Any]]]:
    """The row of every task, under the latest of ``versions`` that has one.

    Parameters
    ----------
    groups : dict
        (family, method) -> tasks.
    out : Path
        The sweep file.
    versions : sequence of str
        Code versions to accept, most recent first.

    Returns
    -------
    dict
        (family, method) -> seed -> row.
    """
    rows = {r["key"]: r for r in read_rows(out)}
    found: dict[tuple[str, str], dict[int, dict[str, Any]]] = {}
    for group, tasks in groups.items():
        found[group] = {}
        for task in tasks:
            row = next((rows[k] for k in (task.key(v) for v in versions) if k in rows), None)
            if row is not None:
                found[group][task.seed] = row
    return found


def _ratio(a: float, b: float) -> float | None:
    return a / b if b > 0 else None


def summarise(found: dict[tuple[str, str], dict[int, dict[str, Any]]],
              failures: list[dict[str, Any]], families: Sequence[str],
              missions: int) -> list[dict[str, Any]]:
    """Per family and method: the figures of the report.

    The best baseline of a family is the baseline with the highest mean reward on the missions
    it shares with the team runs; the ratio to it is of the means over the missions both ran
    (paired means), the worst paired ratio and the wins are per mission.

    Parameters
    ----------
    found : dict
        `collect`'s rows.
    failures : list of dict
        `run`'s failing missions.
    families : sequence of str
        Families in report order.
    missions : int
        Missions asked for per family and method.

    Returns
    -------
    list of dict
        One entry per family and method.
    """
    failed: dict[tuple[str, str], list[dict[str, Any]]] = defaultdict(list)
    for f in failures:
        failed[(f["family"], f["method"])].append(f)
    out = []
    for fam in families:
        runs = {m: found.get((fam, m), {}) for m in METHODS}
        team = runs[TEAM]

        def paired_base_mean(base: str, runs: dict[str, dict[int, dict[str, Any]]] = runs,
                             team: dict[int, dict[str, Any]] = team) -> float:
            shared = [s for s in runs[base] if s in team] or list(runs[base])
            return statistics.fmean(runs[base][s]["reward"] for s in shared)

        seeds_all = {s for rows in runs.values() for s in rows}
        mission_best = {s: max(rows[s]["reward"] for rows in runs.values() if s in rows)
                        for s in seeds_all}
        bases = [b for b in BASELINES if runs[b]]
        best = max(bases, key=paired_base_mean) if bases else None
        for method in METHODS:
            rows = runs[method]
            seeds = sorted(rows)
            entry: dict[str, Any] = {
                "family": fam, "method": method, "asked": missions, "missions": len(seeds),
                "failed": len(failed[(fam, method)]),
                "errors": sorted({f["error"] for f in failed[(fam, method)]}),
                "mean_reward": statistics.fmean(rows[s]["reward"] for s in seeds) if seeds
                else None,
                "near_zero_missions": sum(rows[s]["reward"] < NEAR_ZERO * mission_best[s]
                                          for s in seeds),
                "mission_wall_s_median": statistics.median(rows[s]["wall_time_s"]
                                                           for s in seeds) if seeds else None,
                "solver": rows[seeds[0]]["solver"] if seeds and method == TEAM else None,
                "fallbacks": sum(rows[s].get("fallbacks", 0) for s in seeds),
                "best_baseline": best, "paired_missions": 0,
                "ratio_to_best_baseline_mean": None, "paired_ratio_min": None,
                "worst_paired_seed": None, "wins_vs_best_baseline": None,
            }
            if best is not None and seeds:
                base = runs[best]
                shared = [s for s in seeds if s in base]
                entry["paired_missions"] = len(shared)
                if shared:
                    entry["ratio_to_best_baseline_mean"] = _ratio(
                        statistics.fmean(rows[s]["reward"] for s in shared),
                        statistics.fmean(base[s]["reward"] for s in shared))
                    ratios = {s: _ratio(rows[s]["reward"], base[s]["reward"]) for s in shared}
                    valid = {s: r for s, r in ratios.items() if r is not None}
                    if valid:
                        worst = min(valid, key=lambda s: valid[s])
                        entry["paired_ratio_min"] = valid[worst]
                        entry["worst_paired_seed"] = worst
                    entry["wins_vs_best_baseline"] = sum(
                        rows[s]["reward"] > base[s]["reward"] * (1 + 1e-9) for s in shared)
            out.append(entry)
    return out


def _get(summary: list[dict[str, Any]], fam: str, method: str) -> dict[str, Any]:
    return next(s for s in summary if s["family"] == fam and s["method"] == method)


def _standing(ratio: float) -> str:
    if ratio > 1 + LEVEL:
        return "ahead of"
    if ratio < 1 - LEVEL:
        return "behind"
    return "level with"


def reading(summary: list[dict[str, Any]], found: dict[tuple[str, str], dict[int, Any]],
            families: Sequence[str]) -> dict[str, str]:
    """One sentence per family, composed from the figures (nothing in it is typed by hand).

    Parameters
    ----------
    summary : list of dict
        `summarise`'s entries.
    found : dict
        `collect`'s rows (for the cross-family comparisons).
    families : sequence of str
        Families in report order.

    Returns
    -------
    dict
        Family -> sentence.
    """
    ref = _get(summary, REFERENCE, TEAM) if REFERENCE in families else None
    out = {}
    for fam in families:
        team = _get(summary, fam, TEAM)
        parts = []
        best = team["best_baseline"]
        if team["missions"] == 0:
            parts.append("the team formulation completed no mission")
        elif best is None:
            parts.append(f"the team formulation averages {team['mean_reward']:.1f}, and no "
                         "baseline completed a mission to compare with")
        else:
            r = team["ratio_to_best_baseline_mean"]
            bmean = _get(summary, fam, best)["mean_reward"]
            text = (f"the team formulation averages {team['mean_reward']:.1f} against "
                    f"{bmean:.1f} for {best}, the better baseline here")
            if r is not None:
                wins = team["wins_vs_best_baseline"]
                text += (f": {_standing(r)} it ({r:.3f}x of the paired means over "
                         f"{team['paired_missions']} missions, {wins} "
                         f"win{'' if wins == 1 else 's'}")
                if team["paired_ratio_min"] is not None:
                    text += f", worst mission {team['paired_ratio_min']:.3f}x"
                text += ")"
            if ref is not None and fam != REFERENCE and ref["ratio_to_best_baseline_mean"]:
                text += (f", against {ref['ratio_to_best_baseline_mean']:.3f}x on plain "
                         f"{REFERENCE}")
            parts.append(text)
            other = [b for b in BASELINES if b != best]
            for b in other:
                o = _get(summary, fam, b)
                if o["missions"] and o["ratio_to_best_baseline_mean"] is not None:
                    parts.append(f"{b} reaches {o['ratio_to_best_baseline_mean']:.3f}x of "
                                 f"{best}")
        for method in METHODS:
            s = _get(summary, fam, method)
            if s["failed"]:
                parts.append(f"{method} raised on {s['failed']} of {s['asked']} missions "
                             f"({'; '.join(s['errors'])})")
            if s["near_zero_missions"]:
                parts.append(f"{method} earned under {NEAR_ZERO:.0%} of the best method on "
                             f"{s['near_zero_missions']} of {s['missions']} missions")
        if fam != REFERENCE and REFERENCE in families and same_missions(fam, REFERENCE):
            parts += _against_reference(fam, found)
        if fam == "m4n16-moving-known" and "m4n16-moving" in families:
            parts += _known_vs_observed(found)
        sentence = "; ".join(parts)
        out[fam] = sentence[0].upper() + sentence[1:] + "."
    return out


def same_missions(fam: str, other: str) -> bool:
    """Whether two families differ only in mission-model parameters (so that a seed draws the
    same vehicles and targets in both, with or without the features)."""
    a, b = family_params(get_family(fam)), family_params(get_family(other))
    return all(k in MODEL_PARAMETERS for k in a if k != "name" and a[k] != b[k])


def _against_reference(fam: str, found: dict[tuple[str, str], dict[int, Any]]) -> list[str]:
    """Each method's mean on this family over its mean on the same missions without it."""
    ratios = []
    for method in METHODS:
        here, ref = found.get((fam, method), {}), found.get((REFERENCE, method), {})
        shared = [s for s in here if s in ref]
        if shared:
            base = statistics.fmean(ref[s]["reward"] for s in shared)
            if base > 0:
                ratio = statistics.fmean(here[s]["reward"] for s in shared) / base
                ratios.append(f"{method} {ratio:.3f}x")
    if not ratios:
        return []
    return [f"against the same missions without the features ({REFERENCE}), the means are "
            + ", ".join(ratios)]


def _known_vs_observed(found: dict[tuple[str, str], dict[int, Any]]) -> list[str]:
    """The two moving families draw the same missions: compare each method across them."""
    parts = []
    for method in METHODS:
        obs, known = found.get(("m4n16-moving", method), {}), found.get(
            ("m4n16-moving-known", method), {})
        shared = [s for s in known if s in obs]
        if not shared:
            continue
        a = statistics.fmean(obs[s]["reward"] for s in shared)
        b = statistics.fmean(known[s]["reward"] for s in shared)
        same = all(obs[s]["reward"] == known[s]["reward"] for s in shared)
        if same:
            parts.append(f"{method}'s rewards are identical with the motion known and observed "
                         f"(the same {len(shared)} missions)")
        elif a > 0:
            better = sum(known[s]["reward"] > obs[s]["reward"] for s in shared)
            parts.append(f"knowing the motion moves {method}'s mean from {a:.1f} to {b:.1f} "
                         f"({b / a:.3f}x, better on {better} of the same {len(shared)} "
                         "missions)")
    return parts


def describe(fam: str) -> str:
    """A family's parameters that differ from plain m4n16's."""
    base, params = family_params(get_family(REFERENCE)), family_params(get_family(fam))
    diff = [f"{k}={v}" for k, v in params.items() if k != "name" and base.get(k) != v]
    return ", ".join(diff) or "plain m4n16"


def markdown(summary: list[dict[str, Any]], sentences: dict[str, str],
             failures: list[dict[str, Any]], families: Sequence[str], command: str,
             versions: Sequence[str]) -> str:
    """The report.

    Parameters
    ----------
    summary : list of dict
        `summarise`'s entries.
    sentences : dict
        `reading`'s sentences.
    failures : list of dict
        `run`'s failing missions.
    families : sequence of str
        Families in report order.
    command : str
        The command line.
    versions : sequence of str
        The code version(s) the rows come from.

    Returns
    -------
    str
        Markdown text.
    """
    f = lambda v, d=3: "-" if v is None else f"{v:.{d}f}"  # noqa: E731
    team_solver = get_formulation(TEAM).default_solver
    lines = [
        "# Mission-model features: CRH against the baselines",
        "",
        f"Command: `{command}`  ",
        f"Code version {' then '.join(dict.fromkeys(versions))}, "
        f"{platform.processor() or platform.machine()}, Python {platform.python_version()}.",
        "",
        f"Families (`crh_opt.workflow.families`; all M = 4 unless said, N = 16, area 40, T = 400; "
        f"`{REFERENCE}` without the features for reference):",
        "",
        *[f"- `{fam}`: {describe(fam)}" for fam in families if fam != REFERENCE],
        "",
        f"Methods: `team` (the CRH controller, team formulation, its default solver "
        f"`{team_solver}`), and the baseline policies `routing` (OR-Tools team orienteering "
        "with decaying rewards, re-planned at events; pairs by distance, and with "
        "`grouping=search` the team formulation's searched grouping) and `assignment` (the "
        "step model's best sequence, re-planned at events). Rewards are expected rewards "
        "from the exact simulator. The best baseline is the one with the highest mean on "
        "the missions it shares with `team`; `/ best baseline` is the ratio of paired "
        "means, `worst paired` the lowest per-mission ratio (missions where the best "
        "baseline earned nothing are left out of it), wins are missions above the best "
        f"baseline; a mission where a method earns under {NEAR_ZERO:.0%} of the best "
        "method's reward counts as near zero for it. Mission seconds are wall time on a "
        "2-worker sweep of a shared machine: indicative only.",
        "",
        "## Reward per family",
        "",
        "| family | method | missions | mean reward | / best baseline (paired means) | worst "
        f"paired | wins | missions < {NEAR_ZERO:.0%} of the best | median mission s |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for s in summary:
        n = f"{s['missions']}/{s['asked']}" + (f" ({s['failed']} raised)" if s["failed"] else "")
        ratio = (f"{f(s['ratio_to_best_baseline_mean'])} ({s['best_baseline']}, "
                 f"{s['paired_missions']} paired)" if s["best_baseline"] else "-")
        wins = ("-" if s["wins_vs_best_baseline"] is None
                else f"{s['wins_vs_best_baseline']}/{s['paired_missions']}")
        lines.append(
            f"| {s['family']} | {s['method']} | {n} | {f(s['mean_reward'], 1)} | {ratio} | "
            f"{f(s['paired_ratio_min'])} | {wins} | {s['near_zero_missions']} | "
            f"{f(s['mission_wall_s_median'], 2)} |")
    lines += ["", "## What the numbers say", ""]
    lines += [f"- **{fam}**: {sentences[fam]}" for fam in families]
    lines += ["", "## Missions that raised", ""]
    if failures:
        lines += ["| family | method | seed | error |", "|---|---|---|---|"]
        lines += [f"| {x['family']} | {x['method']} | {x['seed']} | "
                  f"{x['error'].replace('|', '/')} |" for x in failures]
    else:
        lines.append("None: every method completed every mission.")
    lines.append("")
    return "\n".join(lines)


def configure(parser: argparse.ArgumentParser) -> None:
    """The benchmark's options."""
    parser.add_argument("--quick", action="store_true",
                        help=f"{QUICK_MISSIONS} missions per family and method")
    parser.add_argument("--workers", type=int, default=2, help="local Dask workers (0: none)")
    parser.add_argument("--sweep", default=str(ROOT / "reports" / "sweeps"
                                               / "model_features.jsonl"))
    parser.add_argument("--no-reference", action="store_true",
                        help=f"leave out the plain {REFERENCE} reference runs")


def run_benchmark(args: argparse.Namespace, command: str) -> Report:
    """Run every family and method; the report holds any method that raised."""
    missions = QUICK_MISSIONS if args.quick else MISSIONS
    families = list(FAMILIES) if args.no_reference else [*FAMILIES, REFERENCE]
    groups = {(fam, m): tasks_for(fam, m, missions) for fam in families for m in METHODS}
    sweep = Path(args.sweep)
    sweep.parent.mkdir(parents=True, exist_ok=True)
    start_version = code_version()
    failures = run(groups, sweep, args.workers, sys.stderr.isatty())
    end_version = code_version()
    if end_version != start_version:
        print(f"the code changed during the run ({start_version} -> {end_version}): rows of "
              "both versions are reported", file=sys.stderr)
    versions = [end_version, start_version]
    found = collect(groups, sweep, versions)
    used = [v for v in dict.fromkeys((start_version, end_version))
            if any(r["code_version"] == v for rows in found.values() for r in rows.values())]
    summary = summarise(found, failures, families, missions)
    sentences = reading(summary, found, families)
    for fam in families:
        print(f"{fam}: {sentences[fam]}")
    doc = {"code_versions": used or [end_version], "missions": missions,
           "families": {fam: family_params(get_family(fam)) for fam in families},
           "summary": summary, "reading": sentences, "failures": failures}
    return Report(doc, markdown(summary, sentences, failures, families, command,
                                used or [end_version]))


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and write the report (`benchmarks.common.main`).

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit status: 0, also when a method raised on some missions (they are in the report).
    """
    return common.main("bench_model", __doc__ or "", configure, run_benchmark, argv,
                       out="model_features")


if __name__ == "__main__":
    raise SystemExit(main())
