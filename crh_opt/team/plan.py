"""Team plans: teams with routes, their value under the team-of-b wait model, and the search.

A plan gives each team (`crh_opt.team.grouping.form_teams`) a route, an ordered list of
targets; `plan_value` scores it by the *team-of-b wait model* and `plan_routes` improves it by
construction, local search and ruin-and-recreate rounds, bounded by work (deterministic) and
never lowering the value. The model, the moves and their guarantees are written out in
docs/model.md (*The team formulation*: the wait model, the local search); the compiled
kernels are in `crh_opt.team._kernels`. Indices are local: the decision vehicles and active
targets of `crh_opt.team.arrays.TeamArrays`, in their order.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from crh_opt.notice import waiting
from crh_opt.team import _kernels as kern
from crh_opt.team.arrays import TeamArrays, as_int64_2d, normalized
from crh_opt.team.config import TeamConfig

# What a first call of the kernels may wait for (`crh_opt.notice.waiting`).
KERNELS_NOTICE = "preparing the team kernels (numba compiles them on the first run only)"

# The search budget when none is given: the team formulation's own (`TeamConfig`).
DEFAULT_CONFIG = TeamConfig()

# Above this M x N the plan's search is *focused* (docs/model.md, *The plan's local search*):
# each ruin-and-recreate round, and each candidate grouping of `crh_opt.team.regroup`, looks
# only at the moves next to the routes it changed. At and below it (every family up to m50n200
# and the golden missions) the search is exactly the unfocused one.
FOCUS_ABOVE = 10_000


def focused(arrays: TeamArrays) -> bool:
    """Whether a plan of this problem is searched focused (M x N above `FOCUS_ABOVE`)."""
    return arrays.positions.shape[0] * arrays.y.shape[0] > FOCUS_ABOVE


@dataclass(frozen=True)
class TeamPlan:
    """Teams and their routes, with the plan's value.

    Attributes
    ----------
    teams : numpy.ndarray
        (K, b) int64 local vehicle indices, -1 padded.
    routes : numpy.ndarray
        (K, N) int64 local target indices in visiting order, -1 padded.
    value : float
        `plan_value` of this plan.
    evaluations : int
        Moves evaluated by the local search (work, for stats).
    """

    teams: np.ndarray
    routes: np.ndarray
    value: float
    evaluations: int

    def route(self, k: int) -> np.ndarray:
        """Targets of team ``k`` in visiting order.

        Parameters
        ----------
        k : int
            Team row.

        Returns
        -------
        numpy.ndarray
            Local target indices, without padding.
        """
        row = self.routes[k]
        return row[row >= 0]

    def next_targets(self) -> np.ndarray:
        """Each vehicle's team's first target, -1 if none (a spare may skip it: `member_targets`).

        Returns
        -------
        numpy.ndarray
            (M,) int64, with M = largest vehicle index in `teams` + 1.
        """
        m = int(self.teams.max()) + 1 if self.teams.size else 0
        out = np.full(m, -1, dtype=np.int64)
        for k in range(self.teams.shape[0]):
            r = self.route(k)
            if r.size:
                members = self.teams[k][self.teams[k] >= 0]
                out[members] = r[0]
        return out


def plan_value(arrays: TeamArrays, teams: np.ndarray, routes: np.ndarray) -> float:
    """Value of a plan under the team-of-b wait model (module docstring).

    Parameters
    ----------
    arrays : TeamArrays
        The problem.
    teams : numpy.ndarray
        (K, b) local vehicle indices, -1 padded.
    routes : numpy.ndarray
        (K, L) local target indices in visiting order; a -1 ends the route. Used as given (a
        target in two routes counts twice).

    Returns
    -------
    float
        The sum over teams of the expected rewards of their routes.
    """
    a = normalized(arrays)
    members, nmem = kern.compact_teams(as_int64_2d(teams))
    r = routes_for(routes, members.shape[0], a.y.shape[0])
    skip = np.zeros(a.y.shape[0], dtype=np.bool_)
    model = kern.team_tables(a, members, nmem, r, False)
    return float(kern.plan_value_kernel(a, a.positions, a.time, members, nmem, r, skip, model,
                                        kern.make_cursor(members.shape[1]),
                                        np.empty((1, 0), dtype=np.int64)))


def routes_for(routes: ArrayLike | None, k: int, n: int | None = None) -> np.ndarray:
    """Routes as a (k, L >= 1) int64 array; with ``n``, checks the targets are in range."""
    if routes is None:
        return np.full((k, 1), -1, dtype=np.int64)
    r = np.ascontiguousarray(routes, dtype=np.int64)
    if r.ndim == 1:
        r = r.reshape(k, -1)
    if r.shape[0] != k:
        raise ValueError(f"routes has {r.shape[0]} rows for {k} teams")
    if r.shape[1] == 0:
        r = np.full((k, 1), -1, dtype=np.int64)
    if n is not None and (r >= n).any():
        raise ValueError(f"routes name targets beyond the {n} present")
    return r


def plan_routes(
    arrays: TeamArrays,
    teams: np.ndarray,
    warm_routes: np.ndarray | None = None,
    config: TeamConfig = DEFAULT_CONFIG,
    *,
    neighbours: int = 10,
    threshold: float = 0.0,
    live: np.ndarray | None = None,
    distances: np.ndarray | None = None,
) -> TeamPlan:
    """Routes for ``teams`` by construction and local search (module docstring).

    Parameters
    ----------
    arrays : TeamArrays
        The problem.
    teams : numpy.ndarray
        (K, b) local vehicle indices, -1 padded (`form_teams`).
    warm_routes : numpy.ndarray, optional
        (K, L) routes to start from, already in the current local target indexing, -1 padded;
        indices outside [0, N) and repeats are dropped.
    config : TeamConfig
        The search's budget: ``passes`` (most improvement passes; 0: construction only),
        ``tolerance`` (targets that can be worth at most this are not inserted),
        ``restarts`` (ruin-and-recreate rounds after the local search; 0: none),
        ``cold_restarts`` (extra rounds when no warm route holds a present target) and
        ``ruin`` (most targets removed in a round).
    neighbours : int
        Size of each target's list of nearest targets, which restricts the moves between
        routes (module docstring).
    threshold : float
        Record-to-record acceptance: a round's plan is kept as the next round's start while it
        is within this fraction of the best value found; 0 keeps only plans as good as the best.
    live : numpy.ndarray, optional
        (K,) bool: search focused, from the start on the routes marked (the others are taken
        as already improved); default focused rounds only, and only above `FOCUS_ABOVE`.
    distances : numpy.ndarray, optional
        ``crh_opt.team._kernels.target_distances`` of ``arrays``, when many plans of one problem
        are searched (the grouping search): computed once instead of per call.

    Returns
    -------
    TeamPlan
        The plan, its value and the number of moves evaluated.
    """
    passes, tolerance, ruin = config.passes, config.tolerance, config.ruin
    if not threshold >= 0.0:
        raise ValueError("threshold must be >= 0")
    a = normalized(arrays)
    t = as_int64_2d(teams)
    n = a.y.shape[0]
    warm = routes_for(warm_routes, t.shape[0])
    rounds = int(config.restarts)
    if not ((warm >= 0) & (warm < n)).any():
        rounds += int(config.cold_restarts)
    rounds = rounds if n > 1 and passes > 0 else 0
    noise = _round_noise(a, t.shape[0], rounds)
    if live is None:
        live = np.ones(t.shape[0] if focused(a) else 0, dtype=np.bool_)
    dd = np.empty((0, 0)) if distances is None else np.ascontiguousarray(distances, dtype=float)
    with waiting(KERNELS_NOTICE):
        routes, evals, _built, _wins = kern.local_search(
            a, t, warm, int(passes), float(tolerance), int(neighbours), noise, int(ruin),
            float(threshold), np.ascontiguousarray(live, dtype=np.bool_), dd)
    routes = np.ascontiguousarray(routes)
    return TeamPlan(
        teams=t.copy(), routes=routes, value=plan_value(a, t, routes), evaluations=int(evals)
    )


def _round_noise(a: TeamArrays, teams: int, rounds: int) -> np.ndarray:
    """Uniforms driving the ruin-and-recreate rounds, (rounds, 4 + N).

    From a generator seeded by the problem's size, its time and the round count only: the same
    inputs give the same rounds, and no global random state is read or changed.
    """
    n = a.y.shape[0]
    if rounds == 0:
        return np.empty((0, 4 + n))
    tick = round(a.time * 1000.0) % (1 << 31)
    rng = np.random.default_rng([0x7EA3, n, teams, tick, rounds])
    return np.ascontiguousarray(rng.random((rounds, 4 + n)))


def remap_routes(
    previous_teams: np.ndarray,
    previous_routes: np.ndarray,
    teams: np.ndarray,
    target_map: np.ndarray,
) -> np.ndarray:
    """Warm routes for new teams from the previous plan (for `plan_routes`).

    A new team takes the route of the previous team holding its lowest-indexed member that was
    in one; each route goes to one new team at most (the first to claim it).

    Parameters
    ----------
    previous_teams : numpy.ndarray
        Previous teams, already in the current local vehicle indexing, -1 padded.
    previous_routes : numpy.ndarray
        Their routes in the previous local target indexing, -1 padded.
    teams : numpy.ndarray
        The new teams.
    target_map : numpy.ndarray
        Previous local target index -> current local index, -1 if gone.

    Returns
    -------
    numpy.ndarray
        (K, L) routes in the current target indexing, -1 padded.
    """
    pt = as_int64_2d(previous_teams)
    pr = np.asarray(previous_routes, dtype=np.int64).reshape(pt.shape[0], -1)
    tm = np.asarray(target_map, dtype=np.int64)
    t = as_int64_2d(teams)
    owner = {int(i): k for k in range(pt.shape[0]) for i in pt[k] if i >= 0}
    out = np.full((t.shape[0], max(pr.shape[1], 1)), -1, dtype=np.int64)
    taken: set[int] = set()
    for k in range(t.shape[0]):
        for i in sorted(int(v) for v in t[k] if v >= 0):
            src = owner.get(i)
            if src is None or src in taken:
                continue
            taken.add(src)
            row = [int(tm[j]) for j in pr[src] if 0 <= j < tm.size and tm[j] >= 0]
            out[k, : len(row)] = row
            break
    return out
