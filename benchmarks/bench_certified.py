"""Try to break the certified bound: simulate many missions and check none exceeds it.

Command: ``python -m benchmarks.bench_certified [--missions N] [--workers W]``. Writes
``reports/certified.md`` and ``reports/certified.json``; each scenario's row is appended to
``reports/certified_rows.jsonl`` as it finishes, so a run stopped early (Ctrl-C, a kill) is
resumed by the same command, and ``--report-only`` summarises the rows so far.

``--recheck "helper_levels=0.9/0.6/0.3/0.1/0.03,ng_size=4"`` simulates nothing: it recomputes
every stored scenario's bound with those options (`bounds.options.CertifiedOptions`) and checks
the same simulated rewards against it, writing ``reports/certified_recheck.md`` and ``.json``.
The bound is valid for every option value by its derivation; this is how a non-default setting
(the sandwich benchmark's, `benchmarks.bench_sandwich`) is tried against thousands of missions
without simulating them again.

For every family without moving targets (`crh_opt.workflow.families.FAMILIES`; the bound
refuses moving targets) and mission seed, the certified bound is computed once
(`bounds.certified`) and the mission is simulated under a rotation of controllers: every
registered formulation with its default solver, the other P_k solvers on the paper's
formulation, and both baseline policies. The missions are shared out by ``SHARE`` (a
team-scale mission costs about 20 small ones): at the default 5,200 every family has at least
a dozen scenarios and the small ones most of the count.
A violation is a mission whose expected reward exceeds the bound by more than 1e-9 relative.
The report gives the number of missions, violations (must be 0), and per family the median
and maximum of reward / bound and of bound / best reward seen (how useful the bound is).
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

# (policy, formulation, solver): each runs on every mission it is given.
CONTROLLERS: list[tuple[str, str | None, str | None]] = [
    ("crh", "paper", "grid"), ("crh", "recommended", None), ("crh", "team", None),
    ("crh", "consistent", None), ("crh", "turn-cost", None), ("crh", "wait", None),
    ("crh", "lookahead", None), ("crh", "lookahead-visits", None),
    ("crh", "paper", "multistart"), ("crh", "paper", "ipopt"), ("crh", "paper", "scipy-de"),
    ("routing", None, None), ("assignment", None, None),
]
# Small and mid-size families: many missions in little time; the team sizes are in
# bench_scale's reports. Moving-target families are left out (the bound refuses them).
FAMILY_NAMES = ["m2n1", "m2n4", "m2n8", "m2n6-emerging", "m3n6-failures",
                "m3n6-emerging-failures", "m4n16", "m4n16-emerging-failures", "m6n16-b3",
                "m4n16-vanishing", "m4n16-joining"]
# Each family's share of the missions. A mission at M = 4, N = 16 costs about 20 times one at
# M <= 3, N <= 8, so the team families get fewer (still a dozen scenarios each) and the small
# ones the bulk of the count.
SHARE = {"m2n1": 13, "m2n4": 17, "m2n8": 15, "m2n6-emerging": 15, "m3n6-failures": 13,
         "m3n6-emerging-failures": 13, "m4n16": 2.3, "m4n16-emerging-failures": 2.3,
         "m6n16-b3": 1.0, "m4n16-vanishing": 2.3, "m4n16-joining": 2.3}
# The expensive controllers run on the two smallest families only.
SLOW = {("crh", "paper", "ipopt"), ("crh", "paper", "scipy-de"), ("assignment", None, None)}
SMALL = ("m2n1", "m2n4")
# Teams of 3: the compiled J of the pair formulations does not model b > 2 and they fall back
# to the (slow) one objective; the team formulation and routing model it.
ONLY: dict[str, list[tuple[str, str | None, str | None]]] = {
    "m6n16-b3": [("crh", "team", None), ("routing", None, None)]}


def run_mission(family: str, seed: int, controllers: list[tuple[str, str | None, str | None]]
                ) -> dict[str, Any]:
    """Bound one mission and simulate it under each controller.

    Parameters
    ----------
    family : str
        Registered family.
    seed : int
        Mission seed (the scenario and the controllers' seed).
    controllers : list of tuple
        ``(policy, formulation, solver)`` triples.

    Returns
    -------
    dict
        The bound, its time and status, and one reward per controller.
    """
    from crh_opt.api import simulate
    from crh_opt.workflow.bounding import compute_bound
    from crh_opt.workflow.families import FAMILIES

    sc = FAMILIES[family].generate(seed)
    b = compute_bound(sc, "certified")
    runs = []
    for policy, formulation, solver in controllers:
        res = simulate(sc, solver, None, formulation, seed, policy=policy)
        runs.append({"policy": policy, "formulation": formulation, "solver": solver,
                     "reward": res.total_reward})
    return {"family": family, "seed": seed, "bound": b.bound, "status": b.status,
            "bound_s": b.elapsed_s, "runs": runs}


def recheck_row(row: dict[str, Any], options: dict[str, Any]) -> dict[str, Any]:
    """One stored scenario's row with its bound recomputed under ``options``.

    Parameters
    ----------
    row : dict
        A row of ``certified_rows.jsonl`` (its simulated rewards are kept).
    options : dict
        Certified-bound options, as on the command line.

    Returns
    -------
    dict
        The row with ``bound``, ``status`` and ``bound_s`` replaced and the stored bound as
        ``bound_default``.
    """
    from crh_opt.workflow.bounding import compute_bound
    from crh_opt.workflow.families import FAMILIES

    b = compute_bound(FAMILIES[row["family"]].generate(row["seed"]), "certified", options)
    return {**row, "bound_default": row["bound"], "bound": b.bound, "status": b.status,
            "bound_s": b.elapsed_s}


def plan(missions: int) -> list[tuple[str, int, list[tuple[str, str | None, str | None]]]]:
    """Spread ``missions`` simulated missions over the families, each a rotation of controllers.

    Parameters
    ----------
    missions : int
        Simulated missions wanted in all.

    Returns
    -------
    list of tuple
        ``(family, seed, controllers)`` tasks.
    """
    total = sum(SHARE.values())
    lists = []
    for f in FAMILY_NAMES:
        ctrl = ONLY.get(f) or [c for c in CONTROLLERS if f in SMALL or c not in SLOW]
        seeds = max(1, round(missions * SHARE[f] / total / len(ctrl)))
        lists.append([(f, s, ctrl) for s in range(seeds)])
    # Round robin over the families, so that a run stopped early covers all of them.
    tasks = []
    for k in range(max(len(x) for x in lists)):
        tasks += [x[k] for x in lists if k < len(x)]
    return tasks


def main(argv: list[str] | None = None) -> int:
    """Run the check and write the report (module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--missions", type=int, default=5200)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default=str(ROOT / "reports" / "certified"))
    ap.add_argument("--report-only", action="store_true",
                    help="summarise the rows written so far, run nothing")
    ap.add_argument("--recheck", metavar="OPTIONS",
                    help="recompute the stored scenarios' bounds with these options "
                         "(key=value,...) and check the stored rewards against them")
    args = ap.parse_args(argv)
    rows_path = Path(args.out + "_rows.jsonl")
    if args.recheck:
        return recheck(rows_path, args.recheck, args.workers, args.out + "_recheck")
    done = {}
    if rows_path.exists():
        for line in rows_path.read_text().splitlines():
            r = json.loads(line)
            done[(r["family"], r["seed"])] = r
    tasks = [t for t in plan(args.missions) if (t[0], t[1]) not in done]
    started = time.perf_counter()
    if tasks and not args.report_only:
        with rows_path.open("a") as out:
            if args.workers > 1:
                from dask.distributed import Client, LocalCluster, as_completed

                with LocalCluster(n_workers=args.workers, threads_per_worker=1,
                                  processes=True) as cluster, Client(cluster) as client:
                    futures = [client.submit(run_mission, *t, pure=False) for t in tasks]
                    for fut in as_completed(futures):
                        out.write(json.dumps(fut.result()) + "\n")
                        out.flush()
            else:
                for t in tasks:
                    out.write(json.dumps(run_mission(*t)) + "\n")
                    out.flush()
    rows = [json.loads(line) for line in rows_path.read_text().splitlines()]
    wall = time.perf_counter() - started
    doc = summarise(rows, wall)
    Path(args.out + ".json").write_text(json.dumps(doc, indent=1) + "\n")
    Path(args.out + ".md").write_text(markdown(doc))
    print(markdown(doc))
    return 0 if doc["violations"] == 0 else 1


def recheck(rows_path: Path, text: str, workers: int, out: str) -> int:
    """The ``--recheck`` run (module docstring); exit status 1 on any violation."""
    from crh_opt.options import parse_pairs

    options = parse_pairs(text.split(","), "--recheck")
    rows = [json.loads(line) for line in rows_path.read_text().splitlines()]
    rows = [r for r in rows if r["bound"] is not None]
    started = time.perf_counter()
    if workers > 1:
        from dask.distributed import Client, LocalCluster

        with LocalCluster(n_workers=workers, threads_per_worker=1,
                          processes=True) as cluster, Client(cluster) as client:
            new = client.gather([client.submit(recheck_row, r, options, pure=False)
                                 for r in rows])
    else:
        new = [recheck_row(r, options) for r in rows]
    doc = summarise(new, time.perf_counter() - started)
    doc["options"] = text
    ratios = [r["bound"] / r["bound_default"] for r in new
              if r["bound"] is not None and r["bound_default"]]
    doc["bound_over_default_median"] = statistics.median(ratios)
    doc["bound_over_default_min"] = min(ratios)
    Path(out + ".json").write_text(json.dumps(doc, indent=1) + "\n")
    text_md = markdown(doc).replace(
        "# The certified bound, tried on simulated missions",
        f"# The certified bound with `{text}`, re-checked on the same simulated missions\n\n"
        f"Bound / default bound: median {doc['bound_over_default_median']:.3f}, least "
        f"{doc['bound_over_default_min']:.3f}.")
    Path(out + ".md").write_text(text_md)
    print(text_md)
    return 0 if doc["violations"] == 0 else 1


def summarise(rows: list[dict[str, Any]], wall: float) -> dict[str, Any]:
    """Violations and usefulness per family."""
    violations: list[dict[str, Any]] = []
    fams: dict[str, dict[str, list[float]]] = {}
    simulated = 0
    for r in rows:
        if r["bound"] is None:
            continue
        best = max(x["reward"] for x in r["runs"])
        simulated += len(r["runs"])
        for x in r["runs"]:
            if x["reward"] > r["bound"] * (1 + 1e-9) + 1e-9:
                violations.append({**x, "family": r["family"], "seed": r["seed"],
                                   "bound": r["bound"]})
        f = fams.setdefault(r["family"], {"ratio": [], "useful": [], "bound_s": []})
        f["ratio"].extend(x["reward"] / r["bound"] for x in r["runs"] if r["bound"] > 0)
        if best > 0:
            f["useful"].append(r["bound"] / best)
        f["bound_s"].append(r["bound_s"])
    families = []
    for name, f in fams.items():
        families.append({
            "family": name, "missions": len(f["useful"]), "simulated": len(f["ratio"]),
            "reward_over_bound_max": max(f["ratio"]),
            "reward_over_bound_median": statistics.median(f["ratio"]),
            "bound_over_best_median": statistics.median(f["useful"]),
            "bound_over_best_max": max(f["useful"]),
            "bound_s_median": statistics.median(f["bound_s"])})
    useful = [u for f in fams.values() for u in f["useful"]]
    return {"command": "python -m benchmarks.bench_certified " + " ".join(sys.argv[1:]),
            "simulated_missions": simulated, "scenarios": len(rows),
            "violations": len(violations), "violation_rows": violations[:20],
            "bound_over_best_median": statistics.median(useful) if useful else None,
            "families": families, "wall_s": wall}


def markdown(doc: dict[str, Any]) -> str:
    """The report."""
    lines = ["# The certified bound, tried on simulated missions", "",
             f"Command: `{doc['command']}` (this part {doc['wall_s']:.0f} s; rows in "
             f"`reports/certified_rows.jsonl`).", "",
             f"{doc['simulated_missions']} simulated missions on {doc['scenarios']} scenarios "
             f"(every formulation with its default solver, every P_k solver on `paper`, both "
             f"baseline policies): **{doc['violations']} exceed the bound**.", "",
             f"Median bound / best simulated reward of a scenario: "
             f"{doc['bound_over_best_median']:.3f}.", "",
             "| family | scenarios | simulated | reward / bound max | median | bound / best "
             "median | max | bound s (median) |", "|---|---|---|---|---|---|---|---|"]
    for f in doc["families"]:
        lines.append(f"| {f['family']} | {f['missions']} | {f['simulated']} | "
                     f"{f['reward_over_bound_max']:.3f} | {f['reward_over_bound_median']:.3f} | "
                     f"{f['bound_over_best_median']:.3f} | {f['bound_over_best_max']:.3f} | "
                     f"{f['bound_s_median']:.2f} |")
    lines += ["", "Moving-target families are not listed: the certified bound refuses them "
              "(status `unsupported`).", ""]
    return "\n".join(lines)


if __name__ == "__main__":
    raise SystemExit(main())
