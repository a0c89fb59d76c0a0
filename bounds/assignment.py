"""Assignment relaxation (OR-Tools): an upper bound on the exhaustive-search model, any N and M.

Derivation. Take any sequence of the step model and let target j be its k-th visit, at time
``tau``. By `bounds.relaxation`, ``tau >= T_k`` (the position time: k-th smallest earliest
arrival, and the spanning-tree bound on the distance the pair has flown), and the visit collects
at most ``F_j(T_k)`` (the value ceiling: R_j is non-increasing, and the step probability is
``p_max`` only if the chosen helper can be within ``d*`` by then). Each sequence puts every
target at exactly one position and every position holds one target, so its value is at most
``sum_j F_j(T_{sigma(j)})`` for the permutation sigma it induces, hence at most

    ``max over permutations sigma of sum_j F_j(T_{sigma(j)})``,

a linear assignment problem on the N x N weights ``c_jk = F_j(T_k)``: valid for any N and M.

Solved exactly by OR-Tools' ``SimpleLinearSumAssignment`` (min-cost perfect matching with
integer costs). The weights are scaled and rounded *up* to integers (``ceil(c * s)``), so the
integer optimum divided by ``s`` is at least the real optimum: rounding can only loosen the bound
(by at most N / s, about 1e-10 relative here), never invalidate it.

Teams of b > 2 (`bounds.model`): the argument is unchanged, with ``T_k`` and ``F_j`` of the team
model (`bounds.relaxation`). Moving targets are refused (status ``unsupported``, no bound).
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from bounds.feasible import shared_feasible
from bounds.model import StepModel
from bounds.options import AssignmentOptions
from bounds.relaxation import position_times, value_ceiling
from bounds.result import BoundResult, early_result, with_model_status
from bounds.timebound import completion_time_lower_bound

# Largest integer weight: OR-Tools scales costs by about N internally; stay far from int64 limits.
COST_SCALE = 1e12


def assignment_weights(model: StepModel) -> tuple[np.ndarray, np.ndarray]:
    """Position times ``T`` and weights ``c_jk = F_j(T_k)``.

    Parameters
    ----------
    model : StepModel
        The model (N >= 1).

    Returns
    -------
    tuple of numpy.ndarray
        ``T`` (N,) and ``c`` (N, N).
    """
    t = position_times(model)
    return t, value_ceiling(model, t)


def solve_assignment(weights: np.ndarray) -> tuple[float, np.ndarray]:
    """Maximum-weight perfect assignment with OR-Tools, rounded so the value never decreases.

    Parameters
    ----------
    weights : numpy.ndarray
        Non-negative weights, shape (N, N).

    Returns
    -------
    tuple
        (upper bound on the maximum total weight, column assigned to each row).
    """
    from ortools.graph.python import linear_sum_assignment

    n = weights.shape[0]
    top = float(weights.max()) if weights.size else 0.0
    if top <= 0.0:
        return 0.0, np.arange(n)
    scale = COST_SCALE / top
    ints = np.ceil(weights * scale).astype(np.int64)
    solver = linear_sum_assignment.SimpleLinearSumAssignment()
    rows, cols = np.meshgrid(np.arange(n, dtype=np.int32), np.arange(n, dtype=np.int32),
                             indexing="ij")
    solver.add_arcs_with_cost(rows.ravel(), cols.ravel(), -ints.ravel())
    status = solver.solve()
    if status != solver.OPTIMAL:
        raise RuntimeError(f"OR-Tools linear assignment failed: {status}")
    mate = np.array([solver.right_mate(i) for i in range(n)], dtype=np.int64)
    total = int(ints[np.arange(n), mate].sum())
    return total / scale, mate


def assignment(model: StepModel, options: AssignmentOptions | None = None,
               shared: dict[str, Any] | None = None) -> BoundResult:
    """The assignment upper bound (module docstring), with a feasible value beside it.

    Parameters
    ----------
    model : StepModel
        The model.
    options : AssignmentOptions, optional
        Heuristic budget.
    shared : dict, optional
        Cache shared between methods on the same model.

    Returns
    -------
    BoundResult
        ``bound``, ``time_lower_bound``, ``feasible_value``.
    """
    opts = options or AssignmentOptions()
    shared = shared if shared is not None else {}
    started = time.perf_counter()
    n = model.num_targets
    early = early_result("assignment", model, started)
    if early is not None:
        return early
    t, c = assignment_weights(model)
    bound, mate = solve_assignment(c)
    elapsed = time.perf_counter() - started
    time_lb = completion_time_lower_bound(model)
    feas = shared_feasible(model, opts.feasible_time, shared)
    order = np.argsort(mate, kind="stable")
    info = {
        "position_times": [float(x) for x in t],
        "relaxed_order": [model.target_ids[j] for j in order],
        "float_value": math.fsum(float(c[j, mate[j]]) for j in range(n)),
        "feasible_s": feas.elapsed_s,
        "feasible_start": feas.start,
    }
    return BoundResult(
        method="assignment", model=model, bound=float(bound),
        status=with_model_status("ok", model), elapsed_s=elapsed, evaluations=n * n,
        time_lower_bound=time_lb, feasible_value=feas.value,
        feasible_completion_time=feas.completion_time, info=info)

