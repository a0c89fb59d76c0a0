"""Compiled (numba) kernels of the step model: one visit, node bounds, the search, heuristics.

Every kernel takes the model as the arrays of `bounds.model.StepModel.kernel_arrays` and computes
a visit with exactly the arithmetic of `bounds.model.StepModel.visit` (same expressions, same
order), so a sequence the search reports replays to the same value.

The node bounds (derivations)
-----------------------------
A *state* is (vehicle positions ``x_i``, time ``t``, set ``S`` of targets still to visit). Write
``d_ij = |x_i - y_j|``, ``W`` for the sum of the two largest speeds, and ``R_j`` for (2), which is
non-increasing in time.

*Per-target ceiling.* A later visit of j with lead a and helper b happens at some ``tau`` with
``tau >= A = t + d_aj / V_a`` (the lead flies at most at full speed), and the helper is then at
distance at least ``d_bj - V_b (tau - t)`` (it moves at most ``V_b``), which is ``< d*`` only if
``tau > B = t + (d_bj - d*) / V_b``. So the visit collects at most
``max(p_max R_j(max(A, B)), p_min R_j(A))`` (R non-increasing), and the most j can add is
``u_j = max`` of that over the ordered pairs. Hence ``sum_{j in S} u_j`` bounds what the state
can still collect.

*Positions.* The visits of S happen one after another. Let ``T_k`` bound from below the time of
the k-th of them: (i) k distinct targets each need ``tau >= E_j = t + min_i d_ij / V_i``, so
``T_k >= `` the k-th smallest ``E_j``; (ii) by the k-th visit the leads' paths pass through k
targets; contracting the vehicles' current positions into one root node, each vehicle's
polyline (its position, then the targets it led, in order) is no longer than its path, and
together they form a tree spanning the root and those k targets. In every tree each non-root
node's parent edge is at least its nearest-neighbour distance ``nn_j = min(r_j, min_{j' != j}
|y_j - y_j'|)`` (``r_j = min_i d_ij``), and some child of the root costs its ``r_c``; the total
movement is at most ``W (T - t)`` because only the visit's pair moves. So
``T_k >= t + min_c [r_c + (sum of the k - 1 smallest nn_j, j != c)] / W``, and for k = |S| the
exact minimum spanning tree of root + S may replace the sum. If the k-th visit is of j then
``tau >= T_k`` too, so it collects at most ``c_jk = max over pairs of
max(p_max R_j(max(T_k, A, B)), p_min R_j(max(T_k, A)))``. Any sequence assigns each target of S
to one position, so the maximum-weight assignment (Hungarian method, exact) of ``c`` bounds the
remainder; it never exceeds ``sum_j u_j`` (``c_jk <= u_j``).

*Time.* The last visit of S happens no earlier than ``max_j E_j`` nor than ``t + MST(root + S) /
W`` (the same tree argument with all of S).

A node is pruned when its bound is below the incumbent by more than a relative 1e-9 (floating
point slack), so pruning never discards a sequence that beats the incumbent: the pruned search
returns the same optimum as plain enumeration.
"""

from __future__ import annotations

import math
import time

import numba as nb
import numpy as np

INF = np.inf
SLACK = 1e-9


@nb.njit(cache=True)
def now() -> float:
    """Wall clock (``time.perf_counter``), callable from compiled code.

    Returns
    -------
    float
        Seconds.
    """
    with nb.objmode(t="float64"):
        t = time.perf_counter()
    return t


@nb.njit(cache=True)
def reward_at(t: float, r: float, dl: float, al: float, be: float) -> float:
    """R(t) of (2) for one target, the same arithmetic as `crh_opt.reward.reward`.

    Parameters
    ----------
    t : float
        Time.
    r : float
        R_max.
    dl : float
        Deadline D.
    al : float
        alpha.
    be : float
        beta.

    Returns
    -------
    float
        The reward.
    """
    if t <= dl:
        return r * (1.0 - al * t / dl)
    return r * (1.0 - al) * math.exp(-be * (t - dl))


@nb.njit(cache=True)
def apply_visit(src, dst, t, j, a, b, tpos, speeds, r, dl, al, be, dstar, pmax, pmin):
    """One visit of the step model: writes the new positions to ``dst``.

    Parameters
    ----------
    src : numpy.ndarray
        Positions before the visit, (M, 2).
    dst : numpy.ndarray
        Output positions after it, (M, 2).
    t : float
        Start time of the visit.
    j : int
        Target.
    a : int
        Lead.
    b : int
        Helper.
    tpos, speeds, r, dl, al, be, dstar, pmax, pmin : numpy.ndarray
        Model arrays.

    Returns
    -------
    tuple
        (tau, collected reward, helper distance at tau).
    """
    m = src.shape[0]
    for i in range(m):
        dst[i, 0] = src[i, 0]
        dst[i, 1] = src[i, 1]
    yx = tpos[j, 0]
    yy = tpos[j, 1]
    dx = src[a, 0] - yx
    dy = src[a, 1] - yy
    da = math.sqrt(dx * dx + dy * dy)
    flight = da / speeds[a]
    tau = t + flight
    travel = speeds[b] * flight
    dx = src[b, 0] - yx
    dy = src[b, 1] - yy
    db = math.sqrt(dx * dx + dy * dy)
    if db > travel:
        h = db - travel
        f = travel / db
        dst[b, 0] = src[b, 0] + (yx - src[b, 0]) * f
        dst[b, 1] = src[b, 1] + (yy - src[b, 1]) * f
    else:
        h = 0.0
        dst[b, 0] = yx
        dst[b, 1] = yy
    dst[a, 0] = yx
    dst[a, 1] = yy
    p = pmax[j, a, b] if h < dstar[j, a, b] else pmin[j, a, b]
    return tau, reward_at(tau, r[j], dl[j], al[j], be[j]) * p, h


@nb.njit(cache=True)
def hungarian_max(c, n, u, v, p, way, minv, used):
    """Maximum-weight perfect assignment of the n x n block of ``c`` (Hungarian method).

    Parameters
    ----------
    c : numpy.ndarray
        Weights, at least (n, n); rows are assigned to columns.
    n : int
        Size of the block used.
    u, v, minv : numpy.ndarray
        Float scratch, length >= n + 1.
    p, way : numpy.ndarray
        Integer scratch, length >= n + 1.
    used : numpy.ndarray
        Boolean scratch, length >= n + 1.

    Returns
    -------
    float
        The maximum total weight.
    """
    for i in range(n + 1):
        u[i] = 0.0
        v[i] = 0.0
        p[i] = 0
        way[i] = 0
    for i in range(1, n + 1):
        p[0] = i
        j0 = 0
        for jj in range(n + 1):
            minv[jj] = INF
            used[jj] = False
        while True:
            used[j0] = True
            i0 = p[j0]
            delta = INF
            j1 = 0
            for jj in range(1, n + 1):
                if not used[jj]:
                    cur = -c[i0 - 1, jj - 1] - u[i0] - v[jj]
                    if cur < minv[jj]:
                        minv[jj] = cur
                        way[jj] = j0
                    if minv[jj] < delta:
                        delta = minv[jj]
                        j1 = jj
            for jj in range(n + 1):
                if used[jj]:
                    u[p[jj]] += delta
                    v[jj] -= delta
                else:
                    minv[jj] -= delta
            j0 = j1
            if p[j0] == 0:
                break
        while True:
            j1 = way[j0]
            p[j0] = p[j1]
            j0 = j1
            if j0 == 0:
                break
    total = 0.0
    for jj in range(1, n + 1):
        total += c[p[jj] - 1, jj - 1]
    return total


@nb.njit(cache=True)
def _mst_root(rdist, dtt, idx, nr, key, done):
    """Prim's MST over the root (distances ``rdist``) and targets ``idx[:nr]``."""
    for k in range(nr):
        key[k] = rdist[k]
        done[k] = False
    total = 0.0
    for _ in range(nr):
        best = INF
        kb = -1
        for k in range(nr):
            if not done[k] and key[k] < best:
                best = key[k]
                kb = k
        done[kb] = True
        total += best
        jb = idx[kb]
        for k in range(nr):
            if not done[k]:
                d = dtt[jb, idx[k]]
                if d < key[k]:
                    key[k] = d
    return total


@nb.njit(cache=True)
def remaining_bound(pos, t, visited, tpos, speeds, r, dl, al, be, dstar, pmax, pmin, pairs,
                    dtt, w, use_assignment, sc_f, sc_i, sc_c, sc_b):
    """Upper bound on what the state (pos, t, unvisited targets) can still collect.

    See the module docstring for the derivation.

    Parameters
    ----------
    pos : numpy.ndarray
        Vehicle positions, (M, 2).
    t : float
        Time of the state.
    visited : numpy.ndarray
        True for targets already visited, (N,).
    tpos, speeds, r, dl, al, be, dstar, pmax, pmin, pairs : numpy.ndarray
        Model arrays.
    dtt : numpy.ndarray
        Target-to-target distances, (N, N).
    w : float
        Sum of the two largest speeds.
    use_assignment : int
        Use the position (assignment) bound when at least this many targets remain; 0 never.
    sc_f, sc_i, sc_c, sc_b : numpy.ndarray
        Scratch (float (12, N + 1 + 2P), int (4, N + 1), float (N, N), bool (N + 1,)).

    Returns
    -------
    float
        The bound.
    """
    n = tpos.shape[0]
    m = pos.shape[0]
    npairs = pairs.shape[0]
    idx = sc_i[0]
    nr = 0
    for j in range(n):
        if not visited[j]:
            idx[nr] = j
            nr += 1
    if nr == 0:
        return 0.0
    rr = sc_f[0]      # r_j: nearest vehicle distance
    ee = sc_f[1]      # E_j
    uu = sc_f[2]      # per-target ceiling u_j
    total_u = 0.0
    for k in range(nr):
        j = idx[k]
        rmin = INF
        emin = INF
        for i in range(m):
            dx = pos[i, 0] - tpos[j, 0]
            dy = pos[i, 1] - tpos[j, 1]
            d = math.sqrt(dx * dx + dy * dy)
            sc_f[5, i] = d
            if d < rmin:
                rmin = d
            e = t + d / speeds[i]
            if e < emin:
                emin = e
        rr[k] = rmin
        ee[k] = emin
        best = 0.0
        for q in range(npairs):
            a = pairs[q, 0]
            b = pairs[q, 1]
            ta = t + sc_f[5, a] / speeds[a]
            tb = t + (sc_f[5, b] - dstar[j, a, b]) / speeds[b]
            s1 = ta if ta > tb else tb
            v1 = pmax[j, a, b] * reward_at(s1, r[j], dl[j], al[j], be[j])
            v0 = pmin[j, a, b] * reward_at(ta, r[j], dl[j], al[j], be[j])
            if v1 > best:
                best = v1
            if v0 > best:
                best = v0
        uu[k] = best
        total_u += best
    if use_assignment == 0 or nr < use_assignment or nr < 2:
        return total_u
    # Position lower bounds T_k (module docstring).
    nn = sc_f[6]
    for k in range(nr):
        j = idx[k]
        v = rr[k]
        for k2 in range(nr):
            if k2 != k:
                d = dtt[j, idx[k2]]
                if d < v:
                    v = d
        nn[k] = v
    order = np.argsort(nn[:nr])
    rank = sc_i[1]
    for q in range(nr):
        rank[order[q]] = q
    pref = sc_f[7]
    pref[0] = 0.0
    for q in range(nr):
        pref[q + 1] = pref[q] + nn[order[q]]
    esort = np.sort(ee[:nr])
    tk = sc_f[8]
    for k in range(1, nr + 1):
        smin = INF
        for c in range(nr):
            if rank[c] < k - 1:
                s = rr[c] + pref[k] - nn[c]
            else:
                s = rr[c] + pref[k - 1]
            if s < smin:
                smin = s
        tk[k - 1] = t + smin / w
    mst = _mst_root(rr, dtt, idx, nr, sc_f[9], sc_b)
    tm = t + mst / w
    if tm > tk[nr - 1]:
        tk[nr - 1] = tm
    for k in range(nr):
        if esort[k] > tk[k]:
            tk[k] = esort[k]
        if k > 0 and tk[k - 1] > tk[k]:
            tk[k] = tk[k - 1]
    # Weights c_jk.
    for k in range(nr):
        j = idx[k]
        for i in range(m):
            dx = pos[i, 0] - tpos[j, 0]
            dy = pos[i, 1] - tpos[j, 1]
            sc_f[5, i] = math.sqrt(dx * dx + dy * dy)
        for kk in range(nr):
            tt = tk[kk]
            if tt <= ee[k]:
                sc_c[k, kk] = uu[k]
                continue
            best = 0.0
            for q in range(npairs):
                a = pairs[q, 0]
                b = pairs[q, 1]
                ta = t + sc_f[5, a] / speeds[a]
                tb = t + (sc_f[5, b] - dstar[j, a, b]) / speeds[b]
                s1 = ta if ta > tb else tb
                if tt > s1:
                    s1 = tt
                s0 = ta if ta > tt else tt
                v1 = pmax[j, a, b] * reward_at(s1, r[j], dl[j], al[j], be[j])
                v0 = pmin[j, a, b] * reward_at(s0, r[j], dl[j], al[j], be[j])
                if v1 > best:
                    best = v1
                if v0 > best:
                    best = v0
            sc_c[k, kk] = best
    hv = hungarian_max(sc_c, nr, sc_f[10], sc_f[11], sc_i[2], sc_i[3], sc_f[9], sc_b)
    return hv if hv < total_u else total_u


@nb.njit(cache=True)
def remaining_time(pos, t, visited, tpos, speeds, dtt, w, sc_f, sc_i, sc_b):
    """Lower bound on the last visit time from the state (module docstring, *Time*).

    Parameters
    ----------
    pos : numpy.ndarray
        Vehicle positions, (M, 2).
    t : float
        Time of the state.
    visited : numpy.ndarray
        True for targets already visited.
    tpos, speeds : numpy.ndarray
        Model arrays.
    dtt : numpy.ndarray
        Target-to-target distances.
    w : float
        Sum of the two largest speeds.
    sc_f, sc_i, sc_b : numpy.ndarray
        Scratch as in `remaining_bound`.

    Returns
    -------
    float
        The bound (``t`` when nothing remains).
    """
    n = tpos.shape[0]
    m = pos.shape[0]
    idx = sc_i[0]
    nr = 0
    emax = t
    rr = sc_f[0]
    for j in range(n):
        if visited[j]:
            continue
        rmin = INF
        emin = INF
        for i in range(m):
            dx = pos[i, 0] - tpos[j, 0]
            dy = pos[i, 1] - tpos[j, 1]
            d = math.sqrt(dx * dx + dy * dy)
            if d < rmin:
                rmin = d
            e = t + d / speeds[i]
            if e < emin:
                emin = e
        if emin > emax:
            emax = emin
        idx[nr] = j
        rr[nr] = rmin
        nr += 1
    if nr == 0:
        return t
    tm = t + _mst_root(rr, dtt, idx, nr, sc_f[9], sc_b) / w
    return tm if tm > emax else emax


@nb.njit(cache=True)
def _expand(depth, pos, tim, acc, visited, ck, cj, cp, order, cn, ci, tmp,
            vpos, speeds, tpos, r, dl, al, be, dstar, pmax, pmin, pairs, dtt, w,
            mode, prune, use_assignment, sc_f, sc_i, sc_c, sc_b):
    """Generate, score and order the children of the node at ``depth``; returns leaves scored."""
    n = tpos.shape[0]
    npairs = pairs.shape[0]
    cnt = 0
    leaves = 0
    last = depth == n - 1
    for j in range(n):
        if visited[j]:
            continue
        for q in range(npairs):
            a = pairs[q, 0]
            b = pairs[q, 1]
            tau, val, _h = apply_visit(pos[depth], tmp, tim[depth], j, a, b, tpos, speeds,
                                       r, dl, al, be, dstar, pmax, pmin)
            if mode == 0:
                key = acc[depth] + val
            else:
                key = -tau
            if last:
                leaves += 1
            elif prune:
                visited[j] = True
                if mode == 0:
                    key += remaining_bound(tmp, tau, visited, tpos, speeds, r, dl, al, be,
                                           dstar, pmax, pmin, pairs, dtt, w, use_assignment,
                                           sc_f, sc_i, sc_c, sc_b)
                else:
                    key = -remaining_time(tmp, tau, visited, tpos, speeds, dtt, w, sc_f, sc_i,
                                          sc_b)
                visited[j] = False
            ck[depth, cnt] = key
            cj[depth, cnt] = j
            cp[depth, cnt] = q
            cnt += 1
    cn[depth] = cnt
    ci[depth] = 0
    if prune:
        # Most promising first: finds good incumbents early and lets a failed child end the
        # loop (the rest are no better).
        o = np.argsort(-ck[depth, :cnt], kind="mergesort")
        for k in range(cnt):
            order[depth, k] = o[k]
    else:
        for k in range(cnt):
            order[depth, k] = k
    return leaves


@nb.njit(cache=True)
def target_distances(tpos):
    """Pairwise distances between target points, (N, N).

    Parameters
    ----------
    tpos : numpy.ndarray
        Target points, (N, 2).

    Returns
    -------
    numpy.ndarray
        Distances.
    """
    n = tpos.shape[0]
    out = np.zeros((n, n))
    for i in range(n):
        for k in range(n):
            dx = tpos[i, 0] - tpos[k, 0]
            dy = tpos[i, 1] - tpos[k, 1]
            out[i, k] = math.sqrt(dx * dx + dy * dy)
    return out


@nb.njit(cache=True)
def pair_speed(speeds):
    """Sum of the two largest speeds.

    Parameters
    ----------
    speeds : numpy.ndarray
        Speeds (at least two).

    Returns
    -------
    float
        W.
    """
    s = np.sort(speeds)
    return s[-1] + s[-2]


@nb.njit(cache=True)
def search(vpos, speeds, t0, tpos, r, dl, al, be, dstar, pmax, pmin, pairs,
           mode, prune, use_assignment, best0, seq0, deadline, check_every):
    """Depth-first search over every sequence of the step model, optionally branch and bound.

    Parameters
    ----------
    vpos, speeds : numpy.ndarray
        Vehicle positions (M, 2) and speeds (M,).
    t0 : float
        Start time.
    tpos, r, dl, al, be, dstar, pmax, pmin, pairs : numpy.ndarray
        Model arrays (N >= 1 targets).
    mode : int
        0: maximise the total reward; 1: minimise the last visit's time.
    prune : bool
        Prune with the node bounds (module docstring); False is plain enumeration.
    use_assignment : int
        Use the assignment position bound at nodes with at least this many targets left (0:
        never; only the per-target ceilings).
    best0 : float
        Incumbent key (reward, or minus the time in mode 1); ``-inf`` for none.
    seq0 : numpy.ndarray
        Incumbent sequence, (N, 2) rows (target, pair index).
    deadline : float
        ``time.perf_counter()`` value at which to stop (``inf``: never).
    check_every : int
        Nodes between clock checks.

    Returns
    -------
    tuple
        (best key, best sequence (N, 2), sequences scored, nodes generated, status) with
        status 0 when the search finished and 1 when it stopped at the deadline.
    """
    n = tpos.shape[0]
    m = vpos.shape[0]
    npairs = pairs.shape[0]
    w = pair_speed(speeds)
    dtt = target_distances(tpos)
    width = n * npairs
    pos = np.empty((n + 1, m, 2))
    pos[0] = vpos
    tim = np.empty(n + 1)
    tim[0] = t0
    acc = np.zeros(n + 1)
    visited = np.zeros(n, np.bool_)
    ck = np.empty((n, width))
    cj = np.empty((n, width), np.int64)
    cp = np.empty((n, width), np.int64)
    order = np.empty((n, width), np.int64)
    cn = np.zeros(n, np.int64)
    ci = np.zeros(n, np.int64)
    path = np.zeros((n, 2), np.int64)
    tmp = np.empty((m, 2))
    sc_f = np.zeros((12, n + 1 + 2 * npairs + m))
    sc_i = np.zeros((4, n + 1), np.int64)
    sc_c = np.zeros((n, n))
    sc_b = np.zeros(n + 1, np.bool_)
    best = best0
    best_seq = seq0.copy()
    leaves = _expand(0, pos, tim, acc, visited, ck, cj, cp, order, cn, ci, tmp, vpos, speeds,
                     tpos, r, dl, al, be, dstar, pmax, pmin, pairs, dtt, w, mode, prune,
                     use_assignment, sc_f, sc_i, sc_c, sc_b)
    nodes = cn[0]
    status = 0
    since = 0
    depth = 0
    while depth >= 0:
        if ci[depth] >= cn[depth]:
            depth -= 1
            if depth >= 0:
                visited[path[depth, 0]] = False
            continue
        c = order[depth, ci[depth]]
        ci[depth] += 1
        key = ck[depth, c]
        if prune and math.isfinite(best) and key < best - SLACK * (1.0 + abs(best)):
            ci[depth] = cn[depth]
            continue
        j = cj[depth, c]
        q = cp[depth, c]
        path[depth, 0] = j
        path[depth, 1] = q
        if depth == n - 1:
            if key > best:
                best = key
                for k in range(n):
                    best_seq[k, 0] = path[k, 0]
                    best_seq[k, 1] = path[k, 1]
            continue
        tau, val, _h = apply_visit(pos[depth], pos[depth + 1], tim[depth], j, pairs[q, 0],
                                   pairs[q, 1], tpos, speeds, r, dl, al, be, dstar, pmax, pmin)
        tim[depth + 1] = tau
        acc[depth + 1] = acc[depth] + val
        visited[j] = True
        depth += 1
        leaves += _expand(depth, pos, tim, acc, visited, ck, cj, cp, order, cn, ci, tmp, vpos,
                          speeds, tpos, r, dl, al, be, dstar, pmax, pmin, pairs, dtt, w, mode,
                          prune, use_assignment, sc_f, sc_i, sc_c, sc_b)
        nodes += cn[depth]
        since += 1
        if since >= check_every:
            since = 0
            if now() > deadline:
                status = 1
                break
    return best, best_seq, leaves, nodes, status


@nb.njit(cache=True)
def greedy(vpos, speeds, t0, tpos, r, dl, al, be, dstar, pmax, pmin, pairs, rule):
    """A greedy sequence: at each step the (target, pair) best by ``rule``.

    Parameters
    ----------
    vpos, speeds : numpy.ndarray
        Vehicle positions and speeds.
    t0 : float
        Start time.
    tpos, r, dl, al, be, dstar, pmax, pmin, pairs : numpy.ndarray
        Model arrays.
    rule : int
        0: largest reward now (ties: earliest); 1: earliest capture (ties: largest reward);
        2: largest reward per unit of time spent.

    Returns
    -------
    numpy.ndarray
        The sequence, (N, 2) rows (target, pair index).
    """
    n = tpos.shape[0]
    m = vpos.shape[0]
    npairs = pairs.shape[0]
    pos = vpos.copy()
    tmp = np.empty((m, 2))
    visited = np.zeros(n, np.bool_)
    seq = np.zeros((n, 2), np.int64)
    t = t0
    for step in range(n):
        bj = -1
        bq = -1
        bk1 = -INF
        bk2 = -INF
        for j in range(n):
            if visited[j]:
                continue
            for q in range(npairs):
                tau, val, _h = apply_visit(pos, tmp, t, j, pairs[q, 0], pairs[q, 1], tpos,
                                           speeds, r, dl, al, be, dstar, pmax, pmin)
                if rule == 0:
                    k1 = val
                    k2 = -tau
                elif rule == 1:
                    k1 = -tau
                    k2 = val
                else:
                    k1 = val / (tau - t + 1e-9)
                    k2 = -tau
                if k1 > bk1 or (k1 == bk1 and k2 > bk2):
                    bk1 = k1
                    bk2 = k2
                    bj = j
                    bq = q
        t, _val, _h = apply_visit(pos, tmp, t, bj, pairs[bq, 0], pairs[bq, 1], tpos, speeds,
                                  r, dl, al, be, dstar, pmax, pmin)
        pos[:, :] = tmp
        visited[bj] = True
        seq[step, 0] = bj
        seq[step, 1] = bq
    return seq


@nb.njit(cache=True)
def sequence_value(vpos, speeds, t0, tpos, r, dl, al, be, dstar, pmax, pmin, pairs, seq):
    """Total reward and last visit time of a sequence (rows (target, pair index)).

    Parameters
    ----------
    vpos, speeds : numpy.ndarray
        Vehicle positions and speeds.
    t0 : float
        Start time.
    tpos, r, dl, al, be, dstar, pmax, pmin, pairs : numpy.ndarray
        Model arrays.
    seq : numpy.ndarray
        The sequence, (K, 2).

    Returns
    -------
    tuple
        (total reward, time of the last visit).
    """
    m = vpos.shape[0]
    pos = vpos.copy()
    tmp = np.empty((m, 2))
    t = t0
    total = 0.0
    for k in range(seq.shape[0]):
        q = seq[k, 1]
        t, val, _h = apply_visit(pos, tmp, t, seq[k, 0], pairs[q, 0], pairs[q, 1], tpos,
                                 speeds, r, dl, al, be, dstar, pmax, pmin)
        pos[:, :] = tmp
        total += val
    return total, t


@nb.njit(cache=True)
def _order_from(st_pos, st_t, st_v, start, order, seq, speeds, tpos, r, dl, al, be, dstar,
                pmax, pmin, pairs, tmp, tmp2):
    """Score ``order`` from position ``start`` on (state ``start`` given), each visit's pair
    chosen greedily (largest reward now, ties earliest); fills states start+1.. and ``seq``."""
    n = order.shape[0]
    npairs = pairs.shape[0]
    for k in range(start, n):
        j = order[k]
        bv = -INF
        bt = INF
        bq = 0
        for q in range(npairs):
            tau, val, _h = apply_visit(st_pos[k], tmp, st_t[k], j, pairs[q, 0], pairs[q, 1],
                                       tpos, speeds, r, dl, al, be, dstar, pmax, pmin)
            if val > bv or (val == bv and tau < bt):
                bv = val
                bt = tau
                bq = q
                tmp2[:, :] = tmp
        seq[k, 0] = j
        seq[k, 1] = bq
        st_pos[k + 1] = tmp2
        st_t[k + 1] = bt
        st_v[k + 1] = st_v[k] + bv
    return st_v[n]


@nb.njit(cache=True)
def improve(vpos, speeds, t0, tpos, r, dl, al, be, dstar, pmax, pmin, pairs, seq, deadline):
    """Local search from ``seq``: move one target to another position while that helps.

    The pairs are re-chosen greedily (largest reward now, ties earliest) from the first changed
    position on; if the greedy pairs make the starting order worse, the start is returned.

    Parameters
    ----------
    vpos, speeds : numpy.ndarray
        Vehicle positions and speeds.
    t0 : float
        Start time.
    tpos, r, dl, al, be, dstar, pmax, pmin, pairs : numpy.ndarray
        Model arrays.
    seq : numpy.ndarray
        Starting sequence, (N, 2).
    deadline : float
        ``time.perf_counter()`` value at which to stop.

    Returns
    -------
    tuple
        (improved sequence (N, 2), its value, relocation moves tried, stopped at deadline).
    """
    n = tpos.shape[0]
    m = vpos.shape[0]
    start_val, _t = sequence_value(vpos, speeds, t0, tpos, r, dl, al, be, dstar, pmax, pmin,
                                   pairs, seq)
    order = seq[:, 0].copy()
    trial = order.copy()
    base_seq = np.zeros((n, 2), np.int64)
    work_seq = np.zeros((n, 2), np.int64)
    # States (positions, time, reward so far) before each position: for the accepted order
    # (base) and for the move being tried (work, which copies the unchanged prefix state).
    b_pos = np.empty((n + 1, m, 2))
    b_t = np.empty(n + 1)
    b_v = np.zeros(n + 1)
    w_pos = np.empty((n + 1, m, 2))
    w_t = np.empty(n + 1)
    w_v = np.zeros(n + 1)
    b_pos[0] = vpos
    b_t[0] = t0
    tmp = np.empty((m, 2))
    tmp2 = np.empty((m, 2))
    best = _order_from(b_pos, b_t, b_v, 0, order, base_seq, speeds, tpos, r, dl, al, be, dstar,
                       pmax, pmin, pairs, tmp, tmp2)
    tried = 0
    stopped = False
    improved = True
    while improved and not stopped:
        improved = False
        for i in range(n):
            for k in range(n):
                if k == i:
                    continue
                lo = i if i < k else k
                for x in range(n):
                    trial[x] = order[x]
                if i < k:
                    for x in range(i, k):
                        trial[x] = order[x + 1]
                else:
                    for x in range(k + 1, i + 1):
                        trial[x] = order[x - 1]
                trial[k] = order[i]
                w_pos[lo] = b_pos[lo]
                w_t[lo] = b_t[lo]
                w_v[lo] = b_v[lo]
                for x in range(lo):
                    work_seq[x, 0] = base_seq[x, 0]
                    work_seq[x, 1] = base_seq[x, 1]
                v = _order_from(w_pos, w_t, w_v, lo, trial, work_seq, speeds, tpos, r, dl, al,
                                be, dstar, pmax, pmin, pairs, tmp, tmp2)
                tried += 1
                if v > best + 1e-12 * (1.0 + abs(best)):
                    best = v
                    for x in range(n):
                        order[x] = trial[x]
                        base_seq[x, 0] = work_seq[x, 0]
                        base_seq[x, 1] = work_seq[x, 1]
                    for x in range(lo, n + 1):
                        b_pos[x] = w_pos[x]
                        b_t[x] = w_t[x]
                        b_v[x] = w_v[x]
                    improved = True
                if tried % 64 == 0 and now() > deadline:
                    stopped = True
                    break
            if stopped:
                break
    if best < start_val:
        return seq.copy(), start_val, tried, stopped
    return base_seq, best, tried, stopped


_WARM = [False]


def warm_up() -> float:
    """Compile (or load from the cache) every kernel on a tiny model, once per process.

    Timed results exclude this one-off cost; methods report it as ``info["jit_s"]``.

    Returns
    -------
    float
        Seconds spent (0 after the first call).
    """
    if _WARM[0]:
        return 0.0
    started = time.perf_counter()
    vpos = np.array([[0.0, 0.0], [1.0, 0.0]])
    speeds = np.ones(2)
    tpos = np.array([[3.0, 0.0], [0.0, 4.0], [2.0, 2.0]])
    ones = np.ones(3)
    cap = np.full((3, 2, 2), 2.0)
    pmax = np.ones((3, 2, 2))
    pmin = np.zeros((3, 2, 2))
    pairs = np.array([[0, 1], [1, 0]], dtype=np.int64)
    arrays = (vpos, speeds, 0.0, tpos, 50.0 * ones, 30.0 * ones, 0.5 * ones, 0.1 * ones, cap,
              pmax, pmin, pairs)
    seq = greedy(*arrays, 0)
    sequence_value(*arrays, seq)
    improve(*arrays, seq, time.perf_counter() + 1.0)
    for mode in (0, 1):
        search(*arrays, mode, True, 2, -np.inf, seq, np.inf, 256)
        search(*arrays, mode, False, 0, -np.inf, seq, np.inf, 256)
    _WARM[0] = True
    return time.perf_counter() - started
