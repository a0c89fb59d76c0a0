"""Helpers shared by the bound tests: the benchmark family and plain enumeration."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from bounds import kernels as K
from bounds.model import KernelArrays


def bench_mission(rng: np.random.Generator, n: int, m: int) -> dict[str, Any]:
    """The benchmark family of ``benchmarks/bench_bounds.py`` (the same draws, in the same
    order): identical unit-speed vehicles and targets uniform in 20 x 20, the paper's capture
    values, deadlines around a tour's length."""
    tour = 0.7124 * math.sqrt(n * 400.0)
    return {
        "format": "crh-scenario/1", "name": f"bench-n{n}-m{m}", "mission_time": 4 * tour,
        "vehicles": [{"id": f"v{i}", "position": [float(x) for x in rng.uniform(0, 20, 2)],
                      "speed": 1.0} for i in range(m)],
        "targets": [{"id": f"t{j}", "position": [float(x) for x in rng.uniform(0, 20, 2)],
                     "reward": float(rng.uniform(40, 60)),
                     "deadline": float(rng.uniform(1, 2) * tour), "alpha": 0.5, "beta": 0.1,
                     "size": 0.1} for j in range(n)],
        "capture": {"d_star": 2.0, "p_max": 1.0, "p_min": 0.0, "decay": 2.0},
    }


def plain_key(arrays: KernelArrays, mode: int) -> float:
    """The optimum key of plain enumeration of every sequence (no pruning, no table): the best
    reward (`K.REWARD`) or minus the least completion time (`K.COMPLETION`)."""
    none = np.zeros((arrays.targets.shape[0], 2), np.int64)
    return float(K.search(arrays, K.SearchOptions(mode, prune=False), -np.inf, none).best)
