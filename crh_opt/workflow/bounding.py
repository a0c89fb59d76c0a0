"""Bound methods by name (entry-point group ``crh_opt.bounds``): their spec, registry and runner.

The workflow composes bounds into tables and sweep rows without importing the ``bounds``
package: it looks a method up in `BOUNDS` and calls what the entry names. Every caller runs
methods through `iter_bounds` (`compute_all` collects it), so one path shares the per-mission
cache and applies the options.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from crh_opt.errors import OptionError
from crh_opt.options import build_options
from crh_opt.plugins import Registry, unknown


@dataclass(frozen=True)
class BoundSpec:
    """A bound method: options dataclass, ``module:function`` of the method, one-line summary.

    The function is ``(scenario_or_model, options, shared) -> result`` where the result has
    ``bound``, ``status``, ``ok``, ``elapsed_s``, ``min_completion_time``,
    ``completion_time_of_best``, ``summary()`` and ``to_dict(timing)`` (``bounds.result``).

    Attributes
    ----------
    options : type
        The options dataclass.
    target : str
        ``"module:function"``, imported on first use.
    summary : str
        One line for listings.
    assumes : str
        One line on what the bound assumes (shown in tables).
    model : str
        What it bounds: ``"step"`` (the step model of ``bounds.model``; `crh-opt bound --method
        all` takes the tightest of these) or ``"simulator"`` (every controller's expected
        reward in the simulator, e.g. ``certified``).
    """

    options: type
    target: str
    summary: str
    assumes: str = ""
    model: str = "step"

    def load(self) -> Callable[..., Any]:
        """Import and return the method's function.

        Returns
        -------
        callable
            ``(scenario_or_model, options, shared) -> result``.
        """
        module, _, name = self.target.partition(":")
        func: Callable[..., Any] = getattr(importlib.import_module(module), name)
        return func


BOUNDS: Registry[BoundSpec] = Registry(
    "bound method", "crh_opt.bounds", ("exhaustive", "assignment", "lp"))


def bound_names(model: str = "step") -> list[str]:
    """The registered methods that bound ``model``, in registry order.

    Parameters
    ----------
    model : str
        ``"step"`` or ``"simulator"`` (`BoundSpec.model`).

    Returns
    -------
    list of str
        Method names.
    """
    return [name for name in BOUNDS if BOUNDS.lookup(name).model == model]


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


def iter_bounds(
    scenario: Any,
    names: Sequence[str],
    options: Mapping[str, Mapping[str, Any]] | None = None,
) -> Iterator[Any]:
    """Run methods one after the other on the same mission, sharing what they can.

    Parameters
    ----------
    scenario : Scenario or model
        The mission.
    names : sequence of str
        Registered methods, in the order to run them.
    options : Mapping, optional
        Per-method option mappings, keyed by method name.

    Yields
    ------
    object
        Each method's result as it finishes (a caller may stop, or be interrupted, between).
    """
    options = options or {}
    for name in [*options, *names]:
        if name not in BOUNDS:
            raise OptionError(unknown("bound method", name, BOUNDS))
    shared: dict[str, Any] = {}
    for name in names:
        yield compute_bound(scenario, name, options.get(name), shared)


def compute_all(
    scenario: Any, options: Mapping[str, Mapping[str, Any]] | None = None,
    model: str = "step",
) -> list[Any]:
    """Run every registered method of one model on the same mission (`iter_bounds`).

    Parameters
    ----------
    scenario : Scenario or model
        The mission.
    options : Mapping, optional
        Per-method option mappings, keyed by method name.
    model : str
        Which methods: those bounding the ``"step"`` model (the default: their bounds compare)
        or the ``"simulator"`` (`BoundSpec.model`).

    Returns
    -------
    list
        One result per method, in registry order.
    """
    return list(iter_bounds(scenario, bound_names(model), options))
