"""Compiled (numba) kernels of the team plan: visit, route and plan values, local search, rollout.

The value model and the moves are documented in docs/model.md (*The team formulation*); this
module holds only the kernels. They take the problem as a `crh_opt.team.arrays.TeamArrays` and
their state as the named tuples below (numba passes both as tuples). Every value comes from one
function, `seq_value`, so the local search, `plan_value` and the rollout's continuation agree
to the last bit on the same route.

Per-pair capture parameters are read through *team tables* (`team_tables`): for team k, target j
and lead slot m, ``wait[k, j, m, m2] = d*_j(lead, member m2) / V_m2`` and ``prob[k, j, m, m2] =
p_max_j(lead, member m2)``, with ``single_p_min_j`` on the diagonal (a team too small to capture
with p_max). Gathering them once keeps the search's inner loop away from
the (N, M, M) arrays, whose entries for one team are N pages apart.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, NamedTuple

import numba as nb
import numpy as np

from crh_opt.model.scalars import capture_probability_scalar, reward_scalar

if TYPE_CHECKING:
    from crh_opt.team.arrays import TeamArrays

INF = np.inf
# Relative slack below which a move is not an improvement: keeps floating-point noise from
# making the search cycle between equal-valued plans.
IMPROVE_RTOL = 1e-10



class Model(NamedTuple):
    """The lookups a visit reads, per team (`team_tables`; ``leg0``/``dd`` by `local_search`).

    Attributes
    ----------
    wait : numpy.ndarray
        (K, N, w, w): ``d*_j(lead, member m2) / V_m2`` for the lead in slot m (module docstring).
    prob : numpy.ndarray
        (K, N, w, w): ``p_max_j(lead, member m2)``, ``single_p_min_j`` on the diagonal.
    inv : numpy.ndarray
        (M,): 1 / V_i.
    leg0 : numpy.ndarray
        (M, N) travel times from the start positions to the disks (`start_legs`), or (0, 0):
        computed on the fly.
    dd : numpy.ndarray
        (N, N) distances between target points (`target_distances`), or (0, 0): on the fly.
    rp : numpy.ndarray
        (N, 5): R_max, deadline, alpha, beta of (2), and the disappearance time.
    ysz : numpy.ndarray
        (N, 3): target x, y and disk radius s_j.
    need : numpy.ndarray
        (N,): vehicles a capture needs, b_j.
    """

    wait: np.ndarray
    prob: np.ndarray
    inv: np.ndarray
    leg0: np.ndarray
    dd: np.ndarray
    rp: np.ndarray
    ysz: np.ndarray
    need: np.ndarray


class Cursor(NamedTuple):
    """A team's members as a route is walked: where each is, when free, and a work array.

    ``locs[m]``: the target member m is at (-1: its start position); ``times[m]``: when it is
    available there; ``arr``: scratch for arrival times. Each of at least the team width.
    """

    locs: np.ndarray
    times: np.ndarray
    arr: np.ndarray


class Search(NamedTuple):
    """The plan under local search, with its cached prefix states.

    ``pre_t[k, q]``, ``pre_v[k, q]``, ``pre_ok[k, q]`` and ``pre_l[k, q]`` are route k's state
    after its first q visits: member times, value so far, whether the route still counts, and
    member locations (the target each member is at, -1 at its start). ``where[j]``, ``at[j]``
    locate target j (route, position; ``where = -1`` if unrouted); ``nbr[j]`` lists the
    targets nearest to j, which restrict the moves between routes (granular neighbourhoods).
    ``live`` (K,), ``changed`` (K,) and ``fresh`` (N,) are the *focused* search's
    (``focused[0]``, large problems only: docs/model.md, *The plan's local search*): a pass then
    looks only at moves touching a live route (one changed in the previous pass, or so far in
    this one) or a fresh target (removed in the current ruin-and-recreate round); unfocused,
    every move is looked at. ``focused[1]``: the search narrows so after each pass.
    """

    members: np.ndarray
    nmem: np.ndarray
    routes: np.ndarray
    lens: np.ndarray
    pre_t: np.ndarray
    pre_v: np.ndarray
    pre_ok: np.ndarray
    pre_l: np.ndarray
    model: Model
    where: np.ndarray
    at: np.ndarray
    nbr: np.ndarray
    live: np.ndarray
    changed: np.ndarray
    fresh: np.ndarray
    focused: np.ndarray


class Work(NamedTuple):
    """Scratch arrays of the search, allocated once per call of `local_search`.

    ``cur``: the member cursor of `seq_value`; ``one``: a one-target sequence; ``scratch``,
    ``scratch2``: candidate routes; ``noskip``: all-False skip flags; ``evals``: the evaluation
    counter (one entry); ``none``: an empty array (no first-target recording).
    """

    cur: Cursor
    one: np.ndarray
    scratch: np.ndarray
    scratch2: np.ndarray
    noskip: np.ndarray
    evals: np.ndarray
    none: np.ndarray


# The search's inner functions allocate nothing, so they are compiled without numba's runtime
# (NRT): with it, every call would count references to each array of the named tuples it is
# passed, which costs more than the visits they evaluate (an m10n50 team mission takes 2.6x the
# CPU time with it; `python -m benchmarks.bench_nrt` measures it). ``_nrt`` is numba's own
# compiler flag for this, not part of its public options; tests/test_team_kernels.py fails if
# numba stops honouring it (the compiled code then calls NRT_incref).
NO_NRT: dict[str, Any] = {"_nrt": False}  # a dict: the flag is not in numba's typing stubs
hot = nb.njit(cache=True, **NO_NRT)


@hot
def _copy(dst: np.ndarray, d0: int, src: np.ndarray, s0: int, n: int) -> None:
    """dst[d0 : d0 + n] = src[s0 : s0 + n] (a slice assignment may allocate; this does not)."""
    for c in range(n):
        dst[d0 + c] = src[s0 + c]


@nb.njit(cache=True)
def make_cursor(width: int) -> Cursor:
    """A fresh member cursor for teams of up to ``width`` members."""
    return Cursor(np.empty(width, dtype=np.int64), np.empty(width), np.empty(width))


# The one compiled reward and capture probability (crh_opt.model.scalars), under the names the
# kernels below use.
reward_at = reward_scalar
probability_at = capture_probability_scalar


@nb.njit(cache=True)
def entry_time(px: float, py: float, vx: float, vy: float, cx: float, cy: float,
               r: float) -> float:
    """First s >= 0 with |p + v s - c| <= r (as `crh_opt.model.geometry.first_entry_times`)."""
    rx = px - cx
    ry = py - cy
    a = vx * vx + vy * vy
    b = 2.0 * (rx * vx + ry * vy)
    c0 = rx * rx + ry * ry - r * r
    if c0 <= 0.0:
        return 0.0
    disc = b * b - 4.0 * a * c0
    if b < 0.0 and disc >= 0.0 and a > 0.0:
        return 2.0 * c0 / (-b + math.sqrt(disc))
    return INF


@nb.njit(cache=True)
def compact_teams(teams: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Members of each team row, ascending, without the -1 padding; and their counts."""
    k, w = teams.shape
    members = np.full((k, max(w, 1)), -1, dtype=np.int64)
    nmem = np.zeros(k, dtype=np.int64)
    for r in range(k):
        for c in range(w):
            if teams[r, c] >= 0:
                members[r, nmem[r]] = teams[r, c]
                nmem[r] += 1
        members[r, : nmem[r]] = np.sort(members[r, : nmem[r]])
    return members, nmem


@nb.njit(cache=True)
def pair_value(cube: np.ndarray, j: int, lead: int, helper: int) -> float:
    """A capture parameter of target j for (lead, helper) from an (N, M, M) or (N, 1, 1) cube.

    An (N, 1, 1) cube holds one value per target for every pair (`crh_opt.team.arrays`
    compacts a per-target parameter so), which is what (N, M, M) would repeat.
    """
    if cube.shape[1] == 1:
        return cube[j, 0, 0]
    return cube[j, lead, helper]


@nb.njit(cache=True)
def team_tables(A: TeamArrays, members: np.ndarray, nmem: np.ndarray, routes: np.ndarray,
                every: bool) -> Model:
    """Wait offsets and probabilities per (team, target, lead slot); see the module docstring.

    With ``every`` all targets are filled for every team, otherwise only the targets of each
    team's own route (the rest stay 0 and must not be visited by that team).
    """
    kk, w = members.shape
    n = A.y.shape[0]
    wait = np.zeros((kk, n, w, w))
    prob = np.zeros((kk, n, w, w))
    for k in range(kk):
        nm = nmem[k]
        count = n if every else routes.shape[1]
        for c in range(count):
            j = c if every else routes[k, c]
            if j < 0 or j >= n:
                if every:
                    continue
                break
            for m in range(nm):
                li = members[k, m]
                prob[k, j, m, m] = A.single_p_min[j]
                for m2 in range(nm):
                    if m2 == m:
                        continue
                    i = members[k, m2]
                    wait[k, j, m, m2] = pair_value(A.d_star, j, li, i) / A.speeds[i]
                    prob[k, j, m, m2] = pair_value(A.p_max, j, li, i)
    inv = np.empty(A.speeds.shape[0])
    for i in range(inv.shape[0]):
        inv[i] = 1.0 / A.speeds[i]
    rp = np.empty((n, 5))
    ysz = np.empty((n, 3))
    for j in range(n):
        rp[j, 0] = A.r_max[j]
        rp[j, 1] = A.deadline[j]
        rp[j, 2] = A.alpha[j]
        rp[j, 3] = A.beta[j]
        rp[j, 4] = A.vanish[j]
        ysz[j, 0] = A.y[j, 0]
        ysz[j, 1] = A.y[j, 1]
        ysz[j, 2] = A.size[j]
    return Model(wait, prob, inv, np.empty((0, 0)), np.empty((0, 0)), rp, ysz, A.need)


@nb.njit(cache=True)
def start_legs(A: TeamArrays, inv: np.ndarray) -> np.ndarray:
    """Travel time of each vehicle from its position to each disk, (M, N)."""
    m, n = A.positions.shape[0], A.y.shape[0]
    out = np.empty((m, n))
    for i in range(m):
        for j in range(n):
            dx = A.positions[i, 0] - A.y[j, 0]
            dy = A.positions[i, 1] - A.y[j, 1]
            out[i, j] = max(math.sqrt(dx * dx + dy * dy) - A.size[j], 0.0) * inv[i]
    return out


@hot
def _helper(arr: np.ndarray, wait: np.ndarray, k: int, j: int, lead: int, m: int, nm: int,
            nd: int) -> bool:
    """Whether member m is among the nd - 1 others ready first for the lead (ties: lower slot)."""
    c = arr[m] - wait[k, j, lead, m]
    rank = 0
    for m2 in range(nm):
        if m2 != lead and m2 != m:
            c2 = arr[m2] - wait[k, j, lead, m2]
            if c2 < c or (c2 == c and m2 < m):
                rank += 1
    return rank < nd - 1


@hot
def seq_value(T: float, model: Model, pos: np.ndarray, k: int, members: np.ndarray, nm: int,
              cur: Cursor, seq: np.ndarray, n: int, skip: np.ndarray,
              first: np.ndarray) -> tuple[float, bool]:
    """Team k visits ``seq[:n]`` in order from state (locs, times): returns (value, counting).

    Member m is at ``pos[members[k, m]]`` if ``cur.locs[m] < 0``, else at y[cur.locs[m]], and is
    available from ``cur.times[m]``; both are updated in place for the members a visit uses (every
    member when the team has at most b_j, else the lead and its b_j - 1 helpers: a spare stays where
    it is, free for a later visit). ``cur.arr`` is a work array of ``nm`` entries. Stops at a -1 or
    at the first capture after T (the flag is then False). Targets with ``skip[j]`` set are passed
    over (the rollout's in-step captures). If ``first`` has entries, ``first[m]`` (-1 on entry) is
    set to the first target member m is used for. The model's ``leg0`` and ``dd`` (when they have
    rows) are lookups of the very same numbers as computed here.

    This is the one implementation of a visit (docs/model.md, *The team-of-b wait model*); it is
    written out in one loop because a call per visit costs more than the visit in numba.
    """
    wait, prob, inv, leg0, dd, rp, ysz, need = model
    locs, times, arr = cur
    record = first.shape[0] > 0
    total = 0.0
    for q in range(n):
        j = seq[q]
        if j < 0:
            break
        if skip[j]:
            continue
        lead = 0
        best = INF
        for m in range(nm):
            i = members[k, m]
            loc = locs[m]
            if loc >= 0:
                if dd.shape[0] > 0:
                    leg = dd[loc, j] * inv[i]
                else:
                    dx = ysz[loc, 0] - ysz[j, 0]
                    dy = ysz[loc, 1] - ysz[j, 1]
                    leg = max(math.sqrt(dx * dx + dy * dy) - ysz[j, 2], 0.0) * inv[i]
            elif leg0.shape[0] > 0:
                leg = leg0[i, j]
            else:
                dx = pos[i, 0] - ysz[j, 0]
                dy = pos[i, 1] - ysz[j, 1]
                leg = max(math.sqrt(dx * dx + dy * dy) - ysz[j, 2], 0.0) * inv[i]
            a = times[m] + leg
            arr[m] = a
            # Members are ascending: a strict < leaves lead ties to the lowest index.
            if a < best:
                best = a
                lead = m
        tau = best
        nd = need[j]
        spares = nm > nd and nm > 1
        if nm == 1 or nm < nd:
            # Too few members: the lead captures on arrival with single p_min (the diagonal).
            p = prob[k, j, lead, lead]
        elif nm == nd:
            # Every member is needed: the lead waits for all of them.
            p = INF
            for m in range(nm):
                if m != lead:
                    c = arr[m] - wait[k, j, lead, m]
                    if c > tau:
                        tau = c
                    if prob[k, j, lead, m] < p:
                        p = prob[k, j, lead, m]
        else:
            # Spare members: the lead waits for the nd - 1 members ready first (ties to the
            # lower slot); the capture's p is the least p_max among them.
            p = INF
            for m in range(nm):
                if m != lead and _helper(arr, wait, k, j, lead, m, nm, nd):
                    c = arr[m] - wait[k, j, lead, m]
                    if c > tau:
                        tau = c
                    if prob[k, j, lead, m] < p:
                        p = prob[k, j, lead, m]
        if tau > T:
            return total, False
        for m in range(nm):
            if spares and m != lead and not _helper(arr, wait, k, j, lead, m, nm, nd):
                continue
            times[m] = max(arr[m], tau)
            locs[m] = j
            if record and first[m] < 0:
                first[m] = j
        # A target gone by the capture (disappears_at) is worth nothing; the route goes on.
        r = 0.0 if tau >= rp[j, 4] else reward_scalar(tau, rp[j, 0], rp[j, 1], rp[j, 2],
                                                      rp[j, 3])
        total += r * p
    return total, True


@hot
def plan_value_kernel(A: TeamArrays, pos: np.ndarray, t0: float, members: np.ndarray,
                      nmem: np.ndarray, routes: np.ndarray, skip: np.ndarray, model: Model,
                      cur: Cursor, first: np.ndarray) -> float:
    """Sum over teams of the route values, every member at ``pos`` available at ``t0``.

    ``cur`` holds work arrays of at least ``members.shape[1]`` entries. ``first`` is (1, 0),
    or (K, width) and -1 on entry: then ``first[k, m]`` is set to the first target member m of
    team k is used for (`seq_value`).
    """
    total = 0.0
    record = first.shape[1] > 0
    for k in range(members.shape[0]):
        nm = nmem[k]
        if nm == 0:
            continue
        cur.times[:nm] = t0
        cur.locs[:nm] = -1
        v, _ok = seq_value(A.mission_time, model, pos, k, members, nm, cur,
                           routes[k], routes.shape[1], skip, first[k if record else 0])
        total += v
    return total


@nb.njit(cache=True)
def member_targets(A: TeamArrays, teams: np.ndarray, routes: np.ndarray) -> np.ndarray:
    """The first target of its team's route each vehicle is used for, -1 if none, (M,).

    Every member of a team of at most b_j goes to each of its targets; in a larger team a spare
    skips the visits it is not needed for and heads for the first one it is (`seq_value`).
    """
    members, nmem = compact_teams(teams)
    model = team_tables(A, members, nmem, routes, False)
    w = members.shape[1]
    first = np.full((members.shape[0], max(w, 1)), -1, dtype=np.int64)
    plan_value_kernel(A, A.positions, A.time, members, nmem, routes,
                      np.zeros(A.y.shape[0], dtype=np.bool_), model, make_cursor(w), first)
    out = np.full(A.positions.shape[0], -1, dtype=np.int64)
    for k in range(members.shape[0]):
        for m in range(nmem[k]):
            out[members[k, m]] = first[k, m]
    return out


# ------------------------------------------------------------------------------------------
# Local search: the plan under search is a `Search`, the scratch arrays a `Work`.
# ------------------------------------------------------------------------------------------


@hot
def _refresh(A: TeamArrays, S: Search, Wk: Work, k: int) -> None:
    """Recompute the prefix states of route k."""
    members, nmem, routes, lens = S.members, S.nmem, S.routes, S.lens
    pre_t, pre_v, pre_ok, pre_l, model = S.pre_t, S.pre_v, S.pre_ok, S.pre_l, S.model
    cur, noskip, none = Wk.cur, Wk.noskip, Wk.none
    times, locs = cur.times, cur.locs
    nm = nmem[k]
    times[:nm] = A.time
    locs[:nm] = -1
    _copy(pre_t[k, 0], 0, times, 0, nm)
    _copy(pre_l[k, 0], 0, locs, 0, nm)
    pre_v[k, 0] = 0.0
    pre_ok[k, 0] = True
    total = 0.0
    ok = True
    for q in range(lens[k]):
        if ok:
            v, ok = seq_value(A.mission_time, model, A.positions, k, members, nm, cur,
                              routes[k, q:], 1, noskip, none)
            total += v
        _copy(pre_t[k, q + 1], 0, times, 0, nm)
        _copy(pre_l[k, q + 1], 0, locs, 0, nm)
        pre_v[k, q + 1] = total
        pre_ok[k, q + 1] = ok


@hot
def _eval_from(A: TeamArrays, S: Search, Wk: Work, k: int, q: int, seq: np.ndarray,
               n: int) -> float:
    """Value of route k changed from position q on: its first q visits, then ``seq[q:n]``."""
    members, nmem, pre_t, pre_v, pre_ok = S.members, S.nmem, S.pre_t, S.pre_v, S.pre_ok
    cur, noskip, none = Wk.cur, Wk.noskip, Wk.none
    Wk.evals[0] += 1
    if not pre_ok[k, q]:
        return pre_v[k, q]
    nm = nmem[k]
    _copy(cur.times, 0, pre_t[k, q], 0, nm)
    _copy(cur.locs, 0, S.pre_l[k, q], 0, nm)
    v, _ok = seq_value(A.mission_time, S.model, A.positions, k, members, nm, cur,
                       seq[q:], n - q, noskip, none)
    return pre_v[k, q] + v


@hot
def _visit_gain(A: TeamArrays, S: Search, Wk: Work, k: int, q: int, x: int) -> float:
    """Value of visiting x right after route k's first q visits: bounds an insertion's gain.

    The visits after x can only lose (they start later; R is non-increasing), up to the
    capture-offset slack (the next leg starts at y[x], not at its disk) and lead-dependent
    p_max; the bound only decides which insertions are evaluated exactly.
    """
    nm = S.nmem[k]
    cur, one = Wk.cur, Wk.one
    _copy(cur.times, 0, S.pre_t[k, q], 0, nm)
    _copy(cur.locs, 0, S.pre_l[k, q], 0, nm)
    one[0] = x
    v, _ok = seq_value(A.mission_time, S.model, A.positions, k, S.members, nm, cur,
                       one, 1, Wk.noskip, Wk.none)
    return v


@hot
def _insertion(A: TeamArrays, S: Search, Wk: Work, k: int, q: int, x: int, base: float,
               best: float) -> float:
    """``base`` + gain of inserting x at position q of route k, or -inf if it cannot beat best."""
    nmem, routes, lens, pre_v, pre_ok = S.nmem, S.routes, S.lens, S.pre_v, S.pre_ok
    if nmem[k] == 0 or q > lens[k] or not pre_ok[k, q]:
        return -INF
    if base + _visit_gain(A, S, Wk, k, q, x) <= best:
        return -INF
    ln = lens[k]
    scratch = Wk.scratch
    _with_insert(routes, k, ln, q, x, scratch)
    return base + _eval_from(A, S, Wk, k, q, scratch, ln + 1) - pre_v[k, ln]


@hot
def _best_insertion(A: TeamArrays, S: Search, Wk: Work, x: int, skip_route: int, base: float,
                    best: float) -> tuple[float, int, int]:
    """Best (gain, route, position) for x over route starts, ends and next to its neighbours."""
    lens, where, at, nbr = S.lens, S.where, S.at, S.nbr
    bk, bq = -1, -1
    for k in range(lens.shape[0]):
        if k == skip_route:
            continue
        for q in (0, lens[k]):
            g = _insertion(A, S, Wk, k, q, x, base, best)
            if g > best:
                best, bk, bq = g, k, q
    for c in range(nbr.shape[1]):
        b = nbr[x, c]
        k = where[b]
        if k < 0 or k == skip_route:
            continue
        for q in (at[b], at[b] + 1):
            g = _insertion(A, S, Wk, k, q, x, base, best)
            if g > best:
                best, bk, bq = g, k, q
    return best, bk, bq


@nb.njit(cache=True)
def target_distances(A: TeamArrays) -> np.ndarray:
    """dd[l, j] = distance from y_l to the disk of j, (N, N)."""
    n = A.y.shape[0]
    dd = np.empty((n, n))
    for a in range(n):
        for j in range(n):
            dx = A.y[a, 0] - A.y[j, 0]
            dy = A.y[a, 1] - A.y[j, 1]
            dd[a, j] = max(math.sqrt(dx * dx + dy * dy) - A.size[j], 0.0)
    return dd


@nb.njit(cache=True)
def nearest_targets(dd: np.ndarray, g: int) -> np.ndarray:
    """nbr[j] = the ``g`` targets b != j with the least ``dd[j, b]``, ties to the lower index.

    The first ``g`` of a stable sort of each row without j, found by keeping a sorted buffer
    in one pass over the row (O(N g) per row, not O(N log N)).
    """
    n = dd.shape[0]
    g = max(g, 0)
    nbr = np.empty((n, g), dtype=np.int64)
    val = np.empty(g)
    for j in range(n):
        c = 0
        for b in range(n):
            if b == j:
                continue
            d = dd[j, b]
            if c == g and (g == 0 or not d < val[g - 1]):
                continue
            # Shift the entries larger than d (strictly: an equal one came first) one up.
            q = c if c < g else g - 1
            while q > 0 and d < val[q - 1]:
                val[q] = val[q - 1]
                nbr[j, q] = nbr[j, q - 1]
                q -= 1
            val[q] = d
            nbr[j, q] = b
            if c < g:
                c += 1
    return nbr


@nb.njit(cache=True)
def _ceiling(A: TeamArrays, leg0: np.ndarray, j: int) -> float:
    """R_j at the earliest instant any vehicle can reach the disk of j (bounds R_j(tau))."""
    t = INF
    for i in range(leg0.shape[0]):
        t = min(t, A.time + leg0[i, j])
    if t > A.mission_time or t >= A.vanish[j]:
        return 0.0
    return reward_at(t, A.r_max[j], A.deadline[j], A.alpha[j], A.beta[j])


@nb.njit(cache=True)
def _ceiling_from(model: Model, A: TeamArrays, j: int) -> float:
    """`_ceiling` from the model's ``leg0``."""
    return _ceiling(A, model.leg0, j)


@nb.njit(cache=True)
def local_search(A: TeamArrays, teams: np.ndarray, warm: np.ndarray, passes: int,
                 tolerance: float, neighbours: int, noise: np.ndarray, ruin: int,
                 threshold: float, live: np.ndarray,
                 distances: np.ndarray) -> tuple[np.ndarray, int, float, int]:
    """Construct from ``warm``, improve, then ruin and recreate (`_iterate`).

    One round per row of ``noise`` (uniforms in [0, 1)); returns (routes, evaluations,
    construction value, rounds that improved the best plan). ``live`` (K,) focuses the search
    on the routes it marks (`Search`; each round then on the routes it ruins), (0,): unfocused.
    ``distances`` is `target_distances` of ``A`` computed once for many calls, or (0, 0).
    """
    n = A.y.shape[0]
    members, nmem = compact_teams(teams)
    kk, w = members.shape
    routes = np.full((kk, n + 1), -1, dtype=np.int64)
    lens = np.zeros(kk, dtype=np.int64)
    where = np.full(n, -1, dtype=np.int64)
    at = np.full(n, -1, dtype=np.int64)
    # Warm routes: present targets, first occurrence only, in their order.
    for k in range(min(kk, warm.shape[0])):
        if nmem[k] == 0:
            continue
        for c in range(warm.shape[1]):
            j = warm[k, c]
            if 0 <= j < n and where[j] < 0:
                routes[k, lens[k]] = j
                where[j] = k
                at[j] = lens[k]
                lens[k] += 1
    base = team_tables(A, members, nmem, routes, True)
    leg0 = start_legs(A, base.inv)
    dd = distances if distances.shape[0] == n and n > 0 else target_distances(A)
    model = Model(base.wait, base.prob, base.inv, leg0, dd, base.rp, base.ysz, base.need)
    nbr = nearest_targets(dd, min(neighbours, n - 1))
    pre_t = np.zeros((kk, n + 2, w))
    pre_v = np.zeros((kk, n + 2))
    pre_ok = np.zeros((kk, n + 2), dtype=np.bool_)
    pre_l = np.full((kk, n + 2, w), -1, dtype=np.int64)
    # focused[0]: passes look at live routes and fresh targets only; focused[1]: each
    # ruin-and-recreate round focuses on the routes it ruins.
    focus = live.shape[0] == kk and kk > 0
    focused = np.array([focus and not live.all(), focus])
    S = Search(members, nmem, routes, lens, pre_t, pre_v, pre_ok, pre_l, model, where, at, nbr,
               live.copy() if focus else np.ones(kk, dtype=np.bool_),
               np.zeros(kk, dtype=np.bool_), np.zeros(n, dtype=np.bool_), focused)
    Wk = Work(cur=make_cursor(w), one=np.empty(1, dtype=np.int64),
              scratch=np.full(n + 1, -1, dtype=np.int64),
              scratch2=np.full(n + 1, -1, dtype=np.int64), noskip=np.zeros(n, dtype=np.bool_),
              evals=np.zeros(1, dtype=np.int64), none=np.empty(0, dtype=np.int64))
    for k in range(kk):
        if nmem[k] > 0:
            _refresh(A, S, Wk, k)
    if nmem.sum() == 0:
        return routes[:, :n], 0, 0.0, 0
    # Candidates for insertion: targets that can still be worth more than `tolerance`, best first.
    ceil = np.empty(n)
    for j in range(n):
        ceil[j] = _ceiling(A, leg0, j)
    order = np.argsort(-ceil, kind="mergesort")
    cand = np.empty(n, dtype=np.int64)
    ncand = 0
    for j in order:
        if ceil[j] > tolerance:
            cand[ncand] = j
            ncand += 1
    _insert_pass(A, S, Wk, _slack(pre_v, lens), cand[:ncand])
    built = 0.0
    for k in range(kk):
        built += pre_v[k, lens[k]]
    _improve(A, S, Wk, cand[:ncand], passes)
    wins = 0
    if noise.shape[0] > 0 and ncand > 0:
        wins = _iterate(A, S, Wk, cand[:ncand], passes, noise, ruin, threshold)
    return routes[:, :n], Wk.evals[0], built, wins


@nb.njit(cache=True)
def _improve(A: TeamArrays, S: Search, Wk: Work, cand: np.ndarray, passes: int) -> None:
    """Improvement passes until one finds nothing or ``passes`` are done."""
    pre_v, lens = S.pre_v, S.lens
    for _ in range(passes):
        if S.focused[1]:
            S.changed[:] = False
        slack = _slack(pre_v, lens)
        improved = _insert_pass(A, S, Wk, slack, cand)
        improved |= _remove_pass(A, S, Wk, slack)
        improved |= _relocate_pass(A, S, Wk, slack)
        improved |= _swap_pass(A, S, Wk, slack)
        improved |= _tails_pass(A, S, Wk, slack)
        improved |= _intra_pass(A, S, Wk, slack)
        _strip_dead(S)
        if not improved:
            break
        if S.focused[1]:
            # Focused: the next pass looks only next to the routes this one changed.
            S.focused[0] = True
            S.live[:] = S.changed


@hot
def _total(pre_v: np.ndarray, lens: np.ndarray) -> float:
    total = 0.0
    for k in range(lens.shape[0]):
        total += pre_v[k, lens[k]]
    return total


@nb.njit(cache=True)
def _restore(A: TeamArrays, S: Search, Wk: Work, saved: np.ndarray, saved_lens: np.ndarray) -> None:
    """Put the routes back to ``saved`` (every route is re-applied, so ``where`` is exact)."""
    nmem = S.nmem
    for k in range(saved_lens.shape[0]):
        if nmem[k] > 0:
            _apply(A, S, Wk, k, saved[k], saved_lens[k])


@nb.njit(cache=True)
def _iterate(A: TeamArrays, S: Search, Wk: Work, cand: np.ndarray, passes: int,
             noise: np.ndarray, ruin: int, threshold: float) -> int:
    """Iterated local search by ruin and recreate (docs/model.md, *The team-of-b wait model*).

    Round r: seed = the routed target picked by ``noise[r, 0]``; remove up to
    ``1 + noise[r, 1] * ruin`` targets as strings (one per route, the routes met in order of
    distance from the seed, each string containing the target met, its length and offset from
    ``noise[r, 2]``); reinsert the removed targets (order from ``noise[r, 3]``: by ceiling, by
    distance from the seed either way, or by ``noise[r, 4:]`` keys) and then the other
    candidates by best insertion; improve. The best plan is kept; the current plan is kept if
    within ``threshold`` (relative) of the best, else reset to the best.
    """
    routes, lens, pre_v, where, at, model = S.routes, S.lens, S.pre_v, S.where, S.at, S.model
    dd = model.dd
    kk, width = routes.shape
    n = where.shape[0]
    best_r = routes.copy()
    best_l = lens.copy()
    best_v = _total(pre_v, lens)
    scratch = Wk.scratch
    touched = np.zeros(kk, dtype=np.bool_)
    removed = np.empty(n, dtype=np.int64)
    order = np.empty(n + cand.shape[0], dtype=np.int64)
    is_removed = np.zeros(n, dtype=np.bool_)
    keys = np.empty(n)
    wins = 0
    for r in range(noise.shape[0]):
        u = noise[r]
        nrouted = 0
        for k in range(kk):
            nrouted += lens[k]
        if nrouted == 0:
            break
        # Seed: the pick-th routed target, routes in order.
        pick = min(int(u[0] * nrouted), nrouted - 1)
        seed = -1
        for k in range(kk):
            if pick < lens[k]:
                seed = routes[k, pick]
                break
            pick -= lens[k]
        want = min(1 + int(u[1] * ruin), nrouted)
        near = np.argsort(dd[seed], kind="mergesort")
        if S.focused[1]:
            # Focused: this round's passes look at the routes it ruins (or changes) only.
            S.focused[0] = True
            S.live[:] = False
        touched[:] = False
        nrem = 0
        for b in near:
            if nrem >= want:
                break
            k = where[b]
            if k < 0 or touched[k]:
                continue
            touched[k] = True
            ln = lens[k]
            ls = min(ln, want - nrem, 1 + int(u[2] * (want - nrem)))
            p0 = min(max(at[b] - int(u[2] * ls), 0), ln - ls)
            for c in range(ls):
                removed[nrem] = routes[k, p0 + c]
                S.fresh[removed[nrem]] = True
                nrem += 1
            _copy(scratch, 0, routes[k], 0, p0)
            _copy(scratch, p0, routes[k], p0 + ls, ln - p0 - ls)
            _apply(A, S, Wk, k, scratch, ln - ls)
        # Recreate: the removed targets first, in the round's order, then every candidate.
        mode = int(u[3] * 4.0)
        for c in range(nrem):
            x = removed[c]
            if mode == 0:
                keys[c] = -_ceiling_from(model, A, x)
            elif mode == 1:
                keys[c] = dd[seed, x]
            elif mode == 2:
                keys[c] = -dd[seed, x]
            else:
                keys[c] = u[4 + (x % (u.shape[0] - 4))] if u.shape[0] > 4 else 0.0
        perm = np.argsort(keys[:nrem], kind="mergesort")
        no = 0
        for c in range(nrem):
            order[no] = removed[perm[c]]
            is_removed[removed[perm[c]]] = True
            no += 1
        for x in cand:
            if not is_removed[x]:
                order[no] = x
                no += 1
        for c in range(nrem):
            is_removed[removed[c]] = False
        _insert_pass(A, S, Wk, _slack(pre_v, lens), order[:no])
        _improve(A, S, Wk, cand, passes)
        for c in range(nrem):
            S.fresh[removed[c]] = False
        v = _total(pre_v, lens)
        if v > best_v + _slack(pre_v, lens):
            best_v = v
            for k in range(kk):
                _copy(best_r[k], 0, routes[k], 0, width)
            best_l[:] = lens
            wins += 1
        elif v < best_v - threshold * abs(best_v):
            _restore(A, S, Wk, best_r, best_l)
    if _total(pre_v, lens) < best_v:
        _restore(A, S, Wk, best_r, best_l)
    return wins


@hot
def _slack(pre_v: np.ndarray, lens: np.ndarray) -> float:
    total = 0.0
    for k in range(lens.shape[0]):
        total += abs(pre_v[k, lens[k]])
    return IMPROVE_RTOL * (1.0 + total)


@hot
def _on(S: Search, k: int) -> bool:
    """Whether the passes look at route k (always, unless the search is focused)."""
    return not S.focused[0] or S.live[k]


@hot
def _look(S: Search, x: int) -> bool:
    """Whether the passes look at moves of target x: fresh, or in or next to a live route."""
    if not S.focused[0] or S.fresh[x]:
        return True
    k = S.where[x]
    if k >= 0 and S.live[k]:
        return True
    for c in range(S.nbr.shape[1]):
        kb = S.where[S.nbr[x, c]]
        if kb >= 0 and S.live[kb]:
            return True
    return False


@hot
def _apply(A: TeamArrays, S: Search, Wk: Work, k: int, seq: np.ndarray, n: int) -> None:
    """Replace route k by ``seq[:n]`` and refresh its prefix states (it becomes live)."""
    routes, lens, where, at = S.routes, S.lens, S.where, S.at
    S.live[k] = True
    S.changed[k] = True
    for q in range(lens[k]):
        if where[routes[k, q]] == k:
            where[routes[k, q]] = -1
    routes[k, :] = -1
    _copy(routes[k], 0, seq, 0, n)
    lens[k] = n
    for q in range(n):
        where[seq[q]] = k
        at[seq[q]] = q
    _refresh(A, S, Wk, k)


@hot
def _with_insert(routes: np.ndarray, k: int, ln: int, q: int, x: int, out: np.ndarray) -> None:
    """Write route k with x inserted at position q into ``out``."""
    _copy(out, 0, routes[k], 0, q)
    out[q] = x
    _copy(out, q + 1, routes[k], q, ln - q)


@hot
def _insert_pass(A: TeamArrays, S: Search, Wk: Work, slack: float, cand: np.ndarray) -> bool:
    """Insert each unrouted candidate at its best position if that gains more than ``slack``."""
    routes, lens, where = S.routes, S.lens, S.where
    scratch = Wk.scratch
    improved = False
    for x in cand:
        if where[x] >= 0 or not _look(S, x):
            continue
        _best, bk, bq = _best_insertion(A, S, Wk, x, -1, 0.0, slack)
        if bk >= 0:
            _with_insert(routes, bk, lens[bk], bq, x, scratch)
            _apply(A, S, Wk, bk, scratch, lens[bk] + 1)
            improved = True
    return improved


@hot
def _remove_pass(A: TeamArrays, S: Search, Wk: Work, slack: float) -> bool:
    """Drop a target when the visits after it gain more than it is worth."""
    routes, lens, pre_v = S.routes, S.lens, S.pre_v
    scratch = Wk.scratch
    improved = False
    for k in range(lens.shape[0]):
        q = 0
        while q < lens[k] and _on(S, k):
            ln = lens[k]
            _copy(scratch, 0, routes[k], 0, q)
            _copy(scratch, q, routes[k], q + 1, ln - q - 1)
            gain = _eval_from(A, S, Wk, k, q, scratch, ln - 1) - pre_v[k, ln]
            if gain > slack:
                _apply(A, S, Wk, k, scratch, ln - 1)
                improved = True
            else:
                q += 1
    return improved


@hot
def _relocate_pass(A: TeamArrays, S: Search, Wk: Work, slack: float) -> bool:
    """Move each routed target to its best position (relocate).

    Candidates: anywhere in its own route; in another route at its start, its end or next to
    one of the target's neighbours.
    """
    routes, lens, pre_v, where, at = S.routes, S.lens, S.pre_v, S.where, S.at
    scratch, without = Wk.scratch, Wk.scratch2
    improved = False
    for x in range(where.shape[0]):
        k1 = where[x]
        if k1 < 0 or not _look(S, x):
            continue
        ln1 = lens[k1]
        q1 = at[x]
        old1 = pre_v[k1, ln1]
        _copy(without, 0, routes[k1], 0, q1)
        _copy(without, q1, routes[k1], q1 + 1, ln1 - q1 - 1)
        removed = _eval_from(A, S, Wk, k1, q1, without, ln1 - 1) - old1
        best, bk, bq = slack, -1, -1
        for q in range(ln1):
            if q == q1:
                continue
            _copy(scratch, 0, without, 0, q)
            scratch[q] = x
            _copy(scratch, q + 1, without, q, ln1 - 1 - q)
            gain = _eval_from(A, S, Wk, k1, min(q, q1), scratch, ln1) - old1
            if gain > best:
                best, bk, bq = gain, k1, q
        best2, bk2, bq2 = _best_insertion(A, S, Wk, x, k1, removed, best)
        if bk2 >= 0:
            best, bk, bq = best2, bk2, bq2
        if bk == k1:
            _copy(scratch, 0, without, 0, bq)
            scratch[bq] = x
            _copy(scratch, bq + 1, without, bq, ln1 - 1 - bq)
            _apply(A, S, Wk, k1, scratch, ln1)
            improved = True
        elif bk >= 0:
            _apply(A, S, Wk, k1, without, ln1 - 1)
            _with_insert(routes, bk, lens[bk], bq, x, scratch)
            _apply(A, S, Wk, bk, scratch, lens[bk] + 1)
            improved = True
    return improved


@hot
def _swap(A: TeamArrays, S: Search, Wk: Work, slack: float, x: int, y: int) -> bool:
    """Exchange the places of routed targets x and y if that gains more than ``slack``."""
    routes, lens, pre_v, where, at = S.routes, S.lens, S.pre_v, S.where, S.at
    s1, s2 = Wk.scratch, Wk.scratch2
    k1, q1, k2, q2 = where[x], at[x], where[y], at[y]
    ln1, ln2 = lens[k1], lens[k2]
    _copy(s1, 0, routes[k1], 0, ln1)
    if k1 == k2:
        s1[q1], s1[q2] = y, x
        gain = _eval_from(A, S, Wk, k1, min(q1, q2), s1, ln1) - pre_v[k1, ln1]
        if gain > slack:
            _apply(A, S, Wk, k1, s1, ln1)
            return True
        return False
    s1[q1] = y
    _copy(s2, 0, routes[k2], 0, ln2)
    s2[q2] = x
    gain = (_eval_from(A, S, Wk, k1, q1, s1, ln1) - pre_v[k1, ln1]
            + _eval_from(A, S, Wk, k2, q2, s2, ln2) - pre_v[k2, ln2])
    if gain > slack:
        _apply(A, S, Wk, k1, s1, ln1)
        _apply(A, S, Wk, k2, s2, ln2)
        return True
    return False


@hot
def _swap_pass(A: TeamArrays, S: Search, Wk: Work, slack: float) -> bool:
    """Swap each routed target with its routed neighbours and within its route.

    First improvement: a swap is applied as soon as it gains more than ``slack``.
    """
    routes, lens, where, nbr = S.routes, S.lens, S.where, S.nbr
    improved = False
    for x in range(where.shape[0]):
        if where[x] < 0 or not _look(S, x):
            continue
        for c in range(nbr.shape[1]):
            y = nbr[x, c]
            if where[y] >= 0 and where[x] >= 0 and _swap(A, S, Wk, slack, x, y):
                improved = True
    for k in range(lens.shape[0]):
        if not _on(S, k):
            continue
        for q1 in range(lens[k]):
            for q2 in range(q1 + 1, lens[k]):
                if _swap(A, S, Wk, slack, routes[k, q1], routes[k, q2]):
                    improved = True
    return improved


@hot
def _tails(A: TeamArrays, S: Search, Wk: Work, slack: float, k1: int, q1: int, k2: int,
           q2: int) -> bool:
    """Exchange tails: k1[:q1] + k2[q2:] and k2[:q2] + k1[q1:], if that gains enough."""
    routes, lens, pre_v = S.routes, S.lens, S.pre_v
    s1, s2 = Wk.scratch, Wk.scratch2
    ln1, ln2 = lens[k1], lens[k2]
    if k1 == k2 or (q1 == ln1 and q2 == ln2):
        return False
    n1 = q1 + ln2 - q2
    n2 = q2 + ln1 - q1
    _copy(s1, 0, routes[k1], 0, q1)
    _copy(s1, q1, routes[k2], q2, ln2 - q2)
    _copy(s2, 0, routes[k2], 0, q2)
    _copy(s2, q2, routes[k1], q1, ln1 - q1)
    gain = (_eval_from(A, S, Wk, k1, q1, s1, n1) - pre_v[k1, ln1]
            + _eval_from(A, S, Wk, k2, q2, s2, n2) - pre_v[k2, ln2])
    if gain > slack:
        _apply(A, S, Wk, k1, s1, n1)
        _apply(A, S, Wk, k2, s2, n2)
        return True
    return False


@hot
def _tails_pass(A: TeamArrays, S: Search, Wk: Work, slack: float) -> bool:
    """Exchange tails (2-opt*) where the new link k1[q1 - 1] -> k2[q2] joins neighbours.

    Also tries exchanging whole routes between teams.
    """
    nmem, routes, lens, where, at, nbr = S.nmem, S.routes, S.lens, S.where, S.at, S.nbr
    kk = lens.shape[0]
    improved = False
    for k1 in range(kk):
        if nmem[k1] == 0:
            continue
        for k2 in range(k1 + 1, kk):
            if nmem[k2] > 0 and (_on(S, k1) or _on(S, k2)) and _tails(
                A, S, Wk, slack, k1, 0, k2, 0
            ):
                improved = True
        q1 = 1
        while q1 <= lens[k1]:
            a = routes[k1, q1 - 1]
            for c in range(nbr.shape[1]):
                b = nbr[a, c]
                k2 = where[b]
                if k2 >= 0 and k2 != k1 and routes[k1, q1 - 1] == a and (
                    _on(S, k1) or _on(S, k2)
                ) and _tails(A, S, Wk, slack, k1, q1, k2, at[b]):
                    improved = True
            q1 += 1
    return improved


@hot
def _intra_pass(A: TeamArrays, S: Search, Wk: Work, slack: float) -> bool:
    """2-opt (reverse a segment) and or-opt (move a segment of 2 or 3, either way round)."""
    routes, lens, pre_v = S.routes, S.lens, S.pre_v
    scratch = Wk.scratch
    improved = False
    for k in range(lens.shape[0]):
        if not _on(S, k):
            continue
        for a in range(lens[k]):
            for b in range(a + 1, lens[k]):
                ln = lens[k]
                _copy(scratch, 0, routes[k], 0, ln)
                for c in range(b - a + 1):
                    scratch[a + c] = routes[k, b - c]
                gain = _eval_from(A, S, Wk, k, a, scratch, ln) - pre_v[k, ln]
                if gain > slack:
                    _apply(A, S, Wk, k, scratch, ln)
                    improved = True
        for seg in (2, 3):
            a = 0
            while a + seg <= lens[k]:
                if _oropt(A, S, Wk, slack, k, a, seg):
                    improved = True
                a += 1
    return improved


@hot
def _oropt(A: TeamArrays, S: Search, Wk: Work, slack: float, k: int, a: int, seg: int) -> bool:
    """Move route k's segment [a, a + seg) to start at c of the rest (first improvement)."""
    routes, lens, pre_v = S.routes, S.lens, S.pre_v
    scratch = Wk.scratch
    ln = lens[k]
    for c in range(ln - seg + 1):
        for rev in (False, True):
            if c == a and not rev:
                continue
            o = 0
            for q in range(ln + 1):
                if o == c:
                    for e in range(seg):
                        scratch[o] = routes[k, a + (seg - 1 - e if rev else e)]
                        o += 1
                if q < ln and not a <= q < a + seg:
                    scratch[o] = routes[k, q]
                    o += 1
            gain = _eval_from(A, S, Wk, k, min(a, c), scratch, ln) - pre_v[k, ln]
            if gain > slack:
                _apply(A, S, Wk, k, scratch, ln)
                return True
    return False


@hot
def _strip_dead(S: Search) -> None:
    """Unroute the targets after a route stops counting (worth 0 there; free to go elsewhere)."""
    routes, lens, pre_ok, where = S.routes, S.lens, S.pre_ok, S.where
    for k in range(lens.shape[0]):
        q = 0
        while q < lens[k] and pre_ok[k, q + 1]:
            q += 1
        for c in range(q, lens[k]):
            where[routes[k, c]] = -1
            routes[k, c] = -1
        lens[k] = q


# ------------------------------------------------------------------------------------------
# Rollout
# ------------------------------------------------------------------------------------------


class Rollout(NamedTuple):
    """What `rollout_rows` reads for one plan and step, gathered once (`rollout_prepare`).

    ``near[i, :nnear[i]]``: the targets vehicle i can possibly enter within the step whatever
    its heading; ``members``, ``nmem``: the teams compacted; ``model``: their route tables.
    """

    near: np.ndarray
    nnear: np.ndarray
    members: np.ndarray
    nmem: np.ndarray
    model: Model


@nb.njit(cache=True)
def rollout_prepare(A: TeamArrays, teams: np.ndarray, routes: np.ndarray,
                    step: float) -> Rollout:
    """The per-plan part of the rollout: reachable targets and team tables (`Rollout`)."""
    m = A.positions.shape[0]
    n = A.y.shape[0]
    near = np.empty((m, n), dtype=np.int64)
    nnear = np.zeros(m, dtype=np.int64)
    for i in range(m):
        reach = A.speeds[i] * step
        for j in range(n):
            dx = A.positions[i, 0] - A.y[j, 0]
            dy = A.positions[i, 1] - A.y[j, 1]
            d = math.sqrt(dx * dx + dy * dy)
            if d <= reach + A.size[j] + 1e-9 * (1.0 + d):
                near[i, nnear[i]] = j
                nnear[i] += 1
    members, nmem = compact_teams(teams)
    model = team_tables(A, members, nmem, routes, False)
    return Rollout(near, nnear, members, nmem, model)


@nb.njit(cache=True)
def rollout_kernel(A: TeamArrays, teams: np.ndarray, routes: np.ndarray, headings: np.ndarray,
                   step: float) -> np.ndarray:
    """In-step captures plus the plan's continuation, for every row of ``headings``."""
    return rollout_rows(A, rollout_prepare(A, teams, routes, step), routes, headings, step)


@nb.njit(cache=True)
def _instep_p(A: TeamArrays, vel: np.ndarray, s: float, j: int, li: int, hdist: np.ndarray,
              htime: np.ndarray) -> float:
    """The capture probability of j entered by vehicle li at s into the step (the simulator's)."""
    m = A.positions.shape[0]
    nd = A.need[j]
    if m == 1 or m < nd:
        return A.single_p_min[j]
    if nd == 2:
        hi = -1
        hbest = INF
        hd = 0.0
        for i in range(m):
            if i == li:
                continue
            dx = A.positions[i, 0] + vel[i, 0] * s - A.y[j, 0]
            dy = A.positions[i, 1] + vel[i, 1] * s - A.y[j, 1]
            d = math.sqrt(dx * dx + dy * dy)
            if d / A.speeds[i] < hbest:
                hbest = d / A.speeds[i]
                hi = i
                hd = d
        return probability_at(hd, pair_value(A.d_star, j, li, hi), pair_value(A.p_max, j, li, hi),
                              pair_value(A.p_min, j, li, hi), pair_value(A.decay, j, li, hi))
    # The simulator's Z_j^b: the nd - 1 others nearest by travel time (stable order); p from
    # the farthest of them (first of equals).
    for i in range(m):
        dx = A.positions[i, 0] + vel[i, 0] * s - A.y[j, 0]
        dy = A.positions[i, 1] + vel[i, 1] * s - A.y[j, 1]
        hdist[i] = math.sqrt(dx * dx + dy * dy)
        htime[i] = INF if i == li else hdist[i] / A.speeds[i]
    order = np.argsort(htime, kind="mergesort")
    hi = order[0]
    for c in range(1, nd - 1):
        if hdist[order[c]] > hdist[hi]:
            hi = order[c]
    return probability_at(hdist[hi], pair_value(A.d_star, j, li, hi),
                          pair_value(A.p_max, j, li, hi), pair_value(A.p_min, j, li, hi),
                          pair_value(A.decay, j, li, hi))


@nb.njit(cache=True)
def _team_changed(members: np.ndarray, nm: int, k: int, row: np.ndarray, ref: np.ndarray,
                  route: np.ndarray, captured: np.ndarray, ref_captured: np.ndarray) -> bool:
    """Whether team k's continuation may differ from the first row's (a heading or a capture)."""
    for m in range(nm):
        i = members[k, m]
        if row[i] != ref[i]:
            return True
    for c in range(route.shape[0]):
        j = route[c]
        if j < 0:
            break
        if captured[j] != ref_captured[j]:
            return True
    return False


@nb.njit(cache=True)
def rollout_rows(A: TeamArrays, R: Rollout, routes: np.ndarray, headings: np.ndarray,
                 step: float) -> np.ndarray:
    """`rollout_kernel` from a `Rollout`.

    A team's continuation depends only on its members' headings and on which targets of its
    route the step captures; rows after the first re-evaluate only the teams where either
    differs from the first row and take the others' values from it (summed in team order as
    `plan_value_kernel` sums them, so every row's value is the same to the last bit).
    """
    m = A.positions.shape[0]
    n = A.y.shape[0]
    near, nnear, members, nmem, model = R
    kk = members.shape[0]
    out = np.zeros(headings.shape[0])
    entry = np.full(n, INF)
    lead = np.full(n, -1, dtype=np.int64)
    captured = np.zeros(n, dtype=np.bool_)
    ref_captured = np.zeros(n, dtype=np.bool_)
    ref_cont = np.zeros(kk)
    touched = np.empty(n, dtype=np.int64)
    vel = np.empty((m, 2))
    reached = np.empty((m, 2))
    cur = make_cursor(members.shape[1])
    none = np.empty(0, dtype=np.int64)
    hdist = np.empty(m)
    htime = np.empty(m)
    t_end = A.time + step
    for b in range(headings.shape[0]):
        for i in range(m):
            vel[i, 0] = A.speeds[i] * math.cos(headings[b, i])
            vel[i, 1] = A.speeds[i] * math.sin(headings[b, i])
            reached[i, 0] = A.positions[i, 0] + vel[i, 0] * step
            reached[i, 1] = A.positions[i, 1] + vel[i, 1] * step
        ntouched = 0
        for i in range(m):
            for c in range(nnear[i]):
                j = near[i, c]
                s = entry_time(A.positions[i, 0], A.positions[i, 1], vel[i, 0], vel[i, 1],
                               A.y[j, 0], A.y[j, 1], A.size[j])
                if s > step:
                    continue
                if lead[j] < 0:
                    touched[ntouched] = j
                    ntouched += 1
                # Vehicles come in index order: a strict < leaves ties to the one listed first.
                if s < entry[j]:
                    entry[j] = s
                    lead[j] = i
        # Headings are held through the step whatever is captured, so each target's capture
        # instant is its earliest entry and the captures do not depend on each other's order.
        instep = 0.0
        for c in range(ntouched):
            j = touched[c]
            s = entry[j]
            te = A.time + s
            captured[j] = True
            if te > A.mission_time:
                continue
            p = _instep_p(A, vel, s, j, lead[j], hdist, htime)
            if te < A.vanish[j]:
                instep += reward_at(te, A.r_max[j], A.deadline[j], A.alpha[j], A.beta[j]) * p
        cont = 0.0
        if t_end <= A.mission_time:
            for k in range(kk):
                nm = nmem[k]
                if nm == 0:
                    continue
                v = ref_cont[k]
                if b == 0 or _team_changed(members, nm, k, headings[b], headings[0], routes[k],
                                           captured, ref_captured):
                    cur.times[:nm] = t_end
                    cur.locs[:nm] = -1
                    v, _ok = seq_value(A.mission_time, model, reached, k, members, nm, cur,
                                       routes[k], routes.shape[1], captured, none)
                if b == 0:
                    ref_cont[k] = v
                cont += v
        out[b] = instep + cont
        for c in range(ntouched):
            j = touched[c]
            entry[j] = INF
            lead[j] = -1
            if b == 0:
                ref_captured[j] = True
            else:
                captured[j] = False
        if b == 0:
            captured[:] = False
    return out
