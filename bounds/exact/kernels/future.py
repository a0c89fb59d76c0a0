r"""The future table W of two (and three) vehicles (docs/bounds.md, *The exact search*, 4.4-4.5).

``W[S, j, m]`` bounds what the targets of S can add after a paired event at target j whose
credited time (its time less its own credit) is at least ``m * slot``. It is a backward DP over
subsets (increasing bitmask: ``S \ {k} < S``), slot by slot, maximising over the next event k
and its helper-excess class; consecutive paired events are at least ``leg[j, k]`` apart less the
two credits; a FREE event is valued at ``pfree_k R_k(t + free_leg[j, k])`` without moving the
pair (removing it from a plan leaves a feasible plan). Times are rounded down to slots (W does
not increase in time); beyond the last slot ``tail[S]`` bounds it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numba as nb
import numpy as np

from bounds.exact.kernels.scalars import reward_or_zero

if TYPE_CHECKING:
    from bounds.exact.tables import Tables


class FutureSpec(NamedTuple):
    """The inputs of `future_table`.

    Attributes
    ----------
    leg : numpy.ndarray
        (N, N) lower bounds on the time between consecutive paired events.
    free_leg : numpy.ndarray
        (N, N) lower bound on a FREE event's lead flight from j's balls into k's disk.
    rpar : numpy.ndarray
        (N, 4) reward parameters.
    pfac : numpy.ndarray
        (N, C) probability bound per helper-excess class.
    pfree : numpy.ndarray
        (N,) probability bound of a FREE event.
    credit : numpy.ndarray
        (C,) time credit per class.
    t_floor : numpy.ndarray
        (N,) earliest visit time of each target.
    mission_time : float
        T.
    slot : float
        Slot width.
    nslots : int
        Number of slots.
    tail : numpy.ndarray
        (2^N,) bound of W beyond its last slot.
    """

    leg: np.ndarray
    free_leg: np.ndarray
    rpar: np.ndarray
    pfac: np.ndarray
    pfree: np.ndarray
    credit: np.ndarray
    t_floor: np.ndarray
    mission_time: float
    slot: float
    nslots: int
    tail: np.ndarray


@nb.njit(cache=True)
def future_table(spec: FutureSpec) -> np.ndarray:
    """W[S, j, m] (module docstring).

    Parameters
    ----------
    spec : FutureSpec
        Legs, values and the slot grid.

    Returns
    -------
    numpy.ndarray
        (2^N, N, nslots).
    """
    leg, free_leg, rpar, pfac = spec.leg, spec.free_leg, spec.rpar, spec.pfac
    pfree, credit, t_floor, tail = spec.pfree, spec.credit, spec.t_floor, spec.tail
    T, slot, nslots = spec.mission_time, spec.slot, spec.nslots
    n = leg.shape[0]
    nc = credit.shape[0]
    full = 1 << n
    W = np.zeros((full, n, nslots))
    for s in range(1, full):  # S \ {k} < S numerically, so it is done before S
        for j in range(n):
            if s >> j & 1:
                continue
            for m in range(nslots):
                t = m * slot
                best = 0.0
                for k in range(n):
                    if not (s >> k & 1):
                        continue
                    rest = s & ~(1 << k)
                    base = t + leg[j, k]
                    for c in range(nc):
                        tk = base - credit[c]
                        if tk < t_floor[k]:
                            tk = t_floor[k]
                        val = reward_or_zero(tk, rpar, k, T) * pfac[k, c]
                        if rest != 0:
                            ts = base - 2.0 * credit[c]
                            if ts < 0.0:
                                ts = 0.0
                            ms = int(ts / slot)
                            val += tail[rest] if ms >= nslots else W[rest, k, ms]
                        if val > best:
                            best = val
                    # k as a FREE event: its lead flies from j; the pair's state is kept.
                    tk = t + free_leg[j, k]
                    if tk < t_floor[k]:
                        tk = t_floor[k]
                    val = reward_or_zero(tk, rpar, k, T) * pfree[k]
                    if rest != 0:
                        val += W[rest, j, m]
                    if val > best:
                        best = val
                W[s, j, m] = best
    return W


@nb.njit(cache=True, inline="always")
def w_lookup(tb: Tables, s: int, j: int, t: float) -> float:
    """W[S, j] at credited time t, rounded down to its slot; the tail bound beyond it.

    Parameters
    ----------
    tb : Tables
        The tables (``W``, ``tail``, ``slot``).
    s : int
        Bitmask of the remaining targets.
    j : int
        Target of the last paired event.
    t : float
        Credited time.

    Returns
    -------
    float
        The bound.
    """
    if s == 0:
        return 0.0
    if t < 0.0:
        t = 0.0
    m = int(t / tb.slot)
    if m >= tb.W.shape[2]:
        return tb.tail[s]
    return tb.W[s, j, m]
