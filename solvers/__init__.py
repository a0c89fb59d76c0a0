"""P_k solvers and their registry.

`SOLVERS` maps each ``--solver`` choice to its options dataclass and its class; `make_solver`
builds one from raw options (strings from ``--solver-opt KEY=VALUE`` or typed values).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from crh_opt.errors import OptionError
from crh_opt.solving import Solver
from solvers.de import DEOptions, DESolver
from solvers.grid import GridOptions, GridSolver
from solvers.ipopt import IpoptOptions, IpoptSolver
from solvers.multistart import MultistartOptions, MultistartSolver
from solvers.options import build_options, parse_pairs


@dataclass(frozen=True)
class SolverSpec:
    """A registry entry: the options dataclass and a factory ``(options, rng) -> Solver``."""

    options: type
    factory: Callable[[Any, np.random.Generator], Solver]
    summary: str


SOLVERS: dict[str, SolverSpec] = {
    "grid": SolverSpec(GridOptions, lambda o, rng: GridSolver(o), "grid over headings"),
    "ipopt": SolverSpec(IpoptOptions, lambda o, rng: IpoptSolver(o),
                        "CasADi/IPOPT on a smoothed J with temperature continuation"),
    "multistart": SolverSpec(MultistartOptions, lambda o, rng: MultistartSolver(o, rng),
                             "Sobol screening + local searches from the best starts"),
    "scipy-de": SolverSpec(DEOptions, lambda o, rng: DESolver(o, rng),
                           "baseline: scipy differential evolution on the true J"),
}


def make_solver(
    name: str,
    options: Mapping[str, Any] | None = None,
    rng: np.random.Generator | None = None,
) -> Solver:
    """Build a registered solver.

    Parameters
    ----------
    name : str
        A key of `SOLVERS`.
    options : Mapping, optional
        Option values (strings are converted by the option's type).
    rng : numpy.random.Generator, optional
        Randomness for seeded solvers; a fixed default is used if omitted.

    Returns
    -------
    Solver
        The solver.
    """
    spec = SOLVERS.get(name)
    if spec is None:
        raise OptionError(f"unknown solver {name!r} (choose from {', '.join(SOLVERS)})")
    opts: Any = build_options(spec.options, options or {}, name)
    return spec.factory(opts, rng if rng is not None else np.random.default_rng(0))


def solver_description(name: str, options: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Name and fully resolved options of a solver, as recorded in results.

    Parameters
    ----------
    name : str
        Solver name.
    options : Mapping, optional
        Raw options.

    Returns
    -------
    dict
        ``{"name": ..., "options": {...}}``.
    """
    spec = SOLVERS.get(name)
    if spec is None:
        raise OptionError(f"unknown solver {name!r} (choose from {', '.join(SOLVERS)})")
    return {"name": name, "options": asdict(build_options(spec.options, options or {}, name))}


__all__ = ["SOLVERS", "SolverSpec", "make_solver", "parse_pairs", "solver_description"]
