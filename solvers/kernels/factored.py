"""The factored J's compiled kernels: per-vehicle tables, and the walk over a product of lists.

`tables` tabulates, for every vehicle and candidate heading, the terms of J that depend on that
vehicle alone, and for every (lead, helper) pair the two factors of the split exponential;
`product` then scores every combination of per-vehicle candidates from those tables with no
transcendental call, and `pair_product` does the same, faster, for the full grid of M = 2 (the
same values, bit for bit). The factorisation is derived in `solvers.factored`; these are its
loops.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np

from crh_opt.model.scalars import reward_scalar

# exp(600) ~ 4e260: far from overflow, and a product of two such factors stays finite.
MAX_EXPONENT = 600.0


class TableInputs(NamedTuple):
    """One P_k at candidate headings, as `tables` reads it.

    Attributes
    ----------
    ends : numpy.ndarray
        Each vehicle's position after the horizon at each candidate heading, (M, K, 2).
    speeds : numpy.ndarray
        Vehicle speeds V_i, (M,).
    targets : numpy.ndarray
        Target points, (N, 2).
    offset : numpy.ndarray
        Capture offsets c_j, (N,).
    t_end : float
        t_k + H_k.
    r_max, deadline, alpha, beta : numpy.ndarray
        Reward parameters of (2), (N,) each.
    d_star, decay : numpy.ndarray
        Capture parameters by [lead, helper, target], (M, M, N) each.
    wait : bool
        Also tabulate the helper-side waited reward (the ``wait`` strategy).
    """

    ends: np.ndarray
    speeds: np.ndarray
    targets: np.ndarray
    offset: np.ndarray
    t_end: float
    r_max: np.ndarray
    deadline: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    d_star: np.ndarray
    decay: np.ndarray
    wait: bool


class Tables(NamedTuple):
    """What `tables` returns; arrays by [vehicle, target, candidate] or by vehicle pair.

    Attributes
    ----------
    dist, travel, lead_time, reward : numpy.ndarray
        Distance ``d``, travel time ``d / V_i``, the lead's travel ``max(d - c_j, 0) / V_i``
        and the reward ``R_j(T + lt)``, (M, N, K) each.
    glead : numpy.ndarray
        Lead factor of the split exponential by [lead a, helper b, target, candidate of a],
        (M, M, N, K).
    ghelp : numpy.ndarray
        Helper factor by [helper b, lead a, target, candidate of b], (M, M, N, K): helper first,
        so that ``ghelp[i]`` (vehicle i helping any lead) is one contiguous block.
    rwait : numpy.ndarray
        The helper-side waited reward by [helper b, lead a, target, candidate of b],
        (M, M, N, K); (M, M, N, 0) without ``wait``.
    largest : float
        The largest exponent magnitude met (the caller refuses the tables above
        `MAX_EXPONENT`).

    Notes
    -----
    A vehicle never helps itself: the pair factors with a == b are not computed (1.0).
    """

    dist: np.ndarray
    travel: np.ndarray
    lead_time: np.ndarray
    reward: np.ndarray
    glead: np.ndarray
    ghelp: np.ndarray
    rwait: np.ndarray
    largest: float


class ProductArrays(NamedTuple):
    """Everything `product` reads: the tables, the turn cost and the pair capture parameters.

    Attributes
    ----------
    travel, dist, lead_time, reward : numpy.ndarray
        As in `Tables`, (M, N, K).
    cost : numpy.ndarray
        Turn cost of each vehicle at each candidate, (M, K).
    glead, ghelp, rwait : numpy.ndarray
        As in `Tables` (``glead`` lead first, ``ghelp`` and ``rwait`` helper first).
    speeds : numpy.ndarray
        Vehicle speeds, (M,).
    d_star, p_max, p_min : numpy.ndarray
        Capture parameters by [lead, helper, target], (M, M, N) each.
    wait : bool
        The ``wait`` strategy.
    """

    travel: np.ndarray
    dist: np.ndarray
    lead_time: np.ndarray
    reward: np.ndarray
    cost: np.ndarray
    glead: np.ndarray
    ghelp: np.ndarray
    rwait: np.ndarray
    speeds: np.ndarray
    d_star: np.ndarray
    p_max: np.ndarray
    p_min: np.ndarray
    wait: bool


@nb.njit(cache=True)
def tables(inputs: TableInputs) -> Tables:  # pragma: no cover - compiled
    """Per-vehicle and per-pair tables, [.., target, candidate].

    The reference of the split exponential, per (lead a, helper b, target j), is the middle of
    the range over candidates of both ``s = V_b lt_a + d*`` and ``d_b``, so neither factor
    overflows.

    Parameters
    ----------
    inputs : TableInputs
        The problem at its candidate headings.

    Returns
    -------
    Tables
        The tables and the largest exponent magnitude.
    """
    w = inputs.ends
    v = inputs.speeds
    y = inputs.targets
    offset = inputs.offset
    t_end = inputs.t_end
    r_max = inputs.r_max
    deadline = inputs.deadline
    alpha = inputs.alpha
    beta = inputs.beta
    d_star = inputs.d_star
    decay = inputs.decay
    wait = inputs.wait
    m, k = w.shape[0], w.shape[1]
    n = y.shape[0]
    dist = np.empty((m, n, k))
    travel = np.empty((m, n, k))
    lead_time = np.empty((m, n, k))
    rew = np.empty((m, n, k))
    for i in range(m):
        for j in range(n):
            for u in range(k):
                dx = w[i, u, 0] - y[j, 0]
                dy = w[i, u, 1] - y[j, 1]
                d = math.sqrt(dx * dx + dy * dy)
                dist[i, j, u] = d
                travel[i, j, u] = d / v[i]
                lt = max(d - offset[j], 0.0) / v[i]
                lead_time[i, j, u] = lt
                rew[i, j, u] = reward_scalar(t_end + lt, r_max[j], deadline[j], alpha[j],
                                             beta[j])
    glead = np.empty((m, m, n, k))
    ghelp = np.empty((m, m, n, k))
    rwait = np.zeros((m, m, n, k if wait else 0))
    largest = 0.0
    for a in range(m):
        for b in range(m):
            for j in range(n):
                ds = d_star[a, b, j]
                lo = math.inf
                hi = -math.inf
                for u in range(k):
                    sv = v[b] * lead_time[a, j, u] + ds
                    db = dist[b, j, u]
                    lo = min(lo, sv, db)
                    hi = max(hi, sv, db)
                ref = 0.5 * (lo + hi)
                kap = decay[a, b, j]
                for u in range(k):
                    el = kap * ((v[b] * lead_time[a, j, u] + ds) - ref)
                    eh = -kap * (dist[b, j, u] - ref)
                    # Every pair's exponents count toward `largest`, a == b too (the support
                    # test sees the same pairs as always), but a vehicle never helps itself:
                    # its factors are never read, and their exponentials are skipped.
                    largest = max(largest, abs(el), abs(eh))
                    if a == b:
                        glead[a, b, j, u] = 1.0
                        ghelp[b, a, j, u] = 1.0
                        continue
                    glead[a, b, j, u] = math.exp(min(el, MAX_EXPONENT))
                    ghelp[b, a, j, u] = math.exp(min(eh, MAX_EXPONENT))
                    if wait:
                        # Helper-side waited reward R(T + (d_b - d*)^+ / V_b).
                        wt = max(dist[b, j, u] - ds, 0.0) / v[b]
                        rwait[b, a, j, u] = reward_scalar(t_end + wt, r_max[j], deadline[j],
                                                          alpha[j], beta[j])
    return Tables(dist, travel, lead_time, rew, glead, ghelp, rwait, largest)


@nb.njit(cache=True)
def product(choice: np.ndarray, counts: np.ndarray, arrays: ProductArrays, best_idx: np.ndarray,
            out: np.ndarray) -> float:  # pragma: no cover - compiled
    """Best value over the product of candidate lists, in lexicographic order (last fastest).

    For each combination of the first M-1 vehicles it finds, per target, their lead and helper;
    the last vehicle then only changes a target's term if it is strictly faster than one of
    them (ties go to the vehicle listed first, as in (3)).

    One function on purpose: numba reference-counts every array bound in a helper on every
    call, and the per-target work (K candidates) is short enough for that to cost a third of
    the time. The inner loops are branch-free, both cases computed and selected, so that LLVM
    vectorises them. `pair_product` is the faster walk of the full M = 2 grid.

    Parameters
    ----------
    choice : numpy.ndarray
        int64 (M, L): row i lists vehicle i's candidate indices.
    counts : numpy.ndarray
        int64 (M,): how many entries of each row are used.
    arrays : ProductArrays
        The tables.
    best_idx : numpy.ndarray
        int64 (M,), written: the best combination's candidate indices.
    out : numpy.ndarray
        Written when not empty: every combination's value, in lexicographic order.

    Returns
    -------
    float
        The best value (the first best on ties).
    """
    travel = arrays.travel
    dist = arrays.dist
    lead_time = arrays.lead_time
    rew = arrays.reward
    cost = arrays.cost
    glead = arrays.glead
    ghelp = arrays.ghelp
    rwait = arrays.rwait
    speeds = arrays.speeds
    d_star = arrays.d_star
    p_max = arrays.p_max
    p_min = arrays.p_min
    wait = arrays.wait
    m = travel.shape[0]
    n = travel.shape[1]
    last = m - 1
    kl = counts[last]
    store = out.shape[0] > 0
    # The last vehicle's rows, gathered once so the inner loop runs over contiguous memory.
    cl = choice[last, :kl]
    kw = kl if wait else 0
    tr_l = np.empty((n, kl))
    di_l = np.empty((n, kl))
    lt_l = np.empty((n, kl))
    rw_l = np.empty((n, kl))
    gl_l = np.empty((m, n, kl))  # glead[last, i]: the last vehicle leads, i helps
    gh_l = np.empty((m, n, kl))  # ghelp[last, i]: i leads, the last vehicle helps
    wh_l = np.empty((m, n, kw))  # rwait[last, i]: the same pair (``wait`` only)
    for j in range(n):
        for c in range(kl):
            u = cl[c]
            tr_l[j, c] = travel[last, j, u]
            di_l[j, c] = dist[last, j, u]
            lt_l[j, c] = lead_time[last, j, u]
            rw_l[j, c] = rew[last, j, u]
            for i in range(m):
                gl_l[i, j, c] = glead[last, i, j, u]
                gh_l[i, j, c] = ghelp[last, i, j, u]
                if wait:
                    wh_l[i, j, c] = rwait[last, i, j, u]
    acc = np.empty(kl)
    pos = np.zeros(max(m - 1, 1), dtype=np.int64)  # odometer over the first m-1 vehicles
    head = np.zeros(m, dtype=np.int64)
    v_l = speeds[last]
    best = -np.inf
    k = 0
    while True:
        prefix_cost = 0.0
        for i in range(m - 1):
            head[i] = choice[i, pos[i]]
            prefix_cost -= cost[i, head[i]]
        for c in range(kl):
            acc[c] = prefix_cost - cost[last, cl[c]]
        for j in range(n):
            # Lead a and helper b of target j among the first m-1 vehicles (ties: lower index).
            t1 = np.inf
            t2 = np.inf
            a = -1
            b = -1
            for i in range(m - 1):
                t = travel[i, j, head[i]]
                if t < t1:
                    t2 = t1
                    b = a
                    t1 = t
                    a = i
                elif t < t2:
                    t2 = t
                    b = i
            ua = head[a]
            lt_a = lead_time[a, j, ua]
            rw_a = rew[a, j, ua]
            d_a = dist[a, j, ua]
            v_a = speeds[a]
            base = 0.0
            if b >= 0:
                ub = head[b]
                hd = dist[b, j, ub] - speeds[b] * lt_a
                if hd < 0.0:
                    hd = 0.0
                if hd < d_star[a, b, j]:
                    p = p_max[a, b, j]
                else:
                    p = p_min[a, b, j] + (p_max[a, b, j] - p_min[a, b, j]) * (
                        glead[a, b, j, ua] * ghelp[b, a, j, ub])
                base = rw_a * p
                if wait:
                    base = max(base, min(rw_a, rwait[b, a, j, ub]) * p_max[a, b, j])
            # Last vehicle leads (a helps): constants of the pair (last, a).
            ds1 = d_star[last, a, j]
            px1 = p_max[last, a, j]
            pn1 = p_min[last, a, j]
            dp1 = px1 - pn1
            gh1 = ghelp[a, last, j, ua]
            # a leads, last vehicle helps: constants of the pair (a, last).
            ds2 = d_star[a, last, j]
            px2 = p_max[a, last, j]
            pn2 = p_min[a, last, j]
            dp2 = px2 - pn2
            gl2 = glead[a, last, j, ua]
            vlt_a = v_l * lt_a
            if wait:
                rwt1 = rwait[a, last, j, ua]
                for c in range(kl):
                    rw_c = rw_l[j, c]
                    hd1 = d_a - v_a * lt_l[j, c]
                    hd1 = hd1 if hd1 > 0.0 else 0.0
                    g1 = pn1 + dp1 * (gl_l[a, j, c] * gh1)
                    v1 = rw_c * (px1 if hd1 < ds1 else g1)
                    v1 = max(v1, min(rw_c, rwt1) * px1)
                    hd2 = di_l[j, c] - vlt_a
                    hd2 = hd2 if hd2 > 0.0 else 0.0
                    g2 = pn2 + dp2 * (gl2 * gh_l[a, j, c])
                    v2 = rw_a * (px2 if hd2 < ds2 else g2)
                    v2 = max(v2, min(rw_a, wh_l[a, j, c]) * px2)
                    t = tr_l[j, c]
                    acc[c] += v1 if t < t1 else (v2 if t < t2 else base)
            else:
                # Without waiting, max(R p, 0) = R p: the wait loop's extra work is skipped.
                for c in range(kl):
                    hd1 = d_a - v_a * lt_l[j, c]
                    hd1 = hd1 if hd1 > 0.0 else 0.0
                    g1 = pn1 + dp1 * (gl_l[a, j, c] * gh1)
                    v1 = rw_l[j, c] * (px1 if hd1 < ds1 else g1)
                    hd2 = di_l[j, c] - vlt_a
                    hd2 = hd2 if hd2 > 0.0 else 0.0
                    g2 = pn2 + dp2 * (gl2 * gh_l[a, j, c])
                    v2 = rw_a * (px2 if hd2 < ds2 else g2)
                    t = tr_l[j, c]
                    acc[c] += v1 if t < t1 else (v2 if t < t2 else base)
        for c in range(kl):
            if store:
                out[k] = acc[c]
            if acc[c] > best:
                best = acc[c]
                for i in range(m - 1):
                    best_idx[i] = head[i]
                best_idx[last] = cl[c]
            k += 1
        # Advance the odometer (vehicle m-2 fastest); done when it wraps.
        i = m - 2
        while i >= 0:
            pos[i] += 1
            if pos[i] < counts[i]:
                break
            pos[i] = 0
            i -= 1
        if i < 0:
            break
    return best


@nb.njit(cache=True)
def pair_product(choice: np.ndarray, counts: np.ndarray, arrays: ProductArrays,
                 best_idx: np.ndarray, out: np.ndarray) -> float:  # pragma: no cover - compiled
    """`product` for M = 2 without ``wait``, vehicle 1 over its whole table: the same values.

    With one vehicle before the last, vehicle 0 leads every target and has no helper (t2 = inf;
    with every travel time finite, ``t < t2`` always holds), so the inner loop needs two
    selects, not three, and no lead/helper search; vehicle 1's rows are read in place, not
    gathered. About a fifth faster than `product` on the full grid at 360 headings.

    Parameters
    ----------
    choice, counts, arrays, best_idx, out
        As in `product`.

    Returns
    -------
    float
        The best value, or NaN when the case does not apply (M != 2, ``wait``, vehicle 1's list
        not ``0 .. K-1`` in order, or a travel time not finite; nothing is written): the caller
        then runs `product`. A real best value is never NaN (it starts at -inf and only a
        strictly larger value replaces it).
    """
    travel = arrays.travel
    m, n, k = travel.shape
    kl = counts[m - 1]
    if m != 2 or arrays.wait or kl != k:
        return np.nan
    for c in range(kl):
        if choice[1, c] != c:
            return np.nan
    for i in range(m):
        for j in range(n):
            for u in range(k):
                if not math.isfinite(travel[i, j, u]):
                    return np.nan
    dist = arrays.dist
    lead_time = arrays.lead_time
    rew = arrays.reward
    cost = arrays.cost
    glead = arrays.glead
    ghelp = arrays.ghelp
    d_star = arrays.d_star
    p_max = arrays.p_max
    p_min = arrays.p_min
    tr_l, di_l, lt_l, rw_l = travel[1], dist[1], lead_time[1], rew[1]
    gl_l = glead[1, 0]  # vehicle 1 leads, 0 helps
    gh_l = ghelp[1, 0]  # vehicle 0 leads, 1 helps
    store = out.shape[0] > 0
    acc = np.empty(kl)
    v_a = arrays.speeds[0]
    v_l = arrays.speeds[1]
    best = -np.inf
    row = 0
    for q in range(counts[0]):
        ua = choice[0, q]
        prefix_cost = 0.0 - cost[0, ua]
        for c in range(kl):
            acc[c] = prefix_cost - cost[1, c]
        for j in range(n):
            t1 = travel[0, j, ua]
            lt_a = lead_time[0, j, ua]
            rw_a = rew[0, j, ua]
            d_a = dist[0, j, ua]
            ds1 = d_star[1, 0, j]  # vehicle 1 leads, 0 helps
            px1 = p_max[1, 0, j]
            pn1 = p_min[1, 0, j]
            dp1 = px1 - pn1
            gh1 = ghelp[0, 1, j, ua]
            ds2 = d_star[0, 1, j]  # vehicle 0 leads, 1 helps
            px2 = p_max[0, 1, j]
            pn2 = p_min[0, 1, j]
            dp2 = px2 - pn2
            gl2 = glead[0, 1, j, ua]
            vlt_a = v_l * lt_a
            for c in range(kl):
                hd1 = d_a - v_a * lt_l[j, c]
                hd1 = hd1 if hd1 > 0.0 else 0.0
                g1 = pn1 + dp1 * (gl_l[j, c] * gh1)
                v1 = rw_l[j, c] * (px1 if hd1 < ds1 else g1)
                hd2 = di_l[j, c] - vlt_a
                hd2 = hd2 if hd2 > 0.0 else 0.0
                g2 = pn2 + dp2 * (gl2 * gh_l[j, c])
                v2 = rw_a * (px2 if hd2 < ds2 else g2)
                acc[c] += v1 if tr_l[j, c] < t1 else v2
        if store:
            for c in range(kl):
                out[row + c] = acc[c]
        for c in range(kl):
            if acc[c] > best:
                best = acc[c]
                best_idx[0] = ua
                best_idx[1] = c
        row += kl
    return best
