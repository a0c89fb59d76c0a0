"""Team-orienteering baseline ("estimate and plan" with a real routing solver), ``routing``.

At every event (start, capture, target appearing, vehicle failing; detected, as in
`policies.assignment`, by a change of the (alive, active) masks) the policy

1. pairs the alive vehicles into teams by a minimum-weight perfect matching of their distances
   (an odd vehicle out joins its nearest team as a third member); teams whose members are all
   still alive are kept, so a plan is not thrown away because someone else failed;
2. poses the team orienteering problem with decaying rewards of the targets present now and
   solves it with OR-Tools routing: one routing vehicle per team, starting at the team's own
   start node (the first arc of a route is the team's convergence time on its first target),
   open routes ending at a zero-cost dummy node, a time dimension in absolute mission time
   capped at ``mission_time``, and every target optional through a disjunction whose penalty is
   its expected reward at the earliest possible arrival. The decay of R_j(t) is modelled by
   soft upper bounds on arrival cumuls: one at the earliest arrival with the slope before the
   deadline, one (on a twin dimension, since a cumul takes only one soft bound) at the deadline
   for the steeper exponential loss after it. The exponential is linearised by a secant over
   ``k / beta`` time units after the deadline; several ``k`` (the ``variants``) are solved, each
   route set is scored with the exact reward (5)-(2) within ``mission_time``, and the best, also
   compared with the previous plan kept as it was, is flown. The search is a first-solution
   strategy plus a local-search metaheuristic limited by ``solution_limit`` (work, never wall
   time), so a mission and seed give byte-identical results however loaded the machine is;
3. flies the plan: every member of a team heads for the team's next target. The member that
   would enter the target's disk first while its partner is still too far loiters on a hold
   circle of radius ``max(2 s_j, d*/2)`` (flying chords of it, re-deciding at most every
   ``loiter_step``) and goes in exactly when its partner will be within ``(1 - margin) d*`` at
   the capture, so captures get p_max. A team with nothing to do circles where it is. With one
   vehicle alive the same plan is made for it alone, with p = p_min.

The plan's exact score, the solver's work (solutions found), the teams, the routes and the
OR-Tools statuses are returned in `Decision.result`.

The rest of the mission model (`policies.tracking`):

- re-plans also happen when a target changes course, disappears, or a vehicle joins (it is
  placed in a team at once, as an odd one out or in a regrouping);
- moving targets are planned as fixed points where the controller puts them
  (``controller.target_motion``: where they are now, or where the nearest vehicle can meet
  them); a team flying to a moving target re-aims every ``loiter_step``;
- a target that disappears is worth nothing from then on, in the plan's exact score and in the
  solver's penalties (a target no team can reach in time is not a candidate);
- targets needing b_j > 2 vehicles: teams have at least ``max b_j`` members over the targets
  present (`_group` forms them greedily), and a team's convergence and probability on such a
  target count b_j members, the lead and its b_j - 1 nearest helpers by travel time in the team
  (the simulator's Z_j^b), p_max of the lead and the farthest of them; a team with fewer than
  b_j members gets the single p_min. Flying such a visit, every member but the one that will be
  ready last holds on the hold circle until that one will be within ``(1 - margin) d*`` at the
  capture.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import networkx as nx
import numpy as np
from ortools.constraint_solver import pywrapcp, routing_enums_pb2
from typing_extensions import override

from crh_opt.controller import Decision, Policy
from crh_opt.errors import OptionError
from crh_opt.plugins import PolicySpec
from crh_opt.reward import reward
from crh_opt.scenario import Scenario
from crh_opt.solving import SolveResult
from crh_opt.state import MissionState
from policies.tracking import aim_point, event_key, helpers_of, moving_now, plan_positions

# Routing time units per mission time unit, and cost units per unit of expected reward: integer
# costs need both scales; 1e-2 time and 1e-5 reward keep rounding well below the decay effects.
TIME_SCALE = 100
VALUE_SCALE = 100_000
# Expected rewards below this fraction of the largest one are not worth a node in the model.
NEGLIGIBLE = 1e-6

Route = tuple[int, ...]
Team = tuple[int, ...]


class RoutingPolicy(Policy):
    """Team orienteering with decaying rewards, solved with OR-Tools and re-planned at events.

    Parameters
    ----------
    scenario : Scenario
        The mission.
    team_size : int
        Vehicles per team (2: pairs by minimum-weight matching; more: greedy grouping).
    solution_limit : int
        Solutions the descent to a local optimum may find per solve (its work limit).
    gls_solutions : int
        Solutions the metaheuristic may find after that descent (its work limit), spent only on
        plans made with new information (the first plan, new targets, failures); 0: none.
    gls_failures : int
        Rejected neighbours after which the metaheuristic stops even short of
        ``gls_solutions`` (on tiny models it may find no new solution at all).
    first_solution : str
        OR-Tools ``FirstSolutionStrategy`` name.
    metaheuristic : str
        OR-Tools ``LocalSearchMetaheuristic`` name of the search after the descent.
    gls_lambda : float
        Guided local search penalty coefficient.
    variants : sequence of float
        Secant horizons ``k`` (in units of ``1 / beta``) of the post-deadline linearisation; each
        is solved and scored exactly. ``0`` is the tangent at the deadline.
    arc_weight : float
        Arc cost per unit travel time, as a fraction of the mean reward slope (a small arc cost
        gives guided local search features to penalise; 0 turns it off).
    warm_start : bool
        Start each solve from the previous plan (what is left of it) when it is still valid.
    margin : float
        A capture is aimed at a partner distance of ``(1 - margin) d*``.
    loiter_step : float
        Longest time between heading updates while a vehicle loiters for its partner.
    neighbors : int
        Nearest neighbours each local-search operator tries per node (``0``: all nodes; a
        bound keeps a move's cost independent of the number of targets).
    grouping : str
        How the first teams are formed: ``distance`` (the matching above) or ``search``: the
        grouping the team formulation searches at its start (`crh_opt.regroup` over the
        team-of-b model of `crh_opt.teamplan`), so that the two can be compared with the same
        teams. Teams formed later (after a failure or a join) are grouped by distance.
    """

    name = "routing"

    def __init__(
        self,
        scenario: Scenario,
        *,
        team_size: int = 2,
        solution_limit: int = 1000,
        gls_solutions: int = 10,
        gls_failures: int = 20_000,
        first_solution: str = "LOCAL_CHEAPEST_COST_INSERTION",
        metaheuristic: str = "GUIDED_LOCAL_SEARCH",
        gls_lambda: float = 0.1,
        variants: Sequence[float] = (1.0,),
        arc_weight: float = 0.1,
        warm_start: bool = True,
        margin: float = 0.25,
        loiter_step: float = 0.5,
        neighbors: int = 0,
        grouping: str = "distance",
    ) -> None:
        if grouping not in ("distance", "search"):
            raise ValueError(f"grouping must be 'distance' or 'search', got {grouping!r}")
        if team_size < 2:
            raise ValueError("team_size must be >= 2")
        if solution_limit < 1 or gls_solutions < 0 or gls_failures < 1:
            raise ValueError("solution_limit and gls_failures must be >= 1, gls_solutions >= 0")
        if not variants:
            raise ValueError("variants must not be empty")
        if not 0.0 <= margin < 1.0:
            raise ValueError("margin must be in [0, 1)")
        if neighbors < 0:
            raise ValueError("neighbors must be >= 0")
        strategies = routing_enums_pb2.FirstSolutionStrategy.Value
        metaheuristics = routing_enums_pb2.LocalSearchMetaheuristic.Value
        if first_solution not in strategies.keys():
            raise ValueError(f"unknown first_solution {first_solution!r}")
        if metaheuristic not in metaheuristics.keys():
            raise ValueError(f"unknown metaheuristic {metaheuristic!r}")
        self._first = strategies.Value(first_solution)
        self._meta = metaheuristics.Value(metaheuristic)
        self.scenario = scenario
        self.team_size = int(team_size)
        self.solution_limit = int(solution_limit)
        self.gls_solutions = int(gls_solutions)
        self.gls_failures = int(gls_failures)
        self.first_solution = first_solution
        self.metaheuristic = metaheuristic
        self.gls_lambda = float(gls_lambda)
        self.variants = tuple(float(k) for k in variants)
        self.arc_weight = float(arc_weight)
        self.warm_start = bool(warm_start)
        self.margin = float(margin)
        self.loiter_step = float(loiter_step)
        self.neighbors = int(neighbors)
        self.grouping = grouping

        self._y = scenario.target_positions
        self._size = scenario.target_array("size")
        self._rmax = scenario.target_array("reward")
        self._deadline = scenario.target_array("deadline")
        self._alpha = scenario.target_array("alpha")
        self._beta = scenario.target_array("beta")
        self._speed = scenario.speeds
        self._table = scenario.capture_table
        self._need = scenario.team_sizes
        self._vanish = scenario.vanish_times
        self._plan_y = self._y
        self._key: tuple[bytes, ...] | None = None
        self._teams: list[Team] = []
        self._routes: dict[Team, Route] = {}
        self._idle_center: dict[Team, np.ndarray] = {}
        self._last: dict[str, Any] = {}

    @property
    def options(self) -> dict[str, Any]:
        """The policy's settings, as recorded in every result's ``info``."""
        return {
            "team_size": self.team_size,
            "solution_limit": self.solution_limit,
            "gls_solutions": self.gls_solutions,
            "gls_failures": self.gls_failures,
            "first_solution": self.first_solution,
            "metaheuristic": self.metaheuristic,
            "gls_lambda": self.gls_lambda,
            "variants": list(self.variants),
            "arc_weight": self.arc_weight,
            "warm_start": self.warm_start,
            "margin": self.margin,
            "loiter_step": self.loiter_step,
            "neighbors": self.neighbors,
            "grouping": self.grouping,
        }

    # -- the Policy protocol -------------------------------------------------------------------
    @override
    def decide(self, state: MissionState) -> Decision:
        """Re-plan if an event changed the mission, then fly every team's next visit.

        ``duration`` is finite while someone loiters or approaches its hold circle, infinite
        otherwise (the plan holds until the next event).
        """
        started = time.perf_counter()
        headings = np.array(state.headings, dtype=float)
        alive = np.flatnonzero(state.alive)
        active = np.flatnonzero(state.active)
        if alive.size == 0 or active.size == 0:
            return Decision(headings=headings, duration=math.inf, status="idle")
        sc = self.scenario
        key = event_key(sc, state)
        replanned = key != self._key
        objective, evaluations, status = math.nan, 0, "ok"
        if replanned:
            # A capture only removes a target from a plan that was already searched; new
            # targets, a failure or a join, a course change or the first plan are new
            # information worth exploring.
            explore = (self._key is None or self._key[0] != key[0]
                       or bool(np.any(state.active & ~np.frombuffer(self._key[1], dtype=bool)))
                       or key[2:] != self._key[2:])
            self._key = key
            size = max(self.team_size, int(self._need[active].max()))
            if self.grouping == "search" and not self._teams and alive.size > 1:
                self._teams = searched_teams(sc, state, alive, active, size)
            else:
                self._teams = self._form_teams(state.positions, alive, size)
            self._plan_y = plan_positions(sc, state, active, alive)
            plan = self._plan(state, active, explore)
            objective, evaluations = plan["objective"], plan["evaluations"]
            status = plan["status"]
            self._last = plan["info"]
        duration = math.inf
        flown: list[int] = []
        for team in self._teams:
            route = self._routes.get(team, ())
            if route:
                wait = self._fly(state, team, route[0], headings)
                flown.append(route[0])
            elif len(team) == 1:
                wait = self._fly_alone(state, team[0], active, headings)
                flown.extend(int(j) for j in active)
            else:
                wait = self._circle(state, team, headings)
            duration = min(duration, wait)
        if moving_now(sc, state, flown):
            duration = min(duration, self.loiter_step)  # re-aim at a target that moves on
        info = dict(self._last) if replanned else {"replanned": False}
        result = SolveResult(
            headings=headings[alive], objective=objective, evaluations=evaluations,
            elapsed_s=time.perf_counter() - started, status=status, solver=self.name, info=info,
        )
        return Decision(headings=headings, duration=duration, result=result, status=status)

    # -- teams ---------------------------------------------------------------------------------
    def _form_teams(self, positions: np.ndarray, alive: np.ndarray, size: int) -> list[Team]:
        """Keep intact teams, regroup the members of broken ones, and place an odd one out.

        ``size`` is the team size wanted now: ``team_size``, or more when a target present
        needs more vehicles (teams smaller than that are regrouped).
        """
        alive_set = {int(i) for i in alive}
        kept: list[Team] = []
        loose: set[int] = set()
        for team in self._teams:
            members = tuple(i for i in team if i in alive_set)
            # A team of three that lost one is still a team; a lone survivor is regrouped.
            intact = len(members) == len(team) and (size == self.team_size or len(team) >= size)
            if intact or len(members) >= size:
                kept.append(members)
            else:
                loose.update(members)
        placed = {i for team in kept for i in team}
        loose.update(i for i in alive_set if i not in placed)
        if len(alive_set) == 1:
            return [(next(iter(alive_set)),)]
        groups, rest = _group(sorted(loose), positions, size)
        teams = kept + groups
        for i in rest:  # join the team whose nearest member is nearest
            if not teams:
                teams.append((i,))
                continue
            gaps = [min(float(np.hypot(*(positions[i] - positions[m]))) for m in t) for t in teams]
            k = int(np.argmin(gaps))
            teams[k] = tuple(sorted((*teams[k], i)))
        routes = {t: r for t, r in self._routes.items() if t in teams}
        self._routes = routes
        return sorted(teams)

    # -- planning ------------------------------------------------------------------------------
    def _team_data(self, state: MissionState, team: Team, cand: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, float]:
        """Convergence time of ``team`` on each candidate, its p on each, and its speed."""
        pos = state.positions[list(team)]
        d = np.hypot(*(self._plan_y[cand][None, :, :] - pos[:, None, :]).transpose(2, 0, 1))
        v = self._speed[list(team)][:, None]
        edge = np.maximum(d - self._size[cand][None, :], 0.0) / v
        if len(team) == 1:
            return edge[0], self._table.single_p_min[cand].copy(), float(v[0, 0])
        conv = np.full(cand.size, math.inf)
        p = np.zeros(cand.size)
        for a_pos, a in enumerate(team):
            for b_pos, b in enumerate(team):
                if a == b:
                    continue
                near = (1.0 - self.margin) * self._table.d_star[cand, a, b]
                ready = np.maximum(d[b_pos] - near, 0.0) / v[b_pos]
                conv = np.minimum(conv, np.maximum(edge[a_pos], ready))
                p = np.maximum(p, self._table.p_max[cand, a, b])
        for c in np.flatnonzero(self._need[cand] > 2):
            conv[c], p[c] = self._team_of_b(team, int(cand[c]), d[:, c], edge[:, c], v[:, 0])
        return conv, p, float(v.min())

    def _team_of_b(self, team: Team, j: int, d: np.ndarray, edge: np.ndarray, v: np.ndarray
                   ) -> tuple[float, float]:
        """Convergence time and p of ``team`` on a target needing b_j > 2 vehicles.

        Each member in turn leads with its b_j - 1 nearest team mates by travel time; the
        convergence is when the lead arrives and every helper is within ``(1 - margin) d*``,
        p is p_max of the lead and the farthest helper. Too small a team: the first arrival,
        single p_min.
        """
        b = int(self._need[j])
        if len(team) < b:
            return float(edge.min()), float(self._table.single_p_min[j])
        conv, p = math.inf, 0.0
        for k, a in enumerate(team):
            helpers, far = helpers_of([q for q in range(len(team)) if q != k], d, v, b)
            ready = max(max(d[h] - (1.0 - self.margin) * float(self._table.d_star[j, a, team[h]]),
                            0.0) / v[h] for h in helpers)
            conv = min(conv, max(float(edge[k]), ready))
            p = max(p, float(self._table.p_max[j, a, team[far]]))
        return conv, p

    def _plan(self, state: MissionState, active: np.ndarray, explore: bool) -> dict[str, Any]:
        """Pose and solve the team orienteering problem; keep the best exactly-scored plan."""
        t0, horizon = float(state.time), float(self.scenario.mission_time)
        teams = self._teams
        data = [self._team_data(state, team, active) for team in teams]
        conv = np.array([c for c, _, _ in data])
        pk = np.array([p for _, p, _ in data])
        speeds = np.array([v for _, _, v in data])
        earliest = t0 + conv.min(axis=0)
        best_value = pk.max(axis=0) * self._reward(active, earliest)
        worth = (earliest <= horizon) & (best_value > NEGLIGIBLE * max(best_value.max(), 1e-300))
        sel = np.flatnonzero(worth)
        cand = active[sel]
        ctx = _Context(t0=t0, horizon=horizon, cand=cand, conv=conv[:, sel], p=pk[:, sel],
                       speeds=speeds, y=self._plan_y[cand], size=self._size[cand])
        previous = [tuple(int(j) for j in self._routes.get(team, ()) if j in set(cand.tolist()))
                    for team in teams]
        best_routes = [list(r) for r in previous]
        best = self._score(ctx, best_routes)
        chosen = "previous"
        statuses: list[str] = []
        evaluations = 0
        if cand.size:
            local = {int(j): n for n, j in enumerate(cand)}
            warm = [[local[j] for j in r] for r in previous] if self.warm_start else None
            for k in self.variants:
                found, status, work = self._solve(ctx, k, warm, explore)
                statuses.extend(status)
                evaluations += work
                for phase, routes in enumerate(found):
                    routes = [[int(cand[n]) for n in r] for r in routes]
                    routes = [self._prune(ctx, i, r) for i, r in enumerate(routes)]
                    value = self._score(ctx, routes)
                    if value > best + 1e-9:
                        best, best_routes = value, routes
                        chosen = f"k={k:g}" + (f" {self.metaheuristic}" if phase else "")
        self._routes = {team: tuple(r) for team, r in zip(teams, best_routes, strict=True)}
        self._idle_center = {team: state.positions[list(team)].mean(axis=0) for team in teams
                             if not best_routes[teams.index(team)]}
        vid, tid = self.scenario.vehicle_ids, self.scenario.target_ids
        ok = cand.size == 0 or any(s.startswith("ROUTING_SUCCESS") or s.startswith(
            "ROUTING_PARTIAL") or s == "ROUTING_OPTIMAL" for s in statuses)
        info = {
            "replanned": True,
            "teams": [[vid[i] for i in team] for team in teams],
            "routes": [[tid[j] for j in r] for r in best_routes],
            "chosen": chosen,
            "ortools_status": statuses,
            "candidates": int(cand.size),
            "options": self.options,
        }
        return {"objective": float(best), "evaluations": int(evaluations),
                "status": "ok" if ok else f"failed: {','.join(statuses)}", "info": info}

    def _reward(self, targets: np.ndarray, t: np.ndarray) -> np.ndarray:
        r = np.asarray(reward(t, self._rmax[targets], self._deadline[targets],
                              self._alpha[targets], self._beta[targets]), dtype=float)
        gone = self._vanish[targets]
        if np.isfinite(gone).any():  # a target is worth nothing once it has disappeared
            r = np.where(np.asarray(t) < gone, r, 0.0)
        return r

    def _times(self, ctx: _Context, team: int, route: Sequence[int]) -> np.ndarray:
        """Capture times of ``route`` (scenario target indices) by team ``team``."""
        out = np.empty(len(route))
        t, prev = ctx.t0, -1
        for n, j in enumerate(route):
            c = ctx.index[j]
            if prev < 0:
                t += ctx.conv[team, c]
            else:
                gap = float(np.hypot(*(ctx.y[c] - ctx.y[prev]))) - ctx.size[c]
                t += max(gap, 0.0) / ctx.speeds[team]
            out[n], prev = t, c
        return out

    def _route_value(self, ctx: _Context, team: int, route: Sequence[int]) -> float:
        if not route:
            return 0.0
        t = self._times(ctx, team, route)
        idx = np.array(route)
        p = ctx.p[team, [ctx.index[j] for j in route]]
        value = p * self._reward(idx, t)
        return float(np.sum(np.where(t <= ctx.horizon, value, 0.0)))

    def _score(self, ctx: _Context, routes: Sequence[Sequence[int]]) -> float:
        """Exact expected reward of a plan (the decaying reward, within mission_time)."""
        return math.fsum(self._route_value(ctx, k, r) for k, r in enumerate(routes))

    def _prune(self, ctx: _Context, team: int, route: list[int]) -> list[int]:
        """Drop visits whose removal raises the route's exact value (the linear model's slips)."""
        value = self._route_value(ctx, team, route)
        improved = True
        while improved and route:
            improved = False
            for n in range(len(route)):
                trial = route[:n] + route[n + 1:]
                v = self._route_value(ctx, team, trial)
                if v > value + 1e-9:
                    route, value, improved = trial, v, True
                    break
        return route

    def _solve(self, ctx: _Context, k: float, warm: list[list[int]] | None, explore: bool
               ) -> tuple[list[list[list[int]]], list[str], int]:
        """Solve with secant horizon ``k``: a descent, then (if ``explore``) the metaheuristic.

        Returns the route sets found (candidate indices), the OR-Tools statuses and the number
        of solutions found.
        """
        n, nteams = ctx.cand.size, len(ctx.speeds)
        nodes = n + nteams + 1
        end = nodes - 1
        manager = pywrapcp.RoutingIndexManager(nodes, nteams, [n + i for i in range(nteams)],
                                               [end] * nteams)
        routing = pywrapcp.RoutingModel(manager)
        gap = np.hypot(*(ctx.y[:, None, :] - ctx.y[None, :, :]).transpose(2, 0, 1))
        gap = np.maximum(gap - ctx.size[None, :], 0.0)
        # One matrix per distinct team speed: the start rows hold each team's own convergence
        # times, and a team never leaves another team's start node.
        starts = np.rint(TIME_SCALE * ctx.conv).astype(np.int64)
        callbacks: dict[float, int] = {}
        per_team: list[int] = []
        for team in range(nteams):
            v = float(ctx.speeds[team])
            if v not in callbacks:
                m = np.zeros((nodes, nodes), dtype=np.int64)
                m[:n, :n] = np.rint(TIME_SCALE * gap / v)
                m[n:n + nteams, :n] = starts
                callbacks[v] = routing.RegisterTransitMatrix(m.tolist())
            per_team.append(callbacks[v])
        cap = math.floor(TIME_SCALE * ctx.horizon)
        start_cumul = math.ceil(TIME_SCALE * ctx.t0 - 1e-9)
        routing.AddDimensionWithVehicleTransits(per_team, 0, max(cap, start_cumul), False, "time")
        routing.AddDimensionWithVehicleTransits(per_team, 0, max(cap, start_cumul), False, "late")
        tdim, ldim = routing.GetDimensionOrDie("time"), routing.GetDimensionOrDie("late")
        for team in range(nteams):
            for dim in (tdim, ldim):
                dim.CumulVar(routing.Start(team)).SetValue(start_cumul)

        earliest = ctx.t0 + ctx.conv.min(axis=0)
        p = ctx.p.max(axis=0)
        r_e = self._reward(ctx.cand, earliest)
        dl = self._deadline[ctx.cand]
        beta = self._beta[ctx.cand]
        secant = 1.0 if k <= 0 else (1.0 - math.exp(-k)) / k
        before = self._rmax[ctx.cand] * self._alpha[ctx.cand] / dl
        r_d = self._rmax[ctx.cand] * (1.0 - self._alpha[ctx.cand])
        late_d = r_d * beta * secant
        late_e = r_e * beta * secant
        unit = VALUE_SCALE / TIME_SCALE  # cost units per (reward / time) per routing time unit
        slopes = []
        for c in range(n):
            index = manager.NodeToIndex(c)
            routing.AddDisjunction([index], _int(VALUE_SCALE * p[c] * r_e[c]))
            if earliest[c] <= dl[c]:
                s1, s2 = p[c] * before[c], max(p[c] * (late_d[c] - before[c]), 0.0)
                tdim.SetCumulVarSoftUpperBound(index, _int(TIME_SCALE * earliest[c]),
                                               _int(unit * s1))
                if s2 > 0.0:
                    ldim.SetCumulVarSoftUpperBound(index, _int(TIME_SCALE * dl[c]),
                                                   _int(unit * s2))
                slopes.append(s1)
            else:
                s1 = p[c] * late_e[c]
                tdim.SetCumulVarSoftUpperBound(index, _int(TIME_SCALE * earliest[c]),
                                               _int(unit * s1))
                slopes.append(s1)
        arc = self.arc_weight * float(np.mean(slopes)) * unit
        if arc > 0.0:
            for team in range(nteams):
                v = float(ctx.speeds[team])
                m = np.zeros((nodes, nodes), dtype=np.int64)
                m[:n, :n] = np.rint(arc * TIME_SCALE * gap / v)
                m[n + team, :n] = np.rint(arc * starts[team])
                routing.SetArcCostEvaluatorOfVehicle(routing.RegisterTransitMatrix(m.tolist()),
                                                     team)

        params = self._params(routing_enums_pb2.LocalSearchMetaheuristic.GREEDY_DESCENT,
                              self.solution_limit, n)
        solution = None
        if warm is not None and any(warm):
            initial = routing.ReadAssignmentFromRoutes(
                [[manager.NodeToIndex(c) for c in r] for r in warm], True)
            if initial is not None:
                solution = routing.SolveFromAssignmentWithParameters(initial, params)
        if solution is None:
            solution = routing.SolveWithParameters(params)
        statuses = [routing_enums_pb2.RoutingSearchStatus.Value.Name(routing.status())]
        work = int(routing.solver().Solutions())
        if solution is None:
            return [], statuses, work
        found = [_read_routes(routing, manager, solution, nteams)]
        if explore and self.gls_solutions > 0:
            # Escape the local optimum from there, within the metaheuristic's own work limit.
            params = self._params(self._meta, self.gls_solutions, n)
            # On a tiny model the metaheuristic can run forever without finding a new solution;
            # a bound on rejected neighbours (work, not time) stops it.
            solver = routing.solver()
            routing.AddSearchMonitor(solver.Limit(2**62, 2**62, self.gls_failures, 2**62))
            better = routing.SolveFromAssignmentWithParameters(solution, params)
            statuses.append(routing_enums_pb2.RoutingSearchStatus.Value.Name(routing.status()))
            work += int(routing.solver().Solutions())
            if better is not None:
                found.append(_read_routes(routing, manager, better, nteams))
        return found, statuses, work

    def _params(self, metaheuristic: int, limit: int, n: int) -> Any:
        """Search parameters: first-solution strategy, ``metaheuristic``, ``limit`` solutions."""
        params = pywrapcp.DefaultRoutingSearchParameters()
        params.first_solution_strategy = self._first
        params.local_search_metaheuristic = metaheuristic
        params.guided_local_search_lambda_coefficient = self.gls_lambda
        params.solution_limit = limit
        # The LNS sub-searches are bounded by wall time by default; make that bound unreachable
        # so that only the solution limit (work) stops a search.
        params.lns_time_limit.seconds = 10**6
        if self.neighbors and n > self.neighbors:
            params.ls_operator_neighbors_ratio = self.neighbors / n
            params.ls_operator_min_neighbors = self.neighbors
        return params

    # -- flying --------------------------------------------------------------------------------
    def _fly(self, state: MissionState, team: Team, j: int, headings: np.ndarray) -> float:
        """Head the team for target ``j``; the first to arrive waits for its partner."""
        y, s = aim_point(self.scenario, state, j, team), float(self._size[j])
        pos = state.positions[list(team)]
        d = np.hypot(*(pos - y).T)
        for i, dist in zip(team, d, strict=True):
            if dist > 0.0:
                headings[i] = _bearing(state.positions[i], y)
        if len(team) == 1:
            return math.inf
        v = self._speed[list(team)]
        if self._need[j] > 2:
            return self._fly_team(state, team, j, y, d, v, headings)
        arrive = np.maximum(d - s, 0.0) / v
        a = int(np.argmin(arrive))
        others = [b for b in range(len(team)) if b != a]
        b = min(others, key=lambda q: (d[q] / v[q], q))
        near, partner = team[a], team[b]
        ready = (1.0 - self.margin) * float(self._table.d_star[j, near, partner])
        # The partner's distance when the near one would enter the disk flying straight in:
        # constant while both fly in, so the near one waits only if it is too large.
        at_entry = d[b] - v[b] * (d[a] - s) / v[a]
        if at_entry < ready:
            return math.inf
        hold = max(2.0 * s, 0.5 * float(self._table.d_star[j, near, partner]))
        if d[a] > hold + 1e-9:
            return float((d[a] - hold) / v[a])
        # On the hold circle: wait until going in lands the capture with the partner ready.
        go = (d[b] - v[b] * (hold - s) / v[a] - ready) / v[b]
        step = min(self.loiter_step, max(go, 0.0), hold / v[a])
        if step <= 1e-9:
            return math.inf
        headings[near] = _chord(state.positions[near], y, hold, float(v[a] * step))
        return float(step)

    def _fly_team(self, state: MissionState, team: Team, j: int, y: np.ndarray,
                  d: np.ndarray, v: np.ndarray, headings: np.ndarray) -> float:
        """`_fly` for a target needing b_j > 2: all but the last one ready hold for it."""
        b, s = int(self._need[j]), float(self._size[j])
        if len(team) < b:
            return math.inf  # single p_min whoever comes: no point waiting
        arrive = np.maximum(d - s, 0.0) / v
        a = int(np.argmin(arrive))
        near = team[a]
        helpers, _far = helpers_of([q for q in range(len(team)) if q != a], d, v, b)
        d_star = np.array([float(self._table.d_star[j, near, team[h]]) for h in helpers])
        ready = (1.0 - self.margin) * d_star
        # Each helper's distance when the near one would enter the disk flying straight in.
        at_entry = np.array([d[h] - v[h] * (d[a] - s) / v[a] for h in helpers])
        if np.all(at_entry < ready):
            return math.inf
        k = int(np.argmax((at_entry - ready) / v[helpers]))
        last, ready_last = helpers[k], float(ready[k])
        hold = max(2.0 * s, 0.5 * float(d_star[k]))
        step = math.inf
        for q in range(len(team)):
            if q == last:
                continue
            i = team[q]
            if d[q] > hold + 1e-9:
                step = min(step, float((d[q] - hold) / v[q]))
                continue
            # On the hold circle: wait until going in lands the capture with the last ready.
            go = (d[last] - v[last] * (hold - s) / v[q] - ready_last) / v[last]
            wait = min(self.loiter_step, max(go, 0.0), hold / v[q])
            if wait <= 1e-9:
                continue
            headings[i] = _chord(state.positions[i], y, hold, float(v[q] * wait))
            step = min(step, float(wait))
        return step

    def _fly_alone(self, state: MissionState, i: int, active: np.ndarray,
                   headings: np.ndarray) -> float:
        """A lone vehicle with nothing worth planning heads for the nearest target."""
        y = plan_positions(self.scenario, state, active, np.array([i]))
        d = np.hypot(*(y[active] - state.positions[i]).T)
        j = int(active[int(np.argmin(d))])
        if d.min() > 0.0:
            headings[i] = _bearing(state.positions[i], y[j])
        return math.inf

    def _circle(self, state: MissionState, team: Team, headings: np.ndarray) -> float:
        """A team with no visit left circles where it was when it ran out of work."""
        center = self._idle_center.get(team)
        if center is None:
            center = state.positions[list(team)].mean(axis=0)
            self._idle_center[team] = center
        radius = float(np.max(self._table.d_star)) if self._table.d_star.size else 2.0
        step = math.inf
        for i in team:
            v = float(self._speed[i])
            dist = float(np.hypot(*(state.positions[i] - center)))
            if dist > radius + 1e-9:
                headings[i] = _bearing(state.positions[i], center)
                step = min(step, (dist - radius) / v)
            else:
                wait = radius / v
                headings[i] = _chord(state.positions[i], center, radius, v * wait)
                step = min(step, wait)
        return max(step, 1e-6)


class _Context:
    """The planning data shared by the solves and the exact scoring of one event."""

    def __init__(self, *, t0: float, horizon: float, cand: np.ndarray, conv: np.ndarray,
                 p: np.ndarray, speeds: np.ndarray, y: np.ndarray, size: np.ndarray) -> None:
        self.t0, self.horizon, self.cand = t0, horizon, cand
        self.conv, self.p, self.speeds, self.y, self.size = conv, p, speeds, y, size
        self.index = {int(j): n for n, j in enumerate(cand)}


def searched_teams(scenario: Scenario, state: MissionState, alive: np.ndarray,
                   active: np.ndarray, size: int) -> list[Team]:
    """The team formulation's grouping at ``state``: its cold-start plan (`crh_opt.team`)."""
    # Imported here, as the team formulation does: numba kernels load only when asked for.
    from crh_opt.formulations import get_formulation
    from crh_opt.problem import target_arrays
    from crh_opt.team import team_context

    form = get_formulation("team")
    ctx = team_context(
        target_arrays(scenario, active, alive, form.capture_timing),
        np.asarray(state.positions[alive], dtype=float),
        np.asarray(scenario.speeds[alive], dtype=float), float(state.time),
        scenario.mission_time, alive, active, team_size=size, step=form.team_step,
        passes=form.team_passes, tolerance=form.team_tolerance, restarts=form.team_restarts,
        cold_restarts=form.team_cold_restarts, ruin=form.team_ruin,
        need=scenario.team_sizes[active], vanish=scenario.vanish_times[active],
        regroup=form.team_regroup)
    return sorted(tuple(sorted(int(alive[i]) for i in row if i >= 0)) for row in ctx.plan.teams)


def _group(loose: list[int], positions: np.ndarray, size: int
           ) -> tuple[list[Team], list[int]]:
    """Teams of ``size`` from ``loose`` vehicles, and the vehicles left over."""
    if len(loose) < 2:
        return [], list(loose)
    if size == 2:
        graph = nx.Graph()
        graph.add_nodes_from(loose)
        for n, a in enumerate(loose):
            for b in loose[n + 1:]:
                graph.add_edge(a, b, weight=float(np.hypot(*(positions[a] - positions[b]))))
        if len(loose) % 2:
            # A zero-cost dummy partner picks the odd one out as part of the optimal matching.
            for a in loose:
                graph.add_edge(-1, a, weight=0.0)
        pairs = sorted(tuple(sorted(e)) for e in nx.min_weight_matching(graph))
        teams: list[Team] = [(int(a), int(b)) for a, b in pairs if a >= 0]
        rest = [int(b) for a, b in pairs if a < 0]
        return teams, rest
    left = list(loose)
    teams = []
    while len(left) >= size:
        pts = positions[left]
        seed = left[int(np.argmax(np.hypot(*(pts - pts.mean(axis=0)).T)))]
        order = sorted(left, key=lambda q: (float(np.hypot(*(positions[q] - positions[seed]))), q))
        team = tuple(sorted(order[:size]))
        teams.append(team)
        left = [q for q in left if q not in team]
    return teams, left


def _bearing(src: np.ndarray, dst: np.ndarray) -> float:
    return math.atan2(float(dst[1] - src[1]), float(dst[0] - src[0]))


def _chord(pos: np.ndarray, center: np.ndarray, radius: float, length: float) -> float:
    """Heading along which a flight of ``length`` from ``pos`` ends on the circle again."""
    w = center - pos
    r = float(np.hypot(*w))
    if r <= 0.0:
        return 0.0
    to_center = math.atan2(float(w[1]), float(w[0]))
    cos = (length**2 + r**2 - radius**2) / (2.0 * length * r)
    if cos >= 1.0:
        return to_center
    if cos <= -1.0:
        return to_center + math.pi
    return to_center + math.acos(cos)


def _read_routes(routing: Any, manager: Any, solution: Any, nteams: int) -> list[list[int]]:
    """The node sequence of each routing vehicle in ``solution`` (starts and ends left out)."""
    routes: list[list[int]] = []
    for team in range(nteams):
        index, route = routing.Start(team), []
        while True:
            index = solution.Value(routing.NextVar(index))
            if routing.IsEnd(index):
                break
            route.append(manager.IndexToNode(index))
        routes.append(route)
    return routes


def _int(x: float) -> int:
    return int(np.rint(x))


@dataclass(frozen=True)
class RoutingOptions:
    """Options of the ``routing`` policy (`RoutingPolicy`'s keywords; ``routing:key=value``).

    Attributes
    ----------
    team_size, solution_limit, gls_solutions, gls_failures : int
        See `RoutingPolicy`.
    first_solution, metaheuristic : str
        OR-Tools strategy names.
    gls_lambda, arc_weight, margin, loiter_step : float
        See `RoutingPolicy`.
    warm_start : bool
        Start each solve from what is left of the previous plan.
    neighbors : int
        Nearest neighbours per local-search operator (0: all).
    grouping : str
        ``distance`` or ``search`` (the team formulation's grouping for the first teams).
    """

    team_size: int = 2
    solution_limit: int = 1000
    gls_solutions: int = 10
    gls_failures: int = 20_000
    first_solution: str = "LOCAL_CHEAPEST_COST_INSERTION"
    metaheuristic: str = "GUIDED_LOCAL_SEARCH"
    gls_lambda: float = 0.1
    arc_weight: float = 0.1
    warm_start: bool = True
    margin: float = 0.25
    loiter_step: float = 0.5
    neighbors: int = 0
    grouping: str = "distance"


def _make(scenario: Scenario, options: RoutingOptions, rng: np.random.Generator
          ) -> RoutingPolicy:
    try:
        return RoutingPolicy(scenario, **dataclasses.asdict(options))
    except ValueError as exc:
        raise OptionError(f"policy routing: {exc}") from None


SPEC = PolicySpec(
    RoutingOptions, _make,
    "estimate and plan: pairs, team orienteering with decaying rewards by OR-Tools routing, "
    "re-planned at events",
)
