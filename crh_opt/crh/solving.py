"""The solver protocol: a `PkProblem` in, a `SolveResult` out.

Solvers live in the ``solvers`` package (downstream of this one); the controller only knows this
protocol. Every result carries its own stats so that benchmarks never re-measure.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from crh_opt.crh.formulations import Formulation
from crh_opt.crh.problem import PkProblem, wrap_angle
from crh_opt.errors import OptionError
from crh_opt.options import build_options
from crh_opt.plugins import Registry


@dataclass(frozen=True)
class SolveResult:
    """What a solver returns for one P_k.

    Attributes
    ----------
    headings : numpy.ndarray
        Chosen headings of the decision vehicles, radians in [-pi, pi), shape (M,).
    objective : float
        The problem's true objective at ``headings`` (J of (7)-(9) for ``paper``), whatever
        surrogate the solver optimised.
    evaluations : int
        Objective evaluations (heading vectors scored) the solver spent.
    elapsed_s : float
        Wall time of the solve, seconds (a wall-clock field: excluded from determinism checks).
    status : str
        ``"ok"``, or a short reason the solve failed (then the controller falls back).
    solver : str
        Name of the solver that produced it.
    info : dict
        Solver-specific details (iterations, smoothing gap, ...), JSON-serialisable.
    """

    headings: np.ndarray
    objective: float
    evaluations: int
    elapsed_s: float
    status: str
    solver: str
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """True when the solve succeeded and its numbers are finite."""
        return (
            self.status == "ok"
            and math.isfinite(self.objective)
            and bool(np.all(np.isfinite(self.headings)))
        )


@runtime_checkable
class Solver(Protocol):
    """Anything with a ``name`` and ``solve(problem) -> SolveResult``."""

    name: str

    def solve(self, problem: PkProblem) -> SolveResult:
        """Solve P_k.

        Parameters
        ----------
        problem : PkProblem
            The problem.

        Returns
        -------
        SolveResult
            Headings and stats.
        """
        ...


def make_result(
    problem: PkProblem,
    headings: np.ndarray,
    *,
    solver: str,
    started: float,
    evaluations: int,
    status: str = "ok",
    info: dict[str, Any] | None = None,
) -> SolveResult:
    """Build a `SolveResult`, scoring ``headings`` with the problem's true objective.

    Parameters
    ----------
    problem : PkProblem
        The problem solved.
    headings : numpy.ndarray
        The solver's headings, shape (M,).
    solver : str
        Solver name.
    started : float
        ``time.perf_counter()`` at the start of the solve.
    evaluations : int
        Evaluations the solver spent (the final scoring is not counted).
    status : str
        ``"ok"`` or a failure reason.
    info : dict, optional
        Solver-specific details.

    Returns
    -------
    SolveResult
        The result, with ``objective`` equal to the true objective at ``headings``.
    """
    u = wrap_angle(np.asarray(headings, dtype=float).reshape(problem.num_vehicles))
    objective = problem.objective(u) if np.all(np.isfinite(u)) else math.nan
    if status == "ok" and not math.isfinite(objective):
        status = "failed: non-finite objective"
    return SolveResult(
        headings=u,
        objective=objective,
        evaluations=int(evaluations),
        elapsed_s=time.perf_counter() - started,
        status=status,
        solver=solver,
        info=dict(info or {}),
    )


@dataclass(frozen=True)
class SolverSpec:
    """A solver registry entry (entry-point group ``crh_opt.solvers``).

    Attributes
    ----------
    options : type
        The options dataclass (validated in ``__post_init__``).
    factory : callable
        ``(options, rng) -> Solver``.
    summary : str
        One line for listings.
    supports : callable
        ``supports(formulation) -> bool``: whether the solver handles that formulation's
        objective natively. Pairs it does not are refused before any work (`check_supported`),
        so a result labelled with a solver was produced by it.
    """

    options: type
    factory: Callable[[Any, np.random.Generator], Solver]
    summary: str
    supports: Callable[[Formulation], bool] = field(default=lambda form: form.team is None)


SOLVERS: Registry[SolverSpec] = Registry(
    "solver", "crh_opt.solvers", ("grid", "ipopt", "multistart", "scipy-de", "rollout"))


def check_supported(solver: str, formulation: Formulation) -> None:
    """Refuse a solver and formulation that do not go together, in one line.

    Parameters
    ----------
    solver : str
        A registered solver.
    formulation : Formulation
        The formulation.
    """
    if not SOLVERS.lookup(solver).supports(formulation):
        fits = [name for name, spec in SOLVERS.items() if spec.supports(formulation)]
        raise OptionError(f"solver {solver} does not support formulation {formulation.name!r} "
                          f"(solvers that do: {', '.join(fits) or 'none'})")


def solver_spec(text: str, options: Mapping[str, Any] | None = None
                ) -> tuple[str, dict[str, Any]]:
    """A registered solver and its options from ``NAME`` or ``NAME:key=value,...``, validated.

    Parameters
    ----------
    text : str
        The spec (``grid``, ``grid:resolution=24,refine=2``).
    options : Mapping, optional
        More options (``--solver-opt``); they override the spec's own.

    Returns
    -------
    tuple of (str, dict)
        The solver's name and its raw option values (every one a valid option of it).
    """
    from crh_opt.options import split_spec

    name, own = split_spec(text, "solver")
    merged = {**own, **(options or {})}
    build_options(SOLVERS.lookup(name).options, merged, f"solver {name}")
    return name, merged


def make_solver(
    name: str,
    options: Mapping[str, Any] | None = None,
    rng: np.random.Generator | None = None,
) -> Solver:
    """Build a registered solver from raw options.

    Parameters
    ----------
    name : str
        A registered solver (`SOLVERS`).
    options : Mapping, optional
        Option values (strings are converted by the option's type).
    rng : numpy.random.Generator, optional
        Randomness for seeded solvers; a fixed default is used if omitted.

    Returns
    -------
    Solver
        The solver.
    """
    spec = SOLVERS.lookup(name)
    opts: Any = build_options(spec.options, options or {}, f"solver {name}")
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
    spec = SOLVERS.lookup(name)
    return {"name": name,
            "options": asdict(build_options(spec.options, options or {}, f"solver {name}"))}
