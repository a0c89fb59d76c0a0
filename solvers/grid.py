"""Grid search over headings: the default, plain and correct P_k solver.

Each vehicle's heading ranges over ``resolution`` equally spaced angles
``-pi + 2 pi k / resolution`` (default 72, i.e. 5 degrees). When ``resolution ** M`` is at most
``max_product`` the full product is scored and the best cell returned (the global optimum over the
grid; ties go to the first cell in lexicographic order). Otherwise coordinate ascent: starting
from the better of the current headings and the headings toward each vehicle's nearest target, each
vehicle in turn takes its best grid heading with the others fixed, until a full sweep improves
nothing (or ``sweeps`` sweeps).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from crh_opt.problem import PkProblem
from crh_opt.solving import SolveResult, make_result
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
        Largest full product scored exhaustively; beyond it, coordinate ascent.
    sweeps : int
        Maximum coordinate-ascent sweeps.
    """

    resolution: int = 72
    max_product: int = 300_000
    sweeps: int = 50

    def __post_init__(self) -> None:
        require(self.resolution >= 4, "grid", f"resolution must be >= 4, got {self.resolution}")
        require(self.max_product >= 1, "grid", "max_product must be >= 1")
        require(self.sweeps >= 1, "grid", "sweeps must be >= 1")


class GridSolver:
    """Grid search over headings (see the module docstring).

    Parameters
    ----------
    options : GridOptions, optional
        Resolution and strategy limits.
    """

    name = "grid"

    def __init__(self, options: GridOptions | None = None) -> None:
        self.options = options or GridOptions()
        self.angles = -np.pi + 2.0 * np.pi * np.arange(self.options.resolution) / (
            self.options.resolution
        )

    def solve(self, problem: PkProblem) -> SolveResult:
        """Solve P_k on the grid.

        Parameters
        ----------
        problem : PkProblem
            The problem.

        Returns
        -------
        SolveResult
            Best grid headings and stats (``info.strategy`` says which strategy ran).
        """
        started = time.perf_counter()
        before = problem.evaluations
        m, res = problem.num_vehicles, self.options.resolution
        if res**m <= self.options.max_product:
            best, strategy = self._full(problem), "product"
        else:
            best, strategy = self._ascent(problem), "coordinate-ascent"
        return make_result(
            problem,
            best,
            solver=self.name,
            started=started,
            evaluations=problem.evaluations - before,
            info={"strategy": strategy, "resolution": res},
        )

    def _full(self, problem: PkProblem) -> np.ndarray:
        m, res = problem.num_vehicles, self.options.resolution
        total = res**m
        best_value, best_index = -np.inf, 0
        for lo in range(0, total, CHUNK):
            idx = np.arange(lo, min(lo + CHUNK, total))
            cells = np.stack(np.unravel_index(idx, (res,) * m), axis=-1)
            values = problem.objective_batch(self.angles[cells])
            k = int(np.argmax(values))
            if values[k] > best_value:
                best_value, best_index = float(values[k]), int(idx[k])
        return self.angles[np.array(np.unravel_index(best_index, (res,) * m))]

    def _ascent(self, problem: PkProblem) -> np.ndarray:
        starts = np.stack((problem.headings, problem.toward_targets()))
        values = problem.objective_batch(starts)
        current = starts[int(np.argmax(values))].copy()
        value = float(values.max())
        for _ in range(self.options.sweeps):
            improved = False
            for i in range(problem.num_vehicles):
                trial = np.repeat(current[None, :], self.options.resolution, axis=0)
                trial[:, i] = self.angles
                scores = problem.objective_batch(trial)
                k = int(np.argmax(scores))
                if scores[k] > value + 1e-12:
                    value, current = float(scores[k]), trial[k]
                    improved = True
            if not improved:
                break
        return current
