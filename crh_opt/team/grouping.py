"""Forming teams of b: a minimum-total-distance matching, keeping intact teams from step to step.

`form_teams` is the distance-based grouping every plan starts from; the grouping search of
`crh_opt.team.regroup` improves on it at the first step.
"""

from __future__ import annotations

import networkx as nx
import numpy as np
from numpy.typing import ArrayLike

# Above this many vehicles to pair, the matching is searched on the graph of each vehicle's
# `MATCH_NEIGHBOURS` nearest others instead of the complete graph (networkx's blossom takes
# O(M^3) on M^2 edges: ~25 s at 200 vehicles). A minimum-distance pairing in the plane uses
# short edges, so it is almost always inside that graph; when the sparse graph has no perfect
# matching, the complete graph is used. At and below it (every family up to m50n200) the
# matching is the exact one on the complete graph.
SPARSE_MATCHING_ABOVE = 100
MATCH_NEIGHBOURS = 10


def form_teams(
    positions: ArrayLike,
    speeds: ArrayLike,
    team_size: int = 2,
    previous: np.ndarray | None = None,
) -> np.ndarray:
    """Group the vehicles in teams of ``team_size`` close together.

    Pairs (``team_size == 2``) are a minimum-total-distance matching (exact: networkx's blossom
    algorithm on the complete graph, maximum cardinality, so with an odd count the one left out
    is the best to leave out); larger teams are grown greedily (closest pair, then the vehicle
    with the least summed distance to the group). Vehicles left over join the team with the
    member nearest to them, one at a time in index order; if no team exists they form one.

    Parameters
    ----------
    positions : array_like
        Vehicle positions, (M, 2).
    speeds : array_like
        Vehicle speeds, (M,); only checked for shape (the grouping is by distance).
    team_size : int
        b >= 1.
    previous : numpy.ndarray, optional
        The previous teams in the current local indexing, -1 padded; the caller marks vehicles
        no longer present with -1. A row is kept, first and in its order, when it still has at
        least ``team_size`` distinct valid members none of which an earlier kept row holds;
        other rows are dissolved and their vehicles regrouped.

    Returns
    -------
    numpy.ndarray
        (K, width) int64, members ascending in each row, -1 padded; kept rows first, then new
        teams by smallest member.
    """
    pos = np.asarray(positions, dtype=float).reshape(-1, 2)
    m = pos.shape[0]
    if np.asarray(speeds).reshape(-1).shape[0] != m:
        raise ValueError("speeds must have one entry per vehicle")
    if team_size < 1:
        raise ValueError("team_size must be >= 1")
    dist = np.hypot(*(pos[:, None, :] - pos[None, :, :]).transpose(2, 0, 1))
    used = np.zeros(m, dtype=bool)
    kept: list[list[int]] = []
    if previous is not None:
        for row in np.atleast_2d(np.asarray(previous, dtype=np.int64)):
            members = sorted({int(i) for i in row if 0 <= i < m})
            if len(members) >= team_size and not used[members].any():
                kept.append(members)
                used[members] = True
    free = [int(i) for i in np.flatnonzero(~used)]
    new: list[list[int]] = []
    if team_size == 1:
        new = [[i] for i in free]
    elif team_size == 2 and len(free) >= 2:
        new = _pairs(free, dist)
    elif team_size > 2:
        new = _greedy_groups(free, dist, team_size)
    new.sort()
    teams = kept + new
    grouped = {i for t in teams for i in t}
    for i in free:
        if i in grouped:
            continue
        if teams:
            k = min(range(len(teams)), key=lambda r: (dist[i, teams[r]].min(), r))
            teams[k] = sorted([*teams[k], i])
        else:
            teams.append([i])
        grouped.add(i)
    width = max((len(t) for t in teams), default=team_size)
    out = np.full((len(teams), width), -1, dtype=np.int64)
    for k, t in enumerate(teams):
        out[k, : len(t)] = t
    return out


def _pairs(free: list[int], dist: np.ndarray) -> list[list[int]]:
    """A minimum-total-distance maximum matching of ``free`` (sparse above a size: see top)."""
    matching = None
    if len(free) > SPARSE_MATCHING_ABOVE:
        sub = dist[np.ix_(free, free)]
        near = np.argsort(sub, axis=1, kind="stable")[:, 1 : MATCH_NEIGHBOURS + 1]
        graph = nx.Graph()
        graph.add_weighted_edges_from((free[x], free[int(y)], float(sub[x, y]))
                                      for x in range(len(free)) for y in near[x])
        matching = nx.min_weight_matching(graph)
        if len(matching) < len(free) // 2:
            matching = None
    if matching is None:
        graph = nx.Graph()
        graph.add_weighted_edges_from(
            (a, b, float(dist[a, b])) for x, a in enumerate(free) for b in free[x + 1 :]
        )
        matching = nx.min_weight_matching(graph)
    return [sorted((int(a), int(b))) for a, b in matching]


def _greedy_groups(free: list[int], dist: np.ndarray, size: int) -> list[list[int]]:
    """Groups of ``size``: closest free pair, grown by the least summed distance; rest left."""
    left = list(free)
    groups: list[list[int]] = []
    while len(left) >= size:
        sub = dist[np.ix_(left, left)] + np.diag(np.full(len(left), np.inf))
        a, b = np.unravel_index(int(np.argmin(sub)), sub.shape)
        group = [left[int(a)], left[int(b)]]
        while len(group) < size:
            rest = [i for i in left if i not in group]
            group.append(min(rest, key=lambda i: (dist[i, group].sum(), i)))
        groups.append(sorted(group))
        left = [i for i in left if i not in group]
    return groups
