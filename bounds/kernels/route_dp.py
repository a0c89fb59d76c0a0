"""Compiled pricing of the route bound (`bounds.route`): region geometry and the labelling DP.

The derivation of every number computed here is in docs/bounds.md, *The route bound*; this
module only implements it. Layout of the label array ``val`` (and of ``pred``), shape
``(S, N, P, D, K)`` with ``D = 2N + 4`` for two vehicles (`price`):

- ``n``: the label is a walk of ``n + 1`` visits (the first ``n + 1`` visits of a sequence);
- ``k``: its last target; ``q``: the ordered (lead, helper) pair of that visit (``pairs[q]``);
- ``e``: what is known of the helper's position at that visit (*helper region*):
  ``e = j < N``: on the segment from ``y_k`` towards ``y_j`` (the helper led the previous visit,
  to ``j``); ``N <= e < 2N``: in the sector at ``y_k`` towards ``y_{e-N}`` (the helper helped the
  previous visit, to ``e - N``, worth ``p_max``); ``e = 2N``: in the disk of radius ``rho_k``;
  ``e = 2N + 1``: nothing (the visit was worth ``p_min``); ``e = 2N + 2`` / ``2N + 3``: the
  label is a first visit (worth ``p_max`` / ``p_min``) and the helper's position is exact;
- ``s``: time slot; the label's true visit time is at least ``G_s = g0 + s dt``.

``val`` holds the largest Lagrangian value (gains minus multipliers) of a walk reaching the
label, ``-inf`` when none does; ``pred`` the flat index of the predecessor label in layer
``n - 1`` (-1 for first visits); ``tmin`` the least visit-time lower bound over the walks
reaching it (``>= G_s``; the next flights start from it).

With M >= 3 vehicles `price_idle` replaces `price`: each helper region times a state of the
vehicles outside the pair (within ``rho_j`` of ``y_j``, unknown, at their start, and for M >= 4
"at its start or within ``rho_j`` of ``y_j``"): ``D = (2N + 4) (N + 2)`` for M = 3 and
``(2N + 4) (2N + 2)`` for M >= 4.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numba as nb
import numpy as np

if TYPE_CHECKING:
    from bounds.route.problem import Labels, RouteProblem

NEG = -np.inf
# Every time lower bound is lowered by this relative amount before it is mapped to a slot, so
# that floating-point rounding in distances can never push a label into a later slot.
TIME_SLACK = 1e-9


@nb.njit(cache=True)
def _seg_dist(px: float, py: float, ux: float, uy: float, r: float) -> float:
    """Distance from the point (px, py) (relative to the segment's origin) to [0, r u]."""
    t = px * ux + py * uy
    if t <= 0.0:
        return math.sqrt(px * px + py * py)
    if t >= r:
        dx = px - r * ux
        dy = py - r * uy
        return math.sqrt(dx * dx + dy * dy)
    dx = px - t * ux
    dy = py - t * uy
    return math.sqrt(dx * dx + dy * dy)


@nb.njit(cache=True)
def _sector_dist(px: float, py: float, ux: float, uy: float, theta: float, r: float) -> float:
    """Distance from (px, py) to the sector {h w : 0 <= h <= r, angle(w, u) <= theta}."""
    norm = math.sqrt(px * px + py * py)
    if norm == 0.0 or r <= 0.0:
        return norm
    cosphi = (px * ux + py * uy) / norm
    cosphi = min(1.0, max(-1.0, cosphi))
    phi = math.acos(cosphi)
    if phi <= theta:
        return max(norm - r, 0.0)
    # Nearest point is on the boundary ray at angle theta on the point's side.
    delta = phi - theta
    along = norm * math.cos(delta)
    if along <= 0.0:
        return norm
    if along >= r:
        # Law of cosines to the ray's end point.
        d2 = norm * norm + r * r - 2.0 * norm * r * math.cos(delta)
        return math.sqrt(max(d2, 0.0))
    return norm * math.sin(delta)


@nb.njit(cache=True)
def region_distances(targets: np.ndarray, dist: np.ndarray, rho: np.ndarray) -> np.ndarray:
    """``RD[k, e, l]``: a lower bound on the distance from ``y_l`` to helper region ``e`` at ``k``.

    Parameters
    ----------
    targets : numpy.ndarray
        Target points, (N, 2).
    dist : numpy.ndarray
        Target distances, (N, N).
    rho : numpy.ndarray
        ``rho_k``, the largest ``d*`` of target k over pairs, (N,).

    Returns
    -------
    numpy.ndarray
        (N, 2N + 2, N); the unknown region (``e = 2N + 1``) gets 0 (never read).
    """
    n = targets.shape[0]
    d = 2 * n + 2
    out = np.zeros((n, d, n))
    for k in range(n):
        for j in range(n):
            if j == k:
                continue
            ljk = dist[j, k]
            if ljk > 0.0:
                ux = (targets[j, 0] - targets[k, 0]) / ljk
                uy = (targets[j, 1] - targets[k, 1]) / ljk
            else:
                ux = 1.0
                uy = 0.0
            rseg = min(rho[k], ljk)
            if ljk > rho[j]:
                theta = math.asin(rho[j] / ljk)
            else:
                theta = math.pi
            for l_ in range(n):
                px = targets[l_, 0] - targets[k, 0]
                py = targets[l_, 1] - targets[k, 1]
                if ljk > 0.0:
                    out[k, j, l_] = _seg_dist(px, py, ux, uy, rseg)
                    out[k, n + j, l_] = _sector_dist(px, py, ux, uy, theta, rho[k])
                else:
                    out[k, j, l_] = dist[k, l_]
                    out[k, n + j, l_] = max(dist[k, l_] - rho[k], 0.0)
        for l_ in range(n):
            out[k, 2 * n, l_] = max(dist[k, l_] - rho[k], 0.0)
    return out


@nb.njit(cache=True, inline="always")
def _slot(t: float, g0: float, dt: float, kk: int) -> int:
    """Largest slot s with ``G_s <= t`` (after the safety slack), clipped to [0, K - 1]."""
    t = t - TIME_SLACK * (1.0 + abs(t))
    x = (t - g0) / dt
    if x <= 0.0:
        return 0
    if x >= kk - 1:
        return kk - 1
    s = int(x)  # x > 0: truncation is the floor
    while s > 0 and g0 + s * dt > t:
        s -= 1
    return s


@nb.njit(cache=True, inline="always")
def _offer(labels: Labels, layer: int, k: int, q: int, e: int, s: int, v: float, t: float,
           here: int) -> None:
    """Offer a walk of value ``v`` and time lower bound ``t`` to the label (layer, k, q, e, s).

    The label keeps the best value (and that walk's predecessor ``here``) and, separately, the
    earliest time of every walk offered to it.
    """
    if v > labels.val[layer, k, q, e, s]:
        labels.val[layer, k, q, e, s] = v
        labels.pred[layer, k, q, e, s] = here
    if t < labels.tmin[layer, k, q, e, s]:
        labels.tmin[layer, k, q, e, s] = t


@nb.njit(cache=True)
def _helper_time(th: float, tl: float, tl_exact: float, earliest: float) -> float:
    """The helper's visit time: its own arrival ``th``, no earlier than the lead's ``tl``.

    The visit happens when both are there, and never before the helper's ``earliest``. When
    the lead's flight is exact (``tl_exact`` finite, its time is the visit's) a helper that
    would arrive after it cannot make the visit: -1 (visit times are never negative).
    """
    if th > tl_exact + TIME_SLACK * (1.0 + abs(th)):
        return -1.0
    return max(th, tl, earliest)


@nb.njit(cache=True)
def _first_visits(labels: Labels, lam: np.ndarray, problem: RouteProblem, kind_max: int,
                  kind_min: int) -> None:
    """Fill layer 0 (values and earliest times): every first visit at its exact time.

    It goes to label kind ``kind_max`` (worth ``p_max``) or ``kind_min`` (worth ``p_min``).
    """
    val, tmin = labels.val, labels.tmin
    first_g, lead_t, first_ok = problem.first_g, problem.lead_t, problem.first_ok
    pos_t, pairs, g0, dt = problem.pos_t, problem.pairs, problem.g0, problem.dt
    _ns, n, p, _d, kk = val.shape
    for k in range(n):
        for q in range(p):
            c = pairs[q, 0]
            t = max(lead_t[c, k], pos_t[0])
            s = _slot(t, g0, dt, kk)
            if first_ok[k, q] & 1:
                v2 = first_g[0, k, q] - lam[k]
                if v2 > val[0, k, q, kind_max, s]:
                    val[0, k, q, kind_max, s] = v2
                if t < tmin[0, k, q, kind_max, s]:
                    tmin[0, k, q, kind_max, s] = t
            if first_ok[k, q] & 2:
                v = first_g[1, k, q] - lam[k]
                if v > val[0, k, q, kind_min, s]:
                    val[0, k, q, kind_min, s] = v
                if t < tmin[0, k, q, kind_min, s]:
                    tmin[0, k, q, kind_min, s] = t


@nb.njit(cache=True)
def _best_label(val: np.ndarray, tail: np.ndarray) -> tuple[float, int, int]:
    """Find the best label over every layer, the last layer's with the tail added.

    Returns its value (at least 0), layer and flat index within the layer (-1, -1 when none
    is positive).
    """
    ns, n, p, d, kk = val.shape
    per_layer = n * p * d * kk
    best = 0.0
    best_layer = -1
    best_idx = -1
    for layer in range(ns):
        flat = val[layer].ravel()
        last = layer == ns - 1
        for i in range(per_layer):
            v = flat[i]
            if v == NEG:
                continue
            if last:
                v = v + tail[i % kk]
            if v > best:
                best = v
                best_layer = layer
                best_idx = i
    return best, best_layer, best_idx


@nb.njit(cache=True)
def price(labels: Labels, lam: np.ndarray, tail: np.ndarray, problem: RouteProblem
          ) -> tuple[float, int, int]:
    """Fill the label array of two vehicles for ``lam``; return the best Lagrangian walk value.

    Parameters
    ----------
    labels : Labels
        Label values ``val``, predecessors ``pred`` and earliest times ``tmin`` (the least
        visit-time lower bound over the walks of each label), (S, N, P, D, K), overwritten.
    lam : numpy.ndarray
        Multipliers, (N,), >= 0.
    tail : numpy.ndarray
        Bound on what the visits after the last layer can add, per slot, (K,) (zeros when the
        layers cover every visit).
    problem : RouteProblem
        The model's gains, times and distances (`bounds.route.problem.RouteProblem`).

    Returns
    -------
    tuple
        (best value over every label, max(0, .) not applied; its layer; its flat index).
    """
    val, pred, tmin = labels
    gmax, gmin, help_t, pos_t = problem.gmax, problem.gmin, problem.help_t, problem.pos_t
    dist, rd, fd = problem.dist, problem.rd, problem.fd
    lead_t, speeds, pairs, dstar = problem.lead_t, problem.speeds, problem.pairs, problem.dstar
    g0, dt = problem.g0, problem.dt
    ns, n, p, d, kk = val.shape
    unknown = 2 * n + 1
    disk = 2 * n
    first_max = 2 * n + 2
    first_min = 2 * n + 3
    val[:] = NEG
    pred[:] = -1
    tmin[:] = np.inf
    # First visits, from the start positions (exact times).
    _first_visits(labels, lam, problem, first_max, first_min)
    for layer in range(ns - 1):
        tnext = pos_t[layer + 1]
        for k in range(n):
            for q in range(p):
                a = pairs[q, 0]
                for e in range(d):
                    known = e != unknown
                    near = known and e != first_min
                    if e < n:
                        prev = e
                    elif e < 2 * n:
                        prev = e - n
                    else:
                        prev = -1
                    run = NEG
                    for s in range(kk):
                        v = val[layer, k, q, e, s]
                        if v <= run:
                            continue
                        run = v
                        here = ((k * p + q) * d + e) * kk + s
                        t = tmin[layer, k, q, e, s]
                        for l_ in range(n):
                            if l_ == k or l_ == prev:
                                continue
                            lkl = dist[k, l_]
                            if e < first_max:
                                dreg = rd[k, e, l_]
                            else:
                                dreg = fd[k, q, l_]
                            lam_l = lam[l_]
                            for q2 in range(p):
                                c = pairs[q2, 0]
                                h = pairs[q2, 1]
                                tl_exact = math.inf
                                if c == a:
                                    tl = t + lkl / speeds[c]
                                    tl_exact = tl
                                elif known:
                                    tl = t + dreg / speeds[c]
                                else:
                                    tl = t
                                tl = max(tl, lead_t[c, l_], tnext)
                                s1 = _slot(tl, g0, dt, kk)
                                v1 = v + gmin[l_, q2, s1] - lam_l
                                _offer(labels, layer + 1, l_, q2, unknown, s1, v1, tl, here)
                                if h == a:
                                    th = t + (lkl - dstar[l_, q2]) / speeds[h]
                                    e2 = k
                                elif known:
                                    th = t + (dreg - dstar[l_, q2]) / speeds[h]
                                    e2 = n + k if near else disk
                                else:
                                    th = t
                                    e2 = disk
                                th = _helper_time(th, tl, tl_exact, help_t[l_, q2])
                                if th < 0.0:
                                    continue
                                s2 = _slot(th, g0, dt, kk)
                                v2 = v + gmax[l_, q2, s2] - lam_l
                                _offer(labels, layer + 1, l_, q2, e2, s2, v2, th, here)
    return _best_label(val, tail)


@nb.njit(cache=True)
def best_ends(val: np.ndarray, tail: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Best label per last target over every layer (for extra columns).

    Parameters
    ----------
    val : numpy.ndarray
        Label values, (S, N, P, D, K).
    tail : numpy.ndarray
        Tail bound per slot for the last layer, (K,).

    Returns
    -------
    tuple of numpy.ndarray
        Per target: best value (``-inf`` if none), its layer, its flat index within the layer.
    """
    ns, n, p, d, kk = val.shape
    out_v = np.full(n, NEG)
    out_l = np.full(n, -1, dtype=np.int64)
    out_i = np.full(n, -1, dtype=np.int64)
    block = p * d * kk
    for layer in range(ns):
        flat = val[layer].ravel()
        last = layer == ns - 1
        for i in range(n * block):
            v = flat[i]
            if v == NEG:
                continue
            if last:
                v = v + tail[i % kk]
            k = i // block
            if v > out_v[k]:
                out_v[k] = v
                out_l[k] = layer
                out_i[k] = i
    return out_v, out_l, out_i


@nb.njit(cache=True)
def backtrack(pred: np.ndarray, layer: int, idx: int) -> np.ndarray:
    """Targets of the walk ending at label (``layer``, flat ``idx``), first visit first.

    Parameters
    ----------
    pred : numpy.ndarray
        Predecessors from `price`, (S, N, P, D, K).
    layer : int
        Layer of the last label.
    idx : int
        Its flat index within the layer.

    Returns
    -------
    numpy.ndarray
        int64 (layer + 1,).
    """
    _ns, _n, p, d, kk = pred.shape
    block = p * d * kk
    out = np.empty(layer + 1, dtype=np.int64)
    i = idx
    for n_ in range(layer, -1, -1):
        out[n_] = i // block
        if n_ > 0:
            flat = pred[n_].ravel()
            i = flat[i]
    return out


@nb.njit(cache=True, inline="always")
def _merge(x: int, y: int, n: int) -> int:
    """One idle state true of two idle vehicles with states ``x`` and ``y`` (`price_idle`)."""
    if x == y:
        return x
    unknown = n
    fresh = n + 1
    if x == unknown or y == unknown:
        return unknown
    tx = x if x < n else (x - n - 2 if x > fresh else -1)
    ty = y if y < n else (y - n - 2 if y > fresh else -1)
    if tx >= 0 and ty >= 0 and tx != ty:
        return unknown
    t = tx if tx >= 0 else ty
    # Different states on one target: one is "at its start" or already mixed.
    return n + 2 + t


@nb.njit(cache=True)
def price_idle(labels: Labels, lam: np.ndarray, tail: np.ndarray, problem: RouteProblem
               ) -> tuple[float, int, int]:
    """`price` for M >= 3, with what is known of the idle vehicles in the label.

    Same arguments and result as `price`; the label array is (S, N, P, (2N + 4) NI, K) with
    ``ef = e NI + i`` (derivation in docs/bounds.md, *The route bound*, *Idle vehicles*). ``e`` is
    the helper region, numbered as in `price`; ``i`` one fact true of every vehicle outside the
    pair: ``j < N`` within ``rho_j`` of ``y_j``, ``N`` unknown, ``N + 1`` at its start, and for
    M >= 4 (``NI = 2N + 2``; ``NI = N + 2`` for M = 3) ``N + 2 + j`` at its start or within
    ``rho_j`` of ``y_j``.
    """
    val, pred, tmin = labels
    gmax, gmin, help_t, pos_t = problem.gmax, problem.gmin, problem.help_t, problem.pos_t
    dist, rd, fd, start_d = problem.dist, problem.rd, problem.fd, problem.start_d
    lead_t, speeds, pairs, dstar = problem.lead_t, problem.speeds, problem.pairs, problem.dstar
    g0, dt = problem.g0, problem.dt
    ns, n, p, d, kk = val.shape
    m = speeds.shape[0]
    ni = n + 2 if m == 3 else 2 * n + 2
    disk_e = 2 * n
    unknown_e = 2 * n + 1
    first_max = 2 * n + 2
    first_min = 2 * n + 3
    unknown_i = n
    fresh_i = n + 1
    rdisk = 2 * n   # the disk column of `region_distances`
    left_out = np.empty(p, dtype=np.int64)
    val[:] = NEG
    pred[:] = -1
    tmin[:] = np.inf
    _first_visits(labels, lam, problem, first_max * ni + fresh_i, first_min * ni + fresh_i)
    for layer in range(ns - 1):
        tnext = pos_t[layer + 1]
        for k in range(n):
            for q in range(p):
                a = pairs[q, 0]
                b = pairs[q, 1]
                for ef in range(d):
                    e = ef // ni
                    i = ef - e * ni
                    b_known = e != unknown_e
                    # The helper b's state as an idle vehicle after the next visit.
                    b_idle = k if (e < disk_e + 1 or e == first_max) else unknown_i
                    # p_max of the next visit with b helping again: a sector if this visit
                    # was worth p_max with b near y_k.
                    near = b_known and e != first_min
                    if e < n:
                        prev = e
                    elif e < disk_e:
                        prev = e - n
                    else:
                        prev = -1
                    if i < n:
                        last_i = i
                    elif i > fresh_i:
                        last_i = i - n - 2
                    else:
                        last_i = -1
                    # What is known of the vehicles each next pair leaves out (it depends on
                    # this label's pair and facts only, not on its slot or the next target).
                    for q2 in range(p):
                        i2 = -1
                        for w in range(m):
                            if w == pairs[q2, 0] or w == pairs[q2, 1]:
                                continue
                            if w == a:
                                fw = k
                            elif w == b:
                                fw = b_idle
                            else:
                                fw = i
                            i2 = fw if i2 < 0 else _merge(i2, fw, n)
                        left_out[q2] = i2
                    run = NEG
                    for s in range(kk):
                        v = val[layer, k, q, ef, s]
                        if v <= run:
                            continue
                        run = v
                        here = ((k * p + q) * d + ef) * kk + s
                        t = tmin[layer, k, q, ef, s]
                        for l_ in range(n):
                            # A sequence visits each target once: not the last target, nor the
                            # ones the helper and the idle vehicles were last at.
                            if l_ == k or l_ == prev or l_ == last_i:
                                continue
                            lkl = dist[k, l_]
                            if e < first_max:
                                dreg = rd[k, e, l_]
                            else:
                                dreg = fd[k, q, l_]
                            ddisk = rd[last_i, rdisk, l_] if last_i >= 0 else 0.0
                            lam_l = lam[l_]
                            for q2 in range(p):
                                c = pairs[q2, 0]
                                h = pairs[q2, 1]
                                i2 = left_out[q2]
                                tl_exact = math.inf
                                if c == a:
                                    tl = t + lkl / speeds[c]
                                    tl_exact = tl
                                elif c == b:
                                    tl = t + (dreg / speeds[c] if b_known else 0.0)
                                elif i == fresh_i:
                                    tl = t + start_d[c, l_] / speeds[c]
                                    tl_exact = tl
                                elif i < n:
                                    tl = t + ddisk / speeds[c]
                                elif i > fresh_i:
                                    tl = t + min(ddisk, start_d[c, l_]) / speeds[c]
                                else:
                                    tl = t
                                tl = max(tl, lead_t[c, l_], tnext)
                                s1 = _slot(tl, g0, dt, kk)
                                v1 = v + gmin[l_, q2, s1] - lam_l
                                f1 = unknown_e * ni + i2
                                _offer(labels, layer + 1, l_, q2, f1, s1, v1, tl, here)
                                if h == a:
                                    dh = lkl
                                    e2 = k
                                elif h == b:
                                    dh = dreg if b_known else -1.0
                                    e2 = n + k if near else disk_e
                                else:
                                    if i == fresh_i:
                                        dh = start_d[h, l_]
                                    elif i < n:
                                        dh = ddisk
                                    elif i > fresh_i:
                                        dh = min(ddisk, start_d[h, l_])
                                    else:
                                        dh = -1.0
                                    e2 = disk_e
                                th = t + ((dh - dstar[l_, q2]) / speeds[h] if dh >= 0.0 else 0.0)
                                th = _helper_time(th, tl, tl_exact, help_t[l_, q2])
                                if th < 0.0:
                                    continue
                                s2 = _slot(th, g0, dt, kk)
                                v2 = v + gmax[l_, q2, s2] - lam_l
                                f2 = e2 * ni + i2
                                _offer(labels, layer + 1, l_, q2, f2, s2, v2, th, here)
    return _best_label(val, tail)
