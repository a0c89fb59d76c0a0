"""The CRH core: formulations, the problem P_k, the solver protocol, and the controller.

`Formulation` says how P_k is posed (`FORMULATIONS` registers them); `build_problem` poses a
`PkProblem` at a mission state; a `Solver` (`SolverSpec` in `SOLVERS`) returns a
`SolveResult`; the `CRHController` is the `crh_opt.sim.Policy` that does all three each step.
"""

from crh_opt.crh.controller import CRHController
from crh_opt.crh.formulations import (
    FORMULATIONS,
    Formulation,
    Horizons,
    Lookahead,
    Scoring,
    get_formulation,
)
from crh_opt.crh.problem import PkProblem, build_problem, planning_horizon, wrap_angle
from crh_opt.crh.solving import (
    SOLVERS,
    Solver,
    SolveResult,
    SolverSpec,
    check_supported,
    make_result,
    make_solver,
    solver_description,
    solver_spec,
)

__all__ = [
    "FORMULATIONS",
    "SOLVERS",
    "CRHController",
    "Formulation",
    "Horizons",
    "Lookahead",
    "PkProblem",
    "Scoring",
    "SolveResult",
    "Solver",
    "SolverSpec",
    "build_problem",
    "check_supported",
    "get_formulation",
    "make_result",
    "make_solver",
    "planning_horizon",
    "solver_description",
    "solver_spec",
    "wrap_angle",
]
