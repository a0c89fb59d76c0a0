"""A lower bound on the mission completion time (last visit) of every step-model sequence, any N.

Notation as in `bounds.model`: start time ``t0``, vehicles at ``x_i`` with speeds ``V_i``, targets
``y_j``, ``W`` the sum of the two largest speeds (of the ``c`` largest with teams of b). A *state*
is what a partial sequence leaves: vehicle positions ``p_i``, the time ``t`` of its last visit
(``t0`` for the empty sequence) and the set ``U`` of targets still to visit. The *completion
time* of a sequence is the time of its last visit; the bound is on the smallest completion time
over all sequences, `bounds.exhaustive`'s ``min_completion_time``.

The structural fact everything uses: visits happen one at a time, and visit k lasts its lead's
flight ``f_k = |q - y_j| / V_a`` (``q`` the lead's position when the visit starts), so a
completion from a state ends at ``t + sum_k f_k``.

1. Today's bound (the root of everything below), ``B0 = max(t0 + L / W, max_j E_j)``
-----------------------------------------------------------------------------------------
Take any sequence and its last visit time ``T``. Every target was reached by its lead by then.
Contract the vehicles' start points into one root node. For each vehicle, the polyline from its
start through the targets it led (in visiting order) is no longer than the path it flew, and the
union of these polylines is a tree spanning the root and all N targets, so its length is at
least the minimum spanning tree ``L`` of the complete graph on {root} + targets with edge lengths
``|y_j - y_j'|`` and ``r_j = min_i |x_i - y_j|`` (root to target). During each visit only its
lead and helper move, so by time T the vehicles have flown at most ``W (T - t0)`` in total. Also
no target is visited before its earliest arrival ``E_j = t0 + min_i |x_i - y_j| / V_i``. Hence
``T >= B0``. ``L`` is `bounds.model.StepModel.tree_length` (networkx, computed once per model).
With teams of b > 2 the lead and its helpers move during a visit: ``W`` is then the sum of the
``c`` largest speeds (`bounds.model.StepModel.pair_speed`), and the argument is otherwise the
same.

2. A node bound: a lower bound ``g(s)`` on the completion time of every completion of a state s
----------------------------------------------------------------------------------------------
The arguments of 1 hold from any state (start at ``t`` from the ``p_i``, targets ``U``):
``T >= max_{j in U} (t + min_i |p_i - y_j| / V_i)`` and ``T >= t + MST(root + U) / W`` with the
root the contracted current positions (``r_j = min_i |p_i - y_j|``).

*The separation tree* (two vehicles of equal speed V, the pair model). Write ``sigma = |p_1 -
p_2|`` at the state and let the completion visit ``l_1, l_2, ...`` in order. Let ``delta_k`` be
the distance of the vehicle that did not lead visit k from ``y_{l_k}`` when visit k ends (the
other vehicle, the lead, is on ``y_{l_k}``). Then ``delta_k <= sigma`` for every k:

- visit 1: the lead a flies ``|p_a - y|`` and the helper b moves as far towards y over the same
  time, so ``delta_1 = max(|p_b - y| - |p_a - y|, 0) <= |p_a - p_b| = sigma`` (triangle
  inequality);
- visit k >= 2, same lead as visit k - 1: the lead flies ``d = |y_{l_{k-1}} - y_{l_k}|`` and the
  helper, at distance ``delta_{k-1}`` from ``y_{l_{k-1}}``, is at most ``delta_{k-1} + d`` from
  ``y_{l_k}`` and moves ``d`` towards it: ``delta_k <= delta_{k-1}``;
- visit k >= 2, the other vehicle leads: it flies from ``q``, ``|q - y_{l_{k-1}}| =
  delta_{k-1}``, and the previous lead moves from ``y_{l_{k-1}}`` as far towards ``y_{l_k}``:
  ``delta_k = max(|y_{l_{k-1}} - y_{l_k}| - |q - y_{l_k}|, 0) <= delta_{k-1}``.

In both cases of a visit k >= 2 its lead starts within ``delta_{k-1} <= sigma`` of
``y_{l_{k-1}}``, so ``V f_k >= max(|y_{l_{k-1}} - y_{l_k}| - sigma, 0)``, and ``V f_1 >=
r_{l_1}``. Summing, ``V (T - t)`` is at least the length of the Hamiltonian path root, ``l_1``,
``l_2``, ... in the graph with root edges ``r_j`` and target edges ``max(|y_j - y_j'| - sigma,
0)``; a Hamiltonian path is a spanning tree, so ``T >= t + S / V`` with ``S`` that graph's
minimum spanning tree. (With ``sigma = 0`` this is ``MST / V``, twice ``MST / W``: two vehicles
that travel together gain nothing from the helper's flight.) With unequal speeds ``delta`` can
grow (a slower helper falls behind) and with M > 2 a holding vehicle is arbitrarily far from the
last target, so the separation tree is used for M = 2 with equal speeds only.

``g(s)`` is the largest of these (`bounds.kernels.time_bound.node_time_bound`).

3. Best-first search, stopped on work
-------------------------------------
Search the tree of partial sequences of the exact step model (the root is the empty sequence, a
node's children extend it by one visit, every (target, ordered pair); positions and times by
`bounds.kernels.visit.apply_visit`, the arithmetic of `bounds.model.StepModel.visit`). A node's
key is ``max(g(node), key(parent))``: no more than the completion time of any complete sequence
extending it (both terms are lower bounds on every such sequence). Open nodes are expanded in
order of key; complete sequences found set the incumbent ``I`` (the smallest completion found,
first from the greedy earliest-capture sequence of `bounds.kernels.heuristics.greedy`).
Children keyed at or above ``I`` are dropped, and children that do not fit in memory are
dropped with the smallest of their keys kept as ``lost``. At any moment every complete sequence
either extends an open node (its completion is at least the smallest open key), or extends a
dropped node (at least ``I`` or ``lost``), or was scored (at least ``I``). Hence the minimum
completion time is at least

    ``B1 = min(smallest open key, lost, I)``

whenever the search stops; if it ends with no open node keyed below ``I`` (and nothing lost
below it), ``B1 = I`` is the exact minimum. The search stops on a count of work (generated
children weighted by the square of the targets they leave, the cost of their bounds), so the
same model always gives the same bound; it is skipped when one expansion of the root would
exceed the budget (large N M), leaving ``B1 = g(root)``.

`completion_time_lower_bound` returns ``max(B0, B1)``: both are lower bounds.

Strength and cost
-----------------
The search runs on the exact model, so it covers any M >= 2, unequal speeds and ``t0 != 0``; the
separation tree only sharpens its node bound (M = 2, equal speeds). At the root the vehicles are
usually far apart, so ``g(root)`` is barely above ``B0``; the gain comes from the search, where
the separation shrinks (it never grows, section 2). Within the budget (about 0.5 s at most) the
search finishes, and the bound is the exact minimum, for the benchmark family up to N = 10 with
M = 2 and up to N = 8 with M = 3; beyond, it stops early with a bound between ``B0`` and the
minimum; from N M (M - 1) (N - 1)^2 > `MAX_WORK` on (e.g. N = 200, M = 10) it is ``g(root)``.

Cases the search does not cover
-------------------------------
Teams of b > 2 (`bounds.model`, *Teams of b*): the compiled visit scores (lead, helper) pairs
only, so a team model gets today's bound ``B0`` (section 1, valid for teams as said there).
"""

from __future__ import annotations

import math
import weakref

import numpy as np

from bounds.model import StepModel

MAX_WORK = 20_000_000
"""Work budget of the best-first search (section 3): at most about 0.5 s of compiled search."""

CAPACITY = 1 << 20
"""Most nodes the search stores (about 20 MB of node records plus the heap)."""

_CACHE: weakref.WeakKeyDictionary[StepModel, float | None] = weakref.WeakKeyDictionary()


def tree_time_bound(model: StepModel) -> float | None:
    """Today's bound ``B0 = max(t0 + L / W, max_j E_j)`` (module docstring, section 1).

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
    """``B1`` of the budgeted best-first search (module docstring, section 3).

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
    expand_root = n * (m * (m - 1)) * ((n - 1) * (n - 1) + m)
    if expand_root > max_work:
        lb = node_time_bound(arrays.positions, arrays.start_time, np.zeros(n, np.bool_), arrays,
                             equal_pair, np.empty(n), np.empty(n, np.int64), np.empty(n),
                             np.empty(n, np.bool_))
        return float(lb), False
    _value, incumbent = sequence_value(arrays, greedy(arrays, 1))
    lb, exact, _expansions, _work = best_first(arrays, equal_pair, float(incumbent),
                                                int(max_work), max(int(capacity), 1))
    return float(lb), bool(exact)


def completion_time_lower_bound(model: StepModel) -> float | None:
    """``max(B0, B1)``: never above the step model's minimum completion time (module docstring).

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
