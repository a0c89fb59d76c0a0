"""Teams of the routing policy: who flies together, and what a team can do at each target.

- *Forming* (`form_teams`): teams whose members are all still alive are kept, so a plan is not
  thrown away because someone else failed; the members of broken teams and newcomers are
  grouped (`group`: a minimum-weight perfect matching of distances for pairs, a greedy grouping
  for larger teams), and an odd vehicle out joins the team whose nearest member is nearest.
  With ``grouping=search`` the first teams are instead the team formulation's own
  (`searched_teams`).
- *Estimates* (`team_estimates`): a team's convergence time on each candidate target (its lead
  arrives and its partner is within ``(1 - margin) d*``) and its capture probability there.
  A target needing b_j > 2 vehicles counts b_j members (`team_of_b`): the lead and its
  b_j - 1 nearest helpers by travel time in the team (the simulator's Z_j^b), p_max of the lead
  and the farthest of them; a team with fewer than b_j members gets the single p_min.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import networkx as nx
import numpy as np

from crh_opt.model import Scenario
from crh_opt.model.state import MissionState
from policies.routing.context import MissionArrays, Team
from policies.tracking import helpers_of


def form_teams(teams: Sequence[Team], positions: np.ndarray, alive: np.ndarray, size: int,
               team_size: int) -> list[Team]:
    """Keep intact teams, regroup the members of broken ones, and place an odd one out.

    Parameters
    ----------
    teams : sequence of Team
        The teams so far.
    positions : numpy.ndarray
        Vehicle positions, (M, 2).
    alive : numpy.ndarray
        Indices of the alive vehicles.
    size : int
        The team size wanted now: ``team_size``, or more when a target present needs more
        vehicles (teams smaller than that are regrouped).
    team_size : int
        The policy's own team size.

    Returns
    -------
    list of Team
        The new teams, sorted; one team of one when a single vehicle is alive.
    """
    alive_set = {int(i) for i in alive}
    kept: list[Team] = []
    loose: set[int] = set()
    for team in teams:
        members = tuple(i for i in team if i in alive_set)
        # A team of three that lost one is still a team; a lone survivor is regrouped.
        intact = len(members) == len(team) and (size == team_size or len(team) >= size)
        if intact or len(members) >= size:
            kept.append(members)
        else:
            loose.update(members)
    placed = {i for team in kept for i in team}
    loose.update(i for i in alive_set if i not in placed)
    if len(alive_set) == 1:
        return [(next(iter(alive_set)),)]
    groups, rest = group(sorted(loose), positions, size)
    formed = kept + groups
    for i in rest:  # join the team whose nearest member is nearest
        if not formed:
            formed.append((i,))
            continue
        gaps = [min(float(np.hypot(*(positions[i] - positions[m]))) for m in t) for t in formed]
        k = int(np.argmin(gaps))
        formed[k] = tuple(sorted((*formed[k], i)))
    return sorted(formed)


def group(loose: list[int], positions: np.ndarray, size: int) -> tuple[list[Team], list[int]]:
    """Teams of ``size`` from ``loose`` vehicles, and the vehicles left over.

    Parameters
    ----------
    loose : list of int
        The vehicles to group, sorted.
    positions : numpy.ndarray
        Vehicle positions, (M, 2).
    size : int
        Vehicles per team.

    Returns
    -------
    tuple
        ``(teams, left over)``: pairs by a minimum-weight perfect matching of distances (an
        odd one left over); larger teams greedily, each from the vehicle farthest from the
        centre of those left and its ``size - 1`` nearest.
    """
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


def searched_teams(scenario: Scenario, state: MissionState, alive: np.ndarray,
                   active: np.ndarray, size: int) -> list[Team]:
    """The team formulation's grouping at ``state``: its cold-start plan.

    Parameters
    ----------
    scenario : Scenario
        The mission.
    state : MissionState
        The state at t_k.
    alive : numpy.ndarray
        Indices of the alive vehicles.
    active : numpy.ndarray
        Indices of the targets present.
    size : int
        Vehicles per team.

    Returns
    -------
    list of Team
        The teams of `crh_opt.team.team_context`'s plan, sorted.
    """
    # Imported here, as the team formulation does: numba kernels load only when asked for.
    from crh_opt.crh.formulations import TEAM
    from crh_opt.objective import target_arrays
    from crh_opt.team import team_arrays, team_context

    assert TEAM.team is not None
    arrays = team_arrays(
        target_arrays(scenario, active, alive, TEAM.scoring.capture_timing),
        np.asarray(state.positions[alive], dtype=float),
        np.asarray(scenario.speeds[alive], dtype=float), float(state.time),
        scenario.mission_time, need=scenario.team_sizes[active],
        vanish=scenario.vanish_times[active])
    ctx = team_context(arrays, alive, active, dataclasses.replace(TEAM.team, size=size))
    return sorted(tuple(sorted(int(alive[i]) for i in row if i >= 0)) for row in ctx.plan.teams)


def team_estimates(arrays: MissionArrays, y: np.ndarray, positions: np.ndarray, team: Team,
                   cand: np.ndarray, margin: float) -> tuple[np.ndarray, np.ndarray, float]:
    """Convergence time of ``team`` on each candidate, its p on each, and its speed.

    Parameters
    ----------
    arrays : MissionArrays
        The mission's arrays.
    y : numpy.ndarray
        Every target's planning position, (N, 2).
    positions : numpy.ndarray
        Vehicle positions, (M, 2).
    team : Team
        The team's vehicles.
    cand : numpy.ndarray
        Candidate target indices, (C,).
    margin : float
        Convergence is the partner within ``(1 - margin) d*``.

    Returns
    -------
    tuple
        ``(convergence times (C,), probabilities (C,), speed)``: for a pair, the best over
        which member leads; the team's speed is its slowest member's.
    """
    pos = positions[list(team)]
    d = np.hypot(*(y[cand][None, :, :] - pos[:, None, :]).transpose(2, 0, 1))
    v = arrays.speeds[list(team)][:, None]
    edge = np.maximum(d - arrays.size[cand][None, :], 0.0) / v
    table = arrays.table
    if len(team) == 1:
        return edge[0], table.single_p_min[cand].copy(), float(v[0, 0])
    conv = np.full(cand.size, math.inf)
    p = np.zeros(cand.size)
    for a_pos, a in enumerate(team):
        for b_pos, b in enumerate(team):
            if a == b:
                continue
            near = (1.0 - margin) * table.d_star[cand, a, b]
            ready = np.maximum(d[b_pos] - near, 0.0) / v[b_pos]
            conv = np.minimum(conv, np.maximum(edge[a_pos], ready))
            p = np.maximum(p, table.p_max[cand, a, b])
    for c in np.flatnonzero(arrays.need[cand] > 2):
        conv[c], p[c] = team_of_b(arrays, team, int(cand[c]), d[:, c], edge[:, c], v[:, 0],
                                  margin)
    return conv, p, float(v.min())


def team_of_b(arrays: MissionArrays, team: Team, j: int, d: np.ndarray, edge: np.ndarray,
              v: np.ndarray, margin: float) -> tuple[float, float]:
    """Convergence time and p of ``team`` on a target needing b_j > 2 vehicles.

    Each member in turn leads with its b_j - 1 nearest team mates by travel time; the
    convergence is when the lead arrives and every helper is within ``(1 - margin) d*``, p is
    p_max of the lead and the farthest helper. Too small a team: the first arrival, single
    p_min.

    Parameters
    ----------
    arrays : MissionArrays
        The mission's arrays.
    team : Team
        The team's vehicles.
    j : int
        The target.
    d : numpy.ndarray
        Each member's distance to target ``j``.
    edge : numpy.ndarray
        Each member's travel time to the edge of its disk.
    v : numpy.ndarray
        Each member's speed.
    margin : float
        Convergence is every helper within ``(1 - margin) d*``.

    Returns
    -------
    tuple
        ``(convergence time, probability)``.
    """
    table = arrays.table
    b = int(arrays.need[j])
    if len(team) < b:
        return float(edge.min()), float(table.single_p_min[j])
    conv, p = math.inf, 0.0
    for k, a in enumerate(team):
        helpers, far = helpers_of([q for q in range(len(team)) if q != k], d, v, b)
        ready = max(max(d[h] - (1.0 - margin) * float(table.d_star[j, a, team[h]]), 0.0) / v[h]
                    for h in helpers)
        conv = min(conv, max(float(edge[k]), ready))
        p = max(p, float(table.p_max[j, a, team[far]]))
    return conv, p
