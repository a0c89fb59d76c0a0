"""Convenience functions: the Python API's front door (composes core, solvers and policies).

Solvers and baseline policies are found by name in the plugin registries (`crh_opt.plugins`);
nothing here imports the packages that implement them.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
from typing_extensions import override

from crh_opt.controller import CRHController, Policy
from crh_opt.formulations import get_formulation
from crh_opt.objective import TargetTerm, evaluate_positions, evaluate_terms
from crh_opt.options import build_options, parse_pairs
from crh_opt.plugins import CRH_POLICY, POLICIES
from crh_opt.problem import PkProblem, build_problem, target_arrays
from crh_opt.result import MissionResult
from crh_opt.scenario import Scenario, load_scenario
from crh_opt.simulator import run_mission
from crh_opt.solving import (
    Solver,
    SolveResult,
    check_supported,
    make_solver,
    solver_description,
)
from crh_opt.state import MissionState

DEFAULT_SOLVER = "grid"


def _as_scenario(scenario: Scenario | str | Path) -> Scenario:
    return scenario if isinstance(scenario, Scenario) else load_scenario(scenario)


def _present(scenario: Scenario, time: float) -> np.ndarray:
    return np.flatnonzero(scenario.target_array("appears_at") <= time)


def _positions(scenario: Scenario, positions: Any) -> np.ndarray:
    x = np.asarray(positions, dtype=float)
    m = len(scenario.vehicles)
    if x.shape != (m, 2):
        raise ValueError(f"positions must have shape ({m}, 2), got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError("positions must be finite")
    return x


def expected_reward(scenario: Scenario | str | Path, time: float, positions: Any) -> float:
    """Total expected reward J (7)-(9) of the targets present at ``time``.

    Parameters
    ----------
    scenario : Scenario or path
        The mission.
    time : float
        The instant the positions refer to (t_k + H_k when scoring a plan).
    positions : array_like
        Vehicle positions, shape (M, 2), in the file's vehicle order; all vehicles alive.

    Returns
    -------
    float
        J, summed over targets with ``appears_at <= time`` (visits are not tracked here).
    """
    sc = _as_scenario(scenario)
    x = _positions(sc, positions)
    vi = np.arange(len(sc.vehicles))
    targets = target_arrays(sc, _present(sc, time), vi)
    return float(evaluate_positions(x, sc.speeds, float(time), targets))


def expected_reward_terms(
    scenario: Scenario | str | Path, time: float, positions: Any
) -> list[TargetTerm]:
    """Per-target terms of `expected_reward` (target/lead/helper indices refer to the scenario).

    Parameters
    ----------
    scenario : Scenario or path
        The mission.
    time : float
        The instant the positions refer to.
    positions : array_like
        Vehicle positions, shape (M, 2).

    Returns
    -------
    list of TargetTerm
        One per present target.
    """
    sc = _as_scenario(scenario)
    x = _positions(sc, positions)
    tj = _present(sc, time)
    vi = np.arange(len(sc.vehicles))
    terms = evaluate_terms(x, sc.speeds, float(time), target_arrays(sc, tj, vi))
    return [
        TargetTerm(
            target=int(tj[t.target]),
            lead=t.lead,
            helper=t.helper,
            tau=t.tau,
            distance=t.distance,
            probability=t.probability,
            reward=t.reward,
            value=t.value,
        )
        for t in terms
    ]


def initial_state(scenario: Scenario) -> MissionState:
    """The mission state at t = 0, before any step (targets present at 0 are active).

    Parameters
    ----------
    scenario : Scenario
        The mission.

    Returns
    -------
    MissionState
        Positions, headings, alive vehicles and active targets at t = 0.
    """
    return MissionState(
        time=0.0,
        positions=np.array(scenario.vehicle_positions),
        headings=np.array([v.heading for v in scenario.vehicles], dtype=float),
        alive=scenario.fail_times > 0.0,
        active=scenario.target_array("appears_at") <= 0.0,
    )


def _rngs(seed: int | None) -> tuple[np.random.Generator, np.random.Generator]:
    solver_rng, sample_rng = np.random.default_rng(seed).spawn(2)
    return solver_rng, sample_rng


def plan(
    scenario: Scenario | str | Path,
    solver: str | None = None,
    solver_options: Mapping[str, Any] | None = None,
    formulation: str | None = None,
    seed: int | None = 0,
) -> tuple[PkProblem | None, SolveResult | None]:
    """Pose and solve P_0 at the scenario's initial state.

    Parameters
    ----------
    scenario : Scenario or path
        The mission.
    solver : str, optional
        Registered solver name; defaults to the formulation's (``grid``, or ``rollout`` for
        the team formulation).
    solver_options : Mapping, optional
        Its options.
    formulation : str, optional
        Formulation; defaults to the scenario's.
    seed : int, optional
        Seed for seeded solvers.

    Returns
    -------
    tuple
        The problem and the solver's result; both None when there is nothing to plan.
    """
    sc = _as_scenario(scenario)
    form = get_formulation(formulation or sc.controller.formulation)
    solver = solver or form.default_solver
    check_supported(solver, form)
    problem = build_problem(sc, initial_state(sc), form, sc.controller.commit_range)
    if problem is None:
        return None, None
    solver_rng, _ = _rngs(seed)
    return problem, make_solver(solver, solver_options, solver_rng).solve(problem)


class _LazySolver(Solver):
    """A registered solver built on its first use (the fallback is rarely needed)."""

    def __init__(self, name: str) -> None:
        self.name = name
        self._solver: Solver | None = None

    @override
    def solve(self, problem: PkProblem) -> SolveResult:
        """Build the solver on first use, then solve."""
        if self._solver is None:
            self._solver = make_solver(self.name)
        return self._solver.solve(problem)


def make_policy(scenario: Scenario, name: str, rng: np.random.Generator) -> Policy:
    """Build a registered baseline policy, ``NAME`` or ``NAME:key=value,...``.

    Parameters
    ----------
    scenario : Scenario
        The mission.
    name : str
        A registered policy (`crh_opt.plugins.POLICIES`), optionally with option overrides.
    rng : numpy.random.Generator
        Randomness for seeded policies.

    Returns
    -------
    Policy
        The policy.
    """
    base, _, overrides = name.partition(":")
    spec = POLICIES.lookup(base)
    values = parse_pairs(overrides.split(",") if overrides else [], f"policy {base}")
    options: Any = build_options(spec.options, values, f"policy {base}")
    return spec.factory(scenario, options, rng)


def simulate(
    scenario: Scenario | str | Path,
    solver: str | None = None,
    solver_options: Mapping[str, Any] | None = None,
    formulation: str | None = None,
    seed: int | None = 0,
    sample: bool = False,
    max_steps: int = 100_000,
    *,
    policy: str = CRH_POLICY,
    on_step: Callable[[float, int], None] | None = None,
) -> MissionResult:
    """Simulate a mission under the CRH controller or a registered baseline policy.

    Parameters
    ----------
    scenario : Scenario or path
        The mission.
    solver : str, optional
        Registered P_k solver of the CRH controller; defaults to the formulation's (``grid``, or
        ``rollout`` for the team formulation). A solver that does not support the formulation
        is refused up front; when a supported solver fails on a step, the controller falls
        back to the grid and the step (and the summary) says so.
    solver_options : Mapping, optional
        Solver options (``--solver-opt``).
    formulation : str, optional
        Formulation; defaults to the scenario's ``controller.formulation``.
    seed : int, optional
        The one seed: seeds the solver (or policy) and the capture draws through independent
        child generators of ``numpy.random.default_rng(seed)``.
    sample : bool
        Draw capture successes and report the realised reward.
    max_steps : int
        Cap on control steps.
    policy : str
        ``crh`` (the CRH controller, the default) or a registered baseline policy such as
        ``assignment``, optionally with options (``routing:solution_limit=200``); solver and
        formulation then do not apply.
    on_step : callable, optional
        Called as ``on_step(t, steps)`` after every step, with the mission time reached and
        the steps taken so far (progress display; see `crh_opt.simulator.run_mission`).

    Returns
    -------
    MissionResult
        The mission's outcome; on Ctrl-C, the mission so far, ``end_reason`` ``interrupted``.
    """
    sc = _as_scenario(scenario)
    solver_rng, sample_rng = _rngs(seed)
    if policy != CRH_POLICY:
        baseline = make_policy(sc, policy, solver_rng)
        return run_mission(sc, baseline, rng=sample_rng, sample=sample, max_steps=max_steps,
                           solver_info={"name": policy}, formulation="-", seed=seed,
                           on_step=on_step)
    form = get_formulation(formulation or sc.controller.formulation)
    solver = solver or form.default_solver
    check_supported(solver, form)
    primary = make_solver(solver, solver_options, solver_rng)
    fallback = _LazySolver(DEFAULT_SOLVER) if solver != DEFAULT_SOLVER else None
    controller = CRHController(sc, primary, form, fallback=fallback)
    return run_mission(
        sc,
        controller,
        rng=sample_rng,
        sample=sample,
        max_steps=max_steps,
        solver_info=solver_description(solver, solver_options),
        formulation=form.name,
        seed=seed,
        on_step=on_step,
    )
