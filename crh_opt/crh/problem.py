"""The P_k problem object (10): everything a solver needs, as arrays ready for batch evaluation.

`build_problem` poses P_k from a `MissionState` under a `Formulation`; solvers receive the
`PkProblem` and return headings. The decision variables are the headings of the *alive* vehicles,
in file order (``vehicle_index`` maps them back to the scenario).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from crh_opt.crh.formulations import Formulation
from crh_opt.model.geometry import segments_enter_disks
from crh_opt.model.reward import reward
from crh_opt.model.scenario import Scenario
from crh_opt.model.state import MissionState
from crh_opt.objective.continuation import continuation
from crh_opt.objective.expected import TargetArrays, TargetTerm, evaluate_positions, evaluate_terms
from crh_opt.objective.targets import target_arrays, target_positions

if TYPE_CHECKING:
    from crh_opt.team.context import TeamContext

TWO_PI = 2.0 * np.pi


@dataclass(frozen=True, eq=False)
class PkProblem:
    """Problem P_k: maximise the formulation's objective over the headings of the alive vehicles.

    Attributes
    ----------
    time : float
        t_k.
    horizon : float
        Planning horizon H_k; headings are held over [t_k, t_k + H_k].
    action_horizon : float
        h_k: how long the chosen headings are applied unless an event comes first.
    positions : numpy.ndarray
        Positions of the alive vehicles at t_k, shape (M, 2).
    speeds : numpy.ndarray
        Their speeds, shape (M,).
    headings : numpy.ndarray
        Their current headings, shape (M,): a warm start and the reference of the turn cost.
    vehicle_index : numpy.ndarray
        Index of each decision vehicle in the scenario, shape (M,).
    target_index : numpy.ndarray
        Index of each active target in the scenario, shape (N,).
    targets : TargetArrays
        The active targets' data (capture parameters restricted to the alive vehicles).
    turn_weight : float
        Weight of the direction-change cost (0 in the paper's formulation).
    in_horizon : bool
        Count the visits the headings make on the way, before t_k + H_k: a target whose disk a
        vehicle's segment [x_i(t_k), x_i(t_k + H_k)] enters is captured then, so (with the
        lookahead) it must be the first target scored (see `crh_opt.objective.expected`).
    formulation : str
        Name of the formulation that posed the problem.
    team : TeamContext or None
        Under a team formulation, the teams, their plan and the step: the objective is then the
        rollout value (`crh_opt.team.context`) instead of J.
    """

    time: float
    horizon: float
    action_horizon: float
    positions: np.ndarray
    speeds: np.ndarray
    headings: np.ndarray
    vehicle_index: np.ndarray
    target_index: np.ndarray
    targets: TargetArrays
    turn_weight: float = 0.0
    formulation: str = "paper"
    in_horizon: bool = False
    team: TeamContext | None = None
    _evaluations: list[int] = field(default_factory=lambda: [0], repr=False)

    @property
    def num_vehicles(self) -> int:
        """M, the number of decision headings."""
        return int(self.positions.shape[0])

    @property
    def num_targets(self) -> int:
        """N, the number of active targets."""
        return self.targets.count

    @property
    def reach(self) -> np.ndarray:
        """Distance each vehicle covers over the planning horizon, V_i H_k, shape (M,)."""
        return self.speeds * self.horizon

    def project(self, headings: np.ndarray) -> np.ndarray:
        """Projected positions x(t_k + H_k) for headings of shape (..., M); returns (..., M, 2).

        Parameters
        ----------
        headings : numpy.ndarray
            Headings in radians, last axis over the M decision vehicles.

        Returns
        -------
        numpy.ndarray
            Positions at t_k + H_k.
        """
        u = np.asarray(headings, dtype=float)
        step = np.stack((np.cos(u), np.sin(u)), axis=-1) * self.reach[:, None]
        return self.positions + step

    def objective_batch(self, headings: np.ndarray) -> np.ndarray:
        """The formulation's objective at a batch of heading vectors.

        Parameters
        ----------
        headings : numpy.ndarray
            Shape (B, M).

        Returns
        -------
        numpy.ndarray
            Shape (B,). Counts B evaluations in `evaluations`.
        """
        u = np.atleast_2d(np.asarray(headings, dtype=float))
        self._evaluations[0] += u.shape[0]
        if self.team is not None:
            return self.team.values(u)
        ends = self.project(u)
        forced = self.entered(ends) if self.in_horizon else None
        value = evaluate_positions(ends, self.speeds, self.time + self.horizon, self.targets,
                                   forced=forced)
        if self.turn_weight:
            value = value - self.turn_weight * (1.0 - np.cos(u - self.headings)).sum(axis=-1)
        return np.asarray(value, dtype=float).reshape(u.shape[0])

    def entered(self, ends: np.ndarray) -> np.ndarray:
        """Which targets some vehicle's planned segment enters, shape (B, N).

        Parameters
        ----------
        ends : numpy.ndarray
            Projected positions, shape (B, M, 2).

        Returns
        -------
        numpy.ndarray
            True where the segment from ``positions`` to ``ends`` of any vehicle comes within
            s_j of y_j (closest approach of the segment, exact).
        """
        return segments_enter_disks(self.positions, ends, self.targets.positions,
                                    self.targets.size)

    def objective(self, headings: np.ndarray) -> float:
        """The formulation's objective at one heading vector (for ``paper``: J of (7)-(9)).

        Parameters
        ----------
        headings : numpy.ndarray
            Shape (M,).

        Returns
        -------
        float
            The objective value.
        """
        return float(self.objective_batch(np.asarray(headings, dtype=float)[None, :])[0])

    def terms(self, headings: np.ndarray) -> list[TargetTerm]:
        """Per-target terms of J at ``headings`` (indices are local to this problem).

        Parameters
        ----------
        headings : numpy.ndarray
            Shape (M,).

        Returns
        -------
        list of TargetTerm
            One per active target.
        """
        return evaluate_terms(
            self.project(headings), self.speeds, self.time + self.horizon, self.targets
        )

    @property
    def evaluations(self) -> int:
        """How many heading vectors `objective_batch` has scored so far."""
        return self._evaluations[0]

    def toward_targets(self) -> np.ndarray:
        """Headings pointing each vehicle at its nearest active target by travel time, (M,).

        Returns
        -------
        numpy.ndarray
            A cheap, sensible starting point for local solvers.
        """
        diff = self.targets.positions[None, :, :] - self.positions[:, None, :]
        dist = np.hypot(diff[..., 0], diff[..., 1])
        nearest = np.argmin(dist / self.speeds[:, None], axis=1)
        d = diff[np.arange(self.num_vehicles), nearest]
        return np.arctan2(d[:, 1], d[:, 0])


def wrap_angle(u: np.ndarray) -> np.ndarray:
    """Wrap angles to [-pi, pi).

    Parameters
    ----------
    u : numpy.ndarray
        Angles in radians.

    Returns
    -------
    numpy.ndarray
        The same angles in [-pi, pi).
    """
    return (np.asarray(u, dtype=float) + np.pi) % TWO_PI - np.pi


def planning_horizon(
    positions: np.ndarray, speeds: np.ndarray, target_positions: np.ndarray
) -> float:
    """Planning horizon H_k by (11): the least travel time of any vehicle to any target point.

    Parameters
    ----------
    positions : numpy.ndarray
        Alive vehicles' positions, (M, 2).
    speeds : numpy.ndarray
        Their speeds, (M,).
    target_positions : numpy.ndarray
        Active targets' positions, (N, 2).

    Returns
    -------
    float
        H_k.
    """
    diff = target_positions[None, :, :] - positions[:, None, :]
    return float((np.hypot(diff[..., 0], diff[..., 1]) / speeds[:, None]).min())


def _spent(scenario: Scenario, targets: np.ndarray, time: float) -> bool:
    """Whether every one of ``targets`` is worth exactly nothing at ``time`` (and after it)."""
    r = reward(time, scenario.target_array("reward")[targets],
               scenario.target_array("deadline")[targets],
               scenario.target_array("alpha")[targets], scenario.target_array("beta")[targets])
    return bool(np.all(np.asarray(r) == 0.0))


def build_problem(
    scenario: Scenario,
    state: MissionState,
    formulation: Formulation,
    commit_range: float,
    previous: PkProblem | None = None,
) -> PkProblem | None:
    """Pose P_k at ``state`` under ``formulation``.

    Parameters
    ----------
    scenario : Scenario
        The mission.
    state : MissionState
        The current state (t_k, positions, alive vehicles, active targets).
    formulation : Formulation
        How to pose the problem.
    commit_range : float
        The commit range r of (13).
    previous : PkProblem, optional
        The problem of the previous step: a team formulation warm-starts its plan from it.

    Returns
    -------
    PkProblem or None
        None when nothing is there to plan for: no vehicle is alive, no target is active, or
        every active target's reward is spent (exactly 0 from t_k on, since (2) never rises).
    """
    vi = np.flatnonzero(state.alive)
    tj = np.flatnonzero(state.active)
    if vi.size == 0 or tj.size == 0 or _spent(scenario, tj, float(state.time)):
        return None
    positions = np.array(state.positions[vi], dtype=float)
    speeds = np.array(scenario.speeds[vi], dtype=float)
    scoring = formulation.scoring
    targets = target_arrays(scenario, tj, vi, scoring.capture_timing,
                            positions=target_positions(scenario, state, tj, positions, speeds))
    if scoring.strategy == "wait":
        targets = dataclasses.replace(targets, wait=True)
    if formulation.team is not None:
        # Imported here: the team kernels (numba, networkx) load only when a team formulation
        # is used, so the command line and the other formulations start fast.
        from crh_opt.team.arrays import team_arrays
        from crh_opt.team.context import team_context

        arrays = team_arrays(targets, positions, speeds, float(state.time),
                             scenario.mission_time, need=scenario.team_sizes[tj],
                             vanish=scenario.vanish_times[tj])
        team = team_context(arrays, vi, tj, formulation.team,
                            previous=previous.team if previous is not None else None)
        return PkProblem(
            time=float(state.time), horizon=team.step, action_horizon=team.step,
            positions=positions, speeds=speeds, headings=np.array(state.headings[vi], dtype=float),
            vehicle_index=vi, target_index=tj, targets=targets, formulation=formulation.name,
            team=team)
    horizon = planning_horizon(positions, speeds, targets.positions)
    if formulation.lookahead is not None:
        cont = continuation(targets, positions, speeds, state.time + horizon, speeds * horizon,
                            exact=formulation.lookahead.exact,
                            discount=formulation.lookahead.discount)
        targets = dataclasses.replace(targets, continuation=cont)
    return PkProblem(
        time=float(state.time),
        horizon=horizon,
        action_horizon=formulation.action_horizon(horizon, commit_range),
        positions=positions,
        speeds=speeds,
        headings=np.array(state.headings[vi], dtype=float),
        vehicle_index=vi,
        target_index=tj,
        targets=targets,
        turn_weight=scoring.turn_weight,
        formulation=formulation.name,
        in_horizon=scoring.in_horizon,
    )
