"""The pointwise J's compiled kernels: J at heading vectors, and the pattern search's bookkeeping.

`objective` is a scalar transcription of `crh_opt.objective.expected` (+ the turn cost of
`PkProblem.objective_batch`) at one heading vector, following the same expressions in the same
order (`solvers.pointwise`); `evaluate_many` applies it to a batch. `stencil_points` and
`accept` are the two steps of one round of the pattern search of
`solvers.pointwise.pattern_search`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np

from crh_opt.model.scalars import capture_probability_scalar, reward_scalar

# A stencil point is a move only if it beats the running best by this fraction of
# max(1, |J|): rounding noise is no improvement (the grid's coordinate ascent uses the same).
RELATIVE_GAIN = 1e-12
# Moves strictly improve J, so a search ends; this cap on moves per halving only guards
# against endless creeping by tiny gains.
MOVES_PER_HALVING = 50


class PointArrays(NamedTuple):
    """A problem's data as the compiled J takes it: one typed tuple (numba: heterogeneous).

    Attributes
    ----------
    positions, reach, speeds : numpy.ndarray
        Vehicle positions (M, 2), reach V_i H_k and speeds (M,).
    t_end : float
        t_k + H_k.
    targets : numpy.ndarray
        Target points, (N, 2).
    r_max, deadline, alpha, beta, offset : numpy.ndarray
        Reward parameters of (2) and capture offsets, (N,) each.
    d_star, p_max, p_min, decay : numpy.ndarray
        Capture parameters, (N, M, M).
    single_p_min : numpy.ndarray
        Probability of a capture without a helper, (N,).
    turn_weight : float
        Weight of the turn cost.
    headings : numpy.ndarray
        Current headings (the turn cost's reference), (M,).
    wait : bool
        The ``wait`` strategy.
    lookahead : bool
        Add the continuation value.
    times : numpy.ndarray
        Continuation time grid, (K,) (unused without lookahead).
    values : numpy.ndarray
        Continuation values, (N, K).
    discount : float
        Continuation discount.
    """

    positions: np.ndarray
    reach: np.ndarray
    speeds: np.ndarray
    t_end: float
    targets: np.ndarray
    r_max: np.ndarray
    deadline: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    offset: np.ndarray
    d_star: np.ndarray
    p_max: np.ndarray
    p_min: np.ndarray
    decay: np.ndarray
    single_p_min: np.ndarray
    turn_weight: float
    headings: np.ndarray
    wait: bool
    lookahead: bool
    times: np.ndarray
    values: np.ndarray
    discount: float



class SearchState(NamedTuple):
    """The batched pattern search's running state, one row per start (updated in place).

    Attributes
    ----------
    headings : numpy.ndarray
        Each start's current point, (S, M).
    values : numpy.ndarray
        J there, (S,).
    steps : numpy.ndarray
        Each start's stencil step, (S,).
    halvings : numpy.ndarray
        int64 (S,): halvings so far.
    moves : numpy.ndarray
        int64 (S,): moves so far.
    """

    headings: np.ndarray
    values: np.ndarray
    steps: np.ndarray
    halvings: np.ndarray
    moves: np.ndarray


@nb.njit(cache=True)
def stencil_points(state: SearchState, live: np.ndarray,
                   offsets: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """The stencil points of every live start, start after start, each in code order.

    Parameters
    ----------
    state : SearchState
        The search.
    live : numpy.ndarray
        int64: the starts still searching.
    offsets : numpy.ndarray
        The stencil, (K, M), in units of the step.

    Returns
    -------
    numpy.ndarray
        (len(live) * K, M) points.
    """
    u = state.headings
    steps = state.steps
    k, m = offsets.shape
    out = np.empty((live.shape[0] * k, m))
    for a in range(live.shape[0]):
        q = live[a]
        for c in range(k):
            for i in range(m):
                out[a * k + c, i] = u[q, i] + steps[q] * offsets[c, i]
    return out


@nb.njit(cache=True)
def accept(state: SearchState, live: np.ndarray, trial: np.ndarray, scores: np.ndarray,
           halvings: int) -> np.ndarray:  # pragma: no cover - compiled
    """Move each live start to the stencil point that beats its running best, or halve its step.

    Parameters
    ----------
    state : SearchState
        The search, updated in place.
    live : numpy.ndarray
        int64: the starts still searching (reused for the result).
    trial : numpy.ndarray
        The points of `stencil_points`.
    scores : numpy.ndarray
        J at them.
    halvings : int
        Halvings after which a start stops.

    Returns
    -------
    numpy.ndarray
        The starts still live.
    """
    u = state.headings
    values = state.values
    steps = state.steps
    done = state.halvings
    moves = state.moves
    k = trial.shape[0] // max(live.shape[0], 1)
    kept = 0
    for a in range(live.shape[0]):
        q = live[a]
        best = values[q]
        pick = -1
        for c in range(k):
            v = scores[a * k + c]
            if v > best + RELATIVE_GAIN * max(1.0, abs(best)):
                best = v
                pick = c
        if pick >= 0:
            u[q] = trial[a * k + pick]
            values[q] = best
            moves[q] += 1
        else:
            steps[q] *= 0.5
            done[q] += 1
        # Moves strictly improve J; the cap only guards against endless creeping.
        if done[q] < halvings and moves[q] < MOVES_PER_HALVING * halvings:
            live[kept] = q
            kept += 1
    return live[:kept]


@nb.njit(cache=True)
def objective(u: np.ndarray, arrays: PointArrays) -> float:  # pragma: no cover - compiled
    """J at one heading vector.

    Parameters
    ----------
    u : numpy.ndarray
        Headings, (M,).
    arrays : PointArrays
        The problem.

    Returns
    -------
    float
        J(u), as `PkProblem.objective_batch` computes it.
    """
    pos = arrays.positions
    reach = arrays.reach
    speeds = arrays.speeds
    t_end = arrays.t_end
    y = arrays.targets
    r_max = arrays.r_max
    deadline = arrays.deadline
    alpha = arrays.alpha
    beta = arrays.beta
    offset = arrays.offset
    d_star = arrays.d_star
    p_max = arrays.p_max
    p_min = arrays.p_min
    decay = arrays.decay
    single = arrays.single_p_min
    weight = arrays.turn_weight
    h0 = arrays.headings
    wait = arrays.wait
    look = arrays.lookahead
    times = arrays.times
    values = arrays.values
    discount = arrays.discount
    m = pos.shape[0]
    n = y.shape[0]
    wx = np.empty(m)
    wy = np.empty(m)
    for i in range(m):
        wx[i] = pos[i, 0] + math.cos(u[i]) * reach[i]
        wy[i] = pos[i, 1] + math.sin(u[i]) * reach[i]
    dist = np.empty(m)
    total = 0.0
    for j in range(n):
        t1 = np.inf
        t2 = np.inf
        a = 0
        b = -1
        for i in range(m):
            dx = wx[i] - y[j, 0]
            dy = wy[i] - y[j, 1]
            dist[i] = math.sqrt(dx * dx + dy * dy)
            t = dist[i] / speeds[i]
            if t < t1:
                t2 = t1
                b = a if i > 0 else -1
                t1 = t
                a = i
            elif t < t2:
                t2 = t
                b = i
        lt = max(dist[a] - offset[j], 0.0) / speeds[a]
        tau = t_end + lt
        r = reward_scalar(tau, r_max[j], deadline[j], alpha[j], beta[j])
        hd = 0.0
        if m >= 2:
            hd = max(dist[b] - speeds[b] * lt, 0.0)
            p = capture_probability_scalar(hd, d_star[j, a, b], p_max[j, a, b], p_min[j, a, b],
                                           decay[j, a, b])
            if wait:
                # The lead may wait at the target until the helper is within d*.
                wt = max(max(dist[b] - d_star[j, a, b], 0.0) / speeds[b], lt)
                tau_w = t_end + wt
                r_w = reward_scalar(tau_w, r_max[j], deadline[j], alpha[j], beta[j])
                if r_w * p_max[j, a, b] > r * p:
                    tau = tau_w
                    hd = min(d_star[j, a, b], hd)
                    p = p_max[j, a, b]
                    r = r_w
        else:
            p = single[j]
        if look:
            # Lookahead: best first target plus the continuation value once together.
            together = tau + hd / speeds[b if m >= 2 else a]
            q = min(max(together, times[0]), times[-1])
            k = np.searchsorted(times, q, side="right") - 1
            k = min(max(k, 0), times.shape[0] - 2)
            w = (q - times[k]) / (times[k + 1] - times[k])
            value = r * p + discount * (values[j, k] * (1.0 - w) + values[j, k + 1] * w)
            if value > total:
                total = value
        else:
            total += r * p
    if weight != 0.0:
        cost = 0.0
        for i in range(m):
            cost += 1.0 - math.cos(u[i] - h0[i])
        total -= weight * cost
    return total


@nb.njit(cache=True)
def evaluate_many(u: np.ndarray, out: np.ndarray,
                  arrays: PointArrays) -> None:  # pragma: no cover - compiled
    """J at each row of ``u``.

    Parameters
    ----------
    u : numpy.ndarray
        Headings, (B, M).
    out : numpy.ndarray
        Written: J at each row, (B,).
    arrays : PointArrays
        The problem.
    """
    for k in range(u.shape[0]):
        out[k] = objective(u[k], arrays)
