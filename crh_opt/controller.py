"""The CRH controller: at each t_k pose P_k, solve it, and say which headings to apply for how long.

Policies share one small protocol, `Policy`: given the mission state, return a `Decision`. The
CRH controller is the default policy; others (an explicit-assignment baseline) sit beside it.

While no target is present (all visited, or the rest yet to appear) the vehicles hold their
current headings, flying straight at full speed as (1) prescribes, until the next event.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from typing_extensions import override

from crh_opt.formulations import Formulation, get_formulation
from crh_opt.problem import PkProblem, build_problem
from crh_opt.scenario import Scenario
from crh_opt.solving import Solver, SolveResult
from crh_opt.state import MissionState


@dataclass(frozen=True)
class Decision:
    """Headings to apply from ``state.time`` and for how long, plus what produced them.

    Attributes
    ----------
    headings : numpy.ndarray
        Headings of all vehicles, shape (M,); entries of failed vehicles are ignored.
    duration : float
        Action horizon h_k; ``inf`` when idle (hold headings until the next event).
    problem : PkProblem or None
        The problem solved (None when idle).
    result : SolveResult or None
        The solver's result (after any fallback).
    fallback : bool
        True when the primary solver failed and the fallback solver's result was used.
    status : str
        ``"ok"``, ``"idle"``, or the primary solver's failure reason when it fell back.
    pose_s : float
        Wall time spent posing P_k (a team formulation plans its routes there), seconds.
    """

    headings: np.ndarray
    duration: float
    problem: PkProblem | None = None
    result: SolveResult | None = None
    fallback: bool = False
    status: str = "ok"
    pose_s: float = 0.0


class Policy(Protocol):
    """A control policy: the mission state in, a `Decision` out."""

    name: str

    def decide(self, state: MissionState) -> Decision:
        """Choose headings at ``state``.

        Parameters
        ----------
        state : MissionState
            The current mission state.

        Returns
        -------
        Decision
            What to apply.
        """
        ...


class CRHController(Policy):
    """Cooperative receding-horizon controller (Section II-B).

    Parameters
    ----------
    scenario : Scenario
        The mission.
    solver : Solver
        Solver for P_k.
    formulation : Formulation or str, optional
        How P_k is posed; defaults to the scenario's ``controller.formulation``.
    fallback : Solver, optional
        Used when ``solver`` reports a failure or non-finite numbers (the grid, normally).
    commit_range : float, optional
        The commit range r of (13); defaults to the scenario's ``controller.commit_range``.
    """

    name = "crh"

    def __init__(
        self,
        scenario: Scenario,
        solver: Solver,
        formulation: Formulation | str | None = None,
        fallback: Solver | None = None,
        commit_range: float | None = None,
    ) -> None:
        self.scenario = scenario
        self.solver = solver
        if formulation is None:
            formulation = scenario.controller.formulation
        self.formulation = (
            get_formulation(formulation) if isinstance(formulation, str) else formulation
        )
        self.fallback = fallback
        self.commit_range = (
            scenario.controller.commit_range if commit_range is None else float(commit_range)
        )
        # The last problem posed: formulations that warm-start (the team plan) build on it.
        self._previous: PkProblem | None = None

    @override
    def decide(self, state: MissionState) -> Decision:
        """Solve P_k at ``state`` (or idle when nothing is there to plan for)."""
        posing = time.perf_counter()
        problem = build_problem(self.scenario, state, self.formulation, self.commit_range,
                                previous=self._previous)
        pose_s = time.perf_counter() - posing
        self._previous = problem if problem is not None else self._previous
        if problem is None:
            return Decision(headings=np.array(state.headings), duration=math.inf, status="idle")
        result = _safe_solve(self.solver, problem)
        status, fallback = "ok", False
        if not result.ok and self.fallback is not None:
            status = result.status if result.status != "ok" else "failed: non-finite result"
            fallback = True
            result = _safe_solve(self.fallback, problem)
        if not result.ok:
            # Nothing usable: hold the current headings for one action horizon; the mission goes on.
            status = result.status
            headings = np.array(state.headings)
        else:
            headings = np.array(state.headings)
            headings[problem.vehicle_index] = result.headings
        return Decision(
            headings=headings,
            duration=problem.action_horizon,
            problem=problem,
            result=result,
            fallback=fallback,
            status=status,
            pose_s=pose_s,
        )


def _safe_solve(solver: Solver, problem: PkProblem) -> SolveResult:
    """Run a solver; an exception becomes a failed result instead of ending the mission."""
    started = time.perf_counter()
    try:
        return solver.solve(problem)
    except Exception as exc:
        return SolveResult(
            headings=np.array(problem.headings),
            objective=math.nan,
            evaluations=0,
            elapsed_s=time.perf_counter() - started,
            status=f"failed: {type(exc).__name__}: {exc}"[:200],
            solver=getattr(solver, "name", type(solver).__name__),
        )
