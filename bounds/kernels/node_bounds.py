"""Node bounds of the branch and bound, compiled: what a state can still collect, and when it ends.

Derivations
-----------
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
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np

from bounds.kernels.hungarian import hungarian_max
from bounds.kernels.spanning_tree import root_tree_length
from bounds.model import KernelArrays
from crh_opt.kernels import reward_scalar

INF = np.inf


class Scratch(NamedTuple):
    """Work arrays of the node bounds, allocated once per search (`make_scratch`).

    Attributes
    ----------
    f : numpy.ndarray
        Float rows, (12, N + 1 + 2P + M).
    i : numpy.ndarray
        Integer rows, (4, N + 1).
    c : numpy.ndarray
        Assignment weights, (N, N).
    b : numpy.ndarray
        Boolean row, (N + 1,).
    """

    f: np.ndarray
    i: np.ndarray
    c: np.ndarray
    b: np.ndarray


@nb.njit(cache=True)
def make_scratch(arrays: KernelArrays) -> Scratch:
    """Scratch sized for the model.

    Parameters
    ----------
    arrays : KernelArrays
        The model.

    Returns
    -------
    Scratch
        Zeroed work arrays.
    """
    n = arrays.targets.shape[0]
    m = arrays.positions.shape[0]
    npairs = arrays.pairs.shape[0]
    return Scratch(np.zeros((12, n + 1 + 2 * npairs + m)), np.zeros((4, n + 1), np.int64),
                   np.zeros((n, n)), np.zeros(n + 1, np.bool_))


@nb.njit(cache=True)
def _reach(pos: np.ndarray, t: float, j: int, arrays: KernelArrays, dist: np.ndarray
           ) -> tuple[float, float]:
    """Fill ``dist`` with ``d_ij`` for every vehicle i; return ``(r_j, E_j)`` from time ``t``."""
    rmin = INF
    emin = INF
    for i in range(pos.shape[0]):
        dx = pos[i, 0] - arrays.targets[j, 0]
        dy = pos[i, 1] - arrays.targets[j, 1]
        d = math.sqrt(dx * dx + dy * dy)
        dist[i] = d
        if d < rmin:
            rmin = d
        e = t + d / arrays.speeds[i]
        if e < emin:
            emin = e
    return rmin, emin


@nb.njit(cache=True)
def _pair_ceiling(arrays: KernelArrays, j: int, t: float, dist: np.ndarray, tt: float) -> float:
    """Most target j can collect in a visit at ``tau >= tt`` from time ``t``.

    The per-target ceiling of the module docstring with ``tt = -inf``, ``c_jk`` with
    ``tt = T_k``; ``dist`` holds ``d_ij`` for every vehicle i.
    """
    best = 0.0
    for q in range(arrays.pairs.shape[0]):
        a = arrays.pairs[q, 0]
        b = arrays.pairs[q, 1]
        ta = t + dist[a] / arrays.speeds[a]
        tb = t + (dist[b] - arrays.d_star[j, a, b]) / arrays.speeds[b]
        s1 = ta if ta > tb else tb
        if tt > s1:
            s1 = tt
        s0 = ta if ta > tt else tt
        v1 = arrays.p_max[j, a, b] * reward_scalar(s1, arrays.r_max[j], arrays.deadline[j],
                                                   arrays.alpha[j], arrays.beta[j])
        v0 = arrays.p_min[j, a, b] * reward_scalar(s0, arrays.r_max[j], arrays.deadline[j],
                                                   arrays.alpha[j], arrays.beta[j])
        if v1 > best:
            best = v1
        if v0 > best:
            best = v0
    return best


@nb.njit(cache=True)
def remaining_bound(pos: np.ndarray, t: float, visited: np.ndarray, arrays: KernelArrays,
                    use_assignment: int, sc: Scratch) -> float:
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
    arrays : KernelArrays
        The model.
    use_assignment : int
        Use the position (assignment) bound when at least this many targets remain; 0 never.
    sc : Scratch
        Work arrays (`make_scratch`).

    Returns
    -------
    float
        The bound.
    """
    tpos = arrays.targets
    dtt = arrays.target_distances
    n = tpos.shape[0]
    sc_f = sc.f
    idx = sc.i[0]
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
    dist = sc_f[5]
    total_u = 0.0
    for k in range(nr):
        j = idx[k]
        rmin, emin = _reach(pos, t, j, arrays, dist)
        rr[k] = rmin
        ee[k] = emin
        best = _pair_ceiling(arrays, j, t, dist, -INF)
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
    rank = sc.i[1]
    for q in range(nr):
        rank[order[q]] = q
    pref = sc_f[7]
    pref[0] = 0.0
    for q in range(nr):
        pref[q + 1] = pref[q] + nn[order[q]]
    esort = np.sort(ee[:nr])
    tk = sc_f[8]
    w = arrays.pair_speed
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
    mst = root_tree_length(rr, dtt, idx, nr, sc_f[9], sc.b)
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
        _reach(pos, t, j, arrays, dist)
        for kk in range(nr):
            tt = tk[kk]
            if tt <= ee[k]:
                sc.c[k, kk] = uu[k]
            else:
                sc.c[k, kk] = _pair_ceiling(arrays, j, t, dist, tt)
    hv = hungarian_max(sc.c, nr, sc_f[10], sc_f[11], sc.i[2], sc.i[3], sc_f[9], sc.b)
    return hv if hv < total_u else total_u


@nb.njit(cache=True)
def remaining_time(pos: np.ndarray, t: float, visited: np.ndarray, arrays: KernelArrays,
                   sc: Scratch) -> float:
    """Lower bound on the last visit time from the state (module docstring, *Time*).

    Parameters
    ----------
    pos : numpy.ndarray
        Vehicle positions, (M, 2).
    t : float
        Time of the state.
    visited : numpy.ndarray
        True for targets already visited.
    arrays : KernelArrays
        The model.
    sc : Scratch
        Work arrays (`make_scratch`).

    Returns
    -------
    float
        The bound (``t`` when nothing remains).
    """
    tpos = arrays.targets
    n = tpos.shape[0]
    idx = sc.i[0]
    nr = 0
    emax = t
    rr = sc.f[0]
    for j in range(n):
        if visited[j]:
            continue
        rmin, emin = _reach(pos, t, j, arrays, sc.f[5])
        if emin > emax:
            emax = emin
        idx[nr] = j
        rr[nr] = rmin
        nr += 1
    if nr == 0:
        return t
    tree = root_tree_length(rr, arrays.target_distances, idx, nr, sc.f[9], sc.b)
    tm = t + tree / arrays.pair_speed
    return tm if tm > emax else emax
