"""`OfflinePolicy`: plan the whole mission at the first decision, then fly the plan.

At its first decision the policy builds the offline problem (`policies.offline.problem`), the
warm starts (`policies.offline.warm`), searches the plan (`policies.offline.search`) and turns
it into timed trajectories (`policies.offline.flight`). Every decision then heads each vehicle
for its trajectory's next waypoint and asks the simulator for exactly the time to the earliest
one; a lead whose target is still there at its capture time keeps heading in until it has
entered, so rounding never makes it turn away on the disk's edge.

It does not re-plan, so it does not use the event cycle of `policies.replan`
(`policies.replan.EventPolicy` holds the headings while nothing is present, and a clairvoyant
plan flies towards targets before they appear).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from crh_opt.errors import OptionError, ScenarioError
from crh_opt.model import MissionState, Scenario
from crh_opt.sim import Decision, DecisionStats, MissionResult, run_mission
from policies.offline.options import OWNER, OfflineOptions
from policies.offline.planner import Planned, plan_mission

#: A decision lasts at least this long (the simulator needs progress).
MIN_STEP = 1e-9
#: Ids listed in a refusal before "...".
LISTED = 4


def _ids(names: Sequence[str]) -> str:
    shown = ", ".join(names[:LISTED])
    return shown + (", ..." if len(names) > LISTED else "")


def hindsight(scenario: Scenario) -> dict[str, list[str]]:
    """What a plan made at t = 0 knows that no causal controller does.

    Parameters
    ----------
    scenario : Scenario
        The mission.

    Returns
    -------
    dict
        ``emerging targets``, ``failures`` and ``joining vehicles`` -> the ids concerned (only
        the features present).
    """
    found = {
        "emerging targets": [t.id for t in scenario.targets if t.appears_at > 0.0],
        "failures": [v.id for v in scenario.vehicles if v.fails_at is not None],
        "joining vehicles": [v.id for v in scenario.vehicles if v.appears_at > 0.0],
    }
    return {k: v for k, v in found.items() if v}


def check_scenario(scenario: Scenario, options: OfflineOptions) -> dict[str, list[str]]:
    """Refuse what the planner cannot model or may not know; the hindsight it will use.

    Parameters
    ----------
    scenario : Scenario
        The mission.
    options : OfflineOptions
        The policy's options (``clairvoyant``).

    Returns
    -------
    dict
        `hindsight` of the scenario (empty unless ``clairvoyant``).

    Raises
    ------
    ScenarioError
        For moving targets (plans visit fixed points).
    OptionError
        For emerging targets, failures or joining vehicles without ``clairvoyant``.
    """
    moving = [t.id for t in scenario.targets if t.motion is not None]
    if moving:
        raise ScenarioError("targets", f"{OWNER} does not model moving targets "
                            f"({_ids(moving)}): its plans visit fixed points")
    known = hindsight(scenario)
    if known and not options.clairvoyant:
        what = "; ".join(f"{k} ({_ids(v)})" for k, v in known.items())
        raise OptionError(f"{OWNER}: scenario {scenario.name!r} has {what}, which a plan made "
                          "at t = 0 would know in advance; set offline:clairvoyant=true for "
                          "that hindsight plan (not a causal result)")
    return known


class OfflinePolicy:
    """Whole-mission plan made once, then flown (module docstring).

    Parameters
    ----------
    scenario : Scenario
        The mission (checked by `check_scenario`).
    options : OfflineOptions
        The policy's settings.
    rng : numpy.random.Generator
        All of the plan's randomness (drawn at the first decision).
    """

    name = "offline"

    def __init__(self, scenario: Scenario, options: OfflineOptions,
                 rng: np.random.Generator) -> None:
        self.scenario = scenario
        self.options = options
        self.rng = rng
        self.known = check_scenario(scenario, options)
        self.planned: Planned | None = None
        self._at = [0] * len(scenario.vehicles)

    def decide(self, state: MissionState) -> Decision:
        """Plan at the first call; head every vehicle for its trajectory's next waypoint.

        Parameters
        ----------
        state : MissionState
            The current mission state.

        Returns
        -------
        Decision
            The headings, held until the earliest next waypoint. The first decision's stats
            carry the planner's value (``objective``), its evaluations (with ``fixed_start``,
            the fixed search's too), its wall time (``pose_s``: teams, problem and warm-start
            simulations; ``elapsed_s``: the rest), and in ``info`` the flown (re-timed) value,
            the warm starts and the plan (`policies.offline.planner.plan_mission`); every
            decision's ``info`` says whether the plan is ``clairvoyant``.
        """
        started = time.perf_counter()
        first = self.planned is None
        if self.planned is None:
            self.planned = self._plan()
        headings = np.array(state.headings, dtype=float)
        duration = math.inf
        for i in np.flatnonzero(state.alive):
            duration = min(duration, self._steer(int(i), state, headings))
        info: dict[str, Any] = {"clairvoyant": bool(self.known)}
        objective, evaluations, pose_s = None, 0, 0.0
        if first:
            info |= self.planned.info
            objective = self.planned.result.value
            evaluations = self.planned.result.evaluations
            evaluations += int(info.get("fixed", {}).get("evaluations", 0))
            pose_s = float(info["pose_s"])
        stats = DecisionStats(
            objective=objective, evaluations=evaluations,
            elapsed_s=time.perf_counter() - started - pose_s, pose_s=pose_s, solver=self.name,
            info=info)
        return Decision(headings=headings, duration=max(duration, MIN_STEP), status="ok",
                        stats=stats)

    def _plan(self) -> Planned:
        """The whole mission's plan (`policies.offline.planner.plan_mission`)."""
        warm_seed = int(self.rng.integers(2**31 - 1))
        planned = plan_mission(self.scenario, self.options, self.rng, warm_seed=warm_seed)
        planned.info["clairvoyant"] = bool(self.known)
        planned.info["hindsight"] = self.known
        return planned

    def _steer(self, i: int, state: MissionState, headings: np.ndarray) -> float:
        """Set vehicle i's heading for its next waypoint; how long it holds."""
        assert self.planned is not None
        problem = self.planned.problem
        tr = self.planned.flight.trajectories[i]
        t = float(state.time)
        k = self._at[i]
        # a lead at its entry waypoint whose target is still there keeps going in
        while k + 1 < len(tr.times) and tr.times[k + 1] <= t + 1e-9:
            j = tr.entries.get(k + 1)
            if j is not None and state.active[j]:
                break
            k += 1
        self._at[i] = k
        if k + 1 >= len(tr.times):
            return math.inf
        pos = state.positions[i]
        j = tr.entries.get(k + 1)
        if j is not None and state.active[j] and tr.times[k + 1] <= t + 1e-9:
            y = problem.y[j]
            headings[i] = math.atan2(y[1] - pos[1], y[0] - pos[0])
            d = float(np.hypot(*(y - pos)))
            return max(d - problem.size[j], 0.0) / problem.vspeed[i] + 1e-9
        target = tr.points[k + 1]
        dx, dy = target[0] - pos[0], target[1] - pos[1]
        if math.hypot(dx, dy) > 1e-12:
            headings[i] = math.atan2(dy, dx)
        return tr.times[k + 1] - t


def fly_plan(scenario: Scenario, planned: Planned) -> MissionResult:
    """The simulated mission flying an already-made plan (`plan_mission`), without the checks.

    Parameters
    ----------
    scenario : Scenario
        The mission the plan was made for.
    planned : Planned
        The plan.

    Returns
    -------
    MissionResult
        The simulator's result (its total expected reward is the plan's feasible value).
    """
    policy = OfflinePolicy(scenario, OfflineOptions(clairvoyant=True), np.random.default_rng(0))
    policy.planned = planned
    return run_mission(scenario, policy)


def make_policy(scenario: Scenario, options: Any, rng: np.random.Generator) -> OfflinePolicy:
    """The ``offline`` policy's factory (`crh_opt.sim.PolicySpec.factory`).

    Parameters
    ----------
    scenario : Scenario
        The mission.
    options : OfflineOptions
        The policy's settings.
    rng : numpy.random.Generator
        All of its randomness.

    Returns
    -------
    OfflinePolicy
        The policy (the scenario checked; the plan is made at its first decision).
    """
    if not isinstance(options, OfflineOptions):
        raise OptionError(f"{OWNER}: options must be OfflineOptions, got {type(options).__name__}")
    return OfflinePolicy(scenario, options, rng)
