"""Compare the P_k solvers on seeded random instances posed at states of real missions.

Usage: python -m benchmarks.bench_solvers [--quick] [--per-class K] [--seed S] [--out PREFIX]

Instances (`bench_solvers_instances`): M in {2, 3, 4} vehicles, N in {4, 8, 16} active targets,
each P_k posed at a state drawn from a simulated mission (t = 0 and later). Every solver runs on
every instance; the best value any of them found, including a very fine refined grid, is the
reference of the gaps. Times are each result's own ``elapsed_s`` (solvers carry their stats),
after a warm-up pass (numba code loaded, IPOPT nlpsol built: "a reused solver"). The process is
pinned to one core. Prints every figure and writes PREFIX.md and PREFIX.json (default
reports/solvers).
"""

from __future__ import annotations

import os

# One core, as the speed targets are stated: pin threads before numpy/numba start their pools.
for _var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numba as nb  # noqa: E402
import numpy as np  # noqa: E402

from benchmarks import common  # noqa: E402
from benchmarks.bench_solvers_instances import Instance, make_instances  # noqa: E402
from crh_opt.crh.problem import PkProblem  # noqa: E402
from crh_opt.crh.solving import make_solver  # noqa: E402
from solvers.features import features  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
MS = (2, 3, 4)
NS = (4, 8, 16)
WITHIN = 1e-3  # "within 0.1 %"
# Solvers compared (label, registry name, options). The last ones are references.
ENTRIES: list[tuple[str, str, dict[str, Any]]] = [
    ("grid", "grid", {}),
    ("grid-360", "grid", {"resolution": 360}),
    ("ipopt", "ipopt", {}),
    ("multistart", "multistart", {}),
    ("scipy-de", "scipy-de", {}),
]
# Very fine grid: full product, refined (the reference for the gaps, and the M = 4 full grid).
FINE = {2: {"resolution": 720}, 3: {"resolution": 144}, 4: {"resolution": 72}}
TARGETS = {"grid360_ms": 4.0, "grid_vs_loop": 3.0, "ipopt_ms": 5.0, "multistart_share": 0.99,
           "multistart_m4_ratio": 0.1, "fig4_solver_s": 0.5}


# -- the reference: a straightforward compiled scalar loop over the same grid ------------------
@nb.njit(cache=True)
def scalar_grid_loop(angles, pos, reach, speeds, t_end, y, r_max, deadline, alpha, beta, offset,
                     d_star, p_max, p_min, decay):  # pragma: no cover - compiled
    """Best cell of the M = 2 grid, scoring every cell from scratch (sqrt/exp per term)."""
    k = angles.shape[0]
    n = y.shape[0]
    c = np.cos(angles)
    s = np.sin(angles)
    best = -np.inf
    bi = 0
    bk = 0
    for i0 in range(k):
        x0 = pos[0, 0] + c[i0] * reach[0]
        y0 = pos[0, 1] + s[i0] * reach[0]
        for i1 in range(k):
            x1 = pos[1, 0] + c[i1] * reach[1]
            y1 = pos[1, 1] + s[i1] * reach[1]
            total = 0.0
            for j in range(n):
                d0 = math.sqrt((x0 - y[j, 0]) ** 2 + (y0 - y[j, 1]) ** 2)
                d1 = math.sqrt((x1 - y[j, 0]) ** 2 + (y1 - y[j, 1]) ** 2)
                if d1 / speeds[1] < d0 / speeds[0]:
                    a, b, da, db = 1, 0, d1, d0
                else:
                    a, b, da, db = 0, 1, d0, d1
                lt = max(da - offset[j], 0.0) / speeds[a]
                tau = t_end + lt
                if tau <= deadline[j]:
                    r = r_max[j] * (1.0 - alpha[j] * tau / deadline[j])
                else:
                    r = r_max[j] * (1.0 - alpha[j]) * math.exp(-beta[j] * (tau - deadline[j]))
                hd = max(db - speeds[b] * lt, 0.0)
                if hd < d_star[j, a, b]:
                    p = p_max[j, a, b]
                else:
                    p = p_min[j, a, b] + (p_max[j, a, b] - p_min[j, a, b]) * math.exp(
                        -decay[j, a, b] * (hd - d_star[j, a, b]))
                total += r * p
            if total > best:
                best = total
                bi = i0
                bk = i1
    return best, bi, bk


def loop_solve(problem: PkProblem, resolution: int) -> tuple[float, float]:
    """Time the scalar loop on ``problem``; returns (seconds, best value).

    Parameters
    ----------
    problem : PkProblem
        An M = 2 problem of the ``paper`` or ``consistent`` formulation.
    resolution : int
        Headings per vehicle.

    Returns
    -------
    tuple of float
        Wall time of the loop (including its setup) and the best grid value.
    """
    assert problem.num_vehicles == 2 and not features(problem) - {"capture_offset"}
    tg = problem.targets
    started = time.perf_counter()
    angles = -np.pi + 2.0 * np.pi * np.arange(resolution) / resolution
    best, _, _ = scalar_grid_loop(angles, problem.positions, problem.reach, problem.speeds,
                                  problem.time + problem.horizon, tg.positions, tg.r_max,
                                  tg.deadline, tg.alpha, tg.beta, tg.capture_offset, tg.d_star,
                                  tg.p_max, tg.p_min, tg.decay)
    return time.perf_counter() - started, float(best)


# -- running ------------------------------------------------------------------------------------
def quantile(values: list[float], q: float) -> float:
    """The q-quantile (linear interpolation) of ``values``.

    Parameters
    ----------
    values : list of float
        Samples.
    q : float
        In [0, 1].

    Returns
    -------
    float
        The quantile (nan when empty).
    """
    return float(np.quantile(values, q)) if values else math.nan


def run(args: argparse.Namespace) -> dict[str, Any]:
    """Run every measurement and return the report document.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed command line.

    Returns
    -------
    dict
        The JSON report.
    """
    t_start = time.perf_counter()
    instances: list[Instance] = []
    for m in MS:
        for n in NS:
            instances += make_instances(args.seed, m, n, args.per_class)
    steps = [i.step for i in instances]
    print(f"{len(instances)} instances in {time.perf_counter() - t_start:.1f} s "
          f"(mission step of the state: median {statistics.median(steps):.0f}, "
          f"{sum(s > 0 for s in steps)} of {len(steps)} after t = 0)")
    rng = np.random.default_rng(args.seed)
    solvers = {label: make_solver(name, opts, rng.spawn(1)[0]) for label, name, opts in ENTRIES}
    fine = {m: make_solver("grid", {**opts, "max_product": 10**9, "refine": 12})
            for m, opts in FINE.items()}
    full4 = make_solver("grid", {"resolution": 72, "max_product": 10**9})
    # Warm-up: one instance of each (M, N) through every solver (numba load, nlpsol builds).
    seen: set[tuple[int, int]] = set()
    for inst in instances:
        if (inst.m, inst.n) not in seen:
            seen.add((inst.m, inst.n))
            for solver in solvers.values():
                solver.solve(inst.problem)
    loop_solve(instances[0].problem if instances[0].m == 2 else
               next(i.problem for i in instances if i.m == 2), 8)

    rows: list[dict[str, Any]] = []
    for q, inst in enumerate(instances):
        row: dict[str, Any] = {"m": inst.m, "n": inst.n, "time": inst.time, "step": inst.step,
                               "formulation": inst.formulation, "results": {}}
        for label, solver in solvers.items():
            res = solver.solve(inst.problem)
            row["results"][label] = {"objective": res.objective, "elapsed_s": res.elapsed_s,
                                     "evaluations": res.evaluations, "status": res.status}
        res = fine[inst.m].solve(inst.problem)
        row["results"]["fine-grid"] = {"objective": res.objective, "elapsed_s": res.elapsed_s,
                                       "evaluations": res.evaluations, "status": res.status}
        if inst.m == 4:
            res = full4.solve(inst.problem)
            row["results"]["full-grid-72"] = {"objective": res.objective,
                                              "elapsed_s": res.elapsed_s,
                                              "evaluations": res.evaluations,
                                              "status": res.status}
        best = max(r["objective"] for r in row["results"].values())
        row["best"] = best
        for r in row["results"].values():
            r["gap"] = (best - r["objective"]) / abs(best) if best else 0.0
        rows.append(row)
        print(f"\r{q + 1}/{len(instances)} solved", end="", flush=True)
    print()

    doc: dict[str, Any] = {"instances": len(instances), "per_class": args.per_class,
                           "seed": args.seed}
    labels = [e[0] for e in ENTRIES] + ["fine-grid", "full-grid-72"]
    summary: dict[str, Any] = {}
    for label in labels:
        for m in (*MS, "all"):
            sel = [r["results"][label] for r in rows
                   if label in r["results"] and (m == "all" or r["m"] == m)]
            if not sel:
                continue
            summary.setdefault(label, {})[str(m)] = {
                "instances": len(sel),
                "within_0.1%": sum(r["gap"] <= WITHIN for r in sel) / len(sel),
                "gap_mean": statistics.fmean(r["gap"] for r in sel),
                "gap_max": max(r["gap"] for r in sel),
                "time_median_ms": 1e3 * quantile([r["elapsed_s"] for r in sel], 0.5),
                "time_p95_ms": 1e3 * quantile([r["elapsed_s"] for r in sel], 0.95),
                "evaluations_median": quantile([r["evaluations"] for r in sel], 0.5),
                "failures": sum(r["status"] != "ok" for r in sel),
            }
    doc["summary"] = summary

    # Every solver against scipy-de: time ratio at equal or better objective.
    versus: dict[str, Any] = {}
    for label in labels:
        if label == "scipy-de":
            continue
        for m in (*MS, "all"):
            pairs = [(r["results"][label], r["results"]["scipy-de"]) for r in rows
                     if label in r["results"] and (m == "all" or r["m"] == m)]
            if not pairs:
                continue
            de_t = quantile([d["elapsed_s"] for _, d in pairs], 0.5)
            s_t = quantile([s["elapsed_s"] for s, _ in pairs], 0.5)
            versus.setdefault(label, {})[str(m)] = {
                "time_ratio_de_over_solver": de_t / s_t,
                "objective_at_least_de": sum(
                    s["objective"] >= d["objective"] - 1e-9 * abs(d["objective"])
                    for s, d in pairs) / len(pairs),
                "gap_mean_solver": statistics.fmean(s["gap"] for s, _ in pairs),
                "gap_mean_de": statistics.fmean(d["gap"] for _, d in pairs),
            }
    doc["versus_scipy_de"] = versus

    # Targets measured with repeats: grid at 360 and IPOPT on M = 2, N = 8.
    m2n8 = [i for i in instances if i.m == 2 and i.n == 8]
    g360, ip, loop, agree = [], [], [], []
    for inst in m2n8:
        g_t = [solvers["grid-360"].solve(inst.problem) for _ in range(args.repeats)]
        g360.append(statistics.median(r.elapsed_s for r in g_t))
        ip.append(statistics.median(solvers["ipopt"].solve(inst.problem).elapsed_s
                                    for _ in range(args.repeats)))
        l_t = [loop_solve(inst.problem, 360) for _ in range(args.repeats)]
        loop.append(statistics.median(t for t, _ in l_t))
        agree.append(abs(l_t[0][1] - g_t[0].info["grid_objective"]))
    doc["m2n8"] = {
        "instances": len(m2n8),
        "repeats": args.repeats,
        "grid360_median_ms": 1e3 * statistics.median(g360),
        "grid360_p95_ms": 1e3 * quantile(g360, 0.95),
        "scalar_loop_median_ms": 1e3 * statistics.median(loop),
        "grid_vs_loop_ratio": statistics.median(loop) / statistics.median(g360),
        "loop_minus_grid_best_max_abs": max(agree),
        "ipopt_median_ms": 1e3 * statistics.median(ip),
        "ipopt_p95_ms": 1e3 * quantile(ip, 0.95),
    }
    m4_ms = summary["multistart"]["4"]
    doc["m4"] = {
        "multistart_median_ms": m4_ms["time_median_ms"],
        "multistart_within_0.1%": m4_ms["within_0.1%"],
        "full_grid_72_median_ms": summary["full-grid-72"]["4"]["time_median_ms"],
        "full_grid_72_within_0.1%": summary["full-grid-72"]["4"]["within_0.1%"],
        "fine_grid_median_ms": summary["fine-grid"]["4"]["time_median_ms"],
        "fine_grid_within_0.1%": summary["fine-grid"]["4"]["within_0.1%"],
    }
    doc["m4"]["ratio_vs_full_grid_72"] = (doc["m4"]["multistart_median_ms"]
                                          / doc["m4"]["full_grid_72_median_ms"])
    doc["m4"]["ratio_vs_fine_grid"] = (doc["m4"]["multistart_median_ms"]
                                       / doc["m4"]["fine_grid_median_ms"])
    doc["fig4"] = fig4(args.repeats)
    doc["rows"] = rows
    doc["total_s"] = time.perf_counter() - t_start
    return doc


def fig4(repeats: int) -> dict[str, Any]:
    """``crh-opt simulate scenarios/paper_fig4.json`` with the grid at resolution 360.

    Parameters
    ----------
    repeats : int
        Runs (fresh processes); medians are reported.

    Returns
    -------
    dict
        Solver time (the result's ``stats.solve_time_s``), first-step time, process wall time.
    """
    cmd = [sys.executable, "-m", "crh_opt", "simulate", "scenarios/paper_fig4.json",
           "--solver-opt", "resolution=360", "--json"]
    solve, wall, first = [], [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, check=True)
        wall.append(time.perf_counter() - t0)
        d = json.loads(out.stdout)
        solve.append(d["stats"]["solve_time_s"])
        first.append(d["steps"][0]["elapsed_s"])
    return {"command": "crh-opt simulate scenarios/paper_fig4.json --solver-opt resolution=360",
            "problems_solved": d["stats"]["problems_solved"], "total_reward": d["total_reward"],
            "solve_time_s_median": statistics.median(solve),
            "first_step_s_median": statistics.median(first),
            "process_wall_s_median": statistics.median(wall)}


# -- report ---------------------------------------------------------------------------------------
def verdict(ok: bool) -> str:
    """``met`` / ``NOT met``.

    Parameters
    ----------
    ok : bool
        Whether the target holds.

    Returns
    -------
    str
        The word for the report.
    """
    return "**met**" if ok else "**NOT met**"


def markdown(doc: dict[str, Any]) -> str:
    """The Markdown report.

    Parameters
    ----------
    doc : dict
        The JSON report.

    Returns
    -------
    str
        Markdown text.
    """
    s, v, t = doc["summary"], doc["versus_scipy_de"], TARGETS
    m28, m4, f4 = doc["m2n8"], doc["m4"], doc["fig4"]
    ms_all = s["multistart"]["all"]
    lines = [
        "# P_k solvers compared",
        "",
        f"Command: `{doc['command']}`",
        "",
        f"{doc['instances']} seeded instances ({doc['per_class']} per class, M in {{2, 3, 4}} x "
        f"N in {{4, 8, 16}}, seed {doc['seed']}), each posed at a state of a simulated mission "
        "(paper and consistent formulations alternate). Gap = (best known - objective) / best "
        "known, the best known being the best of every solver below including the very fine "
        "grid (full product, refined; resolution 720 for M = 2, 144 for M = 3, 72 for M = 4). "
        "Times are the results' own `elapsed_s`, one core, after a warm-up (compiled code "
        f"loaded, nlpsol built). Python {doc['python']}, run took {doc['total_s']:.0f} s.",
        "",
        "## Targets",
        "",
        "| target | measured | verdict |",
        "|---|---|---|",
        f"| grid at 360, M=2, N=8: <= {t['grid360_ms']:g} ms per P_k | median "
        f"{m28['grid360_median_ms']:.2f} ms (p95 {m28['grid360_p95_ms']:.2f}) over "
        f"{m28['instances']} instances x {m28['repeats']} | "
        f"{verdict(m28['grid360_median_ms'] <= t['grid360_ms'])} |",
        f"| grid >= {t['grid_vs_loop']:g}x faster than a compiled scalar loop | loop "
        f"{m28['scalar_loop_median_ms']:.2f} ms vs grid {m28['grid360_median_ms']:.2f} ms: "
        f"**{m28['grid_vs_loop_ratio']:.1f}x** (best values differ by at most "
        f"{m28['loop_minus_grid_best_max_abs']:.1e}) | "
        f"{verdict(m28['grid_vs_loop_ratio'] >= t['grid_vs_loop'])} |",
        f"| ipopt reused, M=2, N=8: median <= {t['ipopt_ms']:g} ms | median "
        f"{m28['ipopt_median_ms']:.2f} ms (p95 {m28['ipopt_p95_ms']:.2f}) | "
        f"{verdict(m28['ipopt_median_ms'] <= t['ipopt_ms'])} |",
        f"| multistart within 0.1 % on >= 99 % | {100 * ms_all['within_0.1%']:.1f} % of "
        f"{ms_all['instances']} (worst gap {100 * ms_all['gap_max']:.3f} %) | "
        f"{verdict(ms_all['within_0.1%'] >= t['multistart_share'])} |",
        f"| multistart M=4: <= 1/10 of the full grid's time at the same accuracy | "
        f"{m4['multistart_median_ms']:.1f} ms vs full grid (72^4 cells) "
        f"{m4['full_grid_72_median_ms']:.1f} ms: ratio **{m4['ratio_vs_full_grid_72']:.3f}**; "
        f"within 0.1 %: multistart {100 * m4['multistart_within_0.1%']:.0f} %, full grid "
        f"{100 * m4['full_grid_72_within_0.1%']:.0f} %, full grid refined "
        f"{100 * m4['fine_grid_within_0.1%']:.0f} % ({m4['fine_grid_median_ms']:.1f} ms) | "
        f"{verdict(m4['ratio_vs_full_grid_72'] <= t['multistart_m4_ratio'] and m4['multistart_within_0.1%'] >= m4['full_grid_72_within_0.1%'])} |",  # noqa: E501
    ]
    de_rows = [(label, "all") for label in ("grid", "ipopt", "multistart")]
    de_rows.append(("grid-360", "2"))  # the 360 grid is the M = 2 target's configuration
    for label, m in de_rows:
        a = v[label][m]
        ok = a["time_ratio_de_over_solver"] > 1 and a["gap_mean_solver"] <= a["gap_mean_de"]
        scope = "all M" if m == "all" else f"M = {m}"
        lines.append(
            f"| {label} ({scope}) beats scipy-de on time at equal or better objective | "
            f"{a['time_ratio_de_over_solver']:.1f}x faster; mean gap "
            f"{100 * a['gap_mean_solver']:.3f} % vs scipy-de {100 * a['gap_mean_de']:.3f} %; "
            f"objective >= scipy-de's on {100 * a['objective_at_least_de']:.0f} % of instances | "
            f"{verdict(ok)} |")
    lines += [
        f"| `{f4['command']}`: < {t['fig4_solver_s']:g} s solver time | "
        f"stats.solve_time_s median {f4['solve_time_s_median']:.3f} s "
        f"({f4['problems_solved']} P_k; first step {1e3 * f4['first_step_s_median']:.1f} ms; "
        f"whole process {f4['process_wall_s_median']:.2f} s) | "
        f"{verdict(f4['solve_time_s_median'] < t['fig4_solver_s'])} |",
        "",
        "## Per solver (all instances, then per M)",
        "",
        "| solver | M | within 0.1 % | mean gap % | max gap % | median ms | p95 ms | "
        "median evals | failures |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for label, per in s.items():
        for m, r in per.items():
            lines.append(
                f"| {label} | {m} | {100 * r['within_0.1%']:.1f} % | {100 * r['gap_mean']:.4f} | "
                f"{100 * r['gap_max']:.3f} | {r['time_median_ms']:.2f} | {r['time_p95_ms']:.2f} "
                f"| {r['evaluations_median']:.0f} | {r['failures']} |")
    lines += [
        "",
        "## Against scipy-de (time ratio = scipy-de median / solver median)",
        "",
        "| solver | M | time ratio | objective >= scipy-de's | mean gap % (solver / scipy-de) |",
        "|---|---|---|---|---|",
    ]
    for label, per in v.items():
        for m, r in per.items():
            lines.append(
                f"| {label} | {m} | {r['time_ratio_de_over_solver']:.1f} | "
                f"{100 * r['objective_at_least_de']:.0f} % | {100 * r['gap_mean_solver']:.4f} / "
                f"{100 * r['gap_mean_de']:.4f} |")
    lines += [
        "",
        "## Notes",
        "",
        "- Solvers: `grid` (default, resolution 72: full product for M <= 3, pairwise "
        "coordinate ascent for M = 4), `grid-360` (resolution 360: full product for M = 2, "
        "ascent beyond), `ipopt` (defaults: start at the best of the current "
        "headings, the nearest-target headings and a 16^M coarse grid; one IPOPT solve at "
        "temperature 0.03 d*; pattern-search polish on the true J), `multistart` (defaults: "
        "1024 Sobol points, 16 pattern searches on the true J from the best distinct ones "
        "plus one from the best cell of a 16^M coarse grid), `scipy-de` (scipy defaults, "
        "vectorised). `fine-grid` and `full-grid-72` are references (full products, forced "
        "by `max_product`).",
        "- The scalar loop (`scalar_grid_loop` in this script) scores every cell of the same "
        "grid from scratch (cos/sin of the grid angles tabulated once; sqrt and exp per "
        "(cell, target)); the grid solver uses the factored kernel of `solvers/factored.py`.",
        "- Solver time excludes the one-time load of compiled code, which solvers do when they "
        "are built (about 0.3 s per process, in the process wall time above).",
        "- 'Equal or better objective' is judged on the mean gap over the instances; the share "
        "of single instances where the solver's J is at least scipy-de's is shown beside it "
        "(a grid solver loses single instances to a continuous optimiser by its resolution, and "
        "wins others where scipy-de stops in a worse basin).",
        "- `grid-360` beyond M = 2 scores 360^2 cells per pair of vehicles in the coordinate "
        "ascent and is slower than scipy-de there (table above); the default resolution stays "
        "72.",
        "- `--quick` (2 instances per class, 2 timing repeats) runs in well under a minute; "
        "its figures are noisier.",
    ]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and write the reports.

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments.

    Returns
    -------
    int
        0 (the report says which targets were met).
    """
    return common.main("bench_solvers", __doc__ or "", configure, _report, argv, out="solvers")


def configure(ap: argparse.ArgumentParser) -> None:
    """The benchmark's options."""
    ap.add_argument("--quick", action="store_true", help="2 instances per class, 2 repeats")
    ap.add_argument("--per-class", type=int, default=None, help="instances per (M, N) class")
    ap.add_argument("--repeats", type=int, default=None, help="timing repeats")
    ap.add_argument("--seed", type=int, default=2024)


def _report(args: argparse.Namespace, command: str) -> common.Report:
    """Pin one core, run every solver on every instance, render the report."""
    args.per_class = args.per_class or (2 if args.quick else 16)
    args.repeats = args.repeats or (2 if args.quick else 5)
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    doc = {"command": command, "python": platform.python_version()}
    doc.update(run(args))
    text = markdown(doc)
    print(text)
    return common.Report(doc, text)


if __name__ == "__main__":
    raise SystemExit(main())
