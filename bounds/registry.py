"""The built-in bound methods' registry entries.

Each is registered in pyproject.toml as an entry point of the group ``crh_opt.bounds``; the core
runs them by name (`crh_opt.bounding.compute_bound`). An entry's function takes a `Scenario` or
a `bounds.model.StepModel`; the step model is built once per mission and kept in ``shared``.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from bounds.options import AssignmentOptions, ExhaustiveOptions, LPOptions
from crh_opt.plugins import BoundSpec

if TYPE_CHECKING:
    from bounds.result import BoundResult

STEP_MODEL = ("step model: p = p_max if the helper is within d* at the lead's arrival at y_j, "
              "else p_min; targets present at t = 0, no failures")

EXHAUSTIVE = BoundSpec(ExhaustiveOptions, "bounds.registry:exhaustive",
                       "the paper's exhaustive search, exact (branch and bound)", STEP_MODEL)
ASSIGNMENT = BoundSpec(AssignmentOptions, "bounds.registry:assignment",
                       "OR-Tools assignment relaxation, any N and M", STEP_MODEL)
LP = BoundSpec(LPOptions, "bounds.registry:lp",
               "time-indexed LP relaxation with pair rows (cvxpy)", STEP_MODEL)


def _model(scenario: Any, shared: dict[str, Any]) -> Any:
    from bounds.model import StepModel, step_model

    if isinstance(scenario, StepModel):
        return scenario
    cached = shared.get("step_model")
    if cached is None or shared.get("step_model_of") is not scenario:
        cached = step_model(scenario)
        shared["step_model"], shared["step_model_of"] = cached, scenario
    return cached


def _run(target: str, scenario: Any, options: Any, shared: dict[str, Any]) -> BoundResult:
    module, _, name = target.partition(":")
    func = getattr(importlib.import_module(module), name)
    result: BoundResult = func(_model(scenario, shared), options, shared)
    return result


def exhaustive(scenario: Any, options: ExhaustiveOptions, shared: dict[str, Any]
               ) -> BoundResult:
    """The exhaustive search (`bounds.exhaustive.exhaustive`) on a scenario or step model.

    Parameters
    ----------
    scenario : Scenario or StepModel
        The mission.
    options : ExhaustiveOptions
        Its options.
    shared : dict
        Cache shared between methods.

    Returns
    -------
    BoundResult
        The bound.
    """
    return _run("bounds.exhaustive:exhaustive", scenario, options, shared)


def assignment(scenario: Any, options: AssignmentOptions, shared: dict[str, Any]
               ) -> BoundResult:
    """The assignment relaxation (`bounds.assignment.assignment`) on a scenario or step model.

    Parameters
    ----------
    scenario : Scenario or StepModel
        The mission.
    options : AssignmentOptions
        Its options.
    shared : dict
        Cache shared between methods.

    Returns
    -------
    BoundResult
        The bound.
    """
    return _run("bounds.assignment:assignment", scenario, options, shared)


def lp(scenario: Any, options: LPOptions, shared: dict[str, Any]) -> BoundResult:
    """The LP relaxation (`bounds.lp.lp`) on a scenario or step model.

    Parameters
    ----------
    scenario : Scenario or StepModel
        The mission.
    options : LPOptions
        Its options.
    shared : dict
        Cache shared between methods.

    Returns
    -------
    BoundResult
        The bound.
    """
    return _run("bounds.lp:lp", scenario, options, shared)
