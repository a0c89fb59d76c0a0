"""Event simulator: advance the mission exactly from event to event.

Each step the policy chooses headings at t_k; the simulator then advances straight to the first
of: the end of the action horizon t_k + h_k, a vehicle entering an active target's disk (found by
exact segment-disk intersection in the frame of relative motion, never by sampling time), a
target appearing, changing course (the end of a segment of its motion), or disappearing, a
vehicle failing or joining, or ``mission_time``. Everything that happens at that instant is
processed in this order:

1. failures: a vehicle is in the mission on [appears_at, fails_at) and gone from ``fails_at``;
2. joins: a vehicle with ``appears_at`` <= t enters at its position;
3. appearances: targets with ``appears_at`` <= t become active;
4. disappearances: a target is present on [appears_at, disappears_at): from ``disappears_at``
   on it is gone, unvisited, worth nothing;
5. visits: every active target with an alive vehicle within s_j is captured. The lead is the
   vehicle that entered (the one listed first if several are inside); the helpers are the
   b_j - 1 other alive vehicles closest by travel time (listed first on ties), b_j the
   target's team size (2 unless the scenario says otherwise); the expected reward is
   R_j(t) * p(d) with d the distance of the farthest helper and p that helper's and the
   lead's capture parameters, or R_j(t) * p_min with fewer than b_j vehicles alive. The
   target is removed whether or not the capture succeeds.

Then the policy replans at once. The mission ends at ``mission_time`` (visits at exactly that
instant count), when no target is left or still to appear before it, when no vehicle is left or
still to join, or when interrupted (Ctrl-C: the result so far, ``end_reason`` ``interrupted``).

Termination: every step ends at an event or after at least the formulation's ``min_step``; there
are at most N appearances, N visits, N disappearances, M joins, M failures and one event per
motion waypoint, so a mission has finitely many steps; ``max_steps`` (default 100000) caps it in
any case.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from crh_opt.errors import is_interrupt
from crh_opt.model import Scenario
from crh_opt.model.capture import capture_probability, helpers_of
from crh_opt.model.geometry import first_entry_times
from crh_opt.model.reward import reward
from crh_opt.model.state import MissionState
from crh_opt.sim.policy import Decision, Policy
from crh_opt.sim.result import Capture, MissionResult, StepRecord

# Two event times closer than this (relative) are the same instant: entries found in one solve of
# the quadratic at the same time as the step's end are processed together.
TIME_RTOL = 1e-12


@dataclass(frozen=True)
class RunLabel:
    """What produced a mission, as its result records it.

    Attributes
    ----------
    solver : dict or None
        The P_k solver's name and options; None: ``{"name": <the policy's name>}``.
    formulation : str
        The formulation's name (``"-"`` for a policy that poses none).
    seed : int or None
        The mission's seed.
    """

    solver: dict[str, Any] | None = None
    formulation: str = "paper"
    seed: int | None = None


@dataclass(frozen=True)
class RunControl:
    """How a mission's loop is driven: its step cap and a progress hook.

    Attributes
    ----------
    max_steps : int
        Hard cap on control steps (see the module docstring for the bound it backs up).
    on_step : callable or None
        Called as ``on_step(t, steps)`` after every step, with the mission time reached and
        the steps taken so far (a progress display).
    """

    max_steps: int = 100_000
    on_step: Callable[[float, int], None] | None = None


def run_mission(
    scenario: Scenario,
    policy: Policy,
    *,
    rng: np.random.Generator | None = None,
    sample: bool = False,
    label: RunLabel | None = None,
    control: RunControl | None = None,
) -> MissionResult:
    """Simulate one mission under ``policy``.

    Parameters
    ----------
    scenario : Scenario
        The mission.
    policy : Policy
        Chooses the headings (normally a CRH controller).
    rng : numpy.random.Generator, optional
        Draws capture successes when ``sample`` is set; required then.
    sample : bool
        Draw each capture's success with probability p and report the realised reward.
    label : RunLabel, optional
        Solver, formulation and seed, recorded in the result.
    control : RunControl, optional
        Step cap and progress hook (default: 100,000 steps, no hook).

    Returns
    -------
    MissionResult
        Captures, trajectory and per-step stats.
    """
    if sample and rng is None:
        raise ValueError("sample=True needs an rng")
    sim = _Mission(scenario, rng if sample else None)
    steps: list[StepRecord] = []
    end_reason = _drive(sim, policy, steps, control or RunControl())
    label = label or RunLabel()
    name = getattr(policy, "name", "policy")
    return MissionResult(
        scenario=scenario.name,
        solver=dict(label.solver or {"name": name}),
        formulation=label.formulation,
        seed=label.seed,
        sampled=sample,
        captures=tuple(sim.captures),
        end_time=sim.times[-1] if end_reason == "interrupted" else sim.t,
        end_reason=end_reason,
        vehicles=scenario.vehicle_ids,
        targets=scenario.target_ids,
        times=tuple(sim.times),
        positions=tuple(sim.rows),
        steps=tuple(steps),
        failures=sim.failures,
        policy=name,
        joins=sim.joins,
        vanished=sim.vanished,
        target_tracks=tuple(sim.tracks),
        policy_summary=_policy_report(policy),
    )


def _policy_report(policy: Policy) -> dict[str, Any]:
    """The policy's end-of-mission summary (its optional ``report()``), or {}."""
    report = getattr(policy, "report", None)
    return dict(report()) if callable(report) else {}


def _drive(sim: _Mission, policy: Policy, steps: list[StepRecord], control: RunControl) -> str:
    """Step the mission until it ends, appending each step's record; return the end reason."""
    trigger = "start"
    max_steps, on_step = control.max_steps, control.on_step
    try:
        while True:
            reason = sim.finished()
            if reason is not None:
                return reason
            if len(steps) >= max_steps:
                return "step_limit"
            start = sim.t
            decision = policy.decide(sim.state())
            events = sim.advance(decision)
            steps.append(_record(len(steps), start, trigger, sim.t - start, decision))
            trigger = "+".join(events)
            if on_step is not None:
                on_step(sim.t, len(steps))
    except (KeyboardInterrupt, SystemError) as exc:
        # Ctrl-C inside a compiled kernel surfaces as a SystemError caused by it.
        if not is_interrupt(exc):
            raise
        # The state is consistent between steps and inside `advance` up to the row it records;
        # what was simulated so far is returned, marked, for the caller to write.
        sim.trim()
        return "interrupted"


def _record(index: int, start: float, trigger: str, applied: float, d: Decision) -> StepRecord:
    st = d.stats
    objective = st.objective
    return StepRecord(
        index=index,
        time=start,
        trigger=trigger,
        horizon=st.horizon,
        action_horizon=st.action_horizon,
        applied=applied,
        headings=tuple(float(u) for u in d.headings),
        objective=None if objective is None or not math.isfinite(objective) else objective,
        evaluations=st.evaluations,
        elapsed_s=st.elapsed_s,
        pose_s=st.pose_s,
        status=d.status,
        solver=st.solver,
        fallback=st.fallback,
        record=dict(st.record),
    )


class _Mission:
    """Mutable mission state; only `run_mission` drives it."""

    def __init__(self, scenario: Scenario, rng: np.random.Generator | None) -> None:
        self.sc = scenario
        self.rng = rng
        self.t = 0.0
        self.pos = np.array(scenario.vehicle_positions, dtype=float)
        self.heading = np.array([v.heading for v in scenario.vehicles], dtype=float)
        self.alive = np.zeros(len(scenario.vehicles), dtype=bool)
        self.joined = np.zeros(len(scenario.vehicles), dtype=bool)
        self.appeared = np.zeros(len(scenario.targets), dtype=bool)
        self.visited = np.zeros(len(scenario.targets), dtype=bool)
        self.gone = np.zeros(len(scenario.targets), dtype=bool)
        self.captures: list[Capture] = []
        self.failures: dict[str, float] = {}
        self.joins: dict[str, float] = {}
        self.vanished: dict[str, float] = {}
        self.times: list[float] = []
        self.rows: list[tuple[tuple[float, float] | None, ...]] = []
        self.tracks: list[tuple[tuple[float, float], ...]] = []
        self.speeds = scenario.speeds
        self.fail_times = scenario.fail_times
        self.join_times = scenario.join_times
        self.appear_times = scenario.target_array("appears_at")
        self.vanish_times = scenario.vanish_times
        self.team_sizes = scenario.team_sizes
        self.sizes = scenario.target_array("size")
        self.ypos = np.array(scenario.target_positions_at(0.0), dtype=float)
        self.r_max = scenario.target_array("reward")
        self.deadline = scenario.target_array("deadline")
        self.alpha = scenario.target_array("alpha")
        self.beta = scenario.target_array("beta")
        # Vehicles present from the start are in the first trajectory row, as before any event.
        self.joined[:] = self.alive[:] = self.join_times <= 0.0
        self._record_row()
        self.process_instant(forced=())

    # -- queries ---------------------------------------------------------------------------
    @property
    def active(self) -> np.ndarray:
        return self.appeared & ~self.visited & ~self.gone

    def state(self) -> MissionState:
        return MissionState(
            time=self.t,
            positions=self.pos.copy(),
            headings=self.heading.copy(),
            alive=self.alive.copy(),
            active=self.active,
            target_positions=self.ypos.copy() if self.sc.moving else None,
        )

    def finished(self) -> str | None:
        if not self.alive.any():
            joining = ~self.joined & (self.join_times <= self.sc.mission_time)
            if not (joining & (self.fail_times > self.join_times)).any():
                return "no_vehicles"
        pending = ~self.appeared & (self.appear_times <= self.sc.mission_time)
        if not self.active.any() and not pending.any():
            return "all_targets_visited"
        if self.t >= self.sc.mission_time:
            return "mission_time"
        return None

    # -- dynamics ----------------------------------------------------------------------------
    def advance(self, decision: Decision) -> list[str]:
        """Apply ``decision`` until the next event; return the events that ended the step."""
        alive = self.alive
        self.heading[alive] = decision.headings[alive]
        velocity = np.zeros_like(self.pos)
        velocity[alive, 0] = self.speeds[alive] * np.cos(self.heading[alive])
        velocity[alive, 1] = self.speeds[alive] * np.sin(self.heading[alive])
        active = self.active
        moving = self.sc.moving
        target_velocity = self.sc.target_velocities_at(self.t) if moving else None

        candidates = {
            "action_horizon": self.t + decision.duration,
            "failure": _min_or_inf(self.fail_times[alive & (self.fail_times > self.t)]),
            "appearance": _min_or_inf(self.appear_times[~self.appeared]),
            "mission_time": self.sc.mission_time,
        }
        vi, tj = np.flatnonzero(alive), np.flatnonzero(active)
        entry = first_entry_times(self.pos[vi], velocity[vi], self.ypos[tj], self.sizes[tj],
                                  None if target_velocity is None else target_velocity[tj])
        candidates["capture"] = self.t + (entry.min() if entry.size else math.inf)
        # Kept out of the dict unless they can happen, so the names of the events that end a
        # step stay as they were for scenarios without these features.
        if not self.joined.all():
            candidates["join"] = _min_or_inf(self.join_times[~self.joined])
        if np.isfinite(self.vanish_times[active]).any():
            candidates["disappearance"] = _min_or_inf(self.vanish_times[active])
        if moving:
            candidates["course_change"] = _min_or_inf(self.sc.next_motion_change(self.t)[active])
        t_new = min(candidates.values())
        if not math.isfinite(t_new):  # cannot happen: mission_time is finite; keep it loud
            raise RuntimeError("no next event")
        tol = TIME_RTOL * max(1.0, abs(t_new))
        events = [name for name, when in candidates.items() if when <= t_new + tol]

        dt = t_new - self.t
        forced: list[tuple[int, int]] = []
        if entry.size:
            hit = np.argwhere(self.t + entry <= t_new + tol)
            forced = [(int(vi[a]), int(tj[b])) for a, b in hit]
        self.pos[alive] += velocity[alive] * dt
        self.t = t_new
        if moving:
            self.ypos = np.array(self.sc.target_positions_at(t_new), dtype=float)
        self._record_row()
        joining = ~self.joined
        self.process_instant(forced)
        self._add_joined(joining & self.alive)
        return events

    def _add_joined(self, now: np.ndarray) -> None:
        """Put the vehicles that joined at this instant into its row, where they enter.

        The row is recorded before the instant's events (a vehicle failing now keeps its last
        position in it); a joining vehicle is there from its join instant on, so that its path
        starts where and when it joined.
        """
        if not now.any():
            return
        self.rows[-1] = tuple(
            (float(self.pos[i, 0]), float(self.pos[i, 1])) if now[i] else row
            for i, row in enumerate(self.rows[-1]))

    def process_instant(self, forced: tuple[tuple[int, int], ...] | list[tuple[int, int]]) -> None:
        """Failures, joins, appearances, disappearances, then visits at the current instant."""
        t = self.t
        for i in np.flatnonzero(self.alive & (self.fail_times <= t)):
            self.alive[i] = False
            self.failures[self.sc.vehicle_ids[i]] = float(self.fail_times[i])
        for i in np.flatnonzero(~self.joined & (self.join_times <= t)):
            self.joined[i] = True
            if self.fail_times[i] > t:
                self.alive[i] = True
                if self.join_times[i] > 0.0:
                    self.joins[self.sc.vehicle_ids[i]] = float(self.join_times[i])
            elif self.fail_times[i] > 0.0 and self.sc.vehicle_ids[i] not in self.failures:
                self.failures[self.sc.vehicle_ids[i]] = float(self.fail_times[i])
        self.appeared |= self.appear_times <= t
        for k in np.flatnonzero(self.active & (self.vanish_times <= t)):
            self.gone[k] = True
            self.vanished[self.sc.target_ids[k]] = float(self.vanish_times[k])
        if not self.alive.any():
            return
        inside: dict[int, set[int]] = {}
        for vehicle_index, target_index in forced:
            if self.alive[vehicle_index] and self.active[target_index]:
                inside.setdefault(target_index, set()).add(vehicle_index)
        dist = np.hypot(*(self.pos[:, None, :] - self.ypos[None, :, :]).transpose(2, 0, 1))
        for a, b in np.argwhere(dist <= self.sizes[None, :]):
            if self.alive[a] and self.active[b]:
                inside.setdefault(int(b), set()).add(int(a))
        for j in sorted(inside):
            self._capture(j, min(inside[j]), dist[:, j])

    def _capture(self, j: int, lead: int, dist: np.ndarray) -> None:
        table = self.sc.capture_table
        others = np.flatnonzero(self.alive)
        others = others[others != lead]
        b = int(self.team_sizes[j])
        r = float(reward(self.t, self.r_max[j], self.deadline[j], self.alpha[j], self.beta[j]))
        team: tuple[str, ...] = ()
        helpers, helper = helpers_of([int(i) for i in others], dist, self.speeds, b)
        if helpers:
            d = float(dist[helper])
            p = float(
                capture_probability(
                    d,
                    table.d_star[j, lead, helper],
                    table.p_max[j, lead, helper],
                    table.p_min[j, lead, helper],
                    table.decay[j, lead, helper],
                )
            )
            helper_id: str | None = self.sc.vehicle_ids[helper]
            distance: float | None = d
            if b > 2:  # a pair is (lead, helper) already
                team = tuple(self.sc.vehicle_ids[i] for i in (lead, *helpers))
        else:
            p = float(table.single_p_min[j])
            helper_id, distance = None, None
        success = None if self.rng is None else bool(self.rng.random() < p)
        self.visited[j] = True
        self.captures.append(
            Capture(
                target=self.sc.target_ids[j],
                time=self.t,
                lead=self.sc.vehicle_ids[lead],
                helper=helper_id,
                distance=distance,
                probability=p,
                target_reward=r,
                reward=r * p,
                success=success,
                team=team,
            )
        )

    def _record_row(self) -> None:
        self.times.append(self.t)
        self.rows.append(
            tuple(
                (float(x), float(y)) if a else None
                for (x, y), a in zip(self.pos, self.alive, strict=True)
            )
        )
        if self.sc.moving:
            self.tracks.append(tuple((float(x), float(y)) for x, y in self.ypos))

    def trim(self) -> None:
        """Make the recorded trajectory consistent after an interruption mid-step."""
        k = min(len(self.times), len(self.rows), len(self.tracks) if self.sc.moving else 1 << 62)
        del self.times[k:], self.rows[k:]
        if self.sc.moving:
            del self.tracks[k:]


def _min_or_inf(values: np.ndarray) -> float:
    return float(values.min()) if values.size else math.inf
