"""The CRH controller: at each t_k pose P_k, solve it, and say which headings to apply for how long.

The controller is a `crh_opt.sim.Policy`: it turns the mission state into a P_k
(`crh_opt.crh.problem`), has a solver solve it, and returns the headings as a
`crh_opt.sim.Decision` whose stats are the solver's (objective, evaluations, times, horizons).
The CRH types (`PkProblem`, `SolveResult`) stay here; the simulator sees only the decision.

While no target is present (all visited, or the rest yet to appear) the vehicles hold their
current headings, flying straight at full speed as (1) prescribes, until the next event.
"""

from __future__ import annotations

import math
import time

import numpy as np
from typing_extensions import override

from crh_opt.crh.formulations import Formulation, get_formulation
from crh_opt.crh.problem import PkProblem, build_problem
from crh_opt.crh.solving import Solver, SolveResult
from crh_opt.model import Scenario
from crh_opt.model.state import MissionState
from crh_opt.sim.policy import Decision, DecisionStats, Policy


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

    @property
    def problem(self) -> PkProblem | None:
        """The last problem posed (None before the first; idle steps keep the one before)."""
        return self._previous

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
            status=status,
            stats=DecisionStats(
                objective=result.objective,
                evaluations=result.evaluations,
                elapsed_s=result.elapsed_s,
                pose_s=pose_s,
                solver=result.solver,
                horizon=problem.horizon,
                action_horizon=problem.action_horizon,
                fallback=fallback,
            ),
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
