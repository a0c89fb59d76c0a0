"""Plugin registries: solvers, formulations, bound methods and policies, found by entry points.

The core never imports the packages that implement these (``solvers``, ``bounds``,
``policies``): each registers its entries in an entry-point group of its distribution's
metadata, and the core loads an entry by name when it is asked for. A researcher's own package
adds a solver, formulation, bound method or policy the same way, with no change here
(``docs/plugins.md``)::

    [project.entry-points."crh_opt.solvers"]
    my-solver = "my_package.solver:SPEC"

Each group's entries are objects of one kind, defined by the layer that uses them, which also
holds the group's `Registry`: `crh_opt.crh.SolverSpec` (``SOLVERS``, group ``crh_opt.solvers``)
and `crh_opt.crh.Formulation` (``FORMULATIONS``, ``crh_opt.formulations``) in the CRH core,
`crh_opt.sim.PolicySpec` (``POLICIES``, ``crh_opt.policies``) in the simulation layer and
`crh_opt.workflow.BoundSpec` (``BOUNDS``, ``crh_opt.bounds``) in the study workflow. This
module holds only the machinery, so it depends on nothing but `crh_opt.errors`.
"""

from __future__ import annotations

import importlib.metadata
from collections.abc import Iterator, Mapping, Sequence
from typing import Any, Generic, TypeVar

from crh_opt.errors import OptionError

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
