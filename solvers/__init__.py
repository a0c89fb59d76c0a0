"""P_k solvers behind the `crh_opt.crh.solving.Solver` protocol, and their compiled evaluators.

The built-in solvers are registered as entry points of the group ``crh_opt.solvers``
(`solvers.registry`; the core finds them there by name, never by importing this package); build
one with `crh_opt.crh.solving.make_solver`:

- ``grid`` (`solvers.grid`): the default; the product of per-vehicle heading grids, or pairwise
  coordinate ascent on it, optionally refined by a pattern search;
- ``ipopt`` (`solvers.ipopt`): CasADi + IPOPT on the smoothed J of `solvers.smooth`;
- ``multistart`` (`solvers.multistart`): a seeded Sobol screen, then local searches;
- ``scipy-de`` (`solvers.de`): scipy's differential evolution, as a user would call it;
- ``rollout`` (`solvers.rollout`): one vehicle at a time over target-pointing headings (the
  team formulation's solver).

The fast evaluators they share: the factored J on products of candidate lists
(`solvers.factored`), J at single heading vectors and the pattern search (`solvers.pointwise`),
both compiled (`solvers.kernels`); `solvers.features` says which objectives they model, and a
problem they do not model is scored by `PkProblem.objective_batch`. Options are frozen
dataclasses validated on construction (`solvers.options`).
"""
