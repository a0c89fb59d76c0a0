"""Faults: failing solvers are recorded in the step's status and the grid takes over."""

from __future__ import annotations

import math

import numpy as np
from conftest import SCENARIOS

from crh_opt import load_scenario, simulate
from crh_opt.crh.controller import CRHController
from crh_opt.crh.problem import PkProblem
from crh_opt.crh.solving import SolveResult, make_solver
from crh_opt.sim import RunControl
from crh_opt.sim.simulator import run_mission

FIG3 = SCENARIOS / "paper_fig3.json"


class Raising:
    """A solver that raises on every call."""

    name = "raising"

    def solve(self, problem: PkProblem) -> SolveResult:
        """Raise.

        Parameters
        ----------
        problem : PkProblem
            Ignored.

        Returns
        -------
        SolveResult
            Never.
        """
        raise RuntimeError("solver exploded")


class NonFinite:
    """A solver that returns NaN headings and claims success."""

    name = "nan"

    def solve(self, problem: PkProblem) -> SolveResult:
        """Return NaN headings with status ok.

        Parameters
        ----------
        problem : PkProblem
            The problem.

        Returns
        -------
        SolveResult
            Non-finite numbers.
        """
        return SolveResult(np.full(problem.num_vehicles, np.nan), math.nan, 0, 0.0, "ok", "nan")


def test_raising_and_nan_solvers_fall_back_and_the_mission_goes_on() -> None:
    """Every step records the failure; the grid's headings are flown; all targets are visited."""
    sc = load_scenario(FIG3)
    reference = simulate(sc)
    for bad, words in ((Raising(), "failed: RuntimeError: solver exploded"),
                       (NonFinite(), "failed: non-finite result")):
        res = run_mission(sc, CRHController(sc, bad, fallback=make_solver("grid")))
        solved = [s for s in res.steps if s.horizon is not None]
        assert solved and all(s.fallback and s.solver == "grid" for s in solved)
        assert all(s.status == words for s in solved), {s.status for s in solved}
        assert res.total_reward == reference.total_reward  # the grid flew the same mission
        assert res.all_visited


def test_no_fallback_holds_headings_and_records_the_failure() -> None:
    """Without a fallback the vehicles hold their headings for the step; nothing crashes."""
    sc = load_scenario(FIG3)
    res = run_mission(sc, CRHController(sc, Raising()), control=RunControl(max_steps=5))
    assert len(res.steps) == 5
    assert all("solver exploded" in s.status for s in res.steps)
    assert all(s.headings == res.steps[0].headings for s in res.steps)


def test_ipopt_time_limit_is_a_recorded_failure() -> None:
    """IPOPT stopped by its CPU-time limit reports it; the controller falls back to the grid."""
    res = simulate(FIG3, solver="ipopt", solver_options={"max_cpu_time": "1e-9", "polish": "0"})
    failed = [s for s in res.steps if s.fallback]
    assert failed and res.all_visited
    first = next(s for s in res.steps if s.horizon is not None)
    assert first.fallback and first.solver == "grid"
