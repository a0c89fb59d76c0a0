"""The team plan's problem as the kernels read it: `TeamArrays`, float64/int64 contiguous arrays.

`team_arrays` gathers the decision vehicles and the active targets at t_k (`crh_opt.objective`'s
`TargetArrays` restricted to what the team model uses); `normalized` makes any such bundle
contiguous and of the kernels' dtypes.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from crh_opt.objective.expected import TargetArrays


class TeamArrays(NamedTuple):
    """Everything the team-plan kernels read, as float64/int64 contiguous arrays.

    Attributes
    ----------
    positions : numpy.ndarray
        Decision vehicles' positions at ``time``, (M, 2).
    speeds : numpy.ndarray
        Their speeds, (M,).
    time : float
        Absolute time t.
    mission_time : float
        T: a capture after T is worth 0.
    y : numpy.ndarray
        Active target positions, (N, 2).
    r_max, deadline, alpha, beta, size : numpy.ndarray
        Reward parameters (2) and disk radii, (N,) each.
    d_star, p_max, p_min, decay : numpy.ndarray
        Capture parameters per target and (lead, helper) pair, (N, M, M) each; or (N, 1, 1)
        when every pair of a target has the same value (`normalized` makes a broadcast
        (N, M, M) view so; the kernels read both through ``_kernels.pair_value``).
    single_p_min : numpy.ndarray
        Probability with no helper, (N,).
    need : numpy.ndarray
        Vehicles a capture of each target needs, lead included (b_j >= 2), (N,) int64.
    vanish : numpy.ndarray
        When each target disappears (``inf``: never), (N,): a capture from then on is worth 0.
    """

    positions: np.ndarray
    speeds: np.ndarray
    time: float
    mission_time: float
    y: np.ndarray
    r_max: np.ndarray
    deadline: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    size: np.ndarray
    d_star: np.ndarray
    p_max: np.ndarray
    p_min: np.ndarray
    decay: np.ndarray
    single_p_min: np.ndarray
    need: np.ndarray
    vanish: np.ndarray


def as_float64(a: ArrayLike) -> np.ndarray:
    """``a`` as a contiguous float64 array (no copy when it is one already)."""
    return np.ascontiguousarray(a, dtype=np.float64)


def as_int64_2d(a: ArrayLike) -> np.ndarray:
    """``a`` as a contiguous 2-D int64 array (rows: teams or routes)."""
    out = np.ascontiguousarray(a, dtype=np.int64)
    return out.reshape(out.shape[0], -1) if out.ndim != 2 else out


def team_arrays(
    targets: TargetArrays,
    positions: ArrayLike,
    speeds: ArrayLike,
    time: float,
    mission_time: float,
    need: ArrayLike | None = None,
    vanish: ArrayLike | None = None,
) -> TeamArrays:
    """Bundle the active targets and the decision vehicles for the kernels.

    Parameters
    ----------
    targets : TargetArrays
        The active targets, capture parameters over the decision vehicles
        (`crh_opt.crh.problem.target_arrays`); its capture offset, continuation and wait flag are
        not used (the team model times captures at the disk boundary and always waits).
    positions : array_like
        Vehicle positions at ``time``, (M, 2).
    speeds : array_like
        Vehicle speeds, (M,).
    time : float
        Absolute time t.
    mission_time : float
        T.
    need : array_like, optional
        Vehicles each capture needs, lead included, (N,); default 2 for every target (the
        simulator's rendezvous of two).
    vanish : array_like, optional
        When each target disappears, (N,); default never.

    Returns
    -------
    TeamArrays
        The bundle, with fresh contiguous float64 arrays.
    """
    return normalized(
        TeamArrays(
            positions=np.asarray(positions, dtype=float).reshape(-1, 2),
            speeds=np.asarray(speeds, dtype=float).reshape(-1),
            time=float(time),
            mission_time=float(mission_time),
            y=np.asarray(targets.positions, dtype=float).reshape(-1, 2),
            r_max=targets.r_max,
            deadline=targets.deadline,
            alpha=targets.alpha,
            beta=targets.beta,
            size=targets.size,
            d_star=targets.d_star,
            p_max=targets.p_max,
            p_min=targets.p_min,
            decay=targets.decay,
            single_p_min=targets.single_p_min,
            need=(np.full(np.asarray(targets.r_max).size, 2) if need is None
                  else np.asarray(need, dtype=np.int64)),
            vanish=(np.full(np.asarray(targets.r_max).size, np.inf) if vanish is None
                    else np.asarray(vanish, dtype=float)),
        )
    )


def normalized(a: TeamArrays) -> TeamArrays:
    """``a`` with every array contiguous, float64 or int64, in the kernels' shapes.

    One numba signature only: the same dtypes and layouts whatever the caller passed.
    """
    m, n = a.positions.shape[0], a.y.shape[0]
    return TeamArrays(
        positions=as_float64(a.positions).reshape(m, 2),
        speeds=as_float64(a.speeds).reshape(m),
        time=float(a.time),
        mission_time=float(a.mission_time),
        y=as_float64(a.y).reshape(n, 2),
        r_max=as_float64(a.r_max).reshape(n),
        deadline=as_float64(a.deadline).reshape(n),
        alpha=as_float64(a.alpha).reshape(n),
        beta=as_float64(a.beta).reshape(n),
        size=as_float64(a.size).reshape(n),
        d_star=_cube(a.d_star, n, m),
        p_max=_cube(a.p_max, n, m),
        p_min=_cube(a.p_min, n, m),
        decay=_cube(a.decay, n, m),
        single_p_min=as_float64(a.single_p_min).reshape(n),
        need=np.ascontiguousarray(a.need, dtype=np.int64).reshape(n),
        vanish=as_float64(a.vanish).reshape(n),
    )


def _cube(a: ArrayLike, n: int, m: int) -> np.ndarray:
    """A capture-parameter cube as (N, M, M) float64, or (N, 1, 1) if given so or broadcast.

    A view repeating one value per target over the pairs (zero strides on the pair axes, as
    `crh_opt.objective.targets.target_arrays` returns for large fleets) becomes its (N, 1, 1)
    values: the same numbers, without N M^2 of memory.
    """
    x = np.asarray(a)
    if x.ndim == 3 and x.shape[1] == x.shape[2] and (
        x.shape[1] == 1 or (x.shape[1] == m and x.strides[1] == 0 and x.strides[2] == 0)
    ) and x.shape[0] == n:
        return as_float64(x[:, :1, :1]).reshape(n, 1, 1)
    return as_float64(x).reshape(n, m, m)
