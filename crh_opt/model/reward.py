"""Target reward R_j(t), equation (2), in absolute mission time."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike


def reward(
    t: ArrayLike, r_max: ArrayLike, deadline: ArrayLike, alpha: ArrayLike, beta: ArrayLike
) -> np.ndarray:
    """Evaluate the reward function (2), broadcasting over all arguments.

    ``R(t) = r_max * (1 - alpha * t / deadline)`` for ``t <= deadline`` and
    ``R(t) = r_max * (1 - alpha) * exp(-beta * (t - deadline))`` after it.

    Parameters
    ----------
    t : array_like
        Absolute mission time(s) at which the reward is collected.
    r_max : array_like
        Initial reward R_max > 0.
    deadline : array_like
        Deadline D > 0.
    alpha : array_like
        Linear discount over [0, D], in (0, 1].
    beta : array_like
        Exponential decay rate after D, > 0.

    Returns
    -------
    numpy.ndarray
        R(t), same broadcast shape as the inputs.
    """
    t = np.asarray(t, dtype=float)
    r_max = np.asarray(r_max, dtype=float)
    deadline = np.asarray(deadline, dtype=float)
    alpha = np.asarray(alpha, dtype=float)
    beta = np.asarray(beta, dtype=float)
    before = r_max * (1.0 - alpha * t / deadline)
    # Clip the exponent at 0 so the unused branch never overflows for t far before D.
    after = r_max * (1.0 - alpha) * np.exp(-beta * np.maximum(t - deadline, 0.0))
    return np.where(t <= deadline, before, after)
