"""Node bounds of the branch and bound, compiled: what a state can still collect, and when it ends.

A *state* is (vehicle positions, time, targets still to visit). `remaining_bound` bounds what it
can still collect (per-target ceilings, then the maximum-weight assignment of targets to visit
positions at their earliest times); `remaining_time` bounds its last visit's time (earliest
arrivals, spanning trees, and for two vehicles of equal speed the separation trees and paths of
`path_table`). The derivations are in docs/bounds.md, *Node bounds*.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np

from bounds.kernels.hungarian import hungarian_max
from bounds.kernels.spanning_tree import root_tree_length, shifted_tree_length
from bounds.model import KernelArrays
from crh_opt.model.scalars import reward_scalar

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
    hp : numpy.ndarray
        Shortest Hamiltonian paths (`path_table`), (L, 2^N, N); (0, 0, 0) when not used.
    """

    f: np.ndarray
    i: np.ndarray
    c: np.ndarray
    b: np.ndarray
    hp: np.ndarray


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
                   np.zeros((n, n)), np.zeros(n + 1, np.bool_), path_table(arrays))


# Entries (2^N N per level) the tables of `path_table` may hold together: 32 MB (N <= 17).
PATH_ENTRIES = 1 << 22
# Separation levels of the tables, as fractions of the largest target-to-target distance. One
# level (plain distances) is the measured best: at N = 14, M = 2 ten levels (0 to 0.45) cut the
# completion-time search's nodes by a further 6 % only, and cost more to build than they save.
PATH_LEVELS = np.array([0.0])


@nb.njit(cache=True)
def path_table(arrays: KernelArrays) -> np.ndarray:
    """Shortest Hamiltonian paths with shortened edges, for a few separations ``s_l``.

    ``hp[l, U, j]`` is the shortest path through the targets of the bit mask U ending (equally,
    by symmetry, starting) at ``j in U`` with edge lengths ``max(|y - y'| - s_l, 0)``; inf for
    ``j`` not in U. Row ``hp[l, 0, 0]`` holds ``s_l`` itself. Built (Held-Karp, ``O(2^N N^2)`` per
    level) only where the separation bound applies (two vehicles of equal speed), with as many
    levels of `PATH_LEVELS` as fit in `PATH_ENTRIES`; otherwise an empty (0, 0, 0) table.

    Parameters
    ----------
    arrays : KernelArrays
        The model.

    Returns
    -------
    numpy.ndarray
        The tables, (L, 2^N, N) or (0, 0, 0).
    """
    n = arrays.targets.shape[0]
    if separation(arrays.positions, arrays) < 0.0 or n == 0 or n > 20:
        return np.zeros((0, 0, 0))
    levels = min(PATH_LEVELS.shape[0], PATH_ENTRIES // ((1 << n) * n))
    if levels < 1:
        return np.zeros((0, 0, 0))
    dtt = arrays.target_distances
    big = 0.0
    for j in range(n):
        for k in range(n):
            if dtt[j, k] > big:
                big = dtt[j, k]
    hp = np.full((levels, 1 << n, n), INF)
    w = np.empty((n, n))
    for lv in range(levels):
        shift = PATH_LEVELS[lv] * big
        for j in range(n):
            for k in range(n):
                d = dtt[j, k] - shift
                w[j, k] = d if d > 0.0 else 0.0
        h = hp[lv]
        for j in range(n):
            h[1 << j, j] = 0.0
        for u in range(1, 1 << n):
            for j in range(n):
                v = h[u, j]
                if v == INF:
                    continue
                for k in range(n):
                    if u & (1 << k):
                        continue
                    x = v + w[j, k]
                    if x < h[u | (1 << k), k]:
                        h[u | (1 << k), k] = x
        h[0, 0] = shift
    return hp


@nb.njit(cache=True)
def separation(pos: np.ndarray, arrays: KernelArrays) -> float:
    """``sigma = |x_1 - x_2|`` for two vehicles of equal speed, else -1 (no separation bound).

    Parameters
    ----------
    pos : numpy.ndarray
        Vehicle positions, (M, 2).
    arrays : KernelArrays
        The model.

    Returns
    -------
    float
        The separation, or -1.
    """
    if pos.shape[0] != 2 or arrays.speeds[0] != arrays.speeds[1]:
        return -1.0
    dx = pos[0, 0] - pos[1, 0]
    dy = pos[0, 1] - pos[1, 1]
    return math.sqrt(dx * dx + dy * dy)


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

    The per-target ceiling of docs/bounds.md, *Node bounds*, with ``tt = -inf``, ``c_jk`` with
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
def _tree_prefix(rr: np.ndarray, dtt: np.ndarray, idx: np.ndarray, nr: int, shift: float,
                 nn: np.ndarray, pref: np.ndarray, rank: np.ndarray, out: np.ndarray) -> None:
    """``out[k - 1] = min_c [r_c + (sum of the k - 1 smallest nn_j, j != c)]``, k = 1..nr.

    ``nn_j = max(min(r_j, min_{j'} |y_j - y_j'| - shift), 0)``: each non-root node's parent
    edge in a tree over the root and k targets (docs/bounds.md; ``shift = 0`` for the
    position times, the separation sigma for `_path_bounds`).
    """
    for k in range(nr):
        j = idx[k]
        v = rr[k]
        for k2 in range(nr):
            if k2 != k:
                d = dtt[j, idx[k2]] - shift
                if d < v:
                    v = d
        nn[k] = v if v > 0.0 else 0.0
    order = np.argsort(nn[:nr])
    for q in range(nr):
        rank[order[q]] = q
    pref[0] = 0.0
    for q in range(nr):
        pref[q + 1] = pref[q] + nn[order[q]]
    for k in range(1, nr + 1):
        smin = INF
        for c in range(nr):
            if rank[c] < k - 1:
                s = rr[c] + pref[k] - nn[c]
            else:
                s = rr[c] + pref[k - 1]
            if s < smin:
                smin = s
        out[k - 1] = smin


@nb.njit(cache=True)
def _path_bounds(rr: np.ndarray, dtt: np.ndarray, idx: np.ndarray, nr: int, sigma: float,
                 speed: float, t: float, tk: np.ndarray, sc: Scratch) -> None:
    """Raise ``tk[k - 1]`` to ``t + min_c [r_c + (k - 1 smallest nn'_j, j != c)] / speed``.

    The separation bound on the k-th visit's time (docs/bounds.md, *Node bounds*,
    *Separation*); the work rows come from ``sc``.
    """
    out = np.empty(nr)
    _tree_prefix(rr, dtt, idx, nr, sigma, sc.f[3], sc.f[4], sc.i[2], out)
    for k in range(nr):
        v = t + out[k] / speed
        if v > tk[k]:
            tk[k] = v


@nb.njit(cache=True)
def remaining_bound(pos: np.ndarray, t: float, visited: np.ndarray, arrays: KernelArrays,
                    use_assignment: int, sc: Scratch, cut: float = -INF) -> float:
    """Upper bound on what the state (pos, t, unvisited targets) can still collect.

    See docs/bounds.md, *Node bounds*, for the derivation.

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
    cut : float
        A caller that prunes below ``cut`` needs no more: once the per-target ceilings sum
        below it, that sum (still a bound) is returned without the assignment.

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
    if use_assignment == 0 or nr < use_assignment or nr < 2 or total_u < cut:
        return total_u
    # Position lower bounds T_k (docs/bounds.md, *Node bounds*, *Positions*).
    nn = sc_f[6]
    rank = sc.i[1]
    pref = sc_f[7]
    esort = np.sort(ee[:nr])
    tk = sc_f[8]
    w = arrays.pair_speed
    _tree_prefix(rr, dtt, idx, nr, 0.0, nn, pref, rank, tk)
    for k in range(nr):
        tk[k] = t + tk[k] / w
    mst = root_tree_length(rr, dtt, idx, nr, sc_f[9], sc.b)
    tm = t + mst / w
    if tm > tk[nr - 1]:
        tk[nr - 1] = tm
    sigma = separation(pos, arrays)
    if sigma >= 0.0:
        # The separation paths (docs/bounds.md, *Node bounds*, *Separation*), over one speed.
        _path_bounds(rr, dtt, idx, nr, sigma, arrays.speeds[0], t, tk, sc)
        ts = t + shifted_tree_length(rr, dtt, idx, nr, sigma, sc_f[9], sc.b) / arrays.speeds[0]
        if ts > tk[nr - 1]:
            tk[nr - 1] = ts
        if sc.hp.shape[0] > 0:
            mask = 0
            for k in range(nr):
                mask |= 1 << idx[k]
            ts = path_time(rr, idx, nr, mask, sigma, t, arrays.speeds[0], sc.hp)
            if ts > tk[nr - 1]:
                tk[nr - 1] = ts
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
                   sc: Scratch, cut: float = INF) -> float:
    """Lower bound on the last visit time from the state (docs/bounds.md, *Node bounds*, *Time*).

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
    cut : float
        A caller that prunes above ``cut`` needs no more: once a part of the bound exceeds it,
        that part (still a bound) is returned without the trees.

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
    mask = 0
    for j in range(n):
        if visited[j]:
            continue
        rmin, emin = _reach(pos, t, j, arrays, sc.f[5])
        if emin > emax:
            emax = emin
        idx[nr] = j
        rr[nr] = rmin
        nr += 1
        if j < 62:
            mask |= 1 << j
    if nr == 0 or emax > cut:
        return emax
    tree = root_tree_length(rr, arrays.target_distances, idx, nr, sc.f[9], sc.b)
    tm = t + tree / arrays.pair_speed
    if tm > emax:
        emax = tm
    sigma = separation(pos, arrays)
    if sigma >= 0.0 and emax <= cut:
        ts = t + shifted_tree_length(rr, arrays.target_distances, idx, nr, sigma, sc.f[9],
                                     sc.b) / arrays.speeds[0]
        if ts > emax:
            emax = ts
        if sc.hp.shape[0] > 0:
            ts = path_time(rr, idx, nr, mask, sigma, t, arrays.speeds[0], sc.hp)
            if ts > emax:
                emax = ts
    return emax


@nb.njit(cache=True)
def path_time(rr: np.ndarray, idx: np.ndarray, nr: int, mask: int, sigma: float, t: float,
              speed: float, hp: np.ndarray) -> float:
    """The separation path bound on the last visit of the targets U (bit mask ``mask``).

    ``t + (min_j [r_j + H_l(U, j)] - e_l) / V`` for the levels ``s_l`` of `path_table`, with
    ``e_l = (|U| - 1) max(sigma - s_l, 0)``: each target edge of a path is at least
    ``max(|y - y'| - sigma, 0) >= max(|y - y'| - s_l, 0) - max(sigma - s_l, 0)`` (module
    docstring, *Separation*), so the largest over the levels is a bound.
    """
    out = -INF
    for lv in range(hp.shape[0]):
        h = hp[lv]
        s_l = h[0, 0]
        best = INF
        for k in range(nr):
            v = rr[k] + h[mask, idx[k]]
            if v < best:
                best = v
        if sigma > s_l:
            best -= (nr - 1) * (sigma - s_l)
        if best > out:
            out = best
    return t + out / speed
