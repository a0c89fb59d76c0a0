"""Run a registered bound method by name (entry-point group ``crh_opt.bounds``).

The core composes bounds into tables and sweep rows without importing the ``bounds`` package:
it looks the method up in `crh_opt.plugins.BOUNDS` and calls what the entry names.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from crh_opt.errors import OptionError
from crh_opt.options import build_options
from crh_opt.plugins import BOUNDS, unknown


def compute_bound(
    scenario: Any,
    method: str,
    options: Mapping[str, Any] | None = None,
    shared: dict[str, Any] | None = None,
) -> Any:
    """Run one registered bound method.

    Parameters
    ----------
    scenario : Scenario or model
        The mission, or a model the method accepts (the step model of ``bounds``).
    method : str
        A registered bound method.
    options : Mapping, optional
        Values of that method's options dataclass.
    shared : dict, optional
        Cache shared between methods on the same mission (pass the same dict to each call).

    Returns
    -------
    object
        The method's result (``bounds.result.BoundResult`` for the built-in methods).
    """
    spec = BOUNDS.lookup(method)
    opts: Any = build_options(spec.options, options, f"bound {method}")
    return spec.load()(scenario, opts, shared if shared is not None else {})


def compute_all(
    scenario: Any, options: Mapping[str, Mapping[str, Any]] | None = None,
    model: str = "step",
) -> list[Any]:
    """Run every registered method of one model on the same mission, sharing what they can.

    Parameters
    ----------
    scenario : Scenario or model
        The mission.
    options : Mapping, optional
        Per-method option mappings, keyed by method name.
    model : str
        Which methods: those bounding the ``"step"`` model (the default: their bounds compare)
        or the ``"simulator"`` (`crh_opt.plugins.BoundSpec.model`).

    Returns
    -------
    list
        One result per method, in registry order.
    """
    options = options or {}
    for name in options:
        if name not in BOUNDS:
            raise OptionError(unknown("bound method", name, BOUNDS))
    shared: dict[str, Any] = {}
    names = [name for name in BOUNDS if BOUNDS.lookup(name).model == model]
    return [compute_bound(scenario, name, options.get(name), shared) for name in names]
