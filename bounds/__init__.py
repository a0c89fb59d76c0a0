"""Reward upper bounds and time lower bounds of the step-probability model (Section III-B).

The built-in methods are entry points of the group ``crh_opt.bounds`` (`bounds.registry`); run
one by name with `crh_opt.bounding.compute_bound`. Every method takes a scenario or a
`bounds.model.StepModel` and returns a `bounds.result.BoundResult`:

- ``exhaustive``: the paper's exhaustive search, exact (branch and bound; `bounds.exhaustive`);
- ``assignment``: OR-Tools linear-assignment relaxation, any N and M (`bounds.assignment`);
- ``lp``: time-indexed LP relaxation with pair rows, cvxpy (`bounds.lp`).

Each result also carries a completion-time lower bound valid for any N (`bounds.timebound`) and a
feasible sequence's value (`bounds.feasible`), so the bound's tightness is always reported.
"""
