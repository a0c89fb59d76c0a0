"""The explicit-assignment baseline policy ("estimate and plan"), ``--policy assignment``.

At every event (start, capture, target appearing, vehicle failing) the policy poses the step model
of `bounds.model` from the current state (alive vehicles where they are, the targets present
now), takes its best visiting sequence (the exhaustive search for up to ``exhaustive_limit``
targets, else the feasible-sequence heuristic of `bounds.feasible`), and flies it straight: the
lead and the helper of the first visit head for its target; every other vehicle heads for the
target of its own next visit in the sequence, or holds its heading if it has none. The plan is
kept until the next event, when it is made again from scratch. With one vehicle left it flies
to the nearest target by travel time (p = p_min there, as the model says).

The step model lets a helper that arrives first stop at the target; a real vehicle flies at
constant speed, and entering the disk would capture the target at once with its partner far
away. So a vehicle of the first visit that is near its target while its partner is still
farther than d* loiters: it flies tangentially around a hold circle of radius
``max(2 s_j, d*/2)`` (re-deciding every ``loiter_step`` time units) and goes in only once its
partner is within d*. Without this the baseline would throw away most captures for a reason
that is not the policy's idea but the step model's idealisation.

This is the approach the paper contrasts CRH with (Section I): it commits to an assignment and
re-plans only when something happens, where CRH hedges at every step.

Every plan's search is bounded by work (``max_nodes`` for the exhaustive search, ``max_moves``
for the heuristic), so the same mission and seed fly the same plans on any machine under any
load. ``time_limit`` adds an opt-in wall-clock limit; a plan it cuts short has the step status
``time_limit: not reproducible``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from typing_extensions import override

from bounds.options import optional_seconds, positive_count
from crh_opt.bounding import compute_bound
from crh_opt.controller import Decision, Policy
from crh_opt.errors import OptionError
from crh_opt.plugins import PolicySpec
from crh_opt.scenario import Scenario
from crh_opt.solving import SolveResult
from crh_opt.state import MissionState

# Work limits of one plan. Nodes: at M = 10 a node of the exhaustive search costs about 30 us
# (its assignment bound), so 200,000 is the 5 s the time limit used to allow, and the 8-target
# plans of the team-scale missions need about 25,000. Moves: see `bounds.options.FEASIBLE_MOVES`.
MAX_NODES = 200_000
MAX_MOVES = 10_000


class AssignmentPolicy(Policy):
    """Fly the step model's best visiting sequence, re-planned at every event.

    Parameters
    ----------
    scenario : Scenario
        The mission.
    exhaustive_limit : int
        Largest number of present targets solved exactly; above it the heuristic is used.
    time_limit : float or None
        Opt-in wall-clock limit of one plan, seconds (each of the exhaustive search and the
        heuristic); None, the default, keeps missions reproducible.
    loiter_step : float
        Time between heading updates while a vehicle loiters for its partner.
    max_nodes : int
        Nodes the exhaustive search of one plan may generate; a plan that needs more falls back
        to the heuristic.
    max_moves : int
        Relocation moves of the heuristic of one plan.
    """

    name = "assignment"

    def __init__(self, scenario: Scenario, exhaustive_limit: int = 8,
                 time_limit: float | None = None, loiter_step: float = 0.5,
                 max_nodes: int = MAX_NODES, max_moves: int = MAX_MOVES) -> None:
        self.scenario = scenario
        self.exhaustive_limit = exhaustive_limit
        self.time_limit = time_limit
        self.loiter_step = loiter_step
        self.max_nodes = max_nodes
        self.max_moves = max_moves
        self._plan_key: tuple[bytes, bytes] | None = None
        self._goals: dict[int, int] = {}
        self._first: tuple[int, int, int] | None = None

    @override
    def decide(self, state: MissionState) -> Decision:
        """Plan the visiting sequence at ``state`` and head for its first visits.

        Headings are held until the next event (the decision's ``duration`` is infinite).
        """
        started = time.perf_counter()
        headings = np.array(state.headings, dtype=float)
        alive = np.flatnonzero(state.alive)
        active = np.flatnonzero(state.active)
        if alive.size == 0 or active.size == 0:
            return Decision(headings=headings, duration=math.inf, status="idle")
        y = self.scenario.target_positions
        key = (state.alive.tobytes(), state.active.tobytes())
        value, evaluations, status = math.nan, 0, "ok"
        if key != self._plan_key:  # an event changed the mission: plan again from scratch
            self._plan_key, self._first = key, None
            if alive.size == 1:
                i = int(alive[0])
                d = np.hypot(*(y[active] - state.positions[i]).T)
                self._goals = {i: int(active[int(np.argmin(d))])}
            else:
                self._goals, self._first, value, evaluations, status = self._plan(
                    state, alive, active)
        goals = self._goals
        for i, j in goals.items():
            delta = y[j] - state.positions[i]
            if np.any(delta != 0.0):
                headings[i] = math.atan2(delta[1], delta[0])
        duration = math.inf
        wait = self._waiting(state)
        if wait is not None:
            i, j, until_hold = wait
            if until_hold <= self.loiter_step:
                delta = y[j] - state.positions[i]
                headings[i] = math.atan2(delta[1], delta[0]) + math.pi / 2
                duration = self.loiter_step
            else:
                duration = until_hold
        result = SolveResult(
            headings=headings[alive], objective=value, evaluations=evaluations,
            elapsed_s=time.perf_counter() - started, status=status, solver=self.name,
            info={"goals": {self.scenario.vehicle_ids[i]: self.scenario.target_ids[j]
                            for i, j in goals.items()}},
        )
        return Decision(headings=headings, duration=duration, result=result, status=status)

    def _waiting(self, state: MissionState) -> tuple[int, int, float] | None:
        """The first visit's vehicle that must wait for its partner, its target, and the time.

        The time is until it reaches the hold circle; None when the partner is already within
        d*.
        """
        if self._first is None:
            return None
        j, a, b = self._first
        if not (state.alive[a] and state.alive[b]):
            return None
        y = self.scenario.target_positions[j]
        d = np.hypot(*(state.positions[[a, b]] - y).T)
        table = self.scenario.capture_table
        d_star = float(table.d_star[j, a, b])
        hold = max(2.0 * self.scenario.targets[j].size, 0.5 * d_star)
        a_first = d[0] / self.scenario.speeds[a] <= d[1] / self.scenario.speeds[b]
        near = a if a_first else b
        d_near, d_far = (d[0], d[1]) if a_first else (d[1], d[0])
        if d_far < d_star:
            return None
        return near, j, max(d_near - hold, 0.0) / float(self.scenario.speeds[near])

    def _plan(self, state: MissionState, alive: np.ndarray, active: np.ndarray
              ) -> tuple[dict[int, int], tuple[int, int, int] | None, float, int, str]:
        from bounds.feasible import feasible_sequence
        from bounds.model import step_model

        model = step_model(self.scenario, time=state.time, positions=state.positions,
                           targets=active)
        timed = False
        if active.size <= self.exhaustive_limit:
            res = compute_bound(model, "exhaustive", {
                "max_nodes": self.max_nodes, "time_limit": self.time_limit, "min_time": False,
                "feasible_moves": self.max_moves, "feasible_time": self.time_limit})
            visits = [(v.target, v.lead, v.helper) for v in res.sequence]
            value, evaluations, status = res.bound or math.nan, res.evaluations, "ok"
            timed = res.status.startswith("time_limit") or bool(
                res.info.get("incumbent_not_reproducible"))
            if not visits:
                status = f"fallback to heuristic: {res.status}"
        else:
            visits, value, evaluations, status = [], math.nan, 0, "heuristic"
        if not visits:
            feas = feasible_sequence(model, self.time_limit, self.max_moves)
            visits = [(v.target, v.lead, v.helper) for v in feas.visits]
            value = feas.value
            evaluations += feas.moves
            timed = timed or feas.limit == "time_limit"
        if timed:
            status = (f"time_limit: not reproducible (the plan's search stopped at "
                      f"{self.time_limit:g} s); {status}")
        goals: dict[int, int] = {}
        for j, a, b in visits:  # model indices -> scenario indices
            for v in (a, b):
                goals.setdefault(int(alive[v]), int(active[j]))
        first = None
        if visits:
            j, a, b = visits[0]
            first = (int(active[j]), int(alive[a]), int(alive[b]))
        return goals, first, value, evaluations, status


@dataclass(frozen=True)
class AssignmentOptions:
    """Options of the ``assignment`` policy (see `AssignmentPolicy`).

    Attributes
    ----------
    exhaustive_limit : int
        Largest number of present targets solved exactly.
    max_nodes : int
        Nodes of one plan's exhaustive search (work limit; beyond it the heuristic plans).
    max_moves : int
        Relocation moves of one plan's heuristic (work limit).
    time_limit : float or None
        Opt-in wall-clock limit of one plan's searches, seconds (None: off, reproducible).
    loiter_step : float
        Time between heading updates while loitering.
    """

    exhaustive_limit: int = 8
    max_nodes: int = MAX_NODES
    max_moves: int = MAX_MOVES
    time_limit: float | None = None
    loiter_step: float = 0.5

    def __post_init__(self) -> None:
        owner = "policy assignment"
        positive_count(self.exhaustive_limit, "exhaustive_limit", owner, low=0)
        positive_count(self.max_nodes, "max_nodes", owner)
        positive_count(self.max_moves, "max_moves", owner)
        object.__setattr__(self, "time_limit",
                           optional_seconds(self.time_limit, "time_limit", owner))
        if not (isinstance(self.loiter_step, (int, float)) and self.loiter_step > 0):
            raise OptionError(f"{owner}: loiter_step must be > 0, got {self.loiter_step!r}")


SPEC = PolicySpec(
    AssignmentOptions,
    lambda scenario, o, rng: AssignmentPolicy(scenario, o.exhaustive_limit, o.time_limit,
                                              o.loiter_step, o.max_nodes, o.max_moves),
    "explicit assignment: fly the step model's best sequence, re-planned at events",
)
