"""P_k solvers behind the `crh_opt.solving.Solver` protocol.

The built-in solvers (``grid``, ``ipopt``, ``multistart``, ``scipy-de``) are registered as entry
points of the group ``crh_opt.solvers`` (`solvers.registry`); build one by name with
`crh_opt.solving.make_solver`.
"""
