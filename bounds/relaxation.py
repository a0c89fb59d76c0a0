"""What every relaxation of the step model starts from: visit-time lower bounds and value ceilings.

Notation as in `bounds.model`: start time ``t0``, vehicles at ``x_i`` with speeds ``V_i``, targets
``y_j``, ``d_ij = |x_i - y_j|``, ``W`` = sum of the two largest speeds, ``R_j`` non-increasing.

Earliest visit of one target
    ``E_j = t0 + min_i d_ij / V_i``: the lead flies at most at full speed.

Position times ``T_k`` (lower bound on the time of the k-th visit of any sequence)
    (i) ``T_k >=`` the k-th smallest ``E_j`` (k distinct targets are visited by then);
    (ii) by the k-th visit the leads' paths have passed through k targets. Contract the vehicle
    starts into one root; each vehicle's polyline (start, then the targets it led, in order) is
    no longer than its path, and these polylines form a tree spanning the root and the k
    targets. Each non-root node's parent edge is at least ``nn_j = min(r_j, min_{j' != j}
    |y_j - y_j'|)`` with ``r_j = min_i d_ij``, and at least one node hangs from the root at
    cost ``r_c``. During a visit only the lead and the helper move, so the total path length
    by time T is at most ``W (T - t0)``. Hence
    ``T_k >= t0 + min_c [r_c + (sum of the k - 1 smallest nn_j, j != c)] / W``;
    (iii) for k = N the tree spans every target, so ``T_N >= t0 + MST(root + all targets) / W``
    (`bounds.model.StepModel.tree_length`);
    (iv) for k >= 2, with the pair times ``P`` below: the first k visits contain some target j
    and k - 1 others, the latest of which is visited no earlier than ``P_jj'``, so
    ``T_k >= min_j`` (the (k-1)-th smallest of ``P_jj'`` over ``j' != j``).
    ``T`` is made non-decreasing (the k-th visit is never before the (k-1)-th).

Pair time ``P_jj'`` (lower bound on the later of the visits to j and j', in any sequence)
    If one vehicle a leads both, it flies from ``x_a`` to the first and then to the second:
    ``>= t0 + (min(d_aj, d_aj') + |y_j - y_j'|) / V_a``. If a leads j and b != a leads j', the
    later visit is no earlier than either lead's own flight: ``>= max(A_aj, A_bj')`` with
    ``A_aj = t0 + d_aj / V_a`` (a vehicle never gets farther than ``V (t - t0)`` from its start).
    So ``P_jj'`` is at least the minimum of these over the choices of leads, and at least
    ``t0 + L_jj' / W`` with ``L_jj' = min(r_j + r_j', min(r_j, r_j') + |y_j - y_j'|)``, the
    spanning tree of {root, j, j'} (the argument of (ii) for two targets).

Value ceiling ``F_j(T)`` (most target j can collect if visited at some ``tau >= T``)
    For the ordered pair (a, b): the visit needs ``tau >= A_ab = t0 + d_aj / V_a``, and the
    helper, having moved at most ``V_b (tau - t0)``, is within ``d*`` of ``y_j`` only if
    ``tau > B_ab = t0 + (d_bj - d*_jab) / V_b``. With R non-increasing,
    ``F_j(T) = max_ab max(p_max_jab R_j(max(T, A_ab, B_ab)), p_min_jab R_j(max(T, A_ab)))``,
    non-increasing in T and constant for ``T <= E_j``.

If target j is the k-th visit of a sequence, it collects at most ``F_j(T_k)``.

Teams of b > 2 (the team model of `bounds.model`)
    Every argument above holds with ``W`` the sum of the ``c`` largest speeds, ``c`` the most
    vehicles that move during one visit (`bounds.model.StepModel.movers`):
    ``E_j`` and the pair times only use the leads' own flights (a vehicle is never farther than
    ``V (t - t0)`` from its start, whatever it did as a helper); the tree arguments (ii)-(iv)
    bound the total distance flown by time T, and during a visit the lead and its ``b_j - 1``
    helpers move, at most ``c`` vehicles, so that total is at most ``W (T - t0)``. For the value
    ceiling, a visit of j by lead a with helpers H collects ``p_max_jaf`` only if its farthest
    helper f is within ``d*_jaf``, so ``tau > B_af`` for the pair (a, f), and ``p_min_jaf``
    otherwise: both are terms of the maximum over ordered pairs, so ``F_j`` bounds it. A target
    with ``b_j > M`` is visited by its lead alone for ``single_p_min_j R_j(tau)``,
    ``tau >= E_j``, so for it ``F_j(T) = single_p_min_j R_j(max(T, E_j))``. Hence the
    assignment and LP relaxations bound the team model unchanged.
"""

from __future__ import annotations

import numpy as np

from bounds.model import StepModel, t_plus
from crh_opt.reward import reward


def position_times(model: StepModel) -> np.ndarray:
    """Lower bounds ``T_k`` on the time of the k-th visit, k = 1..N (module docstring).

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
    """Pair times ``P_jj'`` (module docstring), symmetric, ``inf`` on the diagonal.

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
        ``(A, B, pmax, pmin)`` (module docstring, *Value ceiling*).
    """
    d = model.vehicle_distances
    a, b = model.pairs[:, 0], model.pairs[:, 1]
    v = model.speeds
    j = np.arange(model.num_targets)[:, None]
    lead = t_plus(model.start_time, (d[a, :] / v[a, None]).T)
    helper = t_plus(model.start_time, ((d[b, :].T - model.d_star[j, a, b]) / v[b]))
    return lead, helper, model.p_max[j, a, b], model.p_min[j, a, b]


def value_ceiling(model: StepModel, times: np.ndarray) -> np.ndarray:
    """``F_j(T)`` for every target and every time in ``times`` (module docstring).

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
