"""The solver protocol: a `PkProblem` in, a `SolveResult` out.

Solvers live in the ``solvers`` package (downstream of this one); the controller only knows this
protocol. Every result carries its own stats so that benchmarks never re-measure.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from crh_opt.problem import PkProblem, wrap_angle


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
