"""Reward upper bounds and time lower bounds of the step-probability model (Section III-B).

`bounds.registry.BOUNDS` maps each ``crh-opt bound --method`` choice to its options dataclass
and its function (imported on first use, so this package imports nothing heavy). Every method
takes a
`bounds.model.StepModel` and returns a `bounds.result.BoundResult`:

- ``exhaustive``: the paper's exhaustive search, exact (branch and bound; `bounds.exhaustive`);
- ``assignment``: OR-Tools linear-assignment relaxation, any N and M (`bounds.assignment`);
- ``lp``: time-indexed LP relaxation with pair rows, cvxpy (`bounds.lp`).

Each result also carries a completion-time lower bound valid for any N (`bounds.timebound`) and a
feasible sequence's value (`bounds.feasible`), so the bound's tightness is always reported.
"""

from __future__ import annotations

from bounds.registry import BOUNDS, MethodSpec, compute_all, compute_bound

__all__ = ["BOUNDS", "MethodSpec", "compute_all", "compute_bound"]
