"""The distributed CRH policy: every vehicle solves its own P_k on what it knows and hears.

Each simulator step is a *round* (docs/model.md, "Distributed CRH"): messages due are
delivered, every alive vehicle senses the targets within r_s, then each alive vehicle poses P_k
on its local view (`policies.distributed.view`) with the chosen formulation, solves it and keeps
only its own heading, and broadcasts its state and intent (`policies.distributed.radio`). The
round lasts until the first of: any vehicle's own action horizon, the next delivery, the next
instant a vehicle comes within r_s of a target it has not seen (or of one it thinks present and
is gone): so sending, delivery and sensing are events of the exact simulator.

Vehicles whose local views are identical (with full communication, all of them) pose the same
problem; it is solved once for them. Each vehicle's decision time is that problem's posing and
solving time.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from typing_extensions import override

from crh_opt.crh import PkProblem, Solver, SolveResult, build_problem
from crh_opt.crh.formulations import Formulation
from crh_opt.model import Scenario
from crh_opt.model.geometry import first_entry_times
from crh_opt.model.state import MissionState
from crh_opt.sim import Decision, DecisionStats, Policy
from policies.distributed.options import DistributedOptions
from policies.distributed.radio import Knowledge, Message, Radio
from policies.distributed.view import Listener, agree, heard_now, intent_of, local_state

# A sensing instant closer than this is taken as now (the vehicle is on the boundary already).
SENSE_EPS = 1e-9


class DistributedPolicy(Policy):
    """Distributed CRH (Li and Cassandras' [11] setting): own P_k per vehicle, messages between.

    Parameters
    ----------
    scenario : Scenario
        The mission.
    options : DistributedOptions
        Radii, delay, loss probability, formulation.
    formulation : Formulation
        The resolved formulation.
    solver, fallback : Solver
        The P_k solver and the one used when it fails (None: none).
    rng : numpy.random.Generator
        Draws message losses.
    """

    name = "distributed"

    def __init__(self, scenario: Scenario, options: DistributedOptions, formulation: Formulation,
                 solvers: tuple[Solver, Solver | None], rng: np.random.Generator) -> None:
        self.sc, self.opt, self.form = scenario, options, formulation
        self.solver, self.fallback = solvers
        m = len(scenario.vehicles)
        self.speeds = np.asarray(scenario.speeds, dtype=float)
        self.sizes = np.asarray(scenario.target_array("size"), dtype=float)
        self.radius = np.maximum(self.sizes, options.r_s)
        self.ypos0 = np.array(scenario.target_positions_at(0.0), dtype=float)
        self.knowledge = [Knowledge() for _ in range(m)]
        self.previous: list[PkProblem | None] = [None] * m
        self.radio = Radio(m, options.r_c, options.tau, options.q, rng)
        self.rounds = 0
        self.entered = np.zeros(m, dtype=bool)
        # When each vehicle's own action horizon ends; the next round every vehicle decides in.
        self.until = np.full(m, math.inf)
        self.next_decide = -math.inf
        # The instants the policy asked to be woken at (next delivery, next sensing) and the
        # alive and active masks it last saw: a call at neither is a round every vehicle decides.
        self.wake: tuple[float, float] = (math.inf, math.inf)
        self.masks: tuple[bytes, bytes] = (b"", b"")

    @override
    def decide(self, state: MissionState) -> Decision:
        """One round: deliver, sense, the vehicles due decide, they broadcast."""
        t = float(state.time)
        alive = np.asarray(state.alive, dtype=bool)
        ypos = self.ypos0 if state.target_positions is None else state.target_positions
        rnd = _Round(headings=np.array(state.headings, dtype=float), elapsed=[None] * alive.size)
        rnd.links, rnd.lost, rnd.sent = self._hello(t, state, alive)
        before = [(len(k.known), len(k.removed)) for k in self.knowledge]
        rnd.delivered, lost = self.radio.deliver(t, alive, self.knowledge)
        rnd.lost += lost
        self._sense(state, ypos)
        deciders = [int(i) for i in np.flatnonzero(alive)]
        if not self._decision_round(t, state):
            # Woken by a delivery or a sensing instant only: only vehicles that learnt of a
            # target (or of one gone) replan; the others hold their headings and horizons.
            deciders = [i for i in deciders
                        if (len(self.knowledge[i].known), len(self.knowledge[i].removed))
                        != before[i]]
        self._decide_all(state, ypos, deciders, rnd)
        messages = [self._message(i, t, state, rnd.headings[i]) for i in deciders]
        links, lost = self.radio.broadcast(messages, np.asarray(state.positions), alive)
        rnd.links, rnd.lost, rnd.sent = rnd.links + links, rnd.lost + lost, rnd.sent + len(messages)
        if self.opt.tau == 0.0:
            more, lost = self.radio.deliver(t, alive, self.knowledge)
            rnd.delivered, rnd.lost = rnd.delivered + more, rnd.lost + lost
        self.rounds += 1
        self.next_decide = float(self.until[alive].min(initial=math.inf))
        self.wake = (self.radio.next_due(), t + self._next_sensing(state, ypos, rnd.headings))
        self.masks = (alive.tobytes(), np.asarray(state.active).tobytes())
        duration = min(self.next_decide, *self.wake) - t
        decided = bool(rnd.horizons)
        return Decision(
            headings=rnd.headings,
            duration=duration,
            status=("ok" if decided else "idle") if not rnd.statuses else rnd.statuses[0],
            stats=DecisionStats(
                objective=None, evaluations=rnd.evaluations, elapsed_s=rnd.solve_s,
                pose_s=rnd.pose_s, solver=self.opt.solver or self.form.default_solver,
                horizon=min(rnd.horizons) if decided else None,
                action_horizon=duration if decided and math.isfinite(duration) else None,
                record=self._record(rnd),
            ),
        )

    def _decision_round(self, t: float, state: MissionState) -> bool:
        """Whether every vehicle decides now: a horizon ended, or the mission changed.

        The policy woke itself at deliveries and sensing instants (``wake``); any other call is
        the simulator's event (a capture, appearance, failure, join or course change) or the
        end of some vehicle's action horizon, and every vehicle replans, as the centralised
        controller does.
        """
        tol = 1e-12 * max(1.0, abs(t))
        masks = (np.asarray(state.alive).tobytes(), np.asarray(state.active).tobytes())
        ours = any(abs(t - w) <= tol for w in self.wake)
        return masks != self.masks or t >= self.next_decide - tol or not ours

    def _decide_all(self, state: MissionState, ypos: np.ndarray, deciders: list[int],
                    rnd: _Round) -> None:
        """Every decider poses its own P_k on its local view; identical views are solved once."""
        t = float(state.time)
        groups: dict[tuple[Any, ...], list[int]] = {}
        views: dict[tuple[Any, ...], tuple[MissionState, PkProblem | None]] = {}
        for i in deciders:
            team, route = intent_of(self.previous[i], i)
            who = Listener(i, np.asarray(state.positions[i], dtype=float),
                           frozenset(team) - {i}, route, self.opt.r_c, self.opt.grace)
            heard = heard_now(self.knowledge[i], who, t, ypos, self.sizes)
            previous, excluded = agree(self.previous[i], i, heard)
            view = local_state(i, state, heard, self.knowledge[i].known, self.speeds, excluded)
            key = _view_key(view, previous)
            groups.setdefault(key, []).append(i)
            views[key] = (view, previous)
        for key, members in groups.items():
            problem, result, seconds = self._solve(*views[key])
            rnd.evaluations += 0 if result is None else result.evaluations
            rnd.pose_s += seconds[0]
            rnd.solve_s += seconds[1]
            for i in members:
                self.previous[i] = problem if problem is not None else self.previous[i]
                rnd.elapsed[i] = seconds[0] + seconds[1]
                self.until[i] = math.inf
                if problem is None or result is None:
                    continue
                rnd.horizons.append(problem.horizon)
                if result.status != "ok":
                    rnd.statuses.append(result.status)
                if result.ok:
                    rnd.headings[i] = result.headings[int(np.flatnonzero(
                        problem.vehicle_index == i)[0])]
                if problem.num_vehicles == 1 and not result.objective > 0.0:
                    # Alone, with nothing it can earn alone: seek company (below).
                    rnd.headings[i] = self._meeting_heading(state, ypos, i, rnd.headings[i])
                self.until[i] = t + problem.action_horizon

    def _hello(self, t: float, state: MissionState, alive: np.ndarray
               ) -> tuple[list[tuple[int, int]], int, int]:
        """A vehicle entering the mission (at the start, or joining) announces itself first.

        Its hello carries its position and heading, held for no time (``until`` = now): the
        vehicles in range (with tau = 0) count it in the round's decisions already.
        """
        new = [int(i) for i in np.flatnonzero(alive & ~self.entered)]
        self.entered |= alive
        if not new:
            return [], 0, 0
        hellos = [Message(sender=i, time=t, position=(float(state.positions[i][0]),
                                                      float(state.positions[i][1])),
                          heading=float(state.headings[i]), speed=float(self.speeds[i]), until=t)
                  for i in new]
        if self.opt.briefed and self.rounds == 0:
            # The launch state is common knowledge: no radio involved, nothing counted.
            for k in np.flatnonzero(alive):
                for m in hellos:
                    self.knowledge[int(k)].receive(m)
            return [], 0, 0
        links, lost = self.radio.broadcast(hellos, np.asarray(state.positions), alive)
        return links, lost, len(hellos)

    def _meeting_heading(self, state: MissionState, ypos: np.ndarray, i: int,
                         heading: float) -> float:
        """Head for the centroid of the targets the vehicle knows: the meeting convention.

        A vehicle that hears nobody and can earn nothing alone (p_min = 0) flies towards the
        centroid of the targets it knows of, where the other lone vehicles fly too, until it
        hears someone; at the centroid itself it holds its heading.
        """
        known = sorted(self.knowledge[i].known)
        if not known:
            return heading
        gap = ypos[known].mean(axis=0) - np.asarray(state.positions[i], dtype=float)
        return float(np.arctan2(gap[1], gap[0])) if np.hypot(*gap) > 1e-9 else heading

    def _solve(self, view: MissionState, previous: PkProblem | None
               ) -> tuple[PkProblem | None, SolveResult | None, tuple[float, float]]:
        """Pose and solve one local P_k; a failing solver falls back (as the controller does)."""
        started = time.perf_counter()
        problem = build_problem(self.sc, view, self.form, self.sc.controller.commit_range,
                                previous=previous)
        posed = time.perf_counter()
        if problem is None:
            return None, None, (posed - started, 0.0)
        result = _safe_solve(self.solver, problem)
        if not result.ok and self.fallback is not None:
            result = _safe_solve(self.fallback, problem)
        return problem, result, (posed - started, time.perf_counter() - posed)

    def _sense(self, state: MissionState, ypos: np.ndarray) -> None:
        """Every alive vehicle learns the targets within r_s: present ones, and gone ones."""
        active = np.asarray(state.active, dtype=bool)
        present = np.flatnonzero(active)
        for i in np.flatnonzero(state.alive):
            k = self.knowledge[int(i)]
            if math.isinf(self.opt.r_s):
                k.sense(present, np.array(sorted(k.known - set(present.tolist())), dtype=int))
                continue
            near = np.hypot(*(ypos - state.positions[i]).T) <= self.radius * (1 + 1e-12)
            gone = [j for j in k.known if near[j] and not active[j]]
            k.sense(np.flatnonzero(near & active), np.array(gone, dtype=int))

    def _next_sensing(self, state: MissionState, ypos: np.ndarray, headings: np.ndarray) -> float:
        """Time until some vehicle, flying ``headings``, comes within r_s of news: the quadratic."""
        if math.isinf(self.opt.r_s):
            return math.inf
        active = np.asarray(state.active, dtype=bool)
        target_velocity = (self.sc.target_velocities_at(state.time) if self.sc.moving else None)
        best = math.inf
        for i in np.flatnonzero(state.alive):
            k = self.knowledge[int(i)]
            news = active.copy()
            news[sorted(k.known)] = False  # present and known: nothing to learn
            for j in k.known:
                news[j] = not active[j]  # thought present, gone
            cand = np.flatnonzero(news)
            if not cand.size:
                continue
            v = self.speeds[i] * np.array([[math.cos(headings[i]), math.sin(headings[i])]])
            entry = first_entry_times(state.positions[i][None, :], v, ypos[cand],
                                      self.radius[cand],
                                      None if target_velocity is None else target_velocity[cand])
            entry = entry[entry > SENSE_EPS]
            if entry.size:
                best = min(best, float(entry.min()))
        return best

    def _message(self, i: int, t: float, state: MissionState, heading: float) -> Message:
        team, route = intent_of(self.previous[i], i)
        k = self.knowledge[i]
        return Message(sender=i, time=t, position=(float(state.positions[i][0]),
                                                  float(state.positions[i][1])),
                       heading=float(heading), speed=float(self.speeds[i]),
                       until=min(float(self.until[i]), self.sc.mission_time),
                       team=team, route=route, known=frozenset(k.known),
                       removed=frozenset(k.removed))

    def _record(self, rnd: _Round) -> dict[str, Any]:
        ids = self.sc.vehicle_ids
        pairs = sorted({(min(a, b), max(a, b)) for a, b in rnd.links})
        return {"links": [[ids[a], ids[b]] for a, b in pairs], "sent": rnd.sent,
                "copies": len(rnd.links), "delivered": rnd.delivered, "lost": rnd.lost,
                "elapsed_s": rnd.elapsed}

    def report(self) -> dict[str, Any]:
        """Messages per vehicle over the mission, and a note when every vehicle was isolated.

        Returns
        -------
        dict
            ``messages``: vehicle id -> sent (broadcasts), copies (receivers in range),
            delivered, lost, in_flight (of those copies) and received; ``options``; ``note``.
        """
        per: dict[str, dict[str, int]] = {}
        for i, vid in enumerate(self.sc.vehicle_ids):
            c = self.radio.counts[i]
            per[vid] = {"sent": c.sent, "copies": c.copies, "delivered": c.delivered,
                        "lost": c.lost, "in_flight": self.radio.in_flight(i),
                        "received": c.received}
        copies = sum(c["copies"] for c in per.values())
        note = (f"{self.rounds} rounds, {sum(c['sent'] for c in per.values())} broadcasts, "
                f"{copies} copies: {sum(c['delivered'] for c in per.values())} delivered, "
                f"{sum(c['lost'] for c in per.values())} lost, "
                f"{sum(c['in_flight'] for c in per.values())} in flight")
        if copies == 0 and len(per) > 1:
            note = (f"every vehicle was isolated (none was ever within r_c = {self.opt.r_c:g} of "
                    f"another): each acted alone; {self.rounds} rounds")
        return {"options": self.opt.as_info(), "messages": per, "note": note}


@dataclass
class _Round:
    """What one round did, gathered for its `DecisionStats`."""

    headings: np.ndarray
    elapsed: list[float | None]
    links: list[tuple[int, int]] = field(default_factory=list)
    sent: int = 0
    delivered: int = 0
    lost: int = 0
    evaluations: int = 0
    pose_s: float = 0.0
    solve_s: float = 0.0
    horizons: list[float] = field(default_factory=list)
    statuses: list[str] = field(default_factory=list)


def _view_key(view: MissionState, previous: PkProblem | None) -> tuple[Any, ...]:
    alive = np.flatnonzero(view.alive)
    return (view.alive.tobytes(), view.active.tobytes(), view.positions[alive].tobytes(),
            view.headings[alive].tobytes(), id(previous))


def _safe_solve(solver: Solver, problem: PkProblem) -> SolveResult:
    """Run a solver; an exception becomes a failed result instead of ending the mission."""
    started = time.perf_counter()
    try:
        return solver.solve(problem)
    except Exception as exc:
        return SolveResult(headings=np.array(problem.headings), objective=math.nan,
                           evaluations=0, elapsed_s=time.perf_counter() - started,
                           status=f"failed: {type(exc).__name__}: {exc}"[:200],
                           solver=getattr(solver, "name", type(solver).__name__))
