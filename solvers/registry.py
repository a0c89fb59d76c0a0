"""The built-in solvers' registry entries.

Each is registered in pyproject.toml as an entry point of the group ``crh_opt.solvers`` (the
core finds them there, never by importing this package).
"""

from __future__ import annotations

from crh_opt.crh.solving import SolverSpec
from solvers.de import DEOptions, DESolver
from solvers.grid import GridOptions, GridSolver
from solvers.ipopt import IpoptOptions, IpoptSolver, ipopt_supports
from solvers.multistart import MultistartOptions, MultistartSolver
from solvers.rollout import RolloutOptions, RolloutSolver

# The grid, multistart and DE score the problem's own objective (compiled where a kernel models
# it, else objective_batch), so they handle every formulation; the grid's full product is for
# small teams, and past it its pairwise ascent takes over.
GRID = SolverSpec(GridOptions, lambda o, rng: GridSolver(o), "grid over headings",
                  supports=lambda form: True)
IPOPT = SolverSpec(IpoptOptions, lambda o, rng: IpoptSolver(o),
                   "CasADi/IPOPT on a smoothed J with temperature continuation",
                   supports=ipopt_supports)
MULTISTART = SolverSpec(MultistartOptions, lambda o, rng: MultistartSolver(o, rng),
                        "Sobol screening + local searches from the best starts",
                        supports=lambda form: True)
SCIPY_DE = SolverSpec(DEOptions, lambda o, rng: DESolver(o, rng),
                      "baseline: scipy differential evolution on the true J",
                      supports=lambda form: True)
ROLLOUT = SolverSpec(RolloutOptions, lambda o, rng: RolloutSolver(o),
                     "rollout over target-pointing headings, one vehicle at a time "
                     "(the team formulation's solver)", supports=lambda form: form.team is not None)
