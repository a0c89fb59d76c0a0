"""Speed microbenchmark: the grid at 360 headings (M = 2, N = 8) against a factorised loop.

Usage: python -m benchmarks.bench_grid [--instances K] [--repeats R] [--out PREFIX]

The reference (`factorised_loop`) is what a careful researcher would write by hand for M = 2,
compiled with numba on one core: per vehicle, heading and target it tabulates the arrival
time, the lead's reward and the two exponential factors of the helper term (the split of
`solvers.factored`); then for each of the 360 x 360 cells and each target it compares the two
arrival times and multiply-adds the pair's term, vehicle 1's headings in a contiguous,
branch-free inner loop (so that it vectorises). Its time includes the tabulation, as the
grid solver's ``elapsed_s`` includes building its tables. Both are timed on the same P_k
instances (`benchmarks.bench_solvers_instances`, states of real missions, ``paper`` and
``consistent`` formulations), median of ``repeats`` runs per instance, after a warm-up (numba
code loaded). The two must agree on the best value to rounding; the script checks it.

Target: grid time <= 1.5 x the loop's time. Prints every figure and writes
PREFIX.md and PREFIX.json (default reports/grid).
"""

from __future__ import annotations

import os

# One core, as the speed targets are stated: pin threads before numpy/numba start their pools.
for _var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numba as nb  # noqa: E402
import numpy as np  # noqa: E402

from benchmarks import common  # noqa: E402
from benchmarks.bench_solvers_instances import make_instances  # noqa: E402
from crh_opt.crh.problem import PkProblem  # noqa: E402
from crh_opt.crh.solving import make_solver  # noqa: E402
from crh_opt.workflow.sweep import code_version  # noqa: E402
from solvers.features import features  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
RESOLUTION = 360
TARGET_RATIO = 1.5


@nb.njit(cache=True)
def _loop(angles, pos, reach, speeds, t_end, y, r_max, deadline, alpha, beta, offset, d_star,
          p_max, p_min, decay):  # pragma: no cover - compiled
    k = angles.shape[0]
    n = y.shape[0]
    tt = np.empty((2, n, k))    # travel time
    lt = np.empty((2, n, k))    # lead's time to the capture radius
    dd = np.empty((2, n, k))    # distance at the horizon's end
    rr = np.empty((2, n, k))    # reward if this vehicle leads
    gl = np.empty((2, n, k))    # exp(kappa (V_b lt_a + d* - ref)): lead factor (a = row)
    gh = np.empty((2, n, k))    # exp(-kappa (d_b - ref)): helper factor (b = row)
    for i in range(2):
        for j in range(n):
            for u in range(k):
                x = pos[i, 0] + math.cos(angles[u]) * reach[i] - y[j, 0]
                z = pos[i, 1] + math.sin(angles[u]) * reach[i] - y[j, 1]
                d = math.sqrt(x * x + z * z)
                dd[i, j, u] = d
                tt[i, j, u] = d / speeds[i]
                lt[i, j, u] = max(d - offset[j], 0.0) / speeds[i]
                tau = t_end + lt[i, j, u]
                if tau <= deadline[j]:
                    rr[i, j, u] = r_max[j] * (1.0 - alpha[j] * tau / deadline[j])
                else:
                    rr[i, j, u] = r_max[j] * (1.0 - alpha[j]) * math.exp(
                        -beta[j] * (tau - deadline[j]))
    # Reference points keep both factors finite (the same choice as solvers.factored).
    ref = np.empty((2, n))
    for a in range(2):
        b = 1 - a
        for j in range(n):
            lo = math.inf
            hi = -math.inf
            for u in range(k):
                s = speeds[b] * lt[a, j, u] + d_star[j, a, b]
                lo = min(lo, s, dd[b, j, u])
                hi = max(hi, s, dd[b, j, u])
            ref[a, j] = 0.5 * (lo + hi)
            for u in range(k):
                s = speeds[b] * lt[a, j, u] + d_star[j, a, b]
                gl[a, j, u] = math.exp(decay[j, a, b] * (s - ref[a, j]))
                gh[b, j, u] = math.exp(-decay[j, a, b] * (dd[b, j, u] - ref[a, j]))
    # Cells: vehicle 0's heading outer, vehicle 1's inner and contiguous, both cases computed
    # and selected without a branch so that the inner loop vectorises.
    best = -math.inf
    bi = 0
    bk = 0
    acc = np.empty(k)
    for i0 in range(k):
        acc[:] = 0.0
        for j in range(n):
            t0 = tt[0, j, i0]
            lt0 = lt[0, j, i0]
            d0 = dd[0, j, i0]
            r0 = rr[0, j, i0]
            gl0 = gl[0, j, i0]   # 0 leads, 1 helps
            gh0 = gh[0, j, i0]   # 1 leads, 0 helps
            ds01, px01, pn01 = d_star[j, 0, 1], p_max[j, 0, 1], p_min[j, 0, 1]
            ds10, px10, pn10 = d_star[j, 1, 0], p_max[j, 1, 0], p_min[j, 1, 0]
            v0, v1 = speeds[0], speeds[1]
            for i1 in range(k):
                hd = max(dd[1, j, i1] - v1 * lt0, 0.0)        # 0 leads
                p = px01 if hd < ds01 else pn01 + (px01 - pn01) * (gl0 * gh[1, j, i1])
                lead0 = r0 * p
                hd = max(d0 - v0 * lt[1, j, i1], 0.0)         # 1 leads
                p = px10 if hd < ds10 else pn10 + (px10 - pn10) * (gl[1, j, i1] * gh0)
                lead1 = rr[1, j, i1] * p
                acc[i1] += lead1 if tt[1, j, i1] < t0 else lead0
        for i1 in range(k):
            if acc[i1] > best:
                best = acc[i1]
                bi = i0
                bk = i1
    return best, bi, bk


def factorised_loop(problem: PkProblem, resolution: int = RESOLUTION) -> tuple[float, float]:
    """Time the factorised loop on ``problem``; returns (seconds, best value).

    Parameters
    ----------
    problem : PkProblem
        An M = 2 problem of the ``paper`` or ``consistent`` formulation.
    resolution : int
        Headings per vehicle.

    Returns
    -------
    tuple of float
        Wall time (tabulation included) and the best value over the grid.
    """
    if problem.num_vehicles != 2 or features(problem) - {"capture_offset"}:
        raise ValueError("the factorised loop models M = 2 paper/consistent problems only")
    tg = problem.targets
    started = time.perf_counter()
    angles = -np.pi + 2.0 * np.pi * np.arange(resolution) / resolution
    best, _, _ = _loop(angles, problem.positions, problem.reach, problem.speeds,
                       problem.time + problem.horizon, tg.positions, tg.r_max, tg.deadline,
                       tg.alpha, tg.beta, tg.capture_offset, tg.d_star, tg.p_max, tg.p_min,
                       tg.decay)
    return time.perf_counter() - started, float(best)


def run(instances: int, repeats: int) -> dict[str, Any]:
    """Time the grid and the loop on the same instances.

    Parameters
    ----------
    instances : int
        P_k instances (M = 2, N = 8).
    repeats : int
        Runs per instance (median kept).

    Returns
    -------
    dict
        The report document.
    """
    solver = make_solver("grid", {"resolution": RESOLUTION})
    insts = make_instances(0, 2, 8, instances)
    factorised_loop(insts[0].problem)  # warm-up: load the compiled loop
    solver.solve(insts[0].problem)
    rows = []
    for inst in insts:
        grid = [solver.solve(inst.problem) for _ in range(repeats)]
        loop = [factorised_loop(inst.problem) for _ in range(repeats)]
        rows.append({
            "seed": inst.seed, "step": inst.step, "formulation": inst.formulation,
            "grid_ms": 1e3 * statistics.median(r.elapsed_s for r in grid),
            "loop_ms": 1e3 * statistics.median(t for t, _ in loop),
            "grid_best": grid[0].info["grid_objective"], "loop_best": loop[0][1],
        })
    grid_ms = statistics.median(r["grid_ms"] for r in rows)
    loop_ms = statistics.median(r["loop_ms"] for r in rows)
    worst = max(abs(r["grid_best"] - r["loop_best"]) / max(1.0, abs(r["loop_best"]))
                for r in rows)
    return {
        "command": "python -m benchmarks.bench_grid", "code_version": code_version(),
        "machine": f"{platform.machine()}, Python {platform.python_version()}",
        "instances": len(rows), "repeats": repeats, "resolution": RESOLUTION,
        "grid_median_ms": grid_ms, "loop_median_ms": loop_ms, "ratio": grid_ms / loop_ms,
        "target_ratio": TARGET_RATIO, "met": grid_ms <= TARGET_RATIO * loop_ms,
        "best_value_max_rel_diff": worst, "rows": rows,
    }


def markdown(doc: dict[str, Any]) -> str:
    """The report as Markdown.

    Parameters
    ----------
    doc : dict
        From `run`.

    Returns
    -------
    str
        The page.
    """
    verdict = "met" if doc["met"] else "**not met**"
    return "\n".join([
        "# Grid at 360 headings against a factorised loop (M = 2, N = 8)",
        "",
        f"Command: `{doc['command']}`  ",
        f"Code version {doc['code_version']}, {doc['machine']}, one core.",
        "",
        "| figure | value |",
        "|---|---|",
        f"| instances x repeats | {doc['instances']} x {doc['repeats']} |",
        f"| grid solver, median ms (its own `elapsed_s`) | {doc['grid_median_ms']:.3f} |",
        f"| factorised loop, median ms (tabulation included) | {doc['loop_median_ms']:.3f} |",
        f"| grid / loop (target <= {doc['target_ratio']:g}) | {doc['ratio']:.2f}: {verdict} |",
        f"| best values, largest relative difference | {doc['best_value_max_rel_diff']:.1e} |",
        "",
        "The loop is `benchmarks/bench_grid.py:_loop` (module docstring: what it tabulates).",
        "",
    ])


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and write the report."""
    return common.main("bench_grid", __doc__ or "", configure, _report, argv, out="grid")


def configure(parser: argparse.ArgumentParser) -> None:
    """The benchmark's options."""
    parser.add_argument("--instances", type=int, default=12)
    parser.add_argument("--repeats", type=int, default=15)


def _report(args: argparse.Namespace, command: str) -> common.Report:
    """Time both on the same instances; status 1 when they disagree on the best value."""
    doc = run(args.instances, args.repeats)
    print(f"grid {doc['grid_median_ms']:.3f} ms, factorised loop {doc['loop_median_ms']:.3f} ms, "
          f"ratio {doc['ratio']:.2f} (target <= {TARGET_RATIO:g}): "
          f"{'MET' if doc['met'] else 'NOT MET'}; best values agree to "
          f"{doc['best_value_max_rel_diff']:.1e}")
    agree = doc["best_value_max_rel_diff"] <= 1e-9
    if not agree:
        print("ERROR: the grid and the loop disagree on the best value")
    return common.Report(doc, markdown(doc), status=0 if agree else 1)


if __name__ == "__main__":
    raise SystemExit(main())
