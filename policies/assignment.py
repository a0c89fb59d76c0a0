"""The explicit-assignment baseline policy ("estimate and plan"), ``--policy assignment``.

At every event (start, capture, target appearing, vehicle failing; `policies.replan`) the policy
poses the step model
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

The rest of the mission model (`policies.tracking`): a plan is also made again when a target
changes course, disappears or a vehicle joins (a joining vehicle is in the next plan). Moving
targets are planned as fixed points where the controller puts them (``controller.target_motion``:
where they are now, or where the nearest vehicle can meet them), and the vehicles flying to a
moving target re-aim every ``loiter_step``. A target needing b_j > 2 vehicles is visited by a
lead and b_j - 1 helpers: the exhaustive search enumerates pairs, so such plans come from the
step model's team heuristic (`bounds.feasible`). The members of every team visit of the plan
that are already flying to its target (not only the first visit's: a vehicle whose next visit
is a team's must not capture it alone) loiter on its hold circle until the team's farthest
member is within d*, so that the simulator's Z_j^b (the b_j - 1 others nearest by travel
time) is the team, close enough for p_max.

Every plan's search is bounded by work (``max_nodes`` for the exhaustive search, ``max_moves``
for the heuristic), so the same mission and seed fly the same plans on any machine under any
load. ``time_limit`` adds an opt-in wall-clock limit; a plan it cuts short has the step status
``time_limit: not reproducible``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from typing_extensions import override

from bounds.options import optional_seconds, positive_count
from crh_opt.errors import OptionError
from crh_opt.model import Scenario
from crh_opt.model.state import MissionState
from crh_opt.sim import PolicySpec
from crh_opt.workflow.bounding import compute_bound
from policies.replan import EventPolicy, Instant, PlanReport, Steering
from policies.tracking import aim_point, hold_radius, plan_positions

if TYPE_CHECKING:
    from bounds.model import Visit

# Work limits of one plan. Nodes: a node of the exhaustive search costs about 30 us at M = 10
# (its assignment bound), so 200,000 nodes take about 5 s there, and the 8-target plans of the
# team-scale missions need about 25,000. Moves: see `bounds.options.FEASIBLE_MOVES`.
MAX_NODES = 200_000
MAX_MOVES = 10_000

# A plan: each vehicle's goal target, and the team of each visit (target, members).
Goals = dict[int, int]
TeamVisit = tuple[int, tuple[int, ...]]


@dataclass(frozen=True)
class AssignmentOptions:
    """Options of the ``assignment`` policy (see `AssignmentPolicy`).

    Attributes
    ----------
    exhaustive_limit : int
        Largest number of present targets solved exactly; above it the heuristic is used.
    max_nodes : int
        Nodes of one plan's exhaustive search (work limit; a plan that needs more falls back to
        the heuristic).
    max_moves : int
        Relocation moves of one plan's heuristic (work limit).
    time_limit : float or None
        Opt-in wall-clock limit of one plan's searches (each of the exhaustive search and the
        heuristic), seconds; None, the default, keeps missions reproducible.
    loiter_step : float
        Time between heading updates while a vehicle loiters for its partner.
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


class AssignmentPolicy(EventPolicy):
    """Fly the step model's best visiting sequence, re-planned at every event.

    Parameters
    ----------
    scenario : Scenario
        The mission.
    options : AssignmentOptions, optional
        The policy's settings (defaults: `AssignmentOptions()`).
    """

    name = "assignment"

    def __init__(self, scenario: Scenario, options: AssignmentOptions | None = None) -> None:
        self.options = options if options is not None else AssignmentOptions()
        super().__init__(scenario, self.options.loiter_step)
        self._goals: Goals = {}
        self._first: TeamVisit | None = None
        self._team_visits: list[TeamVisit] = []

    @override
    def replan(self, now: Instant) -> PlanReport:
        """Plan the visiting sequence from scratch; one vehicle left flies to the nearest."""
        state, alive, active = now.state, now.alive, now.active
        self._first, self._team_visits = None, []
        y = plan_positions(self.scenario, state, active, alive)
        if alive.size == 1:
            i = int(alive[0])
            d = np.hypot(*(y[active] - state.positions[i]).T)
            self._goals = {i: int(active[int(np.argmin(d))])}
            return PlanReport()
        self._goals, visits, report = self._plan(state, alive, active, y[active])
        self._first = visits[0] if visits else None
        self._team_visits = [v for v in visits if len(v[1]) > 2]
        return report

    @override
    def steer(self, now: Instant, headings: np.ndarray) -> Steering:
        """Head for the goals; vehicles that must wait for their partners loiter.

        Headings are held until the next event unless someone approaches its hold circle or
        loiters on it.
        """
        state, goals = now.state, self._goals
        aims = self._aims(state, goals)
        for i, j in goals.items():
            delta = aims[j] - state.positions[i]
            if np.any(delta != 0.0):
                headings[i] = math.atan2(delta[1], delta[0])
        duration = math.inf
        for i, j, until_hold in self._waiting(state, aims):
            if until_hold <= self.loiter_step:
                delta = aims[j] - state.positions[i]
                headings[i] = math.atan2(delta[1], delta[0]) + math.pi / 2
                duration = min(duration, self.loiter_step)
            else:
                duration = min(duration, until_hold)
        return Steering(duration=duration, targets=sorted(set(goals.values())))

    @override
    def describe(self, replanned: bool) -> dict[str, Any]:
        """Every vehicle's goal target, by id."""
        return {"goals": {self.scenario.vehicle_ids[i]: self.scenario.target_ids[j]
                          for i, j in self._goals.items()}}

    def _aims(self, state: MissionState, goals: dict[int, int]) -> dict[int, np.ndarray]:
        """Where the vehicles going to each goal target head (`policies.tracking.aim_point`)."""
        flying: dict[int, list[int]] = {}
        for i, j in goals.items():
            flying.setdefault(j, []).append(i)
        return {j: aim_point(self.scenario, state, j, vs) for j, vs in flying.items()}

    def _waiting(self, state: MissionState, aims: dict[int, np.ndarray]
                 ) -> list[tuple[int, int, float]]:
        """The vehicles that must wait for their partners, their targets, and the times.

        Each time is until that vehicle reaches the hold circle. For a pair, only the first
        visit waits, and not when the partner is already within d*. For a team of b > 2 (any
        visit of the plan), the members already flying to its target hold until the farthest
        member is within d*.
        """
        out: list[tuple[int, int, float]] = []
        if self._first is not None and len(self._first[1]) == 2:
            out.extend(self._pair_wait(state, aims, *self._first))
        for j, members in self._team_visits:
            out.extend(self._team_wait(state, aims, j, members))
        return out

    def _pair_wait(self, state: MissionState, aims: dict[int, np.ndarray], j: int,
                   members: tuple[int, ...]) -> list[tuple[int, int, float]]:
        """`_waiting` for the first visit's pair."""
        a, b = members
        if not (state.alive[a] and state.alive[b]):
            return []
        sc = self.scenario
        y = aims.get(j, sc.target_positions[j])
        d = np.hypot(*(state.positions[[a, b]] - y).T)
        d_star = float(sc.capture_table.d_star[j, a, b])
        hold = hold_radius(sc.targets[j].size, d_star)
        a_first = d[0] / sc.speeds[a] <= d[1] / sc.speeds[b]
        near = a if a_first else b
        d_near, d_far = (d[0], d[1]) if a_first else (d[1], d[0])
        if d_far < d_star:
            return []
        return [(near, j, max(d_near - hold, 0.0) / float(sc.speeds[near]))]

    def _team_wait(self, state: MissionState, aims: dict[int, np.ndarray], j: int,
                   members: tuple[int, ...]) -> list[tuple[int, int, float]]:
        """`_waiting` for a team of b > 2: who holds at target ``j`` for the farthest member."""
        if not all(state.alive[i] for i in members):
            return []
        here = [k for k, i in enumerate(members) if self._goals.get(i) == j]
        if not here:
            return []
        sc = self.scenario
        y = aims.get(j, sc.target_positions[j])
        idx = list(members)
        d = np.hypot(*(state.positions[idx] - y).T)
        t_arr = d / sc.speeds[idx]
        k_near = min(here, key=lambda k: (t_arr[k], k))
        rest = [k for k in range(len(idx)) if k != k_near]
        k_far = max(rest, key=lambda k: (d[k], -k))
        d_star = float(sc.capture_table.d_star[j, idx[k_near], idx[k_far]])
        if d[k_far] < d_star:
            return []
        hold = hold_radius(sc.targets[j].size, d_star)
        return [(idx[k], j, max(d[k] - hold, 0.0) / float(sc.speeds[idx[k]]))
                for k in here if k != k_far]

    def _plan(self, state: MissionState, alive: np.ndarray, active: np.ndarray,
              y: np.ndarray) -> tuple[Goals, list[TeamVisit], PlanReport]:
        """The step model's best sequence at ``state``: goals, team visits and the figures."""
        from bounds.feasible import feasible_sequence
        from bounds.model import step_model

        opts = self.options
        model = step_model(self.scenario, time=state.time, positions=state.positions,
                           targets=active, vehicles=alive,
                           target_positions=y if self.scenario.moving else None)
        timed = False
        if active.size <= opts.exhaustive_limit:
            res = compute_bound(model, "exhaustive", {
                "max_nodes": opts.max_nodes, "time_limit": opts.time_limit, "min_time": False,
                "feasible_moves": opts.max_moves, "feasible_time": opts.time_limit})
            visits = [(v.target, v.lead, _helpers(v)) for v in res.sequence]
            value, evaluations, status = res.bound or math.nan, res.evaluations, "ok"
            timed = res.status.startswith("time_limit") or bool(
                res.info.get("incumbent_not_reproducible"))
            if not visits:
                status = f"fallback to heuristic: {res.status}"
        else:
            visits, value, evaluations, status = [], math.nan, 0, "heuristic"
        if not visits:
            feas = feasible_sequence(model, opts.time_limit, opts.max_moves)
            visits = [(v.target, v.lead, _helpers(v)) for v in feas.visits]
            value = feas.value
            evaluations += feas.moves
            timed = timed or feas.limit == "time_limit"
        if timed:
            status = (f"time_limit: not reproducible (the plan's search stopped at "
                      f"{opts.time_limit:g} s); {status}")
        goals: Goals = {}
        teams: list[TeamVisit] = []
        for j, a, hs in visits:  # model indices -> scenario indices
            for v in (a, *hs):
                goals.setdefault(int(alive[v]), int(active[j]))
            teams.append((int(active[j]), tuple(int(alive[v]) for v in (a, *hs))))
        return goals, teams, PlanReport(objective=value, evaluations=evaluations, status=status)


def _helpers(visit: Visit) -> tuple[int, ...]:
    """A visit's helpers: its team (b > 2), its one helper, or none (a lone lead)."""
    if visit.helpers:
        return visit.helpers
    return (visit.helper,) if visit.helper >= 0 else ()


SPEC = PolicySpec(
    AssignmentOptions,
    lambda scenario, o, rng: AssignmentPolicy(scenario, o),
    "explicit assignment: fly the step model's best sequence, re-planned at events",
)
