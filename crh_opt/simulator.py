"""Event simulator: advance the mission exactly from event to event.

Each step the policy chooses headings at t_k; the simulator then advances straight to the first
of: the end of the action horizon t_k + h_k, a vehicle entering an active target's disk (found by
exact segment-disk intersection, never by sampling time), a target appearing, a vehicle failing,
or ``mission_time``. Everything that happens at that instant is processed in this order:

1. failures: a vehicle is in the mission on [0, fails_at) and gone from ``fails_at`` on;
2. appearances: targets with ``appears_at`` <= t become active;
3. visits: every active target with an alive vehicle within s_j is captured. The lead is the
   vehicle that entered (the one listed first if several are inside); the helper is the other
   alive vehicle closest by travel time (listed first on ties); the expected reward is
   R_j(t) * p(d) with d the helper's distance, or R_j(t) * p_min with fewer than two vehicles.
   The target is removed whether or not the capture succeeds.

Then the policy replans at once. The mission ends at ``mission_time`` (visits at exactly that
instant count), when no target is left or still to appear before it, or when no vehicle is left.

Termination: every step ends at an event or after at least the formulation's ``min_step``; there
are at most N appearances, N visits and M failures, so a mission has at most
``2N + M + mission_time / min_step + 1`` steps; ``max_steps`` (default 100000) caps it in any case.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from crh_opt.capture import capture_probability
from crh_opt.controller import Decision, Policy
from crh_opt.geometry import first_entry_times
from crh_opt.result import Capture, MissionResult, StepRecord
from crh_opt.reward import reward
from crh_opt.scenario import Scenario
from crh_opt.state import MissionState

# Two event times closer than this (relative) are the same instant: entries found in one solve of
# the quadratic at the same time as the step's end are processed together.
TIME_RTOL = 1e-12


def run_mission(
    scenario: Scenario,
    policy: Policy,
    *,
    rng: np.random.Generator | None = None,
    sample: bool = False,
    max_steps: int = 100_000,
    solver_info: dict[str, Any] | None = None,
    formulation: str = "paper",
    seed: int | None = None,
) -> MissionResult:
    """Simulate one mission under ``policy``.

    Parameters
    ----------
    scenario : Scenario
        The mission.
    policy : Policy
        Chooses the headings (normally a `CRHController`).
    rng : numpy.random.Generator, optional
        Draws capture successes when ``sample`` is set; required then.
    sample : bool
        Draw each capture's success with probability p and report the realised reward.
    max_steps : int
        Hard cap on control steps (see the module docstring for the bound it backs up).
    solver_info : dict, optional
        Solver name and options, recorded in the result.
    formulation : str
        Formulation name, recorded in the result.
    seed : int, optional
        The seed, recorded in the result.

    Returns
    -------
    MissionResult
        Captures, trajectory and per-step stats.
    """
    if sample and rng is None:
        raise ValueError("sample=True needs an rng")
    sim = _Mission(scenario, rng if sample else None)
    steps: list[StepRecord] = []
    trigger = "start"
    end_reason = "mission_time"
    while True:
        reason = sim.finished()
        if reason is not None:
            end_reason = reason
            break
        if len(steps) >= max_steps:
            end_reason = "step_limit"
            break
        start = sim.t
        decision = policy.decide(sim.state())
        events = sim.advance(decision)
        steps.append(_record(len(steps), start, trigger, sim.t - start, decision))
        trigger = "+".join(events)
    return MissionResult(
        scenario=scenario.name,
        solver=dict(solver_info or {"name": getattr(policy, "name", "policy")}),
        formulation=formulation,
        seed=seed,
        sampled=sample,
        captures=tuple(sim.captures),
        end_time=sim.t,
        end_reason=end_reason,
        vehicles=scenario.vehicle_ids,
        targets=scenario.target_ids,
        times=tuple(sim.times),
        positions=tuple(sim.rows),
        steps=tuple(steps),
        failures=sim.failures,
        policy=getattr(policy, "name", "policy"),
    )


def _record(index: int, start: float, trigger: str, applied: float, d: Decision) -> StepRecord:
    res, prob = d.result, d.problem
    alive_headings: tuple[float | None, ...] = tuple(float(u) for u in d.headings)
    return StepRecord(
        index=index,
        time=start,
        trigger=trigger,
        horizon=None if prob is None else prob.horizon,
        action_horizon=None if prob is None else prob.action_horizon,
        applied=applied,
        headings=alive_headings,
        objective=None if res is None or not math.isfinite(res.objective) else res.objective,
        evaluations=0 if res is None else res.evaluations,
        elapsed_s=0.0 if res is None else res.elapsed_s,
        pose_s=d.pose_s,
        status=d.status if res is None or res.ok else res.status,
        solver=None if res is None else res.solver,
        fallback=d.fallback,
    )


class _Mission:
    """Mutable mission state; only `run_mission` drives it."""

    def __init__(self, scenario: Scenario, rng: np.random.Generator | None) -> None:
        self.sc = scenario
        self.rng = rng
        self.t = 0.0
        self.pos = np.array(scenario.vehicle_positions, dtype=float)
        self.heading = np.array([v.heading for v in scenario.vehicles], dtype=float)
        self.alive = np.ones(len(scenario.vehicles), dtype=bool)
        self.appeared = np.zeros(len(scenario.targets), dtype=bool)
        self.visited = np.zeros(len(scenario.targets), dtype=bool)
        self.captures: list[Capture] = []
        self.failures: dict[str, float] = {}
        self.times: list[float] = []
        self.rows: list[tuple[tuple[float, float] | None, ...]] = []
        self.speeds = scenario.speeds
        self.fail_times = scenario.fail_times
        self.appear_times = scenario.target_array("appears_at")
        self.sizes = scenario.target_array("size")
        self.ypos = scenario.target_positions
        self.r_max = scenario.target_array("reward")
        self.deadline = scenario.target_array("deadline")
        self.alpha = scenario.target_array("alpha")
        self.beta = scenario.target_array("beta")
        self._record_row()
        self.process_instant(forced=())

    # -- queries ---------------------------------------------------------------------------
    @property
    def active(self) -> np.ndarray:
        return self.appeared & ~self.visited

    def state(self) -> MissionState:
        return MissionState(
            time=self.t,
            positions=self.pos.copy(),
            headings=self.heading.copy(),
            alive=self.alive.copy(),
            active=self.active,
        )

    def finished(self) -> str | None:
        if not self.alive.any():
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

        candidates = {
            "action_horizon": self.t + decision.duration,
            "failure": _min_or_inf(self.fail_times[alive & (self.fail_times > self.t)]),
            "appearance": _min_or_inf(self.appear_times[~self.appeared]),
            "mission_time": self.sc.mission_time,
        }
        vi, tj = np.flatnonzero(alive), np.flatnonzero(self.active)
        entry = first_entry_times(self.pos[vi], velocity[vi], self.ypos[tj], self.sizes[tj])
        candidates["capture"] = self.t + (entry.min() if entry.size else math.inf)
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
        self._record_row()
        self.process_instant(forced)
        return events

    def process_instant(self, forced: tuple[tuple[int, int], ...] | list[tuple[int, int]]) -> None:
        """Failures, then appearances, then visits at the current instant."""
        t = self.t
        for i in np.flatnonzero(self.alive & (self.fail_times <= t)):
            self.alive[i] = False
            self.failures[self.sc.vehicle_ids[i]] = float(self.fail_times[i])
        self.appeared |= self.appear_times <= t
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
        r = float(reward(self.t, self.r_max[j], self.deadline[j], self.alpha[j], self.beta[j]))
        if others.size:
            # argmin returns the first minimum: ties go to the vehicle listed first.
            helper = int(others[np.argmin(dist[others] / self.speeds[others])])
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


def _min_or_inf(values: np.ndarray) -> float:
    return float(values.min()) if values.size else math.inf
