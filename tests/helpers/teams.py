"""Team-plan problems for tests: random ones and family members, as `TeamArrays`."""

from __future__ import annotations

import numpy as np

from crh_opt.objective import target_arrays
from crh_opt.team.arrays import TeamArrays, team_arrays
from crh_opt.workflow.families import get_family


def random_arrays(rng: np.random.Generator, m: int, n: int, *, area: float = 20.0,
                  mission_time: float | None = None, time: float = 0.0,
                  need: np.ndarray | None = None) -> TeamArrays:
    """A random problem with heterogeneous speeds and per-pair (symmetric) capture tables."""

    def sym(low: float, high: float) -> np.ndarray:
        a = rng.uniform(low, high, (n, m, m))
        return (a + a.transpose(0, 2, 1)) / 2.0

    p_max = sym(0.6, 1.0)
    return TeamArrays(
        positions=rng.uniform(0.0, area, (m, 2)),
        speeds=rng.uniform(0.5, 1.5, m),
        time=time,
        mission_time=float(rng.uniform(30.0, 120.0) if mission_time is None else mission_time),
        y=rng.uniform(0.0, area, (n, 2)),
        r_max=rng.uniform(40.0, 80.0, n),
        deadline=rng.uniform(10.0, 40.0, n),
        alpha=rng.uniform(0.2, 0.9, n),
        beta=rng.uniform(0.05, 0.3, n),
        size=rng.uniform(0.05, 0.5, n),
        d_star=sym(1.0, 3.0),
        p_max=p_max,
        p_min=p_max * sym(0.0, 0.5),
        decay=sym(1.0, 3.0),
        single_p_min=rng.uniform(0.0, 0.3, n),
        need=np.full(n, 2) if need is None else need,
        vanish=np.full(n, np.inf),
    )


def family_arrays(family: str, seed: int, vehicles: int | None = None) -> TeamArrays:
    """Member ``seed`` of ``family`` at t = 0, every target (first ``vehicles`` vehicles)."""
    sc = get_family(family).generate(seed)
    m = len(sc.vehicles) if vehicles is None else vehicles
    n = len(sc.targets)
    targets = target_arrays(sc, np.arange(n), np.arange(m))
    return team_arrays(targets, sc.vehicle_positions[:m], sc.speeds[:m], 0.0, sc.mission_time)
