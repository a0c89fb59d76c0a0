"""Per-mission tables of the exact search's node bounds (docs/bounds.md, *The exact search*, 4).

`build_tables` precomputes once per mission: the ball travel tables (`bounds.exact.kernels.
geometry`), the helper-excess classes and their probability bounds, the cumulative-credit grid
of the Delta DP and, for M <= 3, the future table W (`bounds.exact.kernels.future`). `Tables` is
a NamedTuple: the compiled kernels take it as one argument.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from bounds.exact.kernels.future import FutureSpec, future_table
from bounds.exact.kernels.geometry import one_hop, two_hop
from bounds.exact.kernels.scalars import EXCESS_MAX, reward
from bounds.exact.mission import SLOT, Mission

# W ends where all targets together are worth at most this (absolute); beyond, `tail` bounds it.
TAIL_WORTH = 0.02


class Tables(NamedTuple):
    """Everything the kernels need, precomputed once per mission.

    Attributes
    ----------
    L1, L1far, L2 : numpy.ndarray
        Travel bounds between balls (helper radius D* / D* + EXCESS_MAX; L2 with D*).
    speed : numpy.ndarray
        Vehicle speeds.
    rpar : numpy.ndarray
        (N, 4): r_max, deadline, alpha, beta.
    T : float
        Mission time.
    credit : numpy.ndarray
        Time credit per helper-excess class (C,).
    pfac : numpy.ndarray
        (N, C): probability bound per class.
    pfree : numpy.ndarray
        (N,): probability bound of a FREE event.
    dgrid : numpy.ndarray
        Cumulative credit grid (G,).
    nxt : numpy.ndarray
        int64 (G, C): grid index of Delta_g + credit_c rounded up.
    W : numpy.ndarray
        Future table (2^N, N, S) for M <= 3 (a (1, 1, 1) dummy otherwise).
    slot : float
        Slot width of W.
    tail : numpy.ndarray
        (2^N,): sum_{j in S} R_j(t_cap) p_max,j, the bound of W beyond its last slot.
    t_floor : numpy.ndarray
        Earliest time each target's disk can be reached at all (N,).
    leg : numpy.ndarray
        (N, N) paired-leg bound of W.
    """

    L1: np.ndarray
    L1far: np.ndarray
    L2: np.ndarray
    speed: np.ndarray
    rpar: np.ndarray
    T: float
    credit: np.ndarray
    pfac: np.ndarray
    pfree: np.ndarray
    dgrid: np.ndarray
    nxt: np.ndarray
    W: np.ndarray
    slot: float
    tail: np.ndarray
    t_floor: np.ndarray
    leg: np.ndarray


def credit_grid() -> np.ndarray:
    """Class edges g_0 = 0 < g_1 < ... = EXCESS_MAX of the helper excess delta.

    Returns
    -------
    numpy.ndarray
        Edges; class 0 is delta = 0, class c >= 1 covers [g_{c-1}, g_c].
    """
    g = [0.0, 0.004, 0.01, 0.025, 0.05, 0.1, 0.2, 0.35, 0.5, 0.75, 1.0]
    return np.array([x for x in g if x <= EXCESS_MAX])


def delta_grid(cap: float) -> np.ndarray:
    """Grid of the cumulative credit Delta (values are rounded up to it; ``cap`` last).

    Parameters
    ----------
    cap : float
        Largest possible credit (N * EXCESS_MAX).

    Returns
    -------
    numpy.ndarray
        Increasing grid starting at 0.
    """
    parts = [np.arange(0.0, 0.2, 0.004), np.arange(0.2, 0.5, 0.01), np.arange(0.5, 2.0, 0.05),
             np.arange(2.0, cap, 0.25)]
    g = np.concatenate(parts)
    g = g[g < cap]
    return np.append(g, cap)


def ball_table(mission: Mission, helper_radius: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centres and radii of all balls: 2 j (lead disk), 2 j + 1 (helper disk), 2 N + i (start).

    Parameters
    ----------
    mission : Mission
        The mission.
    helper_radius : numpy.ndarray
        Helper-disk radius per target.

    Returns
    -------
    tuple of numpy.ndarray
        centres (2N + M, 2) and radii (2N + M,).
    """
    n, m = mission.num_targets, mission.num_vehicles
    c = np.zeros((2 * n + m, 2))
    r = np.zeros(2 * n + m)
    c[0:2 * n:2] = mission.y
    c[1:2 * n:2] = mission.y
    r[0:2 * n:2] = mission.size
    r[1:2 * n:2] = helper_radius
    c[2 * n:] = mission.x0
    return c, r


def radius_tables(mission: Mission, eta: float) -> tuple[np.ndarray, np.ndarray]:
    """L1, L2 with helper radius D*_j + eta (floors of plans whose helpers stay within it).

    Parameters
    ----------
    mission : Mission
        The mission.
    eta : float
        Helper excess allowed.

    Returns
    -------
    tuple of numpy.ndarray
        (L1, L2).
    """
    c, r = ball_table(mission, mission.helper_radius() + eta)
    return one_hop(c, r), two_hop(c, r, 2 * mission.num_targets)


def build_tables(mission: Mission) -> Tables:
    """Precompute the travel tables, the delta classes and (for M <= 3) the future table.

    Parameters
    ----------
    mission : Mission
        The mission.

    Returns
    -------
    Tables
        The tables.
    """
    n, m = mission.num_targets, mission.num_vehicles
    dstar = mission.helper_radius()
    c, r = ball_table(mission, dstar)
    _, rfar = ball_table(mission, dstar + EXCESS_MAX)
    credit = credit_grid()
    pfac = np.zeros((n, len(credit)))
    pfree = np.zeros(n)
    for j in range(n):
        pfac[j, 0] = mission.prob_bound(j, 0.0)
        for k in range(1, len(credit)):
            pfac[j, k] = mission.prob_bound(j, dstar[j] + credit[k - 1])
        pfree[j] = mission.prob_bound(j, dstar[j] + EXCESS_MAX)
    dgrid = delta_grid(EXCESS_MAX * n + 1e-9)
    nxt = np.zeros((len(dgrid), len(credit)), dtype=np.int64)
    for g in range(len(dgrid)):
        for k in range(len(credit)):
            idx = int(np.searchsorted(dgrid, dgrid[g] + credit[k] - 1e-12))
            nxt[g, k] = min(idx, len(dgrid) - 1)
    rpar = np.stack([mission.r_max, mission.deadline, mission.alpha, mission.beta], axis=1)
    t_floor = mission.earliest_visit()
    leg = future_legs(mission, dstar) if m == 2 else chain_legs(mission, dstar)
    W, tail = np.zeros((1, 1, 1)), np.zeros(1)
    if m <= 3:
        W, tail = _future(mission, FutureSpec(
            leg, _free_legs(mission, dstar), rpar, pfac, pfree, credit, t_floor,
            float(mission.mission_time), SLOT, 0, tail))
    return Tables(L1=one_hop(c, r), L1far=one_hop(c, rfar), L2=two_hop(c, r, 2 * n),
                  speed=mission.speed.astype(float), rpar=rpar, T=float(mission.mission_time),
                  credit=credit, pfac=pfac, pfree=pfree, dgrid=dgrid, nxt=nxt, W=W, slot=SLOT,
                  tail=tail, t_floor=t_floor, leg=leg)


def _free_legs(mission: Mission, dstar: np.ndarray) -> np.ndarray:
    """A FREE event's lead flight from j's balls into k's disk (two vehicles); none for three.

    With three vehicles a FREE event's lead may be the vehicle not in the chain, so only the
    target's earliest visit bounds its time (a leg of -1e9 is floored there).
    """
    if mission.num_vehicles != 2:
        return np.full((mission.num_targets, mission.num_targets), -1e9)
    dist = np.hypot(*(mission.y[:, None, :] - mission.y[None, :, :]).transpose(2, 0, 1))
    return np.maximum(dist - mission.size[None, :] - dstar[:, None], 0.0) / mission.speed.max()


def _future(mission: Mission, spec: FutureSpec) -> tuple[np.ndarray, np.ndarray]:
    """W and its tail: the slot grid ends at t_cap, where everything left is worth <= 0.02."""
    n = mission.num_targets
    pmax = spec.pfac[:, 0]
    t_cap = tail_time(spec.rpar, pmax, float(mission.mission_time))
    nslots = math.ceil(t_cap / spec.slot) + 1
    tail = np.zeros(1 << n)
    for s in range(1 << n):
        tail[s] = sum(mission.reward_at(j, t_cap) * pmax[j] for j in range(n) if s >> j & 1)
    return future_table(spec._replace(nslots=nslots, tail=tail)), tail


def tail_time(rpar: np.ndarray, pmax: np.ndarray, mission_time: float,
              eps: float = TAIL_WORTH) -> float:
    """First whole time after the last deadline at which all targets are worth <= ``eps`` (or T).

    Parameters
    ----------
    rpar : numpy.ndarray
        (N, 4) reward parameters.
    pmax : numpy.ndarray
        Probability bounds.
    mission_time : float
        T.
    eps : float
        Absolute worth.

    Returns
    -------
    float
        t_cap <= T.
    """
    t = float(rpar[:, 1].max())
    while t < mission_time:
        tot = sum(float(reward(t, *rpar[j])) * pmax[j] for j in range(len(pmax)))
        if tot <= eps:
            return t
        t += 1.0
    return mission_time


def future_legs(mission: Mission, dstar: np.ndarray) -> np.ndarray:
    """Two vehicles: bound on the time between consecutive paired events, whoever leads.

    For events at j then k, one vehicle leads k (ends in k's disk), the other helps; at j one
    was in j's disk and the other in its helper disk. The leg takes at least the minimum over
    the role patterns of the slower vehicle's (distance - radii)^+ / V.

    Parameters
    ----------
    mission : Mission
        The mission (two vehicles).
    dstar : numpy.ndarray
        Helper radii D*_j.

    Returns
    -------
    numpy.ndarray
        (N, N) leg times.
    """
    n = mission.num_targets
    v = mission.speed
    out = np.zeros((n, n))
    for j in range(n):
        for k in range(n):
            dist = float(np.hypot(*(mission.y[j] - mission.y[k])))
            best = math.inf
            for lead_j in range(2):
                for lead_k in range(2):
                    worst = 0.0
                    for i in range(2):
                        rj = mission.size[j] if i == lead_j else dstar[j]
                        rk = mission.size[k] if i == lead_k else dstar[k]
                        worst = max(worst, max(dist - rj - rk, 0.0) / v[i])
                    best = min(best, worst)
            out[j, k] = best
    return out


def chain_legs(mission: Mission, dstar: np.ndarray) -> np.ndarray:
    """Three vehicles: bound on the time between consecutive paired events (in time order).

    Two paired events of three vehicles share a vehicle (2 + 2 > 3); it flies from one of the
    first target's balls to one of the second's, at worst between the two helper disks:
    ``(|y_j - y_k| - D*_j - D*_k)^+ / V_max``.

    Parameters
    ----------
    mission : Mission
        The mission.
    dstar : numpy.ndarray
        Helper radii D*_j.

    Returns
    -------
    numpy.ndarray
        (N, N) leg times.
    """
    dist = np.hypot(*(mission.y[:, None, :] - mission.y[None, :, :]).transpose(2, 0, 1))
    return np.maximum(dist - dstar[:, None] - dstar[None, :], 0.0) / mission.speed.max()
