"""The timing model, compiled: the value of a plan, in full (`evaluate`) or incrementally.

Plan arrays (`policies.offline.plan.Plan`): ``seq`` (M, L) int64, each vehicle's appointments
(target indices) in order, ``slen`` (M,) their counts; ``mem`` (N, B) int64, the members of
target j's capture, lead first, then the helpers, -1 padded, ``nmem`` (N,) their count (0:
target not planned).

Captures are processed in a topological order of the precedence graph (each vehicle's
appointments in order); a cycle (a cross-wait deadlock) makes the plan infeasible (-inf).
For capture j with lead l and helpers h, every member leaves its previous appointment at that
capture's time (or its start point at its join time) and flies straight:

- the lead reaches the disk boundary at ``a_l = t_l + (|x_l - y_j| - s_j)^+ / V_l`` and waits
  just outside the disk;
- a helper is ready at ``c_h = t_h + (|x_h - y_j| - r)^+ / V_h``, ``r = d*_j(l, h) - margin``;
- the capture is at ``tau = max(a_l, max_h c_h, appear_j + APPEAR_EPS)``.

Given tau, a helper goes to the point q of the disk D(y_j, r) it can reach by tau that is
nearest to its next appointment's target (`helper_point`: closed form over the intersection
of two disks), kept at least ``gap`` outside the disks of y_j and of that next target; if
that push makes it late, tau waits for it. After the capture the lead is at its entry point
``y_j + s_j u(x_l - y_j)``, each helper at its q, all free from tau. The capture is worth
``R_j(tau) min_h p_max_j(l, h)`` when ``tau <= T``, ``tau < vanish_j``, every member is
alive (``tau < fail_i``), the team has b_j members and (fixed teams) the pair is allowed;
otherwise 0 (it is still flown). This is what `policies.offline.flight` flies, except for the
detours it makes around other targets' disks.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from crh_opt.model.scalars import reward_scalar

#: A capture is planned at least this long after its target appears.
APPEAR_EPS = 1e-6
NEG_INF = -np.inf


class Cursor(NamedTuple):
    """Where the evaluation of a plan stands (kernel-internal).

    Attributes
    ----------
    x, y, t : numpy.ndarray
        (M,) each vehicle's position and time after its last evaluated appointment.
    ptr : numpy.ndarray
        (M,) int64 each vehicle's next appointment.
    arrived : numpy.ndarray
        (N,) int64 members whose previous appointments are all evaluated, per capture.
    stack : numpy.ndarray
        int64 captures whose members are all ready (evaluable now).
    top : numpy.ndarray
        (1,) int64 stack height.
    """

    x: np.ndarray
    y: np.ndarray
    t: np.ndarray
    ptr: np.ndarray
    arrived: np.ndarray
    stack: np.ndarray
    top: np.ndarray


@njit(cache=True, inline="always")
def hyp(dx, dy):
    """|(dx, dy)|."""
    return math.sqrt(dx * dx + dy * dy)


@njit(cache=True, inline="always")
def reward_at(P, j, t):
    """R_j(t), equation (2)."""
    return reward_scalar(t, P.rmax[j], P.deadline[j], P.alpha[j], P.beta[j])


@njit(cache=True, inline="always")
def slope_at(P, j, t):
    """-dR_j/dt at t (>= 0): the value of one time unit of delay of capture j."""
    if t <= P.deadline[j]:
        return P.rmax[j] * P.alpha[j] / P.deadline[j]
    return P.beta[j] * reward_at(P, j, t)


@njit(cache=True, inline="always")
def allowed(P, lead, h, t):
    """Whether ``lead`` and ``h`` may capture together at t (fixed teams and orphans)."""
    return P.team_of[lead] == P.team_of[h] or t >= P.orphan[lead] or t >= P.orphan[h]


@njit(cache=True, inline="always")
def _proj(nx, ny, cx, cy, r):
    dx, dy = nx - cx, ny - cy
    d = math.sqrt(dx * dx + dy * dy)
    if d <= r:
        return nx, ny
    return cx + r * dx / d, cy + r * dy / d


@njit(cache=True)
def nearest_in_two_disks(c1x, c1y, r1, c2x, c2y, r2, nx, ny):
    """Point of D(c1, r1) ∩ D(c2, r2) nearest to n (the intersection assumed non-empty)."""
    tol = 1e-12 * (1.0 + r1 + r2)
    if hyp(nx - c1x, ny - c1y) <= r1 and hyp(nx - c2x, ny - c2y) <= r2:
        return nx, ny
    best = np.inf
    bx, by = c1x, c1y
    found = False
    px, py = _proj(nx, ny, c1x, c1y, r1)
    if hyp(px - c2x, py - c2y) <= r2 + tol:
        best, bx, by, found = hyp(px - nx, py - ny), px, py, True
    px, py = _proj(nx, ny, c2x, c2y, r2)
    if hyp(px - c1x, py - c1y) <= r1 + tol:
        dd = hyp(px - nx, py - ny)
        if dd < best:
            best, bx, by, found = dd, px, py, True
    if found:
        return bx, by
    # both boundaries: the two intersection points of the circles
    dx, dy = c2x - c1x, c2y - c1y
    d = hyp(dx, dy)
    if d <= 0.0 or d > r1 + r2 or d < abs(r1 - r2):
        # degenerate: the point of D1 nearest c2 (feasible when the intersection is non-empty)
        if d <= 0.0:
            return c1x, c1y
        return c1x + min(r1, d) * dx / d, c1y + min(r1, d) * dy / d
    a = (r1 * r1 - r2 * r2 + d * d) / (2.0 * d)
    h = math.sqrt(max(r1 * r1 - a * a, 0.0))
    mx, my = c1x + a * dx / d, c1y + a * dy / d
    q1x, q1y = mx - h * dy / d, my + h * dx / d
    q2x, q2y = mx + h * dy / d, my - h * dx / d
    if hyp(q1x - nx, q1y - ny) <= hyp(q2x - nx, q2y - ny):
        return q1x, q1y
    return q2x, q2y


@njit(cache=True, inline="always")
def _push_out(qx, qy, cx, cy, rad, fx, fy):
    """Move q radially out of D(c, rad) (direction from c to q, else from c to f)."""
    dx, dy = qx - cx, qy - cy
    d = hyp(dx, dy)
    if d >= rad:
        return qx, qy
    if d < 1e-12:
        dx, dy = fx - cx, fy - cy
        d = hyp(dx, dy)
        if d < 1e-12:
            dx, dy, d = 1.0, 0.0, 1.0
    return cx + rad * dx / d, cy + rad * dy / d


@njit(cache=True)
def helper_point(P, j, r, px, py, budget, nxt):
    """Where a helper coming from (px, py) waits for capture j (module docstring).

    ``r`` is the helper radius d* - margin, ``budget`` the distance it may fly by the capture
    time (at least its distance to D(y_j, r)), ``nxt`` its next appointment's target (-1:
    none). Returns the point q.
    """
    yx, yy = P.y[j, 0], P.y[j, 1]
    if nxt < 0:
        qx, qy = _proj(px, py, yx, yy, r)
    else:
        nx, ny = P.y[nxt, 0], P.y[nxt, 1]
        qx, qy = nearest_in_two_disks(yx, yy, r, px, py, max(budget, 0.0), nx, ny)
        qx, qy = _push_out(qx, qy, nx, ny, P.size[nxt] + P.gap, yx, yy)
    qx, qy = _push_out(qx, qy, yx, yy, P.size[j] + P.gap, px, py)
    return _proj(qx, qy, yx, yy, r)


@njit(cache=True)
def new_cursor(m, n, depth):
    """An empty `Cursor` for M vehicles, N targets and a stack of ``depth``."""
    return Cursor(np.empty(m), np.empty(m), np.empty(m), np.zeros(m, dtype=np.int64),
                  np.zeros(n, dtype=np.int64), np.empty(max(depth, 1), dtype=np.int64),
                  np.zeros(1, dtype=np.int64))


@njit(cache=True, inline="always")
def _ready(plan, cur, i):
    """Count vehicle i in at its next appointment; push that capture once all are in."""
    if cur.ptr[i] < plan.slen[i]:
        j = plan.seq[i, cur.ptr[i]]
        cur.arrived[j] += 1
        if cur.arrived[j] == plan.nmem[j]:
            cur.stack[cur.top[0]] = j
            cur.top[0] += 1


@njit(cache=True)
def timed_capture(P, plan, j, cur, px, py, ready):
    """Time and value of capture j from its members' states in ``cur`` (module docstring).

    Fills, in member order (lead first), ``px``, ``py`` (where each is after the capture) and
    ``ready`` (when each was ready, before waiting). Returns ``(tau, value)``.
    """
    k_n = plan.nmem[j]
    yx, yy = P.y[j, 0], P.y[j, 1]
    s = P.size[j]
    lead = plan.mem[j, 0]
    dx, dy = cur.x[lead] - yx, cur.y[lead] - yy
    dl = math.sqrt(dx * dx + dy * dy)
    ready[0] = cur.t[lead] + max(dl - s, 0.0) / P.vspeed[lead]
    t = max(ready[0], P.appear[j] + APPEAR_EPS)
    for k in range(1, k_n):
        h = plan.mem[j, k]
        r = P.dstar[j, lead, h] - P.margin
        dh = hyp(cur.x[h] - yx, cur.y[h] - yy)
        t = max(t, cur.t[h] + max(dh - r, 0.0) / P.vspeed[h])
    t0 = t
    for k in range(1, k_n):
        h = plan.mem[j, k]
        r = P.dstar[j, lead, h] - P.margin
        nxt = plan.seq[h, cur.ptr[h] + 1] if cur.ptr[h] + 1 < plan.slen[h] else -1
        budget = P.vspeed[h] * (t0 - cur.t[h])
        px[k], py[k] = helper_point(P, j, r, cur.x[h], cur.y[h], budget, nxt)
        ready[k] = cur.t[h] + hyp(px[k] - cur.x[h], py[k] - cur.y[h]) / P.vspeed[h]
        t = max(t, ready[k])
    if dl > s:
        px[0], py[0] = yx + s * dx / dl, yy + s * dy / dl
    else:
        px[0], py[0] = cur.x[lead], cur.y[lead]
    ok = k_n >= P.need[j] and t <= P.mission_time and t < P.vanish[j]
    p = 1.0
    for k in range(k_n):
        i = plan.mem[j, k]
        if not t < P.vfail[i]:
            ok = False
        if k > 0:
            p = min(p, P.pmax[j, lead, i])
            if not allowed(P, lead, i, t):
                ok = False
    return t, (reward_at(P, j, t) * p if ok else 0.0)


@njit(cache=True)
def release(plan, j, t, cur, px, py):
    """Move capture j's members past it (at ``px``, ``py``, free from t); push what is ready."""
    for k in range(plan.nmem[j]):
        i = plan.mem[j, k]
        cur.x[i], cur.y[i], cur.t[i] = px[k], py[k], t
        cur.ptr[i] += 1
        _ready(plan, cur, i)


@njit(cache=True)
def evaluate(P, plan, S):
    """Value of a plan (module docstring); -inf on a deadlock. Fills the schedule ``S``.

    ``S.tau``, ``S.val`` (N,) per target (inf / 0 when not planned), ``S.arr``, ``S.postx``,
    ``S.posty`` (M, L) per appointment (ready time before any wait, position after the
    capture) and ``S.total[0]``, the value returned.
    """
    m, n = plan.seq.shape[0], plan.mem.shape[0]
    S.tau[:] = np.inf
    S.val[:] = 0.0
    cur = new_cursor(m, n, n)
    for i in range(m):
        cur.x[i], cur.y[i], cur.t[i] = P.vpos[i, 0], P.vpos[i, 1], P.vstart[i]
        _ready(plan, cur, i)
    caps = 0
    for j in range(n):
        if plan.nmem[j] > 0:
            caps += 1
    bmax = plan.mem.shape[1]
    px, py, ready = np.empty(bmax), np.empty(bmax), np.empty(bmax)
    done = 0
    total = 0.0
    while cur.top[0] > 0:
        cur.top[0] -= 1
        j = cur.stack[cur.top[0]]
        done += 1
        t, v = timed_capture(P, plan, j, cur, px, py, ready)
        S.tau[j], S.val[j] = t, v
        total += v
        for k in range(plan.nmem[j]):
            i = plan.mem[j, k]
            e = cur.ptr[i]
            S.arr[i, e], S.postx[i, e], S.posty[i, e] = ready[k], px[k], py[k]
        release(plan, j, t, cur, px, py)
    S.total[0] = NEG_INF if done < caps else total
    return S.total[0]


@njit(cache=True)
def _affected(plan, seeds_i, seeds_p, first, dirty):
    """Mark the captures an edit can affect; return them (dirty list) and lower ``first``.

    ``first[i]`` ends as the first appointment of vehicle i to re-evaluate (``slen[i]``: none).
    """
    m, n = plan.seq.shape[0], plan.mem.shape[0]
    dlist = np.empty(n, dtype=np.int64)
    nd = 0
    qi = np.empty(m * 4 + seeds_i.shape[0] + n * plan.mem.shape[1], dtype=np.int64)
    qp = np.empty(qi.shape[0], dtype=np.int64)
    top = 0
    for k in range(seeds_i.shape[0]):
        qi[top], qp[top] = seeds_i[k], max(seeds_p[k], 0)
        top += 1
    while top > 0:
        top -= 1
        i, p = qi[top], qp[top]
        if p >= first[i]:
            continue
        old = first[i]
        first[i] = p
        for q in range(p, old):
            j = plan.seq[i, q]
            if dirty[j]:
                continue
            dirty[j] = True
            dlist[nd] = j
            nd += 1
            for g in range(plan.nmem[j]):
                i2 = plan.mem[j, g]
                if i2 == i:
                    continue
                p2 = -1
                for q2 in range(plan.slen[i2]):
                    if plan.seq[i2, q2] == j:
                        p2 = q2
                        break
                if p2 < first[i2]:
                    qi[top], qp[top] = i2, p2
                    top += 1
    return dlist[:nd]


@njit(cache=True)
def evaluate_delta(P, plan, S, base, seeds_i, seeds_p, removed):
    """Value of an edited plan, re-evaluating only the captures the edit can affect.

    ``S`` holds the evaluation of the plan *before* the edit (value ``base``; only read). The
    edit changed vehicle ``seeds_i[k]``'s sequence from position ``seeds_p[k] + 1`` on (pass
    the position before the first change: a helper's waiting point depends on its next
    appointment) and took the targets ``removed`` out. Every capture reachable from the seeds
    in the precedence graph is re-evaluated in topological order from the unchanged states
    before it; the others keep their values. Equal to `evaluate` of the edited plan (up to
    summation order); -inf on a deadlock.
    """
    m, n = plan.seq.shape[0], plan.mem.shape[0]
    first = plan.slen.copy()
    dirty = np.zeros(n, dtype=np.bool_)
    dlist = _affected(plan, seeds_i, seeds_p, first, dirty)
    total = base
    for x in range(removed.shape[0]):
        total -= S.val[removed[x]]
    for x in range(dlist.shape[0]):
        total -= S.val[dlist[x]]
    cur = new_cursor(m, n, dlist.shape[0])
    for i in range(m):
        cur.ptr[i] = first[i]
        if first[i] >= plan.slen[i]:
            continue
        if first[i] == 0:
            cur.x[i], cur.y[i], cur.t[i] = P.vpos[i, 0], P.vpos[i, 1], P.vstart[i]
        else:
            cur.x[i] = S.postx[i, first[i] - 1]
            cur.y[i] = S.posty[i, first[i] - 1]
            cur.t[i] = S.tau[plan.seq[i, first[i] - 1]]
        _ready(plan, cur, i)
    bmax = plan.mem.shape[1]
    px, py, ready = np.empty(bmax), np.empty(bmax), np.empty(bmax)
    done = 0
    while cur.top[0] > 0:
        cur.top[0] -= 1
        j = cur.stack[cur.top[0]]
        done += 1
        t, v = timed_capture(P, plan, j, cur, px, py, ready)
        total += v
        release(plan, j, t, cur, px, py)
    if done < dlist.shape[0]:
        return NEG_INF
    return total
