"""The sandwich at team scale: best feasible reward, CRH, and the certified bound, per mission.

Command: ``python -m benchmarks.bench_sandwich [--missions K] [--reuse-feasible] [--workers W]``.
Writes ``reports/sandwich.md`` and ``reports/sandwich.json``. ``--reuse-feasible`` takes the
team and routing rewards of the rows already in ``reports/sandwich.json`` (the simulations are
deterministic) and recomputes only the certified bound, for a change to the bound alone;
``--families m4n16,m10n50`` runs only those families and keeps the other rows of the report.

On the team families of the team-scale issue (`crh_opt.workflow.families`: ``m4n16``, ``m10n50``,
``m50n200``, area 20 sqrt(N/4), T = 400) each mission is simulated under the team formulation
(``recommended``'s team counterpart, `--formulation team`) and the routing policy (OR-Tools
team orienteering re-planned at events; at m50n200 its first-solution setting, as in
`benchmarks.bench_scale`), with pairs by distance and with the team formulation's searched
grouping (``grouping=search``); the best of the three is the *best feasible* value, a
simulated expected reward. The certified bound (`bounds.certified`) holds for every controller; the
optimum lies between the two, so ``certified / best feasible`` is the most either can be off.
The simple bound (each target at its earliest possible capture) is printed beside it. The step
model's bounds are not in this table: at M > 2 the step model moves one pair at a time and
bounds a different quantity.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
FAMILIES_RUN = {"m4n16": 10, "m10n50": 5, "m50n200": 5}
FAST_ROUTING = {"m50n200": "routing:solution_limit=1,gls_solutions=0,neighbors=10"}
TARGETS = {"m10n50": 1.3, "m50n200": 1.5}
# Certified-bound options per family. Finer helper rings and a larger ng memory tighten the
# bound by about 4-5 % at m10n50 for about 3x the time (13 -> 38 s a mission); they were tried
# against the 5,179 stored simulations of `benchmarks.bench_certified` (``--recheck``,
# reports/certified_recheck.md). m50n200 keeps the defaults (about 100 pricing passes of 3 s
# each already), and meets its target with them.
FINE = {"helper_levels": "0.9/0.6/0.3/0.1/0.03", "ng_size": 4}
CERTIFIED_OPTIONS: dict[str, dict[str, Any]] = {"m4n16": FINE, "m10n50": FINE}


def run(family: str, seed: int, feasible: dict[str, float] | None = None) -> dict[str, Any]:
    """One mission's row.

    Parameters
    ----------
    family : str
        Registered family.
    seed : int
        Mission seed.
    feasible : dict, optional
        ``team`` and ``routing`` rewards of an earlier run of this mission (not simulated again).

    Returns
    -------
    dict
        Rewards, bounds, ratios and times.
    """
    from crh_opt.api import simulate
    from crh_opt.workflow.bounding import compute_bound
    from crh_opt.workflow.families import FAMILIES

    sc = FAMILIES[family].generate(seed)
    policy = FAST_ROUTING.get(family, "routing")
    if feasible is None:
        team = simulate(sc, None, None, "team", seed).total_reward
        routing = simulate(sc, seed=seed, policy=policy).total_reward
        searched = simulate(sc, seed=seed, policy=policy + (",grouping=search" if ":" in policy
                                                            else ":grouping=search")).total_reward
    else:
        team, routing = feasible["team"], feasible["routing"]
        searched = feasible.get("routing_searched", routing)
    cert = compute_bound(sc, "certified", CERTIFIED_OPTIONS.get(family))
    best = max(team, routing, searched)
    return {"family": family, "seed": seed, "team": team,
            "routing": routing, "routing_searched": searched, "best_feasible": best,
            "certified": cert.bound, "simple": cert.info.get("simple"),
            "status": cert.status, "certified_s": cert.elapsed_s,
            "certified_options": CERTIFIED_OPTIONS.get(family, {}),
            "iterations": cert.info.get("iterations"),
            "ratio": cert.bound / best if cert.bound is not None and best > 0 else None}


def main(argv: list[str] | None = None) -> int:
    """Run and write the report (module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--missions", type=int, default=None,
                    help="missions per family (default: 10, 5 and 1)")
    ap.add_argument("--out", default=str(ROOT / "reports" / "sandwich"))
    ap.add_argument("--reuse-feasible", action="store_true",
                    help="take the simulated rewards from the existing report's rows")
    ap.add_argument("--workers", type=int, default=1,
                    help="missions run in parallel (dask.distributed), one core each")
    ap.add_argument("--families", default=None,
                    help="comma-separated families to run; the other families' rows are "
                         "kept from the existing report")
    args = ap.parse_args(argv)
    run_only = set(args.families.split(",")) if args.families else set(FAMILIES_RUN)
    unknown = run_only - set(FAMILIES_RUN)
    if unknown:
        print(f"error: --families: unknown {', '.join(sorted(unknown))} (choose from "
              f"{', '.join(FAMILIES_RUN)})", file=sys.stderr)
        return 2
    old: dict[tuple[str, int], dict[str, Any]] = {}
    before: dict[str, Any] = {}
    if args.reuse_feasible or args.families:
        before = json.loads(Path(args.out + ".json").read_text())
        for r in before["rows"]:
            old[(r["family"], r["seed"])] = r
    started = time.perf_counter()
    tasks = [(fam, seed, old.get((fam, seed)) if args.reuse_feasible else None)
             for fam, k in FAMILIES_RUN.items() if fam in run_only
             for seed in range(args.missions or k)]
    if args.workers > 1:
        from dask.distributed import Client, LocalCluster

        with LocalCluster(n_workers=args.workers, threads_per_worker=1,
                          processes=True) as cluster, Client(cluster) as client:
            # Longest first (missions to simulate, then the largest families), so that the
            # workers finish together; the rows keep the table's order.
            fams = list(FAMILIES_RUN)
            order = sorted(range(len(tasks)), key=lambda i: (tasks[i][2] is not None,
                                                             -fams.index(tasks[i][0])))
            futures = {i: client.submit(run, *tasks[i], pure=False) for i in order}
            rows = [futures[i].result() for i in range(len(tasks))]
    else:
        rows = [run(*t) for t in tasks]
    rows += [r for (fam, _), r in old.items() if fam not in run_only]
    rows.sort(key=lambda r: (list(FAMILIES_RUN).index(r["family"]), r["seed"]))
    for r in rows:
        print(f"{r['family']} {r['seed']}: best feasible {r['best_feasible']:.1f}, certified "
              f"{r['certified']:.1f} ({r['ratio']:.3f}, {r['certified_s']:.0f} s)")
    doc = summarise(rows, time.perf_counter() - started,
                    "python -m benchmarks.bench_sandwich " + " ".join(sys.argv[1:]))
    kept = sorted({fam for fam, _ in old} - run_only, key=list(FAMILIES_RUN).index)
    if kept:
        # Where the kept rows come from: the earlier report's own command, or for rows it had
        # kept itself, their source.
        sources: dict[str, list[str]] = {}
        for fam, cmd in _sources(before).items():
            if fam in kept:
                sources.setdefault(cmd, []).append(fam)
        doc["kept"] = [{"families": fams, "command": cmd} for cmd, fams in sources.items()]
    Path(args.out + ".json").write_text(json.dumps(doc, indent=1) + "\n")
    Path(args.out + ".md").write_text(markdown(doc))
    print(markdown(doc))
    return 0


def summarise(rows: list[dict[str, Any]], wall: float, command: str) -> dict[str, Any]:
    """Per family: median and max of certified / best feasible, and the targets."""
    fams = []
    for fam in dict.fromkeys(r["family"] for r in rows):
        rs = [r for r in rows if r["family"] == fam and r["ratio"] is not None]
        ratios = [r["ratio"] for r in rs]
        med = statistics.median(ratios)
        limit = TARGETS.get(fam)
        fams.append({"family": fam, "missions": len(rs), "ratio_median": med,
                     "ratio_max": max(ratios),
                     "simple_ratio_median": statistics.median(
                         [r["simple"] / r["best_feasible"] for r in rs]),
                     "certified_s_median": statistics.median([r["certified_s"] for r in rs]),
                     "target": limit, "met": None if limit is None else med <= limit})
    options = {f["family"]: CERTIFIED_OPTIONS.get(f["family"], {}) for f in fams}
    for r in rows:
        # Rows kept from a run with other options say so; the table names one set per family.
        options[r["family"]] = r.get("certified_options", options[r["family"]])
    return {"command": command, "wall_s": wall, "families": fams, "rows": rows,
            "certified_options": options}


def _kept(doc: dict[str, Any]) -> list[dict[str, Any]]:
    """The report's kept-row sources, as a list (older reports hold one dict)."""
    kept = doc.get("kept") or []
    return [kept] if isinstance(kept, dict) else list(kept)


def _sources(doc: dict[str, Any]) -> dict[str, str]:
    """Family -> the command that computed its rows in the report ``doc``."""
    out = {r["family"]: doc["command"] for r in doc.get("rows", [])}
    for k in _kept(doc):
        out.update(dict.fromkeys(k["families"], k["command"]))
    return out


def markdown(doc: dict[str, Any]) -> str:
    """The report."""
    lines = ["# Sandwich at team scale: best feasible against the certified bound", "",
             f"Command: `{doc['command']}` ({doc['wall_s']:.0f} s)."
             + "".join(f" Rows of {', '.join(k['families'])} kept from `{k['command']}`."
                       for k in _kept(doc)), "",
             "Best feasible: the best of the team formulation and the routing policy (pairs by "
             "distance, and the team formulation's searched grouping, `grouping=search`), "
             "simulated. Certified: `bounds.certified`, valid for every controller; "
             "options: " + "; ".join(
                 f"{fam}: " + (", ".join(f"{k}={v}" for k, v in opts.items()) or "defaults")
                 for fam, opts in doc.get("certified_options", {}).items()) + ".", "",
             "| family | missions | certified / best feasible, median | max | simple bound / "
             "best feasible | certified s (median) | target | met |",
             "|---|---|---|---|---|---|---|---|"]
    for f in doc["families"]:
        target = "-" if f["target"] is None else f"<= {f['target']}"
        met = "-" if f["met"] is None else ("yes" if f["met"] else "**no**")
        lines.append(f"| {f['family']} | {f['missions']} | {f['ratio_median']:.3f} | "
                     f"{f['ratio_max']:.3f} | {f['simple_ratio_median']:.3f} | "
                     f"{f['certified_s_median']:.0f} | {target} | {met} |")
    lines += ["", "| family | seed | team | routing | routing, searched grouping | best feasible "
              "| certified | ratio | CG iterations | status |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    for r in doc["rows"]:
        searched = r.get("routing_searched")
        lines.append(f"| {r['family']} | {r['seed']} | {r['team']:.1f} | {r['routing']:.1f} | "
                     f"{'-' if searched is None else f'{searched:.1f}'} | "
                     f"{r['best_feasible']:.1f} | {r['certified']:.1f} | {r['ratio']:.3f} | "
                     f"{r['iterations']} | {r['status']} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    raise SystemExit(main())
