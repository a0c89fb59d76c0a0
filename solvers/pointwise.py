"""J at arbitrary heading vectors, compiled, and the batched pattern search on it.

`evaluate` is a scalar numba transcription of `crh_opt.objective` (+ the turn cost of
`PkProblem.objective_batch`), for local methods that score a few points at a time, where numpy's
per-call overhead dominates. It follows the same expressions in the same order (projection,
distances, stable lead/helper order, (2) and (5) through `crh_opt.kernels`, the ``wait`` strategy
and the ``lookahead`` continuation), and the tests hold it equal to `PkProblem.objective_batch`
for every registered formulation. A problem with a feature outside `SUPPORTED` (see
`solvers.features`) is scored by `PkProblem.objective_batch` instead.

`pattern_search` is the one pattern search of the solvers (multistart's local method, the
IPOPT polish, the grid's refinement): from many starts at once, move to the best point of the
stencil {-s, 0, +s}^M (first best in code order) while it strictly improves, else halve s, until
``halvings`` halvings. Its bookkeeping is compiled; the stencil points are scored in one batch
per round by the compiled J, or by `PkProblem.objective_batch`, so both give the same search.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import numba as nb
import numpy as np

from crh_opt.kernels import capture_probability_scalar, reward_scalar
from crh_opt.problem import PkProblem
from solvers.features import unsupported

SUPPORTED = frozenset({"turn_weight", "capture_offset", "wait", "lookahead"})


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


def problem_arrays(problem: PkProblem) -> PointArrays:
    """The problem's data as the compiled functions take it.

    Parameters
    ----------
    problem : PkProblem
        The problem.

    Returns
    -------
    PointArrays
        Contiguous float64 arrays and scalars.
    """
    tg = problem.targets

    def c(x: np.ndarray) -> np.ndarray:
        return np.ascontiguousarray(x, dtype=np.float64)

    cont = getattr(tg, "continuation", None)
    if cont is None:
        times, values, discount, look = np.zeros(2), np.zeros((tg.count, 2)), 0.0, False
    else:
        times, values, discount, look = cont.times, cont.values, float(cont.discount), True
    return PointArrays(
        c(problem.positions), c(problem.reach), c(problem.speeds),
        float(problem.time + problem.horizon), c(tg.positions), c(tg.r_max), c(tg.deadline),
        c(tg.alpha), c(tg.beta), c(tg.capture_offset), c(tg.d_star), c(tg.p_max), c(tg.p_min),
        c(tg.decay), c(tg.single_p_min), float(problem.turn_weight), c(problem.headings),
        bool(getattr(tg, "wait", False)), look, c(times), c(values), discount,
    )


def supported(problem: PkProblem) -> bool:
    """Whether the compiled evaluator models every feature of ``problem``'s objective.

    Parameters
    ----------
    problem : PkProblem
        The problem.

    Returns
    -------
    bool
        False when `evaluate` and `pattern_search` fall back to `PkProblem.objective_batch`.
    """
    return not unsupported(problem, SUPPORTED)


def evaluate(problem: PkProblem, headings: np.ndarray) -> np.ndarray:
    """The objective at heading vectors ``headings`` (B, M), compiled.

    Parameters
    ----------
    problem : PkProblem
        The problem.
    headings : numpy.ndarray
        Shape (B, M).

    Returns
    -------
    numpy.ndarray
        Shape (B,); equal to ``problem.objective_batch(headings)`` up to rounding (counted in
        ``problem.evaluations`` only when it falls back to it: callers keep their own count).
    """
    u = np.ascontiguousarray(np.atleast_2d(headings), dtype=np.float64)
    if not supported(problem):
        return problem.objective_batch(u)
    out = np.empty(u.shape[0])
    _evaluate_many(u, out, problem_arrays(problem))
    return out


def pattern_search(
    problem: PkProblem, starts: np.ndarray, step: float, halvings: int, compiled: bool = True,
    stencil: str = "full",
) -> tuple[np.ndarray, np.ndarray, int]:
    """Batched pattern search on the true objective from each row of ``starts``.

    The stencil is ``full`` (every combination of -step, 0, +step over the headings: 3^M - 1
    points) or ``compass`` (+-step on one heading at a time: 2M points, for large teams).

    Parameters
    ----------
    problem : PkProblem
        The problem.
    starts : numpy.ndarray
        Start headings, shape (S, M) (or (M,) for one start).
    step : float
        Initial stencil step (radians).
    halvings : int
        Halvings before each search stops.
    compiled : bool
        Score with the compiled J when it models the problem (False, or a problem it does not
        model: `PkProblem.objective_batch`, which counts its evaluations).
    stencil : {"full", "compass"}
        Which neighbours each round scores.

    Returns
    -------
    tuple
        ``(headings (S, M), objective values (S,), evaluations)``.
    """
    u = np.array(np.atleast_2d(starts), dtype=np.float64)
    score: Callable[[np.ndarray], np.ndarray]
    if compiled and supported(problem):
        arrays = problem_arrays(problem)

        def score(x: np.ndarray) -> np.ndarray:
            out = np.empty(x.shape[0])
            _evaluate_many(x, out, arrays)
            return out
    else:
        score = problem.objective_batch
    s, m = u.shape
    offsets: np.ndarray
    if stencil == "compass":
        offsets = np.ascontiguousarray(np.vstack((np.eye(m), -np.eye(m))))
    elif stencil == "full":
        codes = np.arange(3**m)
        offsets = (codes[:, None] // 3 ** np.arange(m)[None, :]) % 3 - 1.0  # (3^m, m), code order
        offsets = np.ascontiguousarray(offsets[np.any(offsets != 0.0, axis=1)])
    else:
        raise ValueError(f"stencil must be 'full' or 'compass', got {stencil!r}")
    values = np.asarray(score(u), dtype=np.float64)
    count = s
    steps = np.full(s, float(step))
    done = np.zeros(s, dtype=np.int64)
    moves = np.zeros(s, dtype=np.int64)
    live = np.arange(s if halvings > 0 else 0, dtype=np.int64)
    while live.size:
        trial = _stencil(u, steps, live, offsets)
        scores = np.ascontiguousarray(score(trial), dtype=np.float64)
        count += scores.size
        live = _accept(u, values, steps, done, moves, live, trial, scores, int(halvings))
    return u, values, int(count)


@nb.njit(cache=True)
def _stencil(u, steps, live, offsets):  # pragma: no cover - compiled
    """The stencil points of every live start, start after start, each in code order."""
    k, m = offsets.shape
    out = np.empty((live.shape[0] * k, m))
    for a in range(live.shape[0]):
        q = live[a]
        for c in range(k):
            for i in range(m):
                out[a * k + c, i] = u[q, i] + steps[q] * offsets[c, i]
    return out


@nb.njit(cache=True)
def _accept(u, values, steps, done, moves, live, trial, scores,
            halvings):  # pragma: no cover - compiled
    """Move each live start to the stencil point that beats its running best, or halve its step.

    Returns the starts still live.
    """
    k = trial.shape[0] // max(live.shape[0], 1)
    kept = 0
    for a in range(live.shape[0]):
        q = live[a]
        best = values[q]
        pick = -1
        for c in range(k):
            v = scores[a * k + c]
            if v > best + 1e-12 * max(1.0, abs(best)):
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
        if done[q] < halvings and moves[q] < 50 * halvings:
            live[kept] = q
            kept += 1
    return live[:kept]


@nb.njit(cache=True)
def _j(u, arrays):  # pragma: no cover - compiled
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
def _evaluate_many(u, out, arrays):  # pragma: no cover - compiled
    for k in range(u.shape[0]):
        out[k] = _j(u[k], arrays)


def warm_up() -> None:
    """Load (or compile) the evaluator and the pattern search now (see `factored.warm_up`)."""
    m, n = 2, 1
    arrays = PointArrays(
        np.zeros((m, 2)), np.ones(m), np.ones(m), 1.0, np.ones((n, 2)), np.ones(n), np.ones(n),
        np.full(n, 0.5), np.ones(n), np.zeros(n), np.ones((n, m, m)), np.ones((n, m, m)),
        np.zeros((n, m, m)), np.ones((n, m, m)), np.zeros(n), 0.0, np.zeros(m), False, False,
        np.array([0.0, 1.0]), np.zeros((n, 2)), 0.0)
    u = np.zeros((1, m))
    values = np.empty(1)
    _evaluate_many(u, values, arrays)
    live = np.zeros(1, dtype=np.int64)
    trial = _stencil(u, np.full(1, 0.1), live, np.ones((1, m)))
    _accept(u, values, np.full(1, 0.1), np.zeros(1, dtype=np.int64),
            np.zeros(1, dtype=np.int64), live, trial, np.zeros(1), 1)
