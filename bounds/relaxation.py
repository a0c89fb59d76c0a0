"""What every relaxation of the step model starts from: visit-time lower bounds and value ceilings.

``E_j``, the earliest visit of target j; the position times ``T_k``, lower bounds on the time of
the k-th visit of any sequence; the pair times ``P_jj'``, on the later of the visits to j and
j'; and the value ceilings ``F_j(T)``, the most target j can collect if visited at ``tau >= T``.
A target visited k-th collects at most ``F_j(T_k)``, for pairs and teams of b alike. The
derivation is in docs/bounds.md, *Visit-time lower bounds and value ceilings*.
"""

from __future__ import annotations

import numpy as np

from bounds.model import StepModel, t_plus
from crh_opt.model import reward


def position_times(model: StepModel) -> np.ndarray:
    """Lower bounds ``T_k`` on the time of the k-th visit, k = 1..N (docs/bounds.md).

    Parameters
    ----------
    model : StepModel
        The model (N >= 1).

    Returns
    -------
    numpy.ndarray
        ``T``, shape (N,), non-decreasing.
    """
    n = model.num_targets
    d, dtt = model.vehicle_distances, model.target_distances
    w = model.pair_speed
    r = d.min(axis=0)
    off = dtt + np.diag(np.full(n, np.inf))
    nn = np.minimum(r, off.min(axis=1)) if n > 1 else r.copy()
    order = np.argsort(nn, kind="stable")
    rank = np.empty(n, dtype=np.int64)
    rank[order] = np.arange(n)
    pref = np.concatenate(([0.0], np.cumsum(nn[order])))
    k = np.arange(1, n + 1)[:, None]                      # (N, 1)
    # Sum of the k-1 smallest nn excluding c: pref[k-1] if c is not among them, else pref[k]-nn_c.
    among = rank[None, :] < (k - 1)
    s = r[None, :] + np.where(among, pref[k] - nn[None, :], pref[k - 1])
    tree = s.min(axis=1)
    tree[-1] = max(tree[-1], model.tree_length)
    t = np.maximum(t_plus(model.start_time, tree / w), np.sort(model.earliest_arrival))
    if n >= 2:
        rows = np.sort(pair_time_matrix(model), axis=1)    # diagonal (inf) sorts last
        t[1:] = np.maximum(t[1:], rows[:, : n - 1].min(axis=0))
    return np.maximum.accumulate(t)


def pair_time_matrix(model: StepModel) -> np.ndarray:
    """Pair times ``P_jj'`` (docs/bounds.md), symmetric, ``inf`` on the diagonal.

    Parameters
    ----------
    model : StepModel
        The model.

    Returns
    -------
    numpy.ndarray
        ``P``, shape (N, N).
    """
    n = model.num_targets
    d, dtt = model.vehicle_distances, model.target_distances
    v = model.speeds
    arrive = d / v[:, None]                                   # (M, N): A_aj - t0
    near = np.minimum(d[:, :, None], d[:, None, :])           # (M, N, N)
    same = ((near + dtt[None, :, :]) / v[:, None, None]).min(axis=0)
    split = np.full((n, n), np.inf)
    for a, b in model.pairs:
        np.minimum(split, np.maximum(arrive[a][:, None], arrive[b][None, :]), out=split)
    split = np.minimum(split, split.T)                        # either target may go first
    r = d.min(axis=0)
    tree = np.minimum(r[:, None] + r[None, :], np.minimum(r[:, None], r[None, :]) + dtt)
    p = t_plus(model.start_time, np.maximum(np.minimum(same, split), tree / model.pair_speed))
    np.fill_diagonal(p, np.inf)
    return p


def pair_thresholds(model: StepModel) -> tuple[np.ndarray, ...]:
    """``A_ab``, ``B_ab``, ``p_max`` and ``p_min`` per (target, ordered pair), each (N, P).

    Parameters
    ----------
    model : StepModel
        The model.

    Returns
    -------
    tuple of numpy.ndarray
        ``(A, B, pmax, pmin)`` (docs/bounds.md, *Value ceiling*).
    """
    d = model.vehicle_distances
    a, b = model.pairs[:, 0], model.pairs[:, 1]
    v = model.speeds
    j = np.arange(model.num_targets)[:, None]
    lead = t_plus(model.start_time, (d[a, :] / v[a, None]).T)
    helper = t_plus(model.start_time, ((d[b, :].T - model.d_star[j, a, b]) / v[b]))
    return lead, helper, model.p_max[j, a, b], model.p_min[j, a, b]


def value_ceiling(model: StepModel, times: np.ndarray) -> np.ndarray:
    """``F_j(T)`` for every target and every time in ``times`` (docs/bounds.md).

    Parameters
    ----------
    model : StepModel
        The model.
    times : numpy.ndarray
        Times T, shape (K,).

    Returns
    -------
    numpy.ndarray
        ``F``, shape (N, K): non-increasing along K when ``times`` is sorted.
    """
    times = np.asarray(times, dtype=float)
    lead, helper, pmax, pmin = pair_thresholds(model)
    n = model.num_targets
    out = np.zeros((n, times.size))
    rj = [model.r_max[:, None], model.deadline[:, None], model.alpha[:, None],
          model.beta[:, None]]
    # One pair at a time keeps the work (N, K) in memory even for M = 10 (90 pairs).
    for q in range(lead.shape[1]):
        s1 = np.maximum(times[None, :], np.maximum(lead[:, q], helper[:, q])[:, None])
        s0 = np.maximum(times[None, :], lead[:, q][:, None])
        v1 = pmax[:, q, None] * reward(s1, *rj)
        v0 = pmin[:, q, None] * reward(s0, *rj)
        np.maximum(out, np.maximum(v1, v0), out=out)
    if model.team_sizes is not None and model.single_p_min is not None:
        # Targets needing more vehicles than the model has: the lead alone, single p_min.
        lone = np.flatnonzero(model.team_sizes > model.num_vehicles)
        if lone.size:
            at = np.maximum(times[None, :], model.earliest_arrival[lone, None])
            out[lone] = model.single_p_min[lone, None] * reward(
                at, *(x[lone] for x in rj))
    return out
