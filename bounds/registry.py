"""The built-in bound methods' registry entries.

Each is registered in pyproject.toml as an entry point of the group ``crh_opt.bounds``; the core
runs them by name (`crh_opt.workflow.bounding.compute_bound`). An entry's function takes a
`Scenario` or a `bounds.model.StepModel`; the step model is built once per mission and kept in
``shared``.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from bounds.options import (
    AssignmentOptions,
    CertifiedOptions,
    ExactOptions,
    ExhaustiveOptions,
    LPOptions,
    RouteOptions,
)
from crh_opt.workflow.bounding import BoundSpec

if TYPE_CHECKING:
    from bounds.result import BoundResult

STEP_MODEL = ("step model: p = p_max if the helper (every helper of a team of b) is within d* "
              "at the lead's arrival at y_j, else p_min; targets present at t = 0, no failures; "
              "moving targets unsupported")

EXHAUSTIVE = BoundSpec(ExhaustiveOptions, "bounds.registry:exhaustive",
                       "the paper's exhaustive search, exact (branch and bound)", STEP_MODEL)
ASSIGNMENT = BoundSpec(AssignmentOptions, "bounds.registry:assignment",
                       "OR-Tools assignment relaxation, any N and M", STEP_MODEL)
LP = BoundSpec(LPOptions, "bounds.registry:lp",
               "time-indexed LP relaxation with pair rows (cvxpy)", STEP_MODEL)
ROUTE = BoundSpec(RouteOptions, "bounds.registry:route",
                  "route relaxation: Lagrangian over label walks with helper regions (column "
                  "generation); M <= 3, else the assignment bound", STEP_MODEL)

CERTIFIED_MODEL = ("the simulator's exact model: continuous g, capture on entering the disk, any "
                   "paths at the vehicles' speeds, emerging targets and failures known in "
                   "hindsight; valid for every controller (moving targets unsupported)")
CERTIFIED = BoundSpec(CertifiedOptions, "bounds.registry:certified",
                      "certified bound: Lagrangian over relaxed vehicle paths (column "
                      "generation, HiGHS)", CERTIFIED_MODEL, model="simulator")

EXACT_MODEL = ("the simulator's exact model: continuous g, capture on entering the disk, any paths "
               "at the vehicles' speeds; static targets present at t = 0, pairs, no failures or "
               "joins (others unsupported); exact up to the proven gap")
EXACT = BoundSpec(ExactOptions, "bounds.exact:exact",
                  "exact optimum of the simulator: branch and bound over visit sequences and "
                  "roles with SOCP leaves, and the best plan flown (small missions)",
                  EXACT_MODEL, model="simulator")


def _model(scenario: Any, shared: dict[str, Any]) -> Any:
    from bounds.model import StepModel, step_model

    if isinstance(scenario, StepModel):
        return scenario
    cached = shared.get("step_model")
    if cached is None or shared.get("step_model_of") is not scenario:
        cached = step_model(scenario)
        shared["step_model"], shared["step_model_of"] = cached, scenario
    return cached


def _on_model(target: str) -> Callable[[Any, Any, dict[str, Any]], BoundResult]:
    """Wrap the method ``target`` (``module:function`` taking a step model) for scenarios.

    The step model is built once per mission and shared between methods.
    """
    module, _, name = target.partition(":")

    def run(scenario: Any, options: Any, shared: dict[str, Any]) -> BoundResult:
        func = getattr(importlib.import_module(module), name)
        result: BoundResult = func(_model(scenario, shared), options, shared)
        return result

    run.__name__ = name
    return run


exhaustive = _on_model("bounds.exhaustive:exhaustive")
assignment = _on_model("bounds.assignment:assignment")
lp = _on_model("bounds.lp:lp")
route = _on_model("bounds.route:route")


def certified(scenario: Any, options: Any, shared: dict[str, Any]) -> BoundResult:
    """The certified bound of a scenario (`bounds.certified`); it needs the scenario itself."""
    from bounds.certified import certified as run
    from bounds.model import StepModel

    if isinstance(scenario, StepModel):
        from bounds.result import BoundResult

        return BoundResult("certified", scenario, None, "unsupported: the certified bound "
                           "needs the scenario, not a step model (it bounds the simulator)",
                           0.0, 0)
    return run(scenario, options, shared)
