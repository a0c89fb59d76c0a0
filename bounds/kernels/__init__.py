"""Compiled (numba) kernels of the step model, one job per module.

- `bounds.kernels.visit`: one visit (`apply_visit`, the arithmetic of
  `bounds.model.StepModel.visit`) and a sequence's value;
- `bounds.kernels.node_bounds`: the node bounds of the search, with their derivations;
- `bounds.kernels.hungarian`, `bounds.kernels.spanning_tree`: the assignment and the tree those
  bounds solve at every node;
- `bounds.kernels.branch_and_bound`: the depth-first search;
- `bounds.kernels.memo`: the table of states that drops dominated partial sequences, with its
  derivation;
- `bounds.kernels.heuristics`: greedy sequences and relocation local search;
- `bounds.kernels.clock`: the wall clock, for the opt-in deadlines (searches stop on work by
  default, see `bounds.options`).

Every kernel takes the model as one `bounds.model.KernelArrays` (a NamedTuple, which numba types
as a heterogeneous tuple), made by `bounds.model.StepModel.kernel_arrays`.
"""

from __future__ import annotations

import time

import numpy as np

from bounds.kernels.branch_and_bound import search
from bounds.kernels.heuristics import greedy, improve
from bounds.kernels.node_bounds import Scratch, make_scratch, remaining_bound, remaining_time
from bounds.kernels.visit import apply_visit, sequence_value
from bounds.model import KernelArrays

_WARM = [False]


def warm_up() -> float:
    """Compile (or load from the cache) every kernel on a tiny model, once per process.

    Timed results exclude this one-off cost; methods report it as ``info["jit_s"]``.

    Returns
    -------
    float
        Seconds spent (0 after the first call).
    """
    if _WARM[0]:
        return 0.0
    started = time.perf_counter()
    tpos = np.array([[3.0, 0.0], [0.0, 4.0], [2.0, 2.0]])
    ones = np.ones(3)
    diff = tpos[:, None, :] - tpos[None, :, :]
    arrays = KernelArrays(
        positions=np.array([[0.0, 0.0], [1.0, 0.0]]), speeds=np.ones(2), start_time=0.0,
        targets=tpos, r_max=50.0 * ones, deadline=30.0 * ones, alpha=0.5 * ones,
        beta=0.1 * ones, d_star=np.full((3, 2, 2), 2.0), p_max=np.ones((3, 2, 2)),
        p_min=np.zeros((3, 2, 2)), pairs=np.array([[0, 1], [1, 0]], dtype=np.int64),
        target_distances=np.sqrt((diff * diff).sum(-1)), pair_speed=2.0)
    seq = greedy(arrays, 0)
    sequence_value(arrays, seq)
    improve(arrays, seq, np.inf, 0)
    for mode in (0, 1):
        search(arrays, mode, True, 2, -np.inf, seq, np.inf, 256, 0, 4, 1)
        search(arrays, mode, False, 0, -np.inf, seq, np.inf, 256, 0, 0, 2)
        search(arrays, mode, False, 0, -np.inf, seq, np.inf, 256)
    _WARM[0] = True
    return time.perf_counter() - started


__all__ = ["KernelArrays", "Scratch", "apply_visit", "greedy", "improve", "make_scratch",
           "remaining_bound", "remaining_time", "search", "sequence_value", "warm_up"]
