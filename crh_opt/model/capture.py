"""Capture probability p(d), equation (5) with g generalising (12).

``p(d) = p_max`` for ``d < d_star``; otherwise
``p(d) = p_min + (p_max - p_min) * exp(-decay * (d - d_star))``, so that g(d_star) = p_max and
g(inf) = p_min. With ``p_min = 0`` this is exactly the paper's (12). The step model of the bounds,
``p_step(d) = p_max if d < d_star else p_min``, is `step_probability`. Who captures with a
lead, the proximity set Z_j^b, is `helpers_of` (the simulator's rule, shared by the baselines).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike


def capture_probability(
    d: ArrayLike, d_star: ArrayLike, p_max: ArrayLike, p_min: ArrayLike, decay: ArrayLike
) -> np.ndarray:
    """Evaluate (5)/(12) at helper distance(s) ``d``, broadcasting over all arguments.

    Parameters
    ----------
    d : array_like
        Distance of the second vehicle from the target at the capture instant (>= 0).
    d_star : array_like
        Threshold distance d* below which the probability is ``p_max``.
    p_max : array_like
        Maximum capture probability.
    p_min : array_like
        Limit of the probability as ``d`` goes to infinity.
    decay : array_like
        Exponential rate of g (the paper's alpha = 2 in (12)).

    Returns
    -------
    numpy.ndarray
        The probability, same broadcast shape as the inputs.
    """
    d = np.asarray(d, dtype=float)
    d_star = np.asarray(d_star, dtype=float)
    p_max = np.asarray(p_max, dtype=float)
    p_min = np.asarray(p_min, dtype=float)
    decay = np.asarray(decay, dtype=float)
    g = p_min + (p_max - p_min) * np.exp(-decay * np.maximum(d - d_star, 0.0))
    return np.where(d < d_star, p_max, g)


def step_probability(
    d: ArrayLike, d_star: ArrayLike, p_max: ArrayLike, p_min: ArrayLike
) -> np.ndarray:
    """The step model: ``p_max`` if ``d < d_star`` else ``p_min`` (what (5) approximates).

    Parameters
    ----------
    d : array_like
        Helper distance at the capture instant.
    d_star : array_like
        Threshold distance.
    p_max : array_like
        Probability inside the threshold.
    p_min : array_like
        Probability outside it.

    Returns
    -------
    numpy.ndarray
        The step probability.
    """
    d = np.asarray(d, dtype=float)
    return np.where(d < np.asarray(d_star, dtype=float), p_max, p_min).astype(float)


def helpers_of(others: Sequence[int], dist: np.ndarray, speeds: np.ndarray,
               need: int) -> tuple[list[int], int]:
    """The simulator's helpers of a lead among ``others``, and the one that sets p.

    Parameters
    ----------
    others : sequence of int
        Candidate helpers, in priority order for ties.
    dist : numpy.ndarray
        Distance of each vehicle to the target, indexed like ``others``' values.
    speeds : numpy.ndarray
        Speeds, indexed the same way.
    need : int
        b_j: the lead and ``need - 1`` helpers.

    Returns
    -------
    tuple
        The ``need - 1`` helpers nearest by travel time (stable order), and the farthest of
        them by distance (the first of equals); ``([], -1)`` if there are too few.
    """
    cand = list(others)
    if len(cand) < need - 1:
        return [], -1
    order = sorted(range(len(cand)), key=lambda k: (dist[cand[k]] / speeds[cand[k]], k))
    helpers = [cand[k] for k in order[: need - 1]]
    far = helpers[0]
    for h in helpers[1:]:
        if dist[h] > dist[far]:
            far = h
    return helpers, far
