"""Convenience functions: the Python API's front door (composes core, solvers and policies).

Solvers, formulations and baseline policies are found by name in their registries
(`crh_opt.crh.SOLVERS`, `crh_opt.crh.FORMULATIONS`, `crh_opt.sim.POLICIES`); nothing here
imports the packages that implement them. A scenario's ``controller.formulation`` is checked
here, when the scenario is run, since formulations live above the mission model.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from typing_extensions import override

from crh_opt.crh import (
    CRHController,
    Formulation,
    PkProblem,
    Solver,
    SolveResult,
    build_problem,
    check_supported,
    get_formulation,
    make_solver,
    solver_description,
    solver_spec,
)
from crh_opt.errors import OptionError, ScenarioError
from crh_opt.model import MissionState, Scenario, load_scenario
from crh_opt.objective import TargetTerm, evaluate_positions, evaluate_terms, target_arrays
from crh_opt.options import build_options, parse_pairs
from crh_opt.sim import (
    CRH_POLICY,
    POLICIES,
    MissionResult,
    Policy,
    RunControl,
    RunLabel,
    run_mission,
)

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


def formulation_of(scenario: Scenario, name: str | None = None) -> Formulation:
    """The formulation a run uses: ``name``, else the scenario's ``controller.formulation``.

    Parameters
    ----------
    scenario : Scenario
        The mission.
    name : str, optional
        A formulation given by the caller (``NAME`` or ``NAME:key=value,...``).

    Returns
    -------
    Formulation
        The formulation.

    Raises
    ------
    OptionError
        ``name`` is not a registered formulation.
    ScenarioError
        The scenario's own ``controller.formulation`` is not (naming the field and file).
    """
    if name is not None:
        return get_formulation(name)
    try:
        return get_formulation(scenario.controller.formulation)
    except OptionError as exc:
        raise ScenarioError("controller.formulation", str(exc), scenario.source) from None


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
        Registered solver, ``NAME`` or ``NAME:key=value,...``; defaults to the formulation's
        (``grid``, or ``rollout`` for the team formulation).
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
    form = formulation_of(sc, formulation)
    solver, solver_options = solver_spec(solver or form.default_solver, solver_options)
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
    *,
    policy: str = CRH_POLICY,
    sample: bool = False,
    control: RunControl | None = None,
) -> MissionResult:
    """Simulate a mission under the CRH controller or a registered baseline policy.

    Parameters
    ----------
    scenario : Scenario or path
        The mission.
    solver : str, optional
        Registered P_k solver of the CRH controller, ``NAME`` or ``NAME:key=value,...``;
        defaults to the formulation's (``grid``, or ``rollout`` for the team formulation). A
        solver that does not support the formulation is refused up front; when a supported
        solver fails on a step, the controller falls back to the grid and the step (and the
        summary) says so.
    solver_options : Mapping, optional
        More solver options (``--solver-opt``); they override the spec's own.
    formulation : str, optional
        Formulation; defaults to the scenario's ``controller.formulation``.
    seed : int, optional
        The one seed: seeds the solver (or policy) and the capture draws through independent
        child generators of ``numpy.random.default_rng(seed)``.
    policy : str
        ``crh`` (the CRH controller, the default) or a registered baseline policy such as
        ``assignment``, optionally with options (``routing:solution_limit=200``); solver and
        formulation then do not apply.
    sample : bool
        Draw capture successes and report the realised reward.
    control : RunControl, optional
        The step cap (default 100,000) and a progress hook called as ``on_step(t, steps)``
        after every step (`crh_opt.sim.RunControl`).

    Returns
    -------
    MissionResult
        The mission's outcome; on Ctrl-C, the mission so far, ``end_reason`` ``interrupted``.
    """
    sc = _as_scenario(scenario)
    solver_rng, sample_rng = _rngs(seed)
    if policy != CRH_POLICY:
        baseline = make_policy(sc, policy, solver_rng)
        return run_mission(sc, baseline, rng=sample_rng, sample=sample,
                           label=RunLabel(solver={"name": policy}, formulation="-", seed=seed),
                           control=control)
    form = formulation_of(sc, formulation)
    solver, solver_options = solver_spec(solver or form.default_solver, solver_options)
    check_supported(solver, form)
    primary = make_solver(solver, solver_options, solver_rng)
    fallback = _LazySolver(DEFAULT_SOLVER) if solver != DEFAULT_SOLVER else None
    controller = CRHController(sc, primary, form, fallback=fallback)
    label = RunLabel(solver=solver_description(solver, solver_options), formulation=form.name,
                     seed=seed)
    return run_mission(sc, controller, rng=sample_rng, sample=sample, label=label,
                       control=control)
