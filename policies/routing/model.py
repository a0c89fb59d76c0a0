"""The team orienteering problem with decaying rewards, posed and solved with OR-Tools routing.

One routing vehicle per team, starting at the team's own start node (the first arc of a route is
the team's convergence time on its first target), open routes ending at a zero-cost dummy node,
a time dimension in absolute mission time capped at ``mission_time``, and every target optional
through a disjunction whose penalty is its expected reward at the earliest possible arrival.

The decay of R_j(t) is modelled by soft upper bounds on arrival cumuls: one at the earliest
arrival with the slope before the deadline, one (on a twin dimension, since a cumul takes only
one soft bound) at the deadline for the steeper exponential loss after it. The exponential is
linearised by a secant over ``k / beta`` time units after the deadline; each secant horizon
``k`` of the policy's ``variants`` is one model (`solve_variant`). A small arc cost per unit of
travel time (``arc_weight``) gives guided local search features to penalise.

The search is a first-solution strategy and a descent limited by ``solution_limit``, then, on
plans made with new information, the metaheuristic limited by ``gls_solutions`` and
``gls_failures``: work, never wall time, so a mission and seed give byte-identical results
however loaded the machine is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from ortools.constraint_solver import pywrapcp, routing_enums_pb2

from policies.routing.context import MissionArrays, PlanContext
from policies.routing.options import RoutingOptions

# Routing time units per mission time unit, and cost units per unit of expected reward: integer
# costs need both scales; 1e-2 time and 1e-5 reward keep rounding well below the decay effects.
TIME_SCALE = 100
VALUE_SCALE = 100_000
# A search limit no search reaches: only the limits that are set stop it.
UNLIMITED = 2**62
# The LNS sub-searches are bounded by wall time by default; a bound this large (seconds) is
# never reached, so that only the solution limit (work) stops a search.
UNREACHABLE_SECONDS = 10**6
# Start times are rounded up to routing time units, but not past rounding noise.
ROUNDING = 1e-9

RouteSet = list[list[int]]


@dataclass(frozen=True)
class _Model:
    """One posed model: OR-Tools' index manager and routing model, and the event's data."""

    manager: Any
    routing: Any
    ctx: PlanContext
    gap: np.ndarray
    starts: np.ndarray

    @property
    def size(self) -> tuple[int, int]:
        """(candidates, teams)."""
        return int(self.ctx.cand.size), len(self.ctx.speeds)


def solve_variant(arrays: MissionArrays, ctx: PlanContext, k: float,
                  warm: list[list[int]] | None, explore: bool,
                  options: RoutingOptions) -> tuple[list[RouteSet], list[str], int]:
    """Solve with secant horizon ``k``: a descent, then (if ``explore``) the metaheuristic.

    Parameters
    ----------
    arrays : MissionArrays
        The mission's arrays.
    ctx : PlanContext
        The event's planning data (at least one candidate).
    k : float
        Secant horizon of the post-deadline linearisation, in units of ``1 / beta``.
    warm : list of list of int or None
        Routes (candidate positions) to start the descent from, when still valid.
    explore : bool
        Run the metaheuristic after the descent (the plan has new information).
    options : RoutingOptions
        Search settings and limits.

    Returns
    -------
    tuple
        ``(route sets found (candidate positions), OR-Tools statuses, solutions found)``.
    """
    model = _pose(ctx)
    slopes = _add_visits(model, arrays, k)
    arc = options.arc_weight * float(np.mean(slopes)) * (VALUE_SCALE / TIME_SCALE)
    if arc > 0.0:
        _add_arc_costs(model, arc)
    return _search(model, warm, explore, options)


def _pose(ctx: PlanContext) -> _Model:
    """The routing model's nodes, travel times and the two time dimensions."""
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
    start_cumul = math.ceil(TIME_SCALE * ctx.t0 - ROUNDING)
    routing.AddDimensionWithVehicleTransits(per_team, 0, max(cap, start_cumul), False, "time")
    routing.AddDimensionWithVehicleTransits(per_team, 0, max(cap, start_cumul), False, "late")
    tdim, ldim = routing.GetDimensionOrDie("time"), routing.GetDimensionOrDie("late")
    for team in range(nteams):
        for dim in (tdim, ldim):
            dim.CumulVar(routing.Start(team)).SetValue(start_cumul)
    return _Model(manager=manager, routing=routing, ctx=ctx, gap=gap, starts=starts)


def _add_visits(model: _Model, arrays: MissionArrays, k: float) -> list[float]:
    """Every candidate optional (its penalty) and the soft bounds of its reward's decay.

    Returns each candidate's first slope (cost per unit lateness), which sets the arc cost.
    """
    ctx, manager, routing = model.ctx, model.manager, model.routing
    tdim, ldim = routing.GetDimensionOrDie("time"), routing.GetDimensionOrDie("late")
    earliest = ctx.t0 + ctx.conv.min(axis=0)
    p = ctx.p.max(axis=0)
    r_e = arrays.reward(ctx.cand, earliest)
    dl = arrays.deadline[ctx.cand]
    beta = arrays.beta[ctx.cand]
    secant = 1.0 if k <= 0 else (1.0 - math.exp(-k)) / k
    before = arrays.r_max[ctx.cand] * arrays.alpha[ctx.cand] / dl
    r_d = arrays.r_max[ctx.cand] * (1.0 - arrays.alpha[ctx.cand])
    late_d = r_d * beta * secant
    late_e = r_e * beta * secant
    unit = VALUE_SCALE / TIME_SCALE  # cost units per (reward / time) per routing time unit
    slopes = []
    for c in range(ctx.cand.size):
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
    return slopes


def _add_arc_costs(model: _Model, arc: float) -> None:
    """Arc costs of ``arc`` cost units per routing time unit of travel, one evaluator a team."""
    routing, gap, starts = model.routing, model.gap, model.starts
    n, nteams = model.size
    nodes = n + nteams + 1
    for team in range(nteams):
        v = float(model.ctx.speeds[team])
        m = np.zeros((nodes, nodes), dtype=np.int64)
        m[:n, :n] = np.rint(arc * TIME_SCALE * gap / v)
        m[n + team, :n] = np.rint(arc * starts[team])
        routing.SetArcCostEvaluatorOfVehicle(routing.RegisterTransitMatrix(m.tolist()), team)


def _search(model: _Model, warm: list[list[int]] | None, explore: bool,
            options: RoutingOptions) -> tuple[list[RouteSet], list[str], int]:
    """The descent (from ``warm`` when it is a valid start), then the metaheuristic."""
    manager, routing = model.manager, model.routing
    n, nteams = model.size
    params = search_parameters(options, routing_enums_pb2.LocalSearchMetaheuristic.GREEDY_DESCENT,
                               options.solution_limit, n)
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
    found = [read_routes(routing, manager, solution, nteams)]
    if explore and options.gls_solutions > 0:
        # Escape the local optimum from there, within the metaheuristic's own work limit.
        params = search_parameters(options, options.metaheuristic_value, options.gls_solutions,
                                   n)
        # On a tiny model the metaheuristic can run forever without finding a new solution;
        # a bound on rejected neighbours (work, not time) stops it.
        solver = routing.solver()
        routing.AddSearchMonitor(solver.Limit(UNLIMITED, UNLIMITED, options.gls_failures,
                                              UNLIMITED))
        better = routing.SolveFromAssignmentWithParameters(solution, params)
        statuses.append(routing_enums_pb2.RoutingSearchStatus.Value.Name(routing.status()))
        work += int(routing.solver().Solutions())
        if better is not None:
            found.append(read_routes(routing, manager, better, nteams))
    return found, statuses, work


def search_parameters(options: RoutingOptions, metaheuristic: int, limit: int, n: int) -> Any:
    """Search parameters: first-solution strategy, ``metaheuristic``, ``limit`` solutions.

    Parameters
    ----------
    options : RoutingOptions
        The first-solution strategy, guided local search's lambda and the neighbour bound.
    metaheuristic : int
        OR-Tools ``LocalSearchMetaheuristic`` value.
    limit : int
        Solutions the search may find.
    n : int
        Candidate targets in the model.

    Returns
    -------
    ortools RoutingSearchParameters
        The parameters, with no wall-clock limit that can be reached.
    """
    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = options.first_solution_strategy
    params.local_search_metaheuristic = metaheuristic
    params.guided_local_search_lambda_coefficient = options.gls_lambda
    params.solution_limit = limit
    params.lns_time_limit.seconds = UNREACHABLE_SECONDS
    if options.neighbors and n > options.neighbors:
        params.ls_operator_neighbors_ratio = options.neighbors / n
        params.ls_operator_min_neighbors = options.neighbors
    return params


def read_routes(routing: Any, manager: Any, solution: Any, nteams: int) -> RouteSet:
    """The node sequence of each routing vehicle in ``solution`` (starts and ends left out).

    Parameters
    ----------
    routing : ortools RoutingModel
        The model.
    manager : ortools RoutingIndexManager
        Its index manager.
    solution : ortools Assignment
        A solution.
    nteams : int
        Routing vehicles (teams).

    Returns
    -------
    list of list of int
        One list of candidate positions per team.
    """
    routes: RouteSet = []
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
