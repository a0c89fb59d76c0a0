"""The simulator's two model functions as compiled scalars: R_j(t) of (2) and p(d) of (5)/(12).

They transcribe `crh_opt.model.reward` and the capture probability of `crh_opt.model.capture`
(tests/test_exact_bound.py checks them against the toolkit's own) so that every kernel of the
exact search shares one definition.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

# "No value": a node bound or DP entry that no plan reaches.
NEG = -1e300
# Helper index of a FREE event: its helper is farther than D*_j + EXCESS_MAX (or absent).
FREE = -1
# Largest helper excess over D*_j the Delta DP covers; beyond it an event counts as FREE.
EXCESS_MAX = 1.0


@nb.njit(cache=True, inline="always")
def reward(t: float, r_max: float, deadline: float, alpha: float, beta: float) -> float:
    """R_j(t) of equation (2).

    Parameters
    ----------
    t : float
        Absolute time.
    r_max, deadline, alpha, beta : float
        The target's parameters.

    Returns
    -------
    float
        The reward at ``t``.
    """
    if t <= deadline:
        return r_max * (1.0 - alpha * t / deadline)
    return r_max * (1.0 - alpha) * math.exp(-beta * (t - deadline))


@nb.njit(cache=True, inline="always")
def probability(d: float, d_star: float, p_max: float, p_min: float, decay: float) -> float:
    """p(d) of equation (5) with g of (12): p_max below d*, then exponential towards p_min.

    Parameters
    ----------
    d : float
        Helper distance (>= 0).
    d_star, p_max, p_min, decay : float
        Capture parameters of the (target, lead, helper) triple.

    Returns
    -------
    float
        The capture probability.
    """
    if d < d_star:
        return p_max
    return p_min + (p_max - p_min) * math.exp(-decay * (d - d_star))


@nb.njit(cache=True, inline="always")
def reward_or_zero(t: float, rpar: np.ndarray, j: int, mission_time: float) -> float:
    """R_j(t), or 0 for a visit after the mission time (it does not count).

    Parameters
    ----------
    t : float
        Visit time.
    rpar : numpy.ndarray
        (N, 4): r_max, deadline, alpha, beta per target.
    j : int
        Target.
    mission_time : float
        T.

    Returns
    -------
    float
        The reward.
    """
    if t > mission_time:
        return 0.0
    return reward(t, rpar[j, 0], rpar[j, 1], rpar[j, 2], rpar[j, 3])
