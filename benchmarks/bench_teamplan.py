"""Microbenchmark of the team-plan kernels (`crh_opt.team.plan`): median wall times.

Run ``python benchmarks/bench_teamplan.py [--repeat R] [--seeds S]``. For each family and seed
it forms pair teams at t = 0 and times: a cold `plan_routes` (no warm start), a warm-started one
(the previous step's plan after the vehicles fly toward it for one time unit, as a CRH step
would do; "warm-3": the same after also removing three teams' first targets, as captures would),
and `rollout_values` on B = 8 candidate heading vectors. The first call of each
kernel (numba compilation or cache load) is not timed. The targets of the issue are printed
beside the medians; the machine's load shows up directly in the numbers.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable
from functools import partial

import numpy as np

from crh_opt.objective import target_arrays
from crh_opt.team.arrays import TeamArrays, team_arrays
from crh_opt.team.grouping import form_teams
from crh_opt.team.plan import TeamPlan, plan_routes
from crh_opt.team.rollout import plan_headings, rollout_values
from crh_opt.workflow.families import get_family

TARGETS_MS = {
    ("m10n50", "warm"): 3.0,
    ("m50n200", "warm"): 60.0,
    ("m10n50", "warm-3"): 3.0,
    ("m50n200", "warm-3"): 60.0,
    ("m50n200", "cold"): 300.0,
    ("m50n200", "rollout"): 0.2,
}


def _median_ms(fn: Callable[[], object], repeat: int) -> float:
    fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def _arrays(family: str, seed: int) -> TeamArrays:
    sc = get_family(family).generate(seed)
    m, n = len(sc.vehicles), len(sc.targets)
    targets = target_arrays(sc, np.arange(n), np.arange(m))
    return team_arrays(targets, sc.vehicle_positions, sc.speeds, 0.0, sc.mission_time)


def _advanced(arrays: TeamArrays, headings: np.ndarray, dt: float) -> TeamArrays:
    """The state after flying ``headings`` for ``dt`` (no capture bookkeeping: a timing input)."""
    step = np.stack((np.cos(headings), np.sin(headings)), axis=1) * arrays.speeds[:, None] * dt
    return arrays._replace(positions=arrays.positions + step, time=arrays.time + dt)


def _without(arrays: TeamArrays, routes: np.ndarray,
             drop: np.ndarray) -> tuple[TeamArrays, np.ndarray]:
    """The problem without targets ``drop`` (as after captures), and the routes re-indexed."""
    n = arrays.y.shape[0]
    keep = np.setdiff1d(np.arange(n), drop)
    new_index = np.full(n, -1)
    new_index[keep] = np.arange(keep.size)
    fields = {f: getattr(arrays, f)[keep] for f in ("y", "r_max", "deadline", "alpha", "beta",
                                                   "size", "d_star", "p_max", "p_min", "decay",
                                                   "single_p_min")}
    mapped = np.where(routes >= 0, new_index[np.maximum(routes, 0)], -1)
    # Close the gaps the dropped targets leave in each route.
    out = np.full_like(mapped, -1)
    for k, row in enumerate(mapped):
        row = row[row >= 0]
        out[k, : row.size] = row
    return arrays._replace(**fields), out


def main() -> None:
    """Print median times per family and seed."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=15)
    parser.add_argument("--seeds", type=int, default=3)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    print(f"{'family':>8} {'seed':>4} {'case':>8} {'median ms':>10} {'target ms':>9} "
          f"{'value':>10} {'evals':>7}")
    for family in ("m10n50", "m50n200"):
        for seed in range(args.seeds):
            arrays = _arrays(family, seed)
            teams = form_teams(arrays.positions, arrays.speeds)
            cold = plan_routes(arrays, teams)
            moved = _advanced(arrays, plan_headings(arrays, cold), 1.0)
            warm = plan_routes(moved, teams, cold.routes)
            # Warm start after the first targets of three teams were captured.
            firsts = np.unique([cold.route(k)[0] for k in range(3) if cold.route(k).size])
            fewer, fewer_routes = _without(moved, cold.routes, firsts)
            warm3 = plan_routes(fewer, teams, fewer_routes)
            heads = plan_headings(arrays, cold)
            cands = heads + np.concatenate(
                [np.zeros((1, heads.size)), rng.normal(0.0, 0.3, (7, heads.size))]
            )
            rows: list[tuple[str, Callable[[], object], TeamPlan | None]] = [
                ("cold", partial(plan_routes, arrays, teams), cold),
                ("warm", partial(plan_routes, moved, teams, cold.routes), warm),
                ("warm-3", partial(plan_routes, fewer, teams, fewer_routes), warm3),
                ("rollout", partial(rollout_values, arrays, cold.teams, cold.routes, cands, 0.5),
                 None),
            ]
            for case, fn, plan in rows:
                ms = _median_ms(fn, args.repeat)
                target = TARGETS_MS.get((family, case))
                print(f"{family:>8} {seed:>4} {case:>8} {ms:>10.3f} "
                      f"{'' if target is None else f'{target:g}':>9} "
                      f"{'' if plan is None else f'{plan.value:.2f}':>10} "
                      f"{'' if plan is None else plan.evaluations:>7}")


if __name__ == "__main__":
    main()
