"""J at arbitrary heading vectors, compiled, and a batched derivative-free local search on it.

`evaluate` is a scalar numba transcription of `crh_opt.objective` (+ the turn cost of
`PkProblem.objective_batch`), for local methods that score a few points at a time, where numpy's
per-call overhead dominates. It follows the same expressions in the same order (projection,
distances, stable lead/helper order, (2), (8), (5), the ``wait`` strategy and the ``lookahead``
continuation), and the tests hold it equal to `PkProblem.objective_batch` for every registered
formulation. A problem with a feature outside `SUPPORTED` (see `solvers.features`) is scored by
`PkProblem.objective_batch` instead, and the pattern search then runs the same algorithm in
numpy on it.

`pattern_search` runs, for many starts at once inside one compiled call, the search of
`solvers.grid.pattern_search`: move to the best point of the stencil {-s, 0, +s}^M (first best in
code order) while it strictly improves, else halve s, until ``halvings`` halvings.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from crh_opt.problem import PkProblem
from solvers.features import unsupported

SUPPORTED = frozenset({"turn_weight", "capture_offset", "wait", "lookahead"})


def problem_arrays(problem: PkProblem) -> tuple[np.ndarray | float, ...]:
    """The problem's data in the argument order of the compiled functions.

    Parameters
    ----------
    problem : PkProblem
        The problem.

    Returns
    -------
    tuple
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
    return (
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
    _evaluate_many(u, out, *problem_arrays(problem))
    return out


def pattern_search(
    problem: PkProblem, starts: np.ndarray, step: float, halvings: int
) -> tuple[np.ndarray, np.ndarray, int]:
    """Batched pattern search on the true objective from each row of ``starts``.

    Parameters
    ----------
    problem : PkProblem
        The problem.
    starts : numpy.ndarray
        Start headings, shape (S, M).
    step : float
        Initial stencil step (radians).
    halvings : int
        Halvings before each search stops.

    Returns
    -------
    tuple
        ``(headings (S, M), objective values (S,), evaluations)``.
    """
    u = np.array(np.atleast_2d(starts), dtype=np.float64)
    if not supported(problem):
        return _pattern_numpy(problem, u, float(step), int(halvings))
    values = np.empty(u.shape[0])
    count = _pattern_many(u, values, float(step), int(halvings), *problem_arrays(problem))
    return u, values, int(count)


def _pattern_numpy(problem: PkProblem, u: np.ndarray, step: float, halvings: int
                   ) -> tuple[np.ndarray, np.ndarray, int]:
    """`_pattern_many`'s algorithm on `evaluate` (for problems the compiled J does not model)."""
    s, m = u.shape
    codes = np.arange(3**m)
    offsets = (codes[:, None] // 3 ** np.arange(m)[None, :]) % 3 - 1.0  # (3^m, m), code order
    offsets = offsets[np.any(offsets != 0.0, axis=1)]
    fx = evaluate(problem, u)
    count = s
    steps = np.full(s, step)
    done = np.zeros(s, dtype=int)
    moves = np.zeros(s, dtype=int)
    active = (done < halvings) & (moves < 50 * halvings)
    while active.any():
        idx = np.flatnonzero(active)
        trial = u[idx, None, :] + steps[idx, None, None] * offsets[None, :, :]
        values = evaluate(problem, trial.reshape(-1, m)).reshape(idx.size, -1)
        count += values.size
        k = np.argmax(values, axis=1)  # first best, like the compiled loop's strict '>'
        best = values[np.arange(idx.size), k]
        better = best > fx[idx] + 1e-12 * np.maximum(1.0, np.abs(fx[idx]))
        mv = idx[better]
        u[mv] = trial[better, k[better]]
        fx[mv] = best[better]
        moves[mv] += 1
        stay = idx[~better]
        steps[stay] *= 0.5
        done[stay] += 1
        active = (done < halvings) & (moves < 50 * halvings)
    return u, fx, int(count)


@nb.njit(cache=True)
def _reward(tau, r_max, deadline, alpha, beta):  # pragma: no cover - compiled
    if tau <= deadline:
        return r_max * (1.0 - alpha * tau / deadline)
    return r_max * (1.0 - alpha) * math.exp(-beta * max(tau - deadline, 0.0))


@nb.njit(cache=True)
def _j(u, pos, reach, speeds, t_end, y, r_max, deadline, alpha, beta, offset, d_star, p_max,
       p_min, decay, single, weight, h0, wait, look, times, values,
       discount):  # pragma: no cover - compiled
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
        r = _reward(tau, r_max[j], deadline[j], alpha[j], beta[j])
        hd = 0.0
        if m >= 2:
            hd = max(dist[b] - speeds[b] * lt, 0.0)
            if hd < d_star[j, a, b]:
                p = p_max[j, a, b]
            else:
                p = p_min[j, a, b] + (p_max[j, a, b] - p_min[j, a, b]) * math.exp(
                    -decay[j, a, b] * max(hd - d_star[j, a, b], 0.0))
            if wait:
                # The lead may wait at the target until the helper is within d*.
                wt = max(max(dist[b] - d_star[j, a, b], 0.0) / speeds[b], lt)
                tau_w = t_end + wt
                r_w = _reward(tau_w, r_max[j], deadline[j], alpha[j], beta[j])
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
def _evaluate_many(u, out, pos, reach, speeds, t_end, y, r_max, deadline, alpha, beta, offset,
                   d_star, p_max, p_min, decay, single, weight, h0, wait, look, times, cvalues,
                   discount):  # pragma: no cover - compiled
    for k in range(u.shape[0]):
        out[k] = _j(u[k], pos, reach, speeds, t_end, y, r_max, deadline, alpha, beta, offset,
                    d_star, p_max, p_min, decay, single, weight, h0, wait, look, times, cvalues,
                    discount)


@nb.njit(cache=True)
def _pattern_many(u, values, step0, halvings, pos, reach, speeds, t_end, y, r_max, deadline,
                  alpha, beta, offset, d_star, p_max, p_min, decay, single, weight, h0, wait,
                  look, times, cvalues, discount):  # pragma: no cover - compiled
    m = u.shape[1]
    size = 3**m
    trial = np.empty(m)
    best_trial = np.empty(m)
    count = 0
    for s in range(u.shape[0]):
        x = u[s]
        fx = _j(x, pos, reach, speeds, t_end, y, r_max, deadline, alpha, beta, offset, d_star,
                p_max, p_min, decay, single, weight, h0, wait, look, times, cvalues, discount)
        count += 1
        step = step0
        done = 0
        moves = 0
        # Moves strictly improve J; the cap only guards against endless creeping.
        while done < halvings and moves < 50 * halvings:
            best = fx
            found = False
            for code in range(size):
                c = code
                centre = True
                for i in range(m):
                    off = c % 3 - 1
                    c //= 3
                    trial[i] = x[i] + step * off
                    if off != 0:
                        centre = False
                if centre:
                    continue
                v = _j(trial, pos, reach, speeds, t_end, y, r_max, deadline, alpha, beta,
                       offset, d_star, p_max, p_min, decay, single, weight, h0, wait, look,
                       times, cvalues, discount)
                count += 1
                if v > best + 1e-12 * max(1.0, abs(best)):
                    best = v
                    found = True
                    for i in range(m):
                        best_trial[i] = trial[i]
            if found:
                for i in range(m):
                    x[i] = best_trial[i]
                fx = best
                moves += 1
            else:
                step *= 0.5
                done += 1
        values[s] = fx
    return count


def warm_up() -> None:
    """Load (or compile) the evaluator and the pattern search now (see `factored.warm_up`)."""
    m, n = 2, 1
    args = (np.zeros((m, 2)), np.ones(m), np.ones(m), 1.0, np.ones((n, 2)), np.ones(n),
            np.ones(n), np.full(n, 0.5), np.ones(n), np.zeros(n), np.ones((n, m, m)),
            np.ones((n, m, m)), np.zeros((n, m, m)), np.ones((n, m, m)), np.zeros(n), 0.0,
            np.zeros(m), False, False, np.array([0.0, 1.0]), np.zeros((n, 2)), 0.0)
    _evaluate_many(np.zeros((1, m)), np.empty(1), *args)
    _pattern_many(np.zeros((1, m)), np.empty(1), 0.1, 1, *args)
