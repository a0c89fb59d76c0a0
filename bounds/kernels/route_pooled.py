"""Compiled pricing of the route bound for M >= 4 interchangeable vehicles (`bounds.route`).

The derivation is in docs/bounds.md, *The route bound*, *Interchangeable vehicles*; this
module only implements it. Layout of ``val`` (and of ``pred`` and ``tmin``), shape
``(S, N, 1, D NM, K)``:

- ``n``, ``k``, ``s``: layer, last target and time slot, as in `bounds.kernels.route_dp`;
- ``D``: the *multiset* of facts of the M - 1 vehicles other than the last visit's lead (the
  lead is exactly on ``y_k``), as a sorted tuple ranked by the combinatorial number system
  (``decode`` maps a rank back): fact ``j < N`` within ``rho_j`` of ``y_j``, ``N`` unknown,
  ``N + 1 + w`` vehicle w at its start (so the vehicles still at their start keep their
  identity; the others are interchangeable);
- ``NM = 2^(ng - 1)``: the ng-route memory, which of the ``ng - 1`` nearest targets of ``y_k``
  the walk has visited since they entered its neighbourhoods;
- ``tmin``: the earliest lower bound on the visit time over every walk reaching the label
  (at least ``G_s``), used instead of ``G_s`` as the start of the next flight.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numba as nb
import numpy as np

from bounds.kernels.route_dp import _best_label, _helper_time, _offer, _slot

if TYPE_CHECKING:
    from bounds.route.problem import Labels, PooledTables, RouteProblem

NEG = -np.inf


@nb.njit(cache=True, inline="always")
def _sort(x: np.ndarray, r: int) -> None:
    """Sort ``x[:r]`` in place (insertion sort: r is M - 1, a handful)."""
    for i in range(1, r):
        v = x[i]
        j = i - 1
        while j >= 0 and x[j] > v:
            x[j + 1] = x[j]
            j -= 1
        x[j + 1] = v


@nb.njit(cache=True, inline="always")
def _rank(x: np.ndarray, r: int, binom: np.ndarray) -> int:
    """Rank of the sorted multiset ``x[:r]``: ``sum_i C(x_i + i, i + 1)``."""
    out = 0
    for i in range(r):
        out += binom[x[i] + i, i + 1]
    return out


@nb.njit(cache=True, inline="always")
def _code(y: np.ndarray, x: np.ndarray, r: int, binom: np.ndarray) -> int:
    """Rank of the facts ``y[:r]`` in any order (sorted into the scratch ``x``)."""
    for i in range(r):
        x[i] = y[i]
    _sort(x, r)
    return _rank(x, r, binom)


@nb.njit(cache=True)
def price_pooled(labels: Labels, lam: np.ndarray, tail: np.ndarray, problem: RouteProblem,
                 tables: PooledTables) -> tuple[float, int, int]:
    """Fill the label array of M >= 4 interchangeable vehicles for ``lam``; best walk value.

    Parameters
    ----------
    labels : Labels
        Label values, predecessors (flat index in the previous layer) and earliest times,
        (S, N, 1, D NM, K), overwritten.
    lam, tail : numpy.ndarray
        As in `bounds.kernels.route_dp.price`.
    problem : RouteProblem
        As in `bounds.kernels.route_dp.price`; gains and ``d*`` are read at pair 0 and the
        speed at vehicle 0 (every pair and vehicle has the same: the caller checks).
    tables : PooledTables
        The fact ranking, start-time and ng-memory tables (`bounds.route.problem.PooledTables`).

    Returns
    -------
    tuple
        (best value over every label, max(0, .) not applied; its layer; its flat index).
    """
    val, pred, tmin = labels
    gmax, gmin, first_g, lead_t = problem.gmax, problem.gmin, problem.first_g, problem.lead_t
    first_ok, pos_t, dist, rd = problem.first_ok, problem.pos_t, problem.dist, problem.rd
    fd, start_d, pairs, dstar = problem.fd, problem.start_d, problem.pairs, problem.dstar
    g0, dt, speed = problem.g0, problem.dt, problem.speeds[0]
    binom, decode, moved_lead, moved_help, ngpos, memnext = tables
    ns, n, _one, dtot, kk = val.shape
    nm = memnext.shape[1]
    m = start_d.shape[0]
    p = pairs.shape[0]
    r = m - 1
    unknown = n
    st0 = n + 1
    rdisk = 2 * n
    val[:] = NEG
    pred[:] = -1
    tmin[:] = np.inf
    x = np.empty(m + 1, dtype=np.int64)
    # First visits: exact times from the start positions; the pair's two vehicles leave the
    # start set, the helper's fact is y_k (p_max) or unknown (p_min).
    for k in range(n):
        for q in range(p):
            a = pairs[q, 0]
            b = pairs[q, 1]
            t = max(lead_t[a, k], pos_t[0])
            s = _slot(t, g0, dt, kk)
            for kind in range(2):
                if not (first_ok[k, q] & (1 << kind)):
                    continue
                c = 0
                for w in range(m):
                    if w != a and w != b:
                        x[c] = st0 + w
                        c += 1
                x[c] = k if kind == 0 else unknown
                _sort(x, r)
                f = _rank(x, r, binom) * nm
                v = first_g[kind, k, q] - lam[k]
                if v > val[0, k, 0, f, s]:
                    val[0, k, 0, f, s] = v
                if t < tmin[0, k, 0, f, s]:
                    tmin[0, k, 0, f, s] = t
    facts = np.empty(r, dtype=np.int64)
    y = np.empty(m + 1, dtype=np.int64)
    # Per role (0..r-1 the tuple's entries, r the last lead): distance lower bound to y_l (-1:
    # none), whether the flight from there is exact, and the start-time bounds.
    dv = np.empty(m)
    ex = np.empty(m, dtype=np.bool_)
    lt = np.empty(m)
    ht = np.empty(m)
    for layer in range(ns - 1):
        tnext = pos_t[layer + 1]
        for k in range(n):
            for ctot in range(dtot):
                code = ctot // nm
                mem = ctot - code * nm
                found = False
                for s in range(kk):
                    if val[layer, k, 0, ctot, s] != NEG:
                        found = True
                        break
                if not found:
                    continue
                mask = 0
                for i in range(r):
                    facts[i] = decode[code, i]
                    if facts[i] >= st0:
                        mask |= 1 << (facts[i] - st0)
                # Layer 0: the one moved entry is the first visit's helper, at a known point
                # for either order of the two moved vehicles (the tuple does not say which led).
                first_helper = -1
                q_ab = 0
                q_ba = 0
                if layer == 0:
                    for i in range(r):
                        if facts[i] < st0:
                            first_helper = i
                    a0 = -1
                    b0 = -1
                    for w in range(m):
                        if not (mask >> w) & 1:
                            if a0 < 0:
                                a0 = w
                            else:
                                b0 = w
                    for qq in range(p):
                        if pairs[qq, 0] == a0 and pairs[qq, 1] == b0:
                            q_ab = qq
                        if pairs[qq, 0] == b0 and pairs[qq, 1] == a0:
                            q_ba = qq
                run = NEG
                for s in range(kk):
                    v = val[layer, k, 0, ctot, s]
                    if v <= run:
                        continue
                    run = v
                    here = (k * dtot + ctot) * kk + s
                    t = tmin[layer, k, 0, ctot, s]
                    for l_ in range(n):
                        if l_ == k:
                            continue
                        pos_l = ngpos[k, l_]
                        if pos_l >= 0 and (mem >> pos_l) & 1:
                            continue
                        # A vehicle near y_j means j was visited: never again.
                        seen = False
                        for i in range(r):
                            if facts[i] == l_:
                                seen = True
                        if seen:
                            continue
                        mem2 = memnext[k, mem, l_]
                        ml = moved_lead[mask, l_]
                        mh = moved_help[mask, l_]
                        for i in range(r):
                            f = facts[i]
                            if i == first_helper:
                                dv[i] = min(fd[k, q_ab, l_], fd[k, q_ba, l_])
                                ex[i] = False
                                lt[i] = ml
                                ht[i] = mh
                            elif f >= st0:
                                w = f - st0
                                dv[i] = start_d[w, l_]
                                ex[i] = True
                                lt[i] = lead_t[w, l_]
                                ht[i] = -np.inf
                            elif f == unknown:
                                dv[i] = -1.0
                                ex[i] = False
                                lt[i] = ml
                                ht[i] = mh
                            else:
                                dv[i] = rd[f, rdisk, l_]
                                ex[i] = False
                                lt[i] = ml
                                ht[i] = mh
                        dv[r] = dist[k, l_]
                        ex[r] = True
                        lt[r] = ml
                        ht[r] = mh
                        lam_l = lam[l_]
                        ds = dstar[l_, 0]
                        for ci in range(r + 1):
                            # Equal facts are interchangeable vehicles: take the first.
                            if 0 < ci < r and facts[ci] == facts[ci - 1]:
                                continue
                            tl = t + (dv[ci] / speed if dv[ci] >= 0.0 else 0.0)
                            tl_exact = tl if ex[ci] else math.inf
                            tl = max(tl, lt[ci], tnext)
                            s1 = _slot(tl, g0, dt, kk)
                            for hi in range(r + 1):
                                if hi == ci:
                                    continue
                                if 0 < hi < r and facts[hi] == facts[hi - 1] and hi - 1 != ci:
                                    continue
                                # The others keep their facts; the last lead, if it sits
                                # this visit out, is on y_k; the helper's entry goes last.
                                c = 0
                                for i in range(r):
                                    if i != ci and i != hi:
                                        y[c] = facts[i]
                                        c += 1
                                if ci != r and hi != r:
                                    y[c] = k
                                    c += 1
                                y[c] = unknown
                                f1 = _code(y, x, r, binom) * nm + mem2
                                v1 = v + gmin[l_, 0, s1] - lam_l
                                _offer(labels, layer + 1, l_, 0, f1, s1, v1, tl, here)
                                th = t + ((dv[hi] - ds) / speed if dv[hi] >= 0.0 else 0.0)
                                th = _helper_time(th, tl, tl_exact, ht[hi])
                                if th < 0.0:
                                    continue
                                s2 = _slot(th, g0, dt, kk)
                                y[c] = l_
                                f2 = _code(y, x, r, binom) * nm + mem2
                                v2 = v + gmax[l_, 0, s2] - lam_l
                                _offer(labels, layer + 1, l_, 0, f2, s2, v2, th, here)
    return _best_label(val, tail)
