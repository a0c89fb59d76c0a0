"""Route bound: a Lagrangian relaxation of the step model's sequences, priced by a labelling DP.

Each visit of a sequence maps to a *label* (layer, target, pair, what is known of the helper's
and the idle vehicles' positions, time slot) and every sequence to a walk of labels whose gains
sum to at least its value; for any multipliers on "each target once", the best walk bounds the
optimum, and column generation improves the multipliers. With M >= 4 interchangeable vehicles
the labels hold the multiset of the vehicles' facts instead (`pooled`). The result is
``min(route, assignment)``; the DP runs for the pair model with ``M <= max_vehicles`` and
``N <= max_targets``, otherwise the bound is the assignment bound and the status says so.
Moving targets are refused. The derivation is in docs/bounds.md, *The route bound*.

- `bounds.route.problem`: the DP's label arrays, tables and sizes;
- `bounds.route.lagrangian`: `route`, the column generation and the combination.

The options are `bounds.options.RouteOptions` (re-exported here).
"""

from bounds.options import RouteOptions
from bounds.route.lagrangian import ROUND_UP, route
from bounds.route.problem import MIN_SLOTS, label_kinds, pooled

__all__ = ["MIN_SLOTS", "ROUND_UP", "RouteOptions", "label_kinds", "pooled", "route"]
