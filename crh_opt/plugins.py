"""Plugin registries: solvers, formulations, bound methods and policies, found by entry points.

The core never imports the packages that implement these (``solvers``, ``bounds``,
``policies``): each registers its entries in an entry-point group of its distribution's
metadata, and the core loads an entry by name when it is asked for. A researcher's own package
adds a solver, formulation, bound method or policy the same way, with no change here
(``docs/plugins.md``)::

    [project.entry-points."crh_opt.solvers"]
    my-solver = "my_package.solver:SPEC"

Each group's entries are objects of one kind: `crh_opt.solving.SolverSpec` for
``crh_opt.solvers``, `crh_opt.formulations.Formulation` for ``crh_opt.formulations``,
`BoundSpec` for ``crh_opt.bounds`` and `PolicySpec` for ``crh_opt.policies``.
"""

from __future__ import annotations

import importlib.metadata
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Generic, Protocol, TypeVar

from crh_opt.errors import OptionError

if TYPE_CHECKING:
    import numpy as np

    from crh_opt.controller import Policy
    from crh_opt.formulations import Formulation
    from crh_opt.scenario import Scenario
    from crh_opt.solving import SolverSpec

T = TypeVar("T")


class Registry(Mapping[str, T], Generic[T]):
    """The entries of one entry-point group, loaded on first use.

    Parameters
    ----------
    kind : str
        What an entry is, for messages ("solver", "bound method", ...).
    group : str
        The entry-point group.
    first : sequence of str
        Names listed first, in this order (the built-in entries, in the order the docs present
        them); every other entry follows, sorted by name. Entry-point metadata has no order of
        its own (installers sort it), so listings and "every method" runs need this one.
    """

    def __init__(self, kind: str, group: str, first: Sequence[str] = ()) -> None:
        self.kind = kind
        self.group = group
        self.first = tuple(first)
        self._points: dict[str, importlib.metadata.EntryPoint] | None = None
        self._loaded: dict[str, T] = {}

    def _entry_points(self) -> dict[str, importlib.metadata.EntryPoint]:
        if self._points is None:
            found = importlib.metadata.entry_points(group=self.group)
            # Two distributions may both name an entry; the first one found wins.
            points: dict[str, importlib.metadata.EntryPoint] = {}
            for ep in found:
                points.setdefault(ep.name, ep)
            rank = {name: i for i, name in enumerate(self.first)}
            order = sorted(points, key=lambda n: (rank.get(n, len(rank)), n))
            self._points = {name: points[name] for name in order}
        return self._points

    def refresh(self) -> None:
        """Forget what was found, so newly installed plugins are seen."""
        self._points = None
        self._loaded.clear()

    def __getitem__(self, name: str) -> T:
        if name not in self._loaded:
            point = self._entry_points()[name]  # KeyError: the Mapping contract
            try:
                self._loaded[name] = point.load()
            except Exception as exc:  # a broken plugin must not look like a missing one
                raise OptionError(
                    f"{self.kind} {name!r}: its plugin {point.value!r} failed to load: "
                    f"{type(exc).__name__}: {exc}"
                ) from exc
        return self._loaded[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._entry_points())

    def __len__(self) -> int:
        return len(self._entry_points())

    def lookup(self, name: str) -> T:
        """The entry called ``name``, or an `OptionError` listing the choices.

        Parameters
        ----------
        name : str
            Entry name.

        Returns
        -------
        object
            The loaded entry.
        """
        if name not in self._entry_points():
            raise OptionError(unknown(self.kind, name, self))
        return self[name]


def unknown(kind: str, name: str, choices: Sequence[str] | Mapping[str, Any]) -> str:
    """The one message for an unknown name.

    Parameters
    ----------
    kind : str
        What was looked up.
    name : str
        The name given.
    choices : sequence or mapping of str
        The valid names.

    Returns
    -------
    str
        ``unknown KIND 'NAME' (choose from A, B, C)``.
    """
    names = ", ".join(choices) if choices else "none installed: is crh-opt installed?"
    return f"unknown {kind} {name!r} (choose from {names})"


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


class PolicyFactory(Protocol):
    """Builds a policy for one mission: ``(scenario, options, rng) -> Policy``."""

    def __call__(self, scenario: Scenario, options: Any, rng: np.random.Generator) -> Policy:
        """Build the policy."""
        ...


@dataclass(frozen=True)
class PolicySpec:
    """A control policy other than the CRH controller (a baseline), by name.

    Attributes
    ----------
    options : type
        Its options dataclass (fields with defaults; ``NAME:key=value`` sets them).
    factory : PolicyFactory
        ``(scenario, options, rng) -> Policy``.
    summary : str
        One line for listings.
    """

    options: type
    factory: PolicyFactory
    summary: str


SOLVERS: Registry[SolverSpec] = Registry(
    "solver", "crh_opt.solvers", ("grid", "ipopt", "multistart", "scipy-de", "rollout"))
FORMULATIONS: Registry[Formulation] = Registry(
    "formulation", "crh_opt.formulations",
    ("paper", "consistent", "turn-cost", "wait", "lookahead", "lookahead-visits", "recommended",
     "team"))
BOUNDS: Registry[BoundSpec] = Registry(
    "bound method", "crh_opt.bounds", ("exhaustive", "assignment", "lp"))
POLICIES: Registry[PolicySpec] = Registry("policy", "crh_opt.policies", ("routing", "assignment"))

# The CRH controller is the core's own policy; every other policy is a plugin.
CRH_POLICY = "crh"


def policy_names() -> list[str]:
    """Every policy name: ``crh`` first, then the registered baselines.

    Returns
    -------
    list of str
        The ``--policy`` choices.
    """
    return [CRH_POLICY, *POLICIES]
