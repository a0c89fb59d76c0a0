"""Team plans for the rollout CRH formulation: teams, routes, their value, local search, rollout.

The vehicles are grouped in teams (`form_teams`); each team gets a route, an ordered list of
targets (`plan_routes`); `plan_value` scores such a plan by the *team-of-b wait model* below and
`rollout_values` scores candidate heading vectors for one step ``h`` followed by the plan. The
compiled kernels are in `crh_opt.teamplan_kernels`; indices are local (the decision vehicles and
active targets of `TeamArrays`, in their order).

The value model (exactly what `plan_value` computes)
----------------------------------------------------
A team with members i (positions p_i, speeds V_i, available from t_i = ``time``) visits its route
[j1, j2, ...] in order. For target j every member flies straight to y_j at full speed and reaches
the disk at ``a_i = t_i + max(|p_i - y_j| - s_j, 0) / V_i``. The lead l is the member with the
smallest a_i (ties to the lowest vehicle index). A capture of j needs b_j vehicles (``need``, 2
unless a target asks for more): the lead waits outside the disk until its b_j - 1 *helpers* are
within d*, the helpers being the b_j - 1 other members ready first, member i ready at
``c_i = a_i - d*_j(l, i) / V_i`` (ties to the lower index; every other member when the team
has exactly b_j). So the capture is at ``tau = max(a_l, max_{helpers} c_i)`` and is worth
``R_j(tau) * min_{helpers} p_max_j(l, i)``; a team of fewer than b_j members (one member, say)
captures on arrival, ``tau = a_l``, worth ``R_j(tau) * single_p_min_j``. A capture at or after
the target's disappearance (``vanish``) is worth 0 (the members still go there). *Spare members*
(a team of more than b_j members, such as the odd vehicle out joining a pair, or a team formed
for a larger b_j elsewhere on its route) do not go: the visit uses the lead and its b_j - 1
helpers only, and every other member stays where it is, available as before, so that it flies
straight on to the first later visit it is used for (with three vehicles left, two capture
while the third goes ahead: leapfrogging, instead of a third vehicle trailing its pair). A
capture with ``tau > T`` (``mission_time``) is worth 0 and the route stops counting there.
After a capture the members it used are at y_j, available from ``max(a_i, tau)`` (the lead
from tau), and their next leg starts from there. The plan value is the sum over teams of these
route values; teams do not interact (no shared targets, no accidental entries; `rollout_values`
accounts for entries during its first step only). The model is optimistic against the
simulator in two small ways: a helper "within d*" is at d* from the disk's boundary (d* + s_j from
y_j, where the simulator's p uses the distance from y_j), and a team is placed at y_j after a
capture although its members stop at the disk's boundary.

Local search (`plan_routes`)
----------------------------
Construction keeps the warm routes (targets out of range or repeated are dropped), then inserts
every unrouted target, best first by the ceiling ``R_j(time + min_i (|p_i - y_j| - s_j)^+ /
V_i)``, at its best-value position when that adds value. Improvement passes then apply, in
this order: best insertion of unrouted targets; removal; relocation of one target (anywhere in
its own route, or into another route); swap of two targets (in one route, or between routes);
exchange of two routes' tails (2-opt*, whole routes included); and within a route 2-opt
(reverse a segment) and or-opt (move a segment of 2 or 3, either way round). Moves between
routes are *granular*: a target goes into another route only at its start, its end or next to
one of its ``neighbours`` nearest targets; swaps pair a target with those neighbours; a tail
exchange must link a target to one of its neighbours. A move is taken only if it gains more
than a relative 1e-10 of the plan value, so the value never decreases (the result is never
worse than the warm start or the construction). Insertions are screened by the value of the
inserted visit alone, which bounds the gain up to the capture-offset slack (the visits after
it start later and R is non-increasing); the screen only skips evaluations, every applied move
is evaluated exactly. The search stops after a pass without improvement or after ``passes``
passes: it is bounded by work, never by wall-clock time, and deterministic. Targets whose
ceiling is at most ``tolerance`` are never inserted (R is non-increasing, so such a visit is
worth at most ``tolerance``); warm routes keep them unless removing them helps. Targets after
the point where a route stops counting are unrouted (they are worth 0 there). A move
re-evaluates only the routes it changes, from the first changed position on, starting from
cached per-position states (member times and value so far).

Rollout (`rollout_values`)
--------------------------
For each candidate heading vector every vehicle flies straight along its heading for ``step``.
Each active target whose disk some vehicle enters in ``[time, time + step]`` (exact segment-disk
intersection, as `crh_opt.geometry.first_entry_times`) is captured at its first entry t_e, as
the simulator does: lead = the entering vehicle (the one listed first on ties), helper = the
other vehicle closest by travel time at t_e, worth ``R_j(t_e) * p(d)`` with the continuous p of
`crh_opt.capture` (``single_p_min`` when M = 1), 0 after T; it is then removed. Vehicles keep
their headings whatever is captured, so each capture instant is the target's earliest entry and
the captures are independent. Then the plan is followed from the reached positions, every
member available at ``time + step``, along the routes without the targets captured in the step.

*Sequential consistency.* If every vehicle heads straight for the first target of its team's
route it is used for (`member_targets`: the team's next target, for a team of at most b_j), no
vehicle enters any disk during the step (in particular each such vehicle's distance to its
next disk exceeds V_i * step, so nobody arrives or waits within the step) and
``time + step <= T``, then every member's arrival time a_i at the visit it flies to is
unchanged, hence so is the rest of the plan, provided the helpers chosen at each visit stay
the same (always so in a team of at most b_j; for a spare, flying on changes its arrival at the
visits it skips, which a large enough change could make it a helper there): the rollout value
equals `plan_value` up to rounding. So a candidate set containing these headings has a best
rollout value at least the plan value (up to rounding). When a vehicle does reach its next disk
within the step, the rollout counts the capture on entry, with the helper where it is then, not
after waiting, and may be lower.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import networkx as nx
import numpy as np
from numpy.typing import ArrayLike

from crh_opt import teamplan_kernels as kern
from crh_opt.objective import TargetArrays

# Iterated local search defaults (`plan_routes`): rounds per call, extra rounds from cold,
# most targets removed per round.
DEFAULT_RESTARTS = 24
DEFAULT_COLD_RESTARTS = 128
DEFAULT_RUIN = 8


class TeamArrays(NamedTuple):
    """Everything the team-plan kernels read, as float64/int64 contiguous arrays.

    Attributes
    ----------
    positions : numpy.ndarray
        Decision vehicles' positions at ``time``, (M, 2).
    speeds : numpy.ndarray
        Their speeds, (M,).
    time : float
        Absolute time t.
    mission_time : float
        T: a capture after T is worth 0.
    y : numpy.ndarray
        Active target positions, (N, 2).
    r_max, deadline, alpha, beta, size : numpy.ndarray
        Reward parameters (2) and disk radii, (N,) each.
    d_star, p_max, p_min, decay : numpy.ndarray
        Capture parameters per target and (lead, helper) pair, (N, M, M) each.
    single_p_min : numpy.ndarray
        Probability with no helper, (N,).
    need : numpy.ndarray
        Vehicles a capture of each target needs, lead included (b_j >= 2), (N,) int64.
    vanish : numpy.ndarray
        When each target disappears (``inf``: never), (N,): a capture from then on is worth 0.
    """

    positions: np.ndarray
    speeds: np.ndarray
    time: float
    mission_time: float
    y: np.ndarray
    r_max: np.ndarray
    deadline: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    size: np.ndarray
    d_star: np.ndarray
    p_max: np.ndarray
    p_min: np.ndarray
    decay: np.ndarray
    single_p_min: np.ndarray
    need: np.ndarray
    vanish: np.ndarray


def _f64(a: ArrayLike) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64)


def _i64_2d(a: ArrayLike) -> np.ndarray:
    out = np.ascontiguousarray(a, dtype=np.int64)
    return out.reshape(out.shape[0], -1) if out.ndim != 2 else out


def team_arrays(
    targets: TargetArrays,
    positions: ArrayLike,
    speeds: ArrayLike,
    time: float,
    mission_time: float,
    need: ArrayLike | None = None,
    vanish: ArrayLike | None = None,
) -> TeamArrays:
    """Bundle the active targets and the decision vehicles for the kernels.

    Parameters
    ----------
    targets : TargetArrays
        The active targets, capture parameters over the decision vehicles
        (`crh_opt.problem.target_arrays`); its capture offset, continuation and wait flag are
        not used (the team model times captures at the disk boundary and always waits).
    positions : array_like
        Vehicle positions at ``time``, (M, 2).
    speeds : array_like
        Vehicle speeds, (M,).
    time : float
        Absolute time t.
    mission_time : float
        T.
    need : array_like, optional
        Vehicles each capture needs, lead included, (N,); default 2 for every target (the
        simulator's rendezvous of two).
    vanish : array_like, optional
        When each target disappears, (N,); default never.

    Returns
    -------
    TeamArrays
        The bundle, with fresh contiguous float64 arrays.
    """
    return _normalized(
        TeamArrays(
            positions=np.asarray(positions, dtype=float).reshape(-1, 2),
            speeds=np.asarray(speeds, dtype=float).reshape(-1),
            time=float(time),
            mission_time=float(mission_time),
            y=np.asarray(targets.positions, dtype=float).reshape(-1, 2),
            r_max=targets.r_max,
            deadline=targets.deadline,
            alpha=targets.alpha,
            beta=targets.beta,
            size=targets.size,
            d_star=targets.d_star,
            p_max=targets.p_max,
            p_min=targets.p_min,
            decay=targets.decay,
            single_p_min=targets.single_p_min,
            need=(np.full(np.asarray(targets.r_max).size, 2) if need is None
                  else np.asarray(need, dtype=np.int64)),
            vanish=(np.full(np.asarray(targets.r_max).size, np.inf) if vanish is None
                    else np.asarray(vanish, dtype=float)),
        )
    )


def _normalized(a: TeamArrays) -> TeamArrays:
    # One numba signature only: the same dtypes and layouts whatever the caller passed.
    m, n = a.positions.shape[0], a.y.shape[0]
    cube = (n, m, m)
    return TeamArrays(
        positions=_f64(a.positions).reshape(m, 2),
        speeds=_f64(a.speeds).reshape(m),
        time=float(a.time),
        mission_time=float(a.mission_time),
        y=_f64(a.y).reshape(n, 2),
        r_max=_f64(a.r_max).reshape(n),
        deadline=_f64(a.deadline).reshape(n),
        alpha=_f64(a.alpha).reshape(n),
        beta=_f64(a.beta).reshape(n),
        size=_f64(a.size).reshape(n),
        d_star=_f64(a.d_star).reshape(cube),
        p_max=_f64(a.p_max).reshape(cube),
        p_min=_f64(a.p_min).reshape(cube),
        decay=_f64(a.decay).reshape(cube),
        single_p_min=_f64(a.single_p_min).reshape(n),
        need=np.ascontiguousarray(a.need, dtype=np.int64).reshape(n),
        vanish=_f64(a.vanish).reshape(n),
    )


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
        graph = nx.Graph()
        graph.add_weighted_edges_from(
            (a, b, float(dist[a, b])) for x, a in enumerate(free) for b in free[x + 1 :]
        )
        new = [sorted((int(a), int(b))) for a, b in nx.min_weight_matching(graph)]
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
    a = _normalized(arrays)
    members, nmem = kern.compact_teams(_i64_2d(teams))
    r = _routes_for(routes, members.shape[0], a.y.shape[0])
    skip = np.zeros(a.y.shape[0], dtype=np.bool_)
    model = kern.team_tables(a, members, nmem, r, False)
    w = members.shape[1]
    return float(kern.plan_value_kernel(a, a.positions, a.time, members, nmem, r, skip, model,
                                        np.empty(w), np.empty(w, dtype=np.int64), np.empty(w),
                                        np.empty((1, 0), dtype=np.int64)))


def _routes_for(routes: ArrayLike | None, k: int, n: int | None = None) -> np.ndarray:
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
    *,
    passes: int = 50,
    tolerance: float = 1e-6,
    neighbours: int = 10,
    restarts: int = DEFAULT_RESTARTS,
    cold_restarts: int = DEFAULT_COLD_RESTARTS,
    ruin: int = DEFAULT_RUIN,
    threshold: float = 0.0,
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
    passes : int
        Most improvement passes (0: construction only).
    tolerance : float
        Targets that can be worth at most this are not inserted.
    neighbours : int
        Size of each target's list of nearest targets, which restricts the moves between
        routes (module docstring).
    restarts : int
        Ruin-and-recreate rounds after the local search (0: none).
    cold_restarts : int
        Extra rounds when the plan starts cold: no warm route holds a present target.
    ruin : int
        Most targets removed in a round (at least 1 is).
    threshold : float
        Record-to-record acceptance: a round's plan is kept as the next round's start while it
        is within this fraction of the best value found; 0 keeps only plans as good as the best.

    Returns
    -------
    TeamPlan
        The plan, its value and the number of moves evaluated.
    """
    if restarts < 0 or cold_restarts < 0:
        raise ValueError("restarts and cold_restarts must be >= 0")
    if ruin < 1:
        raise ValueError("ruin must be >= 1")
    if not threshold >= 0.0:
        raise ValueError("threshold must be >= 0")
    a = _normalized(arrays)
    t = _i64_2d(teams)
    n = a.y.shape[0]
    warm = _routes_for(warm_routes, t.shape[0])
    rounds = int(restarts)
    if not ((warm >= 0) & (warm < n)).any():
        rounds += int(cold_restarts)
    rounds = rounds if n > 1 and passes > 0 else 0
    noise = _round_noise(a, t.shape[0], rounds)
    routes, evals, _built, _wins = kern.local_search(
        a, t, warm, int(passes), float(tolerance), int(neighbours), noise, int(ruin),
        float(threshold))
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


def rollout_values(
    arrays: TeamArrays,
    teams: np.ndarray,
    routes: np.ndarray,
    headings: np.ndarray,
    step: float,
) -> np.ndarray:
    """Score candidate heading vectors: captures during ``step`` plus the plan's continuation.

    Parameters
    ----------
    arrays : TeamArrays
        The problem at time t.
    teams : numpy.ndarray
        (K, b) local vehicle indices, -1 padded.
    routes : numpy.ndarray
        (K, L) the plan's routes, -1 padded.
    headings : numpy.ndarray
        (B, M) candidate headings in radians (or (M,) for one).
    step : float
        How long each candidate is flown, h >= 0.

    Returns
    -------
    numpy.ndarray
        (B,) in-step expected reward plus `plan_value` from the reached state (module
        docstring).
    """
    a = _normalized(arrays)
    t = _i64_2d(teams)
    r = _routes_for(routes, t.shape[0], a.y.shape[0])
    u = np.ascontiguousarray(np.atleast_2d(headings), dtype=np.float64)
    if u.shape[1] != a.positions.shape[0]:
        raise ValueError("headings must have one column per vehicle")
    if not step >= 0.0:
        raise ValueError("step must be >= 0")
    return np.asarray(kern.rollout_kernel(a, t, r, u, float(step)))


def plan_headings(
    arrays: TeamArrays, plan: TeamPlan, fallback: ArrayLike | None = None
) -> np.ndarray:
    """Headings pointing every vehicle at the next target it is used for (`member_targets`).

    Parameters
    ----------
    arrays : TeamArrays
        The problem.
    plan : TeamPlan
        The plan.
    fallback : array_like, optional
        (M,) headings for vehicles without a next target (default 0).

    Returns
    -------
    numpy.ndarray
        (M,) headings in radians.
    """
    m = arrays.positions.shape[0]
    out = np.zeros(m) if fallback is None else np.array(fallback, dtype=float).reshape(m)
    nxt = member_targets(arrays, plan)
    for i in range(min(m, nxt.size)):
        if nxt[i] >= 0:
            d = np.asarray(arrays.y[nxt[i]], dtype=float) - arrays.positions[i]
            out[i] = math.atan2(d[1], d[0])
    return out


def member_targets(arrays: TeamArrays, plan: TeamPlan) -> np.ndarray:
    """The target each vehicle heads for next under the plan, -1 if none.

    In a team of at most b_j members that is the team's next target (`TeamPlan.next_targets`);
    a spare member of a larger team heads for the first target of the route it is used for
    (the value model's spare rule).

    Parameters
    ----------
    arrays : TeamArrays
        The problem.
    plan : TeamPlan
        The plan.

    Returns
    -------
    numpy.ndarray
        (M,) int64 local target indices.
    """
    a = _normalized(arrays)
    t = _i64_2d(plan.teams)
    r = _routes_for(plan.routes, t.shape[0], a.y.shape[0])
    return np.asarray(kern.member_targets(a, t, r))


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
    pt = _i64_2d(previous_teams)
    pr = np.asarray(previous_routes, dtype=np.int64).reshape(pt.shape[0], -1)
    tm = np.asarray(target_map, dtype=np.int64)
    t = _i64_2d(teams)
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
