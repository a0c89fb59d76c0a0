"""The registry of bound methods: `BOUNDS` (the ``crh-opt bound --method`` choices) and the
functions that run them. Re-exported by ``bounds``; kept in a submodule so that it imports the
same way whether ``bounds`` is found as a regular or (stale editable install) namespace package.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from bounds.options import AssignmentOptions, ExhaustiveOptions, LPOptions, build
from crh_opt.errors import OptionError

if TYPE_CHECKING:
    from bounds.model import StepModel
    from bounds.result import BoundResult
    from crh_opt.scenario import Scenario


@dataclass(frozen=True)
class MethodSpec:
    """A registry entry: options dataclass, ``module:function`` of the method, one-line summary.

    Attributes
    ----------
    options : type
        The options dataclass.
    target : str
        ``"module:function"``; the function is ``(model, options, shared) -> BoundResult``.
    summary : str
        One line for listings.
    """

    options: type
    target: str
    summary: str

    def load(self) -> Callable[..., BoundResult]:
        """Import and return the method's function.

        Returns
        -------
        callable
            ``(model, options, shared) -> BoundResult``.
        """
        module, _, name = self.target.partition(":")
        func: Callable[..., BoundResult] = getattr(importlib.import_module(module), name)
        return func


BOUNDS: dict[str, MethodSpec] = {
    "exhaustive": MethodSpec(ExhaustiveOptions, "bounds.exhaustive:exhaustive",
                             "the paper's exhaustive search, exact (branch and bound)"),
    "assignment": MethodSpec(AssignmentOptions, "bounds.assignment:assignment",
                             "OR-Tools assignment relaxation, any N and M"),
    "lp": MethodSpec(LPOptions, "bounds.lp:lp",
                     "time-indexed LP relaxation with pair rows (cvxpy)"),
}


def compute_bound(
    scenario: Scenario | StepModel,
    method: str,
    options: Mapping[str, Any] | None = None,
    shared: dict[str, Any] | None = None,
) -> BoundResult:
    """Run one registered bound method.

    Parameters
    ----------
    scenario : Scenario or StepModel
        The mission (its step model from t = 0 is built) or a model.
    method : str
        A key of `BOUNDS`.
    options : Mapping, optional
        Option values of that method's options dataclass.
    shared : dict, optional
        Cache to share between methods on the same model (pass the same dict to each call).

    Returns
    -------
    BoundResult
        The method's result.
    """
    from bounds.model import StepModel, step_model

    spec = BOUNDS.get(method)
    if spec is None:
        raise OptionError(f"unknown bound method {method!r} (choose from {', '.join(BOUNDS)})")
    opts: Any = build(spec.options, options, method)
    model = scenario if isinstance(scenario, StepModel) else step_model(scenario)
    return spec.load()(model, opts, shared if shared is not None else {})


def compute_all(
    scenario: Scenario | StepModel,
    options: Mapping[str, Mapping[str, Any]] | None = None,
) -> list[BoundResult]:
    """Run every registered method on the same model, sharing the feasible sequence.

    Parameters
    ----------
    scenario : Scenario or StepModel
        The mission or a model.
    options : Mapping, optional
        Per-method option mappings, keyed by method name.

    Returns
    -------
    list of BoundResult
        One per method, in registry order.
    """
    from bounds.model import StepModel, step_model

    options = options or {}
    unknown = sorted(set(options) - set(BOUNDS))
    if unknown:
        raise OptionError(f"unknown bound method {unknown[0]!r} (choose from "
                          f"{', '.join(BOUNDS)})")
    model = scenario if isinstance(scenario, StepModel) else step_model(scenario)
    shared: dict[str, Any] = {}
    return [compute_bound(model, name, options.get(name), shared) for name in BOUNDS]



