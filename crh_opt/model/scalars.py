"""Compiled scalar twins of the reward (2) and the capture probabilities (5), (12).

`crh_opt.model.reward.reward` and `crh_opt.model.capture` are the numpy definitions; the compiled
evaluators (`solvers.pointwise`, `bounds.kernels`) call these instead of transcribing them. The
expressions are the numpy ones, term for term, so both round alike; kept out of
`crh_opt.model.reward` so that importing the core does not import numba.
"""

from __future__ import annotations

import math

import numba as nb


@nb.njit(cache=True)
def reward_scalar(t: float, r_max: float, deadline: float, alpha: float, beta: float) -> float:
    """R(t) of (2) for one target, as `crh_opt.model.reward.reward`.

    Parameters
    ----------
    t : float
        Absolute time of the capture.
    r_max : float
        R_max.
    deadline : float
        Deadline D.
    alpha : float
        Linear discount over [0, D].
    beta : float
        Exponential decay rate after D.

    Returns
    -------
    float
        The reward.
    """
    if t <= deadline:
        return r_max * (1.0 - alpha * t / deadline)
    return r_max * (1.0 - alpha) * math.exp(-beta * max(t - deadline, 0.0))


@nb.njit(cache=True)
def capture_probability_scalar(d: float, d_star: float, p_max: float, p_min: float,
                               decay: float) -> float:
    """p(d) of (5)/(12) for one helper distance, as `crh_opt.model.capture.capture_probability`.

    Parameters
    ----------
    d : float
        Helper distance at the capture instant.
    d_star : float
        Threshold distance d*.
    p_max : float
        Probability within d*.
    p_min : float
        Limit as d goes to infinity.
    decay : float
        Exponential rate of g.

    Returns
    -------
    float
        The probability.
    """
    if d < d_star:
        return p_max
    return p_min + (p_max - p_min) * math.exp(-decay * max(d - d_star, 0.0))


@nb.njit(cache=True)
def step_probability_scalar(d: float, d_star: float, p_max: float, p_min: float) -> float:
    """The step model's probability, as `crh_opt.model.capture.step_probability`.

    Parameters
    ----------
    d : float
        Helper distance at the capture instant.
    d_star : float
        Threshold distance.
    p_max : float
        Probability inside the threshold.
    p_min : float
        Probability outside it.

    Returns
    -------
    float
        ``p_max`` if ``d < d_star`` else ``p_min``.
    """
    return p_max if d < d_star else p_min
