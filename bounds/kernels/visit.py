"""One visit of the step model, compiled, and a sequence's value: what every kernel shares.

`apply_visit` uses exactly the expressions of `bounds.model.StepModel.visit` in the same order, so
a sequence the search reports replays to the same value.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from bounds.model import KernelArrays
from crh_opt.model.scalars import reward_scalar, step_probability_scalar


@nb.njit(cache=True)
def apply_visit(src: np.ndarray, dst: np.ndarray, t: float, j: int, a: int, b: int,
                arrays: KernelArrays) -> tuple[float, float, float]:
    """One visit of the step model: writes the positions it leaves to ``dst``.

    Parameters
    ----------
    src : numpy.ndarray
        Positions before the visit, (M, 2).
    dst : numpy.ndarray
        Output positions after it, (M, 2).
    t : float
        Start time of the visit.
    j : int
        Target.
    a : int
        Lead.
    b : int
        Helper.
    arrays : KernelArrays
        The model.

    Returns
    -------
    tuple
        (tau, collected reward, helper distance at tau).
    """
    m = src.shape[0]
    for i in range(m):
        dst[i, 0] = src[i, 0]
        dst[i, 1] = src[i, 1]
    yx = arrays.targets[j, 0]
    yy = arrays.targets[j, 1]
    dx = src[a, 0] - yx
    dy = src[a, 1] - yy
    da = math.sqrt(dx * dx + dy * dy)
    flight = da / arrays.speeds[a]
    tau = t + flight
    travel = arrays.speeds[b] * flight
    dx = src[b, 0] - yx
    dy = src[b, 1] - yy
    db = math.sqrt(dx * dx + dy * dy)
    if db > travel:
        h = db - travel
        f = travel / db
        dst[b, 0] = src[b, 0] + (yx - src[b, 0]) * f
        dst[b, 1] = src[b, 1] + (yy - src[b, 1]) * f
    else:
        h = 0.0
        dst[b, 0] = yx
        dst[b, 1] = yy
    dst[a, 0] = yx
    dst[a, 1] = yy
    p = step_probability_scalar(h, arrays.d_star[j, a, b], arrays.p_max[j, a, b],
                                arrays.p_min[j, a, b])
    r = reward_scalar(tau, arrays.r_max[j], arrays.deadline[j], arrays.alpha[j], arrays.beta[j])
    return tau, r * p, h


@nb.njit(cache=True)
def sequence_value(arrays: KernelArrays, seq: np.ndarray) -> tuple[float, float]:
    """Total reward and last visit time of a sequence (rows (target, pair index)).

    Parameters
    ----------
    arrays : KernelArrays
        The model.
    seq : numpy.ndarray
        The sequence, (K, 2).

    Returns
    -------
    tuple
        (total reward, time of the last visit).
    """
    m = arrays.positions.shape[0]
    pairs = arrays.pairs
    pos = arrays.positions.copy()
    tmp = np.empty((m, 2))
    t = arrays.start_time
    total = 0.0
    for k in range(seq.shape[0]):
        q = seq[k, 1]
        t, val, _h = apply_visit(pos, tmp, t, seq[k, 0], pairs[q, 0], pairs[q, 1], arrays)
        pos[:, :] = tmp
        total += val
    return total, t
