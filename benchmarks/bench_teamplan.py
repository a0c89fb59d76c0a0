"""Microbenchmark of the team-plan kernels (`crh_opt.teamplan`): median wall times.

Run ``python benchmarks/bench_teamplan.py [--repeat R] [--seeds S]``. For each family and seed
it forms pair teams at t = 0 and times: a cold `plan_routes` (no warm start), a warm-started one
(the previous step's plan after the vehicles fly toward it for one time unit, as a CRH step
would do), and `rollout_values` on B = 8 candidate heading vectors. The first call of each
kernel (numba compilation or cache load) is not timed. The targets of the issue are printed
beside the medians; the machine's load shows up directly in the numbers.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

import numpy as np

from crh_opt.families import get_family
from crh_opt.problem import target_arrays
from crh_opt.teamplan import (
    TeamArrays,
    form_teams,
    plan_headings,
    plan_routes,
    rollout_values,
    team_arrays,
)

TARGETS_MS = {
    ("m10n50", "warm"): 3.0,
    ("m50n200", "warm"): 60.0,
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
            heads = plan_headings(arrays, cold)
            cands = heads + np.concatenate(
                [np.zeros((1, heads.size)), rng.normal(0.0, 0.3, (7, heads.size))]
            )
            rows = [
                ("cold", lambda a=arrays, t=teams: plan_routes(a, t), cold),
                ("warm", lambda a=moved, t=teams, r=cold.routes: plan_routes(a, t, r), warm),
                ("rollout", lambda a=arrays, p=cold, u=cands: rollout_values(
                    a, p.teams, p.routes, u, 0.5), None),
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
