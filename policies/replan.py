"""The decision cycle the event-driven baselines share: re-plan at events, fly the plan between.

An "estimate and plan" baseline makes a plan when an event changes the mission (the re-plan key
of `policies.tracking.event_key`) and flies it until the next one. `EventPolicy.decide` is that
cycle, once for every baseline:

1. nobody alive or nothing present: hold the headings, status ``idle``;
2. the key changed since the last plan: `EventPolicy.replan`, which reports the plan's figures
   (`PlanReport`);
3. every decision: `EventPolicy.steer` sets the headings of the plan's next moves and says for
   how long they hold; a flight towards a target that is moving now is re-aimed within
   ``loiter_step`` (`policies.tracking.moving_now`);
4. the step's `DecisionStats`: the plan's objective, work and status when it re-planned (NaN,
   0 and ``ok`` otherwise), the wall time of the whole decision, the policy's name and its
   `EventPolicy.describe` details.
"""

from __future__ import annotations

import math
import time
from abc import abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from typing_extensions import override

from crh_opt.model import Scenario
from crh_opt.model.state import MissionState
from crh_opt.sim import Decision, DecisionStats, Policy
from policies.tracking import event_key, moving_now


@dataclass(frozen=True)
class Instant:
    """One decision instant, as an event-driven baseline sees it.

    Attributes
    ----------
    state : MissionState
        The mission state.
    alive : numpy.ndarray
        Indices of the alive vehicles (never empty).
    active : numpy.ndarray
        Indices of the targets present (never empty).
    key : tuple of bytes
        The state's re-plan key (`policies.tracking.event_key`).
    previous : tuple of bytes or None
        The key of the last plan (None before the first).
    """

    state: MissionState
    alive: np.ndarray
    active: np.ndarray
    key: tuple[bytes, ...]
    previous: tuple[bytes, ...] | None


@dataclass(frozen=True)
class PlanReport:
    """A new plan's figures, for the decision that made it.

    Attributes
    ----------
    objective : float
        The plan's value by the policy's own model (NaN: none).
    evaluations : int
        The work the plan took, in the policy's unit.
    status : str
        ``"ok"`` or what went wrong.
    """

    objective: float = math.nan
    evaluations: int = 0
    status: str = "ok"


@dataclass(frozen=True)
class Steering:
    """The headings' hold time, and the targets they fly to.

    Attributes
    ----------
    duration : float
        How long the headings hold (``inf``: until the next event).
    targets : sequence of int
        The targets flown to (a moving one shortens ``duration`` to ``loiter_step``).
    """

    duration: float
    targets: Sequence[int]


class EventPolicy(Policy):
    """A baseline that re-plans at events and flies its plan in between (module docstring).

    Parameters
    ----------
    scenario : Scenario
        The mission.
    loiter_step : float
        Longest time between heading updates while a plan waits or tracks a moving target.
    """

    name: str

    def __init__(self, scenario: Scenario, loiter_step: float) -> None:
        self.scenario = scenario
        self.loiter_step = loiter_step
        self._key: tuple[bytes, ...] | None = None

    @override
    def decide(self, state: MissionState) -> Decision:
        """Re-plan if an event changed the mission, then steer by the plan.

        Parameters
        ----------
        state : MissionState
            The current mission state.

        Returns
        -------
        Decision
            The headings, how long they hold, the plan's status and the step's stats.
        """
        started = time.perf_counter()
        headings = np.array(state.headings, dtype=float)
        alive = np.flatnonzero(state.alive)
        active = np.flatnonzero(state.active)
        if alive.size == 0 or active.size == 0:
            return Decision(headings=headings, duration=math.inf, status="idle")
        key = event_key(self.scenario, state)
        now = Instant(state=state, alive=alive, active=active, key=key, previous=self._key)
        replanned = key != self._key
        report = PlanReport()
        if replanned:
            self._key = key
            report = self.replan(now)
        steering = self.steer(now, headings)
        duration = steering.duration
        if moving_now(self.scenario, state, steering.targets):
            duration = min(duration, self.loiter_step)  # re-aim at a target that moves on
        stats = DecisionStats(
            objective=report.objective, evaluations=report.evaluations,
            elapsed_s=time.perf_counter() - started, solver=self.name,
            info=self.describe(replanned))
        return Decision(headings=headings, duration=duration, status=report.status, stats=stats)

    @abstractmethod
    def replan(self, now: Instant) -> PlanReport:
        """Make a new plan at ``now`` (an event changed the mission).

        Parameters
        ----------
        now : Instant
            The decision instant.

        Returns
        -------
        PlanReport
            The plan's figures.
        """

    @abstractmethod
    def steer(self, now: Instant, headings: np.ndarray) -> Steering:
        """Set the headings of the plan's next moves.

        Parameters
        ----------
        now : Instant
            The decision instant.
        headings : numpy.ndarray
            All vehicles' headings, (M,), set in place (the current ones on entry).

        Returns
        -------
        Steering
            How long they hold and which targets they fly to.
        """

    @abstractmethod
    def describe(self, replanned: bool) -> dict[str, Any]:
        """The decision's policy-specific details (`DecisionStats.info`).

        Parameters
        ----------
        replanned : bool
            Whether this decision made a new plan.

        Returns
        -------
        dict
            JSON-like details for the caller.
        """
