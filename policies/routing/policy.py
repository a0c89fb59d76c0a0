"""`RoutingPolicy`: teams, a routing plan made at every event, and the plan flown in between."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from typing_extensions import override

from crh_opt.model import Scenario
from crh_opt.model.state import MissionState
from policies.replan import EventPolicy, Instant, PlanReport, Steering
from policies.routing.context import MissionArrays, PlanContext, Route, Team
from policies.routing.flying import Pilot
from policies.routing.model import solve_variant
from policies.routing.options import RoutingOptions
from policies.routing.scoring import GAIN, plan_value, prune
from policies.routing.teams import form_teams, searched_teams, team_estimates
from policies.tracking import plan_positions

# Expected rewards below this fraction of the largest one are not worth a node in the model.
NEGLIGIBLE = 1e-6
# OR-Tools statuses of a search that found a solution.
FOUND = ("ROUTING_SUCCESS", "ROUTING_PARTIAL")


class RoutingPolicy(EventPolicy):
    """Team orienteering with decaying rewards, solved with OR-Tools and re-planned at events.

    Parameters
    ----------
    scenario : Scenario
        The mission.
    options : RoutingOptions, optional
        The policy's settings (defaults: `RoutingOptions()`).
    """

    name = "routing"

    def __init__(self, scenario: Scenario, options: RoutingOptions | None = None) -> None:
        self.options = options if options is not None else RoutingOptions()
        super().__init__(scenario, self.options.loiter_step)
        self.arrays = MissionArrays.of(scenario)
        self.pilot = Pilot(scenario, self.arrays, self.options.margin, self.options.loiter_step)
        self._plan_y = scenario.target_positions
        self._teams: list[Team] = []
        self._routes: dict[Team, Route] = {}
        self._idle_center: dict[Team, np.ndarray] = {}
        self._last: dict[str, Any] = {}

    @override
    def replan(self, now: Instant) -> PlanReport:
        """Form the teams, pose and solve the orienteering problem, keep the best exact plan."""
        state, key, previous = now.state, now.key, now.previous
        # A capture only removes a target from a plan that was already searched; new targets,
        # a failure or a join, a course change or the first plan are new information worth
        # exploring.
        explore = (previous is None or previous[0] != key[0]
                   or bool(np.any(state.active & ~np.frombuffer(previous[1], dtype=bool)))
                   or key[2:] != previous[2:])
        opts = self.options
        size = max(opts.team_size, int(self.arrays.need[now.active].max()))
        if opts.grouping == "search" and not self._teams and now.alive.size > 1:
            self._teams = searched_teams(self.scenario, state, now.alive, now.active, size)
        else:
            self._teams = form_teams(self._teams, state.positions, now.alive, size,
                                     opts.team_size)
            self._routes = {t: r for t, r in self._routes.items() if t in self._teams}
        self._plan_y = plan_positions(self.scenario, state, now.active, now.alive)
        return self._plan(state, now.active, explore)

    @override
    def steer(self, now: Instant, headings: np.ndarray) -> Steering:
        """Fly every team's next visit; a lone vehicle without one heads for the nearest target.

        The duration is finite while someone loiters or approaches its hold circle, infinite
        otherwise (the plan holds until the next event).
        """
        state = now.state
        duration = math.inf
        flown: list[int] = []
        for team in self._teams:
            route = self._routes.get(team, ())
            if route:
                wait = self.pilot.visit(state, team, route[0], headings)
                flown.append(route[0])
            elif len(team) == 1:
                wait = self.pilot.alone(state, team[0], now.active, headings)
                flown.extend(int(j) for j in now.active)
            else:
                center = self._idle_center.get(team)
                if center is None:
                    center = state.positions[list(team)].mean(axis=0)
                    self._idle_center[team] = center
                wait = self.pilot.circle(state, team, center, headings)
            duration = min(duration, wait)
        return Steering(duration=duration, targets=flown)

    @override
    def describe(self, replanned: bool) -> dict[str, Any]:
        """The new plan's details (teams, routes, statuses, options), or ``replanned: False``."""
        return dict(self._last) if replanned else {"replanned": False}

    def _plan(self, state: MissionState, active: np.ndarray, explore: bool) -> PlanReport:
        """Pose and solve the team orienteering problem; keep the best exactly-scored plan."""
        ctx = self._context(state, active)
        teams, cand = self._teams, ctx.cand
        previous = [tuple(int(j) for j in self._routes.get(team, ()) if j in set(cand.tolist()))
                    for team in teams]
        best_routes = [list(r) for r in previous]
        best = plan_value(self.arrays, ctx, best_routes)
        chosen = "previous"
        statuses: list[str] = []
        evaluations = 0
        if cand.size:
            local = {int(j): n for n, j in enumerate(cand)}
            warm = [[local[j] for j in r] for r in previous] if self.options.warm_start else None
            for k in self.options.variants:
                found, status, work = solve_variant(self.arrays, ctx, k, warm, explore,
                                                    self.options)
                statuses.extend(status)
                evaluations += work
                for phase, routes in enumerate(found):
                    routes = [[int(cand[n]) for n in r] for r in routes]
                    routes = [prune(self.arrays, ctx, i, r) for i, r in enumerate(routes)]
                    value = plan_value(self.arrays, ctx, routes)
                    if value > best + GAIN:
                        best, best_routes = value, routes
                        chosen = f"k={k:g}" + (f" {self.options.metaheuristic}" if phase else "")
        self._routes = {team: tuple(r) for team, r in zip(teams, best_routes, strict=True)}
        self._idle_center = {team: state.positions[list(team)].mean(axis=0) for team in teams
                             if not best_routes[teams.index(team)]}
        vid, tid = self.scenario.vehicle_ids, self.scenario.target_ids
        ok = cand.size == 0 or any(s.startswith(FOUND) or s == "ROUTING_OPTIMAL"
                                   for s in statuses)
        self._last = {
            "replanned": True,
            "teams": [[vid[i] for i in team] for team in teams],
            "routes": [[tid[j] for j in r] for r in best_routes],
            "chosen": chosen,
            "ortools_status": statuses,
            "candidates": int(cand.size),
            "options": self.options.as_info(),
        }
        return PlanReport(objective=float(best), evaluations=int(evaluations),
                          status="ok" if ok else f"failed: {','.join(statuses)}")

    def _context(self, state: MissionState, active: np.ndarray) -> PlanContext:
        """The event's candidates and every team's estimates on them.

        A candidate is a target present that some team can reach within the mission for an
        expected reward worth a node (`NEGLIGIBLE`).
        """
        t0, horizon = float(state.time), float(self.scenario.mission_time)
        data = [team_estimates(self.arrays, self._plan_y, state.positions, team, active,
                               self.options.margin) for team in self._teams]
        conv = np.array([c for c, _, _ in data])
        pk = np.array([p for _, p, _ in data])
        speeds = np.array([v for _, _, v in data])
        earliest = t0 + conv.min(axis=0)
        best_value = pk.max(axis=0) * self.arrays.reward(active, earliest)
        worth = (earliest <= horizon) & (best_value > NEGLIGIBLE * max(best_value.max(), 1e-300))
        sel = np.flatnonzero(worth)
        cand = active[sel]
        return PlanContext(t0=t0, horizon=horizon, cand=cand, conv=conv[:, sel], p=pk[:, sel],
                           speeds=speeds, y=self._plan_y[cand], size=self.arrays.size[cand])
