"""A lower bound on the mission completion time (last visit) of every step-model sequence, any N.

``B0 = max(t0 + L / W, max_j E_j)``, the tree bound (`tree_time_bound`: ``L`` the spanning tree
of the contracted vehicle starts and the targets, ``W`` the most distance the moving vehicles
cover per unit time), and ``B1``, a best-first search over the exact step model stopped on
work whose open-node minimum is a valid bound, exact when it finishes (`search_time_bound`).
`completion_time_lower_bound` returns ``max(B0, B1)``. Teams of b > 2 get ``B0`` alone. The
derivation, with the separation tree of two vehicles of equal speed, is in docs/bounds.md,
*Completion-time lower bounds*.
"""

from __future__ import annotations

import math
import weakref

import numpy as np

from bounds.model import StepModel

MAX_WORK = 20_000_000
"""Work budget of the best-first search (docs/bounds.md, section 3): at most about 0.5 s."""

CAPACITY = 1 << 20
"""Most nodes the search stores (about 20 MB of node records plus the heap)."""

_CACHE: weakref.WeakKeyDictionary[StepModel, float | None] = weakref.WeakKeyDictionary()


def tree_time_bound(model: StepModel) -> float | None:
    """The tree bound ``B0 = max(t0 + L / W, max_j E_j)`` (docs/bounds.md, section 1).

    Parameters
    ----------
    model : StepModel
        The model.

    Returns
    -------
    float or None
        The bound, or None when the model has no targets.
    """
    if model.num_targets == 0:
        return None
    tree = model.start_time + model.tree_length / model.pair_speed
    return float(max(tree, float(model.earliest_arrival.max())))


def search_time_bound(model: StepModel, max_work: int = MAX_WORK,
                      capacity: int = CAPACITY) -> tuple[float, bool] | None:
    """``B1`` of the budgeted best-first search (docs/bounds.md, section 3).

    Parameters
    ----------
    model : StepModel
        The model (pairs only: teams of b > 2 return None).
    max_work : int
        Work budget.
    capacity : int
        Most nodes stored.

    Returns
    -------
    tuple or None
        ``(B1, exact)`` with ``exact`` True when ``B1`` is the minimum completion time; None
        for a model without targets or with teams of b > 2.
    """
    from bounds.kernels.heuristics import greedy
    from bounds.kernels.time_bound import best_first, node_time_bound
    from bounds.kernels.visit import sequence_value

    n, m = model.num_targets, model.num_vehicles
    if n == 0 or model.needs_teams:
        return None
    arrays = model.kernel_arrays()
    equal_pair = m == 2 and float(model.speeds[0]) == float(model.speeds[1])
    if root_expansion_work(n, m) > max_work:
        lb = node_time_bound(arrays.positions, arrays.start_time, np.zeros(n, np.bool_), arrays,
                             equal_pair, np.empty(n), np.empty(n, np.int64), np.empty(n),
                             np.empty(n, np.bool_))
        return float(lb), False
    _value, incumbent = sequence_value(arrays, greedy(arrays, 1))
    lb, exact, _expansions, _work = best_first(arrays, equal_pair, float(incumbent),
                                                int(max_work), max(int(capacity), 1))
    return float(lb), bool(exact)


def root_expansion_work(num_targets: int, num_vehicles: int) -> int:
    """The work of expanding the search's root: ``N M (M - 1) ((N - 1)^2 + M)``.

    Each of the ``N M (M - 1)`` children costs its bound, about the square of the targets it
    leaves; above ``max_work`` the search is skipped and ``B1`` is the root's node bound.

    Parameters
    ----------
    num_targets : int
        N.
    num_vehicles : int
        M.

    Returns
    -------
    int
        The work, in the units of `MAX_WORK`.
    """
    n, m = num_targets, num_vehicles
    return n * (m * (m - 1)) * ((n - 1) * (n - 1) + m)


def completion_time_lower_bound(model: StepModel) -> float | None:
    """``max(B0, B1)``: never above the step model's minimum completion time.

    Computed once per model (a cache keyed by the model object).

    Parameters
    ----------
    model : StepModel
        The model.

    Returns
    -------
    float or None
        The bound, or None when the model has no targets (no visit to time).
    """
    if model in _CACHE:
        return _CACHE[model]
    out = tree_time_bound(model)
    if out is not None:
        found = search_time_bound(model)
        if found is not None and math.isfinite(found[0]):
            out = max(out, found[0])
    _CACHE[model] = out
    return out
