"""The exact score of a routing plan: the decaying reward (5)-(2) of its visits within the mission.

The solver's model is linearised; every route set it returns is scored here, with the true
reward at the true visit times, and pruned of visits that lower that score.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from policies.routing.context import MissionArrays, PlanContext

# Smallest gain of exact value that counts as an improvement (smaller is rounding).
GAIN = 1e-9


def visit_times(ctx: PlanContext, team: int, route: Sequence[int]) -> np.ndarray:
    """Capture times of ``route`` (scenario target indices) by team ``team``.

    Parameters
    ----------
    ctx : PlanContext
        The event's planning data.
    team : int
        The team's position in the plan.
    route : sequence of int
        Its visits, in order.

    Returns
    -------
    numpy.ndarray
        One time per visit: the team's convergence on the first, then the flights between.
    """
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


def route_value(arrays: MissionArrays, ctx: PlanContext, team: int,
                route: Sequence[int]) -> float:
    """Expected reward of one team's route, counting captures within the mission time.

    Parameters
    ----------
    arrays : MissionArrays
        The mission's arrays.
    ctx : PlanContext
        The event's planning data.
    team : int
        The team's position in the plan.
    route : sequence of int
        Its visits (scenario target indices), in order.

    Returns
    -------
    float
        The sum of p R_j(t) over its visits.
    """
    if not route:
        return 0.0
    t = visit_times(ctx, team, route)
    idx = np.array(route)
    p = ctx.p[team, [ctx.index[j] for j in route]]
    value = p * arrays.reward(idx, t)
    return float(np.sum(np.where(t <= ctx.horizon, value, 0.0)))


def plan_value(arrays: MissionArrays, ctx: PlanContext,
               routes: Sequence[Sequence[int]]) -> float:
    """Exact expected reward of a plan (the decaying reward, within mission_time).

    Parameters
    ----------
    arrays : MissionArrays
        The mission's arrays.
    ctx : PlanContext
        The event's planning data.
    routes : sequence of sequence of int
        One route per team, in team order.

    Returns
    -------
    float
        The sum of the routes' values.
    """
    return math.fsum(route_value(arrays, ctx, k, r) for k, r in enumerate(routes))


def prune(arrays: MissionArrays, ctx: PlanContext, team: int, route: list[int]) -> list[int]:
    """Drop visits whose removal raises the route's exact value (the linear model's slips).

    Parameters
    ----------
    arrays : MissionArrays
        The mission's arrays.
    ctx : PlanContext
        The event's planning data.
    team : int
        The team's position in the plan.
    route : list of int
        Its visits, in order.

    Returns
    -------
    list of int
        The route without those visits (first improving removal first, until none is left).
    """
    value = route_value(arrays, ctx, team, route)
    improved = True
    while improved and route:
        improved = False
        for n in range(len(route)):
            trial = route[:n] + route[n + 1:]
            v = route_value(arrays, ctx, team, trial)
            if v > value + GAIN:
                route, value, improved = trial, v, True
                break
    return route
