"""Continuation values for the ``lookahead`` formulations.

The paper's J sums every target's term as if both vehicles could serve each target first, so
positions between several targets score well and the pair hovers there (Section III's
oscillation). The lookahead formulations instead score the best *first* target plus what the
pair can still collect afterwards:

``J(w) = max_j [ R_j(tau_j) p_j(d_j) + discount * V_j(t_j) ]``

where t_j is the instant the helper reaches y_j after the capture, and V_j(t) is the best total
reward of the other active targets for a pair that is together at y_j at time t and then flies
between target points at the slower vehicle's speed, entering each disk at its boundary and
capturing with the target's best p_max over the alive pairs. V_j is computed exactly over all
visiting orders of the ``exact`` targets nearest to y_j (the rest are ignored, so V_j is a lower
bound of that model when more targets remain), on a time grid covering every t_j P_k can produce,
and interpolated linearly.
"""

from __future__ import annotations

import itertools

import numpy as np

from crh_opt.model.reward import reward
from crh_opt.objective.expected import Continuation, TargetArrays

GRID_POINTS = 128


def pair_p_max(targets: TargetArrays) -> np.ndarray:
    """Each target's best capture probability over the alive pairs, shape (N,).

    Parameters
    ----------
    targets : TargetArrays
        Targets with capture parameters over the alive vehicles.

    Returns
    -------
    numpy.ndarray
        ``max_{a != b} p_max[j, a, b]``, or ``single_p_min`` with one vehicle alive.
    """
    m = targets.p_max.shape[-1]
    if m < 2:
        return np.array(targets.single_p_min, dtype=float)
    off = ~np.eye(m, dtype=bool)
    return targets.p_max[:, off].max(axis=-1)


def continuation(
    targets: TargetArrays,
    positions: np.ndarray,
    speeds: np.ndarray,
    start: float,
    reach: np.ndarray,
    exact: int = 5,
    discount: float = 1.0,
) -> Continuation:
    """Tabulate V_j(t) for every active target j (see the module docstring).

    Parameters
    ----------
    targets : TargetArrays
        The active targets.
    positions : numpy.ndarray
        Alive vehicles' positions at t_k, shape (M, 2).
    speeds : numpy.ndarray
        Their speeds, shape (M,).
    start : float
        t_k + H_k: the earliest instant J's terms refer to.
    reach : numpy.ndarray
        Distance each vehicle covers over H_k, shape (M,).
    exact : int
        How many of the nearest other targets V_j enumerates orders over.
    discount : float
        Weight of V_j in J.

    Returns
    -------
    Continuation
        Time grid and values, shape (N, GRID_POINTS).
    """
    y = targets.positions
    n = targets.count
    v = float(np.min(speeds))
    # Longest possible wait before the pair is together at some y_j: lead and helper each cover
    # at most (distance now + reach) after t_k + H_k.
    far = float((np.hypot(*(positions[:, None, :] - y[None]).transpose(2, 0, 1))
                 + reach[:, None]).max()) if n else 0.0
    times = np.linspace(start, start + 2.0 * far / v + 1.0, GRID_POINTS)
    values = np.zeros((n, GRID_POINTS))
    p = pair_p_max(targets)
    leg = np.hypot(*(y[:, None, :] - y[None, :, :]).transpose(2, 0, 1))
    for j in range(n):
        rest = [k for k in np.argsort(leg[j], kind="stable") if k != j][:exact]
        if not rest:
            continue
        orders = np.array(list(itertools.permutations(rest)))  # (P, r)
        prev = np.concatenate([np.full((orders.shape[0], 1), j), orders[:, :-1]], axis=1)
        legs = np.maximum(leg[prev, orders] - targets.size[orders], 0.0) / v
        arrive = times[:, None, None] + np.cumsum(legs, axis=1)[None]  # (K, P, r)
        r = reward(arrive, targets.r_max[orders], targets.deadline[orders],
                   targets.alpha[orders], targets.beta[orders])
        values[j] = (r * p[orders]).sum(axis=-1).max(axis=-1)
    return Continuation(times=times, values=values, discount=discount)
