"""Compiled (numba) kernels of the bounds, one job per module.

The step model's search (`bounds.exhaustive`) and heuristics (`bounds.feasible`):

- `bounds.kernels.visit`: one visit (`apply_visit`, the arithmetic of
  `bounds.model.StepModel.visit`) and a sequence's value;
- `bounds.kernels.node_bounds`: the node bounds of the search (derivations in docs/bounds.md);
- `bounds.kernels.hungarian`, `bounds.kernels.spanning_tree`: the assignment and the tree those
  bounds solve at every node;
- `bounds.kernels.branch_and_bound`: the depth-first search (`search`, configured by one
  `SearchOptions`);
- `bounds.kernels.memo`: the table of states that drops dominated partial sequences;
- `bounds.kernels.heuristics`: greedy sequences and relocation local search;
- `bounds.kernels.time_bound`: the best-first search of the completion-time lower bound;
- `bounds.kernels.clock`: the wall clock, for the opt-in deadlines (searches stop on work by
  default, see `bounds.options`).

The pricing DPs of the Lagrangian bounds: `bounds.kernels.route_dp` and
`bounds.kernels.route_pooled` (the route bound, over `bounds.route.problem.Labels` and
`RouteProblem`), `bounds.kernels.certified_dp` (the certified bound).

The step-model kernels take the model as one `bounds.model.KernelArrays` (a NamedTuple, which
numba types as a heterogeneous tuple), made by `bounds.model.StepModel.kernel_arrays`; every
kernel's state is a named tuple, never a long positional list.
"""

from __future__ import annotations

import time

import numpy as np

from bounds.kernels.branch_and_bound import COMPLETION, REWARD, SearchOptions, search
from bounds.kernels.heuristics import greedy, improve
from bounds.kernels.node_bounds import Scratch, make_scratch, remaining_bound, remaining_time
from bounds.kernels.visit import apply_visit, sequence_value
from bounds.model import KernelArrays
from crh_opt.notice import waiting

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
    with waiting("preparing the step-model kernels (numba compiles them on the first run only)"):
        seq = greedy(arrays, 0)
        sequence_value(arrays, seq)
        improve(arrays, seq, np.inf, 0)
        for mode in (REWARD, COMPLETION):
            search(arrays, SearchOptions(mode, use_assignment=2, memo_bits=4, memo_min=1),
                   -np.inf, seq)
    _WARM[0] = True
    return time.perf_counter() - started


__all__ = ["COMPLETION", "REWARD", "KernelArrays", "Scratch", "SearchOptions", "apply_visit",
           "greedy", "improve", "make_scratch", "remaining_bound", "remaining_time", "search",
           "sequence_value", "warm_up"]
