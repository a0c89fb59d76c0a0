"""Helpers for the baseline-policy tests: a trivial baseline, a recorder, one-line mission runs."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from crh_opt.model import Scenario
from crh_opt.model.state import MissionState
from crh_opt.sim import Decision, Policy
from crh_opt.sim.result import MissionResult
from crh_opt.sim.simulator import run_mission
from policies.replan import Instant, PlanReport


def run(sc: Scenario, policy: Policy) -> MissionResult:
    """The mission under ``policy``, expected rewards (no capture draws)."""
    return run_mission(sc, policy, sample=False)


class Convoy:
    """Trivial baseline: every vehicle heads for the target nearest to the first alive one."""

    name = "convoy"

    def __init__(self, scenario: Scenario) -> None:
        self.y = scenario.target_positions

    def decide(self, state: MissionState) -> Decision:
        """All alive vehicles toward one target, held until the next event."""
        headings = np.array(state.headings, dtype=float)
        alive, active = np.flatnonzero(state.alive), np.flatnonzero(state.active)
        if alive.size and active.size:
            lead = state.positions[alive[0]]
            j = active[int(np.argmin(np.hypot(*(self.y[active] - lead).T)))]
            for i in alive:
                delta = self.y[j] - state.positions[i]
                if np.any(delta != 0.0):
                    headings[i] = math.atan2(delta[1], delta[0])
        return Decision(headings=headings, duration=math.inf)


class Recorder:
    """Wraps an event-driven baseline: records every decision and every plan it makes (its
    ``replan`` calls: the state they were made at)."""

    def __init__(self, policy: Any) -> None:
        self.policy = policy
        self.name = policy.name
        self.decisions: list[tuple[float, Decision]] = []
        self.plans: list[MissionState] = []
        inner = policy.replan

        def replan(now: Instant) -> PlanReport:
            self.plans.append(now.state)
            return inner(now)

        policy.replan = replan

    def decide(self, state: MissionState) -> Decision:
        """The wrapped policy's decision, recorded."""
        d = self.policy.decide(state)
        self.decisions.append((float(state.time), d))
        return d

    @property
    def plan_times(self) -> list[float]:
        """When a plan was made."""
        return [float(s.time) for s in self.plans]
