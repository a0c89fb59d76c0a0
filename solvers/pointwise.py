"""J at arbitrary heading vectors, compiled, and the batched pattern search on it.

`evaluate` is a scalar numba transcription of `crh_opt.objective.expected` (+ the turn cost of
`PkProblem.objective_batch`), for local methods that score a few points at a time, where numpy's
per-call overhead dominates. It follows the same expressions in the same order (projection,
distances, stable lead/helper order, (2) and (5) through `crh_opt.model.scalars`, the ``wait``
strategy and the ``lookahead`` continuation), and the tests hold it equal to
`PkProblem.objective_batch` for every registered formulation. A problem with a feature outside
`SUPPORTED` (see `solvers.features`) is scored by `PkProblem.objective_batch` instead.

`pattern_search` is the one pattern search of the solvers (multistart's local method, the
IPOPT polish, the grid's refinement): from many starts at once, move to the best point of the
stencil {-s, 0, +s}^M (first best in code order) while it strictly improves, else halve s, until
``halvings`` halvings. Its bookkeeping is compiled; the stencil points are scored in one batch
per round by the compiled J, or by `PkProblem.objective_batch`, so both give the same search.
The compiled loops are in `solvers.kernels.pointwise`.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from crh_opt.crh.problem import PkProblem
from crh_opt.notice import waiting
from solvers.features import unsupported
from solvers.kernels.pointwise import (
    PointArrays,
    SearchState,
    accept,
    evaluate_many,
    stencil_points,
)

__all__ = ["SUPPORTED", "PointArrays", "evaluate", "pattern_search", "problem_arrays",
           "supported", "warm_up"]

SUPPORTED = frozenset({"turn_weight", "capture_offset", "wait", "lookahead"})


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
    evaluate_many(u, out, problem_arrays(problem))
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
            evaluate_many(x, out, arrays)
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
    state = SearchState(headings=u, values=values, steps=np.full(s, float(step)),
                        halvings=np.zeros(s, dtype=np.int64), moves=np.zeros(s, dtype=np.int64))
    live = np.arange(s if halvings > 0 else 0, dtype=np.int64)
    while live.size:
        trial = stencil_points(state, live, offsets)
        scores = np.ascontiguousarray(score(trial), dtype=np.float64)
        count += scores.size
        live = accept(state, live, trial, scores, int(halvings))
    return u, values, int(count)


def warm_up() -> None:
    """Load (or compile) the evaluator and the pattern search now (see `factored.warm_up`)."""
    with waiting("preparing the pointwise kernels (numba compiles them on the first run only)"):
        _warm_up()


def _warm_up() -> None:
    m, n = 2, 1
    arrays = PointArrays(
        np.zeros((m, 2)), np.ones(m), np.ones(m), 1.0, np.ones((n, 2)), np.ones(n), np.ones(n),
        np.full(n, 0.5), np.ones(n), np.zeros(n), np.ones((n, m, m)), np.ones((n, m, m)),
        np.zeros((n, m, m)), np.ones((n, m, m)), np.zeros(n), 0.0, np.zeros(m), False, False,
        np.array([0.0, 1.0]), np.zeros((n, 2)), 0.0)
    u = np.zeros((1, m))
    values = np.empty(1)
    evaluate_many(u, values, arrays)
    state = SearchState(u, values, np.full(1, 0.1), np.zeros(1, dtype=np.int64),
                        np.zeros(1, dtype=np.int64))
    live = np.zeros(1, dtype=np.int64)
    trial = stencil_points(state, live, np.ones((1, m)))
    accept(state, live, trial, np.zeros(1), 1)
