"""Event times, the helper-excess (Delta) DP and the node bounds of the exact search.

(docs/bounds.md, *The exact search*, 4.2-4.5.)

A node is a sequence of events (target j, lead a, helper h or FREE). Its vehicles' states are a
`Balls`: per vehicle the ball of its last event, that event's ``t0`` and ``tfar`` times, the ball
before it and its ``t0``. `event_times` extends the earliest-time recursion by one event,
`delta_step` the Delta DP; the node bounds add a bound on the future:

- `node_bound_m2`: two vehicles whose last paired event is known: V + W from it;
- `node_bound_split`: two vehicles before any paired event: the first paired event timed from
  both states, then W, and every remaining target once more as a FREE event;
- `node_bound_chain`: three vehicles, paired events in time order form a chain (W over
  `bounds.exact.tables.chain_legs`);
- `node_bound_multi`: any M, every remaining target at its best direct time.

Every rounding goes towards earlier times or larger values.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numba as nb
import numpy as np

from bounds.exact.kernels.future import w_lookup
from bounds.exact.kernels.scalars import EXCESS_MAX, NEG, reward_or_zero

if TYPE_CHECKING:
    from bounds.exact.tables import Tables


class Balls(NamedTuple):
    """Where each vehicle's last events put it (the earliest-time recursion's state).

    Attributes
    ----------
    vb : numpy.ndarray
        int64 (M,): ball of the vehicle's last event (2 j lead disk, 2 j + 1 helper disk,
        2 N + i its start).
    vt, vtf : numpy.ndarray
        (M,): that event's t0 and tfar.
    pb : numpy.ndarray
        int64 (M,): the ball before it (-1: none).
    pt : numpy.ndarray
        (M,): its t0.
    """

    vb: np.ndarray
    vt: np.ndarray
    vtf: np.ndarray
    pb: np.ndarray
    pt: np.ndarray


@nb.njit(cache=True)
def event_times(st: Balls, j: int, a: int, h: int, tb: Tables) -> tuple[float, float]:
    """(t0, tfar) of a new event (j, a, h) from the participants' states (h = FREE: lead only).

    Parameters
    ----------
    st : Balls
        Vehicle states.
    j, a, h : int
        Target, lead, helper (or FREE).
    tb : Tables
        Travel tables ``L1``, ``L1far``, ``L2`` and ``speed``.

    Returns
    -------
    tuple of float
        t0 (helper radii D*) and tfar (helper radii D* + EXCESS_MAX, 1-hop only).
    """
    t0 = 0.0
    tf = 0.0
    for role in range(2):
        i = a if role == 0 else h
        if i < 0:
            continue
        nb_ = 2 * j + role
        v = tb.speed[i]
        x = st.vt[i] + tb.L1[st.vb[i], nb_] / v
        if st.pb[i] >= 0:
            y = st.pt[i] + tb.L2[st.pb[i], st.vb[i], nb_] / v
            if y > x:
                x = y
        if x > t0:
            t0 = x
        x = st.vtf[i] + tb.L1far[st.vb[i], nb_] / v
        if x > tf:
            tf = x
    return t0, tf


@nb.njit(cache=True)
def delta_step(V0: np.ndarray, V1: np.ndarray, t0: float, tfar: float, j: int, free: bool,
               tb: Tables, big: int, out0: np.ndarray, out1: np.ndarray) -> None:
    """The Delta DP over one new event: out[g'] = max V[g] + R_j(t) p_c, g' = g + credit_c.

    Two layers are carried: V1 holds the sequences in which some event used a class >= ``big``
    (pass ``big`` > number of classes to keep everything in V0). A FREE event adds
    ``pfree_j R_j`` at the credited time and no credit.

    Parameters
    ----------
    V0, V1 : numpy.ndarray
        Parent's values (NEG where unreachable).
    t0, tfar : float
        The event's times.
    j : int
        Target.
    free : bool
        FREE event.
    tb : Tables
        Tables.
    big : int
        First class counted as big.
    out0, out1 : numpy.ndarray
        Child's values (written).
    """
    rpar, pfac, pfree, credit, dgrid, nxt, T = (tb.rpar, tb.pfac, tb.pfree, tb.credit,
                                                tb.dgrid, tb.nxt, tb.T)
    G = V0.shape[0]
    C = credit.shape[0]
    for g in range(G):
        out0[g] = NEG
        out1[g] = NEG
    for g in range(G):
        v0, v1 = V0[g], V1[g]
        if v0 <= NEG and v1 <= NEG:
            continue
        base = t0 - 2.0 * dgrid[g]
        if free:
            t = base if base > tfar else tfar
            val = reward_or_zero(t, rpar, j, T) * pfree[j]
            if v0 > NEG and v0 + val > out0[g]:
                out0[g] = v0 + val
            if v1 > NEG and v1 + val > out1[g]:
                out1[g] = v1 + val
            continue
        for c in range(C):
            t = base - credit[c]
            if t < tfar:
                t = tfar
            val = reward_or_zero(t, rpar, j, T) * pfac[j, c]
            k = nxt[g, c]
            if v0 > NEG:
                v = v0 + val
                if c >= big:
                    if v > out1[k]:
                        out1[k] = v
                elif v > out0[k]:
                    out0[k] = v
            if v1 > NEG:
                v = v1 + val
                if v > out1[k]:
                    out1[k] = v


@nb.njit(cache=True)
def node_bound_m2(V: np.ndarray, t0: float, tfar: float, j: int, rest: int, tb: Tables
                  ) -> float:
    """Two vehicles, last event paired (at j): max_g V[g] + W[rest, j, start].

    The start is the last paired event's time less its own credit: t0 - 2 Delta_g (Delta_g
    includes that credit), or tfar - EXCESS_MAX, whichever is later.

    Parameters
    ----------
    V : numpy.ndarray
        Delta DP of the prefix.
    t0, tfar : float
        Times of the last paired event.
    j : int
        Its target.
    rest : int
        Bitmask of the targets still to visit.
    tb : Tables
        Tables.

    Returns
    -------
    float
        The bound.
    """
    best = NEG
    floor = tfar - EXCESS_MAX
    for g in range(V.shape[0]):
        if V[g] <= NEG:
            continue
        start = t0 - 2.0 * tb.dgrid[g]
        if start < floor:
            start = floor
        val = V[g] + w_lookup(tb, rest, j, start)
        if val > best:
            best = val
    return best


@nb.njit(cache=True)
def _first_paired(st: Balls, shift: float, rest: int, k: int, a: int, h: int, tb: Tables
                  ) -> float:
    """Best value of k as the future's first paired event (a, h), plus W after it."""
    r2 = rest & ~(1 << k)
    t0, tf = event_times(st, k, a, h, tb)
    base = t0 - shift
    best = 0.0
    for c in range(tb.credit.shape[0]):
        tk = base - tb.credit[c]
        if tk < tf:
            tk = tf
        val = reward_or_zero(tk, tb.rpar, k, tb.T) * tb.pfac[k, c]
        ts = base - 2.0 * tb.credit[c]
        if ts < tf - EXCESS_MAX:
            ts = tf - EXCESS_MAX
        val += w_lookup(tb, r2, k, ts)
        if val > best:
            best = val
    return best


@nb.njit(cache=True)
def node_bound_split(V: np.ndarray, st: Balls, rest: int, tb: Tables) -> float:
    """Two vehicles before any paired event (or last together at different events).

    The future's FREE events are bounded one by one at their lead's earliest arrival; the first
    future paired event is timed from both vehicles' states, and W continues from it.

    Parameters
    ----------
    V : numpy.ndarray
        Delta DP of the prefix.
    st : Balls
        Vehicle states.
    rest : int
        Targets still to visit.
    tb : Tables
        Tables.

    Returns
    -------
    float
        The bound.
    """
    n = tb.rpar.shape[0]
    free_sum = 0.0
    for k in range(n):
        if rest >> k & 1:
            best_t = 1e300
            for a in range(2):
                _, tf = event_times(st, k, a, -1, tb)
                if tf < best_t:
                    best_t = tf
            free_sum += reward_or_zero(best_t, tb.rpar, k, tb.T) * tb.pfree[k]
    best = NEG
    for g in range(V.shape[0]):
        if V[g] <= NEG:
            continue
        fut = 0.0
        shift = 2.0 * tb.dgrid[g]
        for k in range(n):
            if not (rest >> k & 1):
                continue
            for a in range(2):
                val = _first_paired(st, shift, rest, k, a, 1 - a, tb)
                if val > fut:
                    fut = val
        val = V[g] + fut + free_sum
        if val > best:
            best = val
    return best


@nb.njit(cache=True)
def node_bound_chain(V: np.ndarray, st: Balls, rest: int, tb: Tables) -> float:
    """Three vehicles: V + the future's first paired event (timed from the states) + W from it.

    W is built over `bounds.exact.tables.chain_legs` (consecutive paired events in time order
    share a vehicle); FREE events are valued at ``pfree R(t_floor)`` wherever they fall, so their
    place in time does not matter.

    Parameters
    ----------
    V : numpy.ndarray
        Delta DP of the prefix.
    st : Balls
        Vehicle states.
    rest : int
        Remaining targets.
    tb : Tables
        Tables (W over the chain legs).

    Returns
    -------
    float
        The bound.
    """
    n = tb.rpar.shape[0]
    m = st.vb.shape[0]
    allfree = 0.0
    for k in range(n):
        if rest >> k & 1:
            allfree += reward_or_zero(tb.t_floor[k], tb.rpar, k, tb.T) * tb.pfree[k]
    best = NEG
    for g in range(V.shape[0]):
        if V[g] <= NEG:
            continue
        fut = allfree
        shift = 2.0 * tb.dgrid[g]
        for k in range(n):
            if not (rest >> k & 1):
                continue
            for a in range(m):
                for h in range(m):
                    if h == a:
                        continue
                    val = _first_paired(st, shift, rest, k, a, h, tb)
                    if val > fut:
                        fut = val
        val = V[g] + fut
        if val > best:
            best = val
    return best


@nb.njit(cache=True)
def _direct_times(st: Balls, rest: int, tb: Tables) -> tuple[np.ndarray, np.ndarray]:
    """(t0, tfar) of each remaining target for every lead and helper (or FREE), flown direct."""
    n = tb.rpar.shape[0]
    m = st.vb.shape[0]
    t0s = np.empty((n, m, m + 1))
    tfs = np.empty((n, m, m + 1))
    for k in range(n):
        if not (rest >> k & 1):
            continue
        for a in range(m):
            for h in range(-1, m):
                if h == a:
                    continue
                t0, tf = event_times(st, k, a, h, tb)
                t0s[k, a, h + 1] = t0
                tfs[k, a, h + 1] = tf
    return t0s, tfs


@nb.njit(cache=True)
def _best_direct(t0s: np.ndarray, tfs: np.ndarray, k: int, shift: float, tb: Tables) -> float:
    """Best value of target k at its direct time, over leads, helpers (FREE too) and classes."""
    m = t0s.shape[1]
    bk = 0.0
    for a in range(m):
        for h in range(-1, m):
            if h == a:
                continue
            t0, tf = t0s[k, a, h + 1], tfs[k, a, h + 1]
            if h < 0:
                t = t0 - shift
                if t < tf:
                    t = tf
                val = reward_or_zero(t, tb.rpar, k, tb.T) * tb.pfree[k]
                if val > bk:
                    bk = val
                continue
            for c in range(tb.credit.shape[0]):
                t = t0 - shift - tb.credit[c]
                if t < tf:
                    t = tf
                val = reward_or_zero(t, tb.rpar, k, tb.T) * tb.pfac[k, c]
                if val > bk:
                    bk = val
    return bk


@nb.njit(cache=True)
def node_bound_multi(V: np.ndarray, st: Balls, rest: int, tb: Tables) -> float:
    """Any M: max_g V[g] + sum over remaining targets of their best value at their direct time.

    Parameters
    ----------
    V : numpy.ndarray
        Delta DP of the prefix.
    st : Balls
        Vehicle states.
    rest : int
        Bitmask of the remaining targets.
    tb : Tables
        Tables.

    Returns
    -------
    float
        The bound.
    """
    n = tb.rpar.shape[0]
    t0s, tfs = _direct_times(st, rest, tb)
    best = NEG
    for g in range(V.shape[0]):
        if V[g] <= NEG:
            continue
        shift = 2.0 * tb.dgrid[g]
        fut = 0.0
        for k in range(n):
            if rest >> k & 1:
                fut += _best_direct(t0s, tfs, k, shift, tb)
        val = V[g] + fut
        if val > best:
            best = val
    return best
