"""`KernelArrays`: the step model as contiguous arrays, the one argument of every kernel."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class KernelArrays(NamedTuple):
    """The step model as the compiled kernels (`bounds.kernels`) take it: one typed tuple.

    numba types a NamedTuple as a heterogeneous tuple, so every kernel takes this one argument
    instead of a dozen arrays in a fixed order.

    Attributes
    ----------
    positions : numpy.ndarray
        Vehicle positions at ``start_time``, float64 (M, 2).
    speeds : numpy.ndarray
        Vehicle speeds, float64 (M,).
    start_time : float
        t0.
    targets : numpy.ndarray
        Target points, float64 (N, 2).
    r_max, deadline, alpha, beta : numpy.ndarray
        Reward parameters of (2), float64 (N,) each.
    d_star, p_max, p_min : numpy.ndarray
        Capture parameters per (target, lead, helper), float64 (N, M, M).
    pairs : numpy.ndarray
        Ordered (lead, helper) pairs, int64 (P, 2).
    target_distances : numpy.ndarray
        ``|y_j - y_j'|``, float64 (N, N) (`StepModel.target_distances`).
    pair_speed : float
        W, the sum of the two largest speeds.
    """

    positions: np.ndarray
    speeds: np.ndarray
    start_time: float
    targets: np.ndarray
    r_max: np.ndarray
    deadline: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    d_star: np.ndarray
    p_max: np.ndarray
    p_min: np.ndarray
    pairs: np.ndarray
    target_distances: np.ndarray
    pair_speed: float

    def restricted(self, positions: np.ndarray, time: float, targets: np.ndarray
                   ) -> KernelArrays:
        """The same model started from another state, over a subset of its targets.

        Parameters
        ----------
        positions : numpy.ndarray
            Vehicle positions at ``time``, (M, 2).
        time : float
            The new start time.
        targets : numpy.ndarray
            Indices of the targets kept, in the order wanted.

        Returns
        -------
        KernelArrays
            Arrays of the restricted model (pairs and speeds unchanged).
        """
        k = np.asarray(targets, dtype=np.int64)
        f = np.ascontiguousarray
        return self._replace(
            positions=f(positions, dtype=np.float64), start_time=float(time),
            targets=f(self.targets[k]), r_max=f(self.r_max[k]), deadline=f(self.deadline[k]),
            alpha=f(self.alpha[k]), beta=f(self.beta[k]), d_star=f(self.d_star[k]),
            p_max=f(self.p_max[k]), p_min=f(self.p_min[k]),
            target_distances=f(self.target_distances[np.ix_(k, k)]))
