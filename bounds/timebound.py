"""A lower bound on the mission completion time (last visit) of every step-model sequence, any N.

Derivation. Take any sequence and its last visit time ``T``. Every target was reached by its lead
by then. Contract the vehicles' start points into one root node. For each vehicle, the polyline
from its start through the targets it led (in visiting order) is no longer than the path it
flew, and the union of these polylines is a tree spanning the root and all N targets, so its
length is at least the minimum spanning tree ``L`` of the complete graph on {root} + targets with
edge lengths ``|y_j - y_j'|`` and ``r_j = min_i |x_i - y_j|`` (root to target). During each visit
only its lead and helper move, so by time T the vehicles have flown at most ``W (T - t0)`` in
total, ``W`` the sum of the two largest speeds. Also no target is visited before its earliest
arrival ``E_j = t0 + min_i |x_i - y_j| / V_i``. Hence

    ``T >= max(t0 + L / W, max_j E_j)``,

which is what `completion_time_lower_bound` returns. ``L`` is
`bounds.model.StepModel.tree_length` (networkx, computed once per model).

With teams of b > 2 (`bounds.model`) the lead and its helpers move during a visit: ``W`` is then
the sum of the ``c`` largest speeds (`bounds.model.StepModel.pair_speed`), and the argument is
otherwise the same.
"""

from __future__ import annotations

from bounds.model import StepModel


def completion_time_lower_bound(model: StepModel) -> float | None:
    """``max(t0 + L / W, max_j E_j)``: never above the step model's minimum completion time.

    Parameters
    ----------
    model : StepModel
        The model.

    Returns
    -------
    float or None
        The bound, or None when the model has no targets (no visit to time).
    """
    if model.num_targets == 0:
        return None
    tree = model.start_time + model.tree_length / model.pair_speed
    return float(max(tree, float(model.earliest_arrival.max())))
