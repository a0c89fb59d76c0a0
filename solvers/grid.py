"""Grid search over headings: the default, plain and correct P_k solver, compiled.

Each vehicle's heading ranges over ``resolution`` equally spaced angles
``-pi + 2 pi k / resolution`` (default 72, i.e. 5 degrees).

- **Full product** when ``resolution ** M`` is at most ``max_product``: every cell is scored and
  the best returned (the global optimum over the grid; ties go to the first cell in
  lexicographic order).
- **Pairwise block coordinate ascent** otherwise: start from the better of the current headings
  and the headings toward each vehicle's nearest target (both snapped to the grid); then, for
  every pair of vehicles in turn, score the full ``resolution ** 2`` product of their headings
  with the others fixed and move to its best cell if it is strictly better. Sweeps repeat until a
  full sweep improves nothing (or ``sweeps`` sweeps). Pairs rather than single vehicles because J
  couples vehicles in pairs (lead and helper of a target): moving one vehicle at a time stalls
  where a target needs both to change course together.
- **Local refinement** (``refine`` > 0): the pattern search of `solvers.pointwise` around the
  best cell over the product of {-s, 0, +s} per vehicle, s starting at half the grid spacing and
  halved whenever the centre is best, ``refine`` halvings in all. It can only improve the
  objective.

Scoring uses the factored, compiled kernel of `solvers.factored` (``kernel=True``, the default),
which equals `PkProblem.objective_batch` to rounding. When the factored kernel cannot represent
a problem (the ``lookahead`` formulations; extreme exponents, see `solvers.factored`), cells are
scored in chunks by the compiled pointwise J of `solvers.pointwise`, or by
`PkProblem.objective_batch` when that cannot either or ``kernel=False``. ``info.kernel`` says
which ran.
"""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass

import numpy as np
from typing_extensions import override

from crh_opt.crh.problem import PkProblem
from crh_opt.crh.solving import Solver, SolveResult, make_result
from solvers import pointwise
from solvers.factored import FactoredTerms, factor_terms, product_best, warm_up
from solvers.kernels.pointwise import RELATIVE_GAIN
from solvers.options import require

CHUNK = 1 << 15


@dataclass(frozen=True)
class GridOptions:
    """Options of the ``grid`` solver.

    Attributes
    ----------
    resolution : int
        Headings per vehicle (>= 4).
    max_product : int
        Largest full product scored exhaustively; beyond it, pairwise coordinate ascent. The
        default covers M = 3 at the default resolution (373,248 cells).
    slow_max_product : int
        The same limit when the factored kernel cannot model the problem (lookahead, visits on
        the way) and every cell costs a full evaluation of J: M = 3 then takes pairwise ascent,
        0.02 s per P_k instead of 0.5 s for the full 373,248 cells.
    sweeps : int
        Maximum coordinate-ascent sweeps.
    refine : int
        Halvings of the local pattern search after the grid (0: none).
    kernel : bool
        Score with the compiled factored kernel (False: `PkProblem.objective_batch`).
    """

    resolution: int = 72
    max_product: int = 1_000_000
    slow_max_product: int = 20_000
    sweeps: int = 50
    refine: int = 0
    kernel: bool = True

    def __post_init__(self) -> None:
        require(self.resolution >= 4, "grid", f"resolution must be >= 4, got {self.resolution}")
        require(self.max_product >= 1, "grid", "max_product must be >= 1")
        require(self.slow_max_product >= 1, "grid", "slow_max_product must be >= 1")
        require(self.sweeps >= 1, "grid", "sweeps must be >= 1")
        require(0 <= self.refine <= 40, "grid", f"refine must be in [0, 40], got {self.refine}")


class _Scorer:
    """Best cell of a product of candidate lists.

    Scores with the factored kernel when it models the problem, else with the compiled pointwise
    J (`solvers.pointwise`, which itself falls back to `PkProblem.objective_batch`).
    """

    def __init__(self, problem: PkProblem, angles: np.ndarray, use_kernel: bool) -> None:
        self.problem = problem
        self.angles = np.ascontiguousarray(np.broadcast_to(angles, (problem.num_vehicles,
                                                                    np.shape(angles)[-1])))
        self.terms: FactoredTerms | None = None
        self.use_kernel = use_kernel
        if use_kernel:
            terms = factor_terms(problem, self.angles)
            self.terms = terms if terms.supported else None
        self.evaluations = 0

    @property
    def kernel(self) -> str:
        """Which evaluator scores: ``factored``, ``pointwise`` or ``objective_batch``."""
        if self.terms is not None:
            return "factored"
        if self.use_kernel and pointwise.supported(self.problem):
            return "pointwise"
        return "objective_batch"

    def best(self, choice: np.ndarray, counts: np.ndarray) -> tuple[float, np.ndarray]:
        """Best value and candidate indices (M,) over the product of ``choice`` rows."""
        if self.terms is not None:
            value, idx, total, _ = product_best(self.terms, choice, counts)
            self.evaluations += total
            return value, idx
        m = self.problem.num_vehicles
        shape = tuple(int(c) for c in counts)
        total = int(np.prod(shape))
        rows = np.arange(m)
        score = pointwise.evaluate if self.use_kernel else (
            lambda p, u: p.objective_batch(u))
        best_value, best_flat = -np.inf, 0
        for lo in range(0, total, CHUNK):
            flat = np.arange(lo, min(lo + CHUNK, total))
            cells = choice[rows, np.stack(np.unravel_index(flat, shape), axis=-1)]
            values = score(self.problem, self.angles[rows, cells])
            k = int(np.argmax(values))
            if values[k] > best_value:
                best_value, best_flat = float(values[k]), int(flat[k])
        self.evaluations += total
        return best_value, choice[rows, np.array(np.unravel_index(best_flat, shape))]


class GridSolver(Solver):
    """Grid search over headings (see the module docstring).

    Parameters
    ----------
    options : GridOptions, optional
        Resolution, strategy limits and refinement.
    """

    name = "grid"

    def __init__(self, options: GridOptions | None = None) -> None:
        self.options = options or GridOptions()
        res = self.options.resolution
        self.angles = -np.pi + 2.0 * np.pi * np.arange(res) / res
        if self.options.kernel:
            warm_up()

    @override
    def solve(self, problem: PkProblem) -> SolveResult:
        """Solve P_k on the grid: the best grid (or refined) headings.

        ``info`` has ``strategy``, ``resolution``, ``kernel``, ``grid_objective`` and, after
        refinement, ``refined``.
        """
        started = time.perf_counter()
        m, res = problem.num_vehicles, self.options.resolution
        scorer = _Scorer(problem, self.angles, self.options.kernel)
        limit = self.options.max_product
        if scorer.kernel != "factored":
            limit = min(limit, self.options.slow_max_product)
        if res**m <= limit:
            full = np.tile(np.arange(res, dtype=np.int64), (m, 1))
            value, idx = scorer.best(full, np.full(m, res, dtype=np.int64))
            strategy = "product"
            sweeps = 0
        else:
            value, idx, sweeps = self._ascent(problem, scorer)
            strategy = "pair-coordinate-ascent"
        best = self.angles[idx]
        info: dict[str, object] = {
            "strategy": strategy,
            "resolution": res,
            "kernel": scorer.kernel,
            "grid_objective": value,
        }
        if sweeps:
            info["sweeps"] = sweeps
        evaluations = scorer.evaluations
        if self.options.refine:
            moved, _values, spent = pointwise.pattern_search(
                problem, best, np.pi / res, self.options.refine, compiled=self.options.kernel)
            evaluations += spent
            info["refined"] = bool(np.any(moved[0] != best))
            best = moved[0]
        return make_result(
            problem,
            best,
            solver=self.name,
            started=started,
            evaluations=evaluations,
            info=info,
        )

    def _ascent(self, problem: PkProblem, scorer: _Scorer) -> tuple[float, np.ndarray, int]:
        m, res = problem.num_vehicles, self.options.resolution
        spacing = 2.0 * np.pi / res
        starts = [problem.headings, problem.toward_targets()]
        one = np.ones(m, dtype=np.int64)
        current, value = np.zeros(m, dtype=np.int64), -np.inf
        for u in starts:
            snapped = np.rint((np.asarray(u) + np.pi) / spacing).astype(np.int64) % res
            v, _ = scorer.best(snapped[:, None], one)
            if v > value:
                current, value = snapped, v
        pairs = list(itertools.combinations(range(m), 2))
        full = np.arange(res, dtype=np.int64)
        sweeps = 0
        for sweeps in range(1, self.options.sweeps + 1):  # noqa: B007 - reported after the loop
            improved = False
            for i, k in pairs:
                choice = np.tile(current[:, None], (1, res))
                choice[i], choice[k] = full, full
                counts = one.copy()
                counts[i] = counts[k] = res
                v, idx = scorer.best(choice, counts)
                if v > value + RELATIVE_GAIN * max(1.0, abs(value)):
                    current, value, improved = idx.copy(), v, True
            if not improved:
                break
        return value, current, sweeps
