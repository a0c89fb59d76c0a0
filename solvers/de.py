"""Baseline: scipy's differential evolution on the true J, as a user would call it.

`scipy.optimize.differential_evolution` maximises J (minimises -J) over [-pi, pi]^M with scipy's
defaults (strategy ``best1bin``, Latin-hypercube initialisation, L-BFGS-B polish), seeded from the
solver's generator. The population is scored in one `PkProblem.objective_batch` call per
generation (``vectorized``), which only makes the baseline faster, never better or worse. Status
is ``ok`` when scipy reports success; otherwise it carries scipy's message.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from typing_extensions import override

from crh_opt.crh.problem import PkProblem
from crh_opt.crh.solving import Solver, SolveResult, make_result
from solvers.options import require


@dataclass(frozen=True)
class DEOptions:
    """Options of the ``scipy-de`` solver (scipy's names and defaults).

    Attributes
    ----------
    popsize : int
        Population size multiplier (population = popsize * M), >= 1.
    maxiter : int
        Maximum generations, >= 1.
    tol : float
        Relative convergence tolerance, >= 0.
    polish : bool
        Finish with L-BFGS-B (finite-difference gradients of the true J).
    vectorized : bool
        Score each generation in one batch.
    """

    popsize: int = 15
    maxiter: int = 1000
    tol: float = 0.01
    polish: bool = True
    vectorized: bool = True

    def __post_init__(self) -> None:
        require(self.popsize >= 1, "scipy-de", f"popsize must be >= 1, got {self.popsize}")
        require(self.maxiter >= 1, "scipy-de", f"maxiter must be >= 1, got {self.maxiter}")
        require(self.tol >= 0.0, "scipy-de", f"tol must be >= 0, got {self.tol}")


class DESolver(Solver):
    """Differential evolution on the true J (see the module docstring).

    Parameters
    ----------
    options : DEOptions, optional
        scipy's settings.
    rng : numpy.random.Generator, optional
        Seeds each run (scipy draws from it).
    """

    name = "scipy-de"

    def __init__(self, options: DEOptions | None = None,
                 rng: np.random.Generator | None = None) -> None:
        self.options = options or DEOptions()
        self.rng = rng if rng is not None else np.random.default_rng(0)
        # Imported when the solver is built: scipy.optimize is heavy and the command line
        # imports every solver module.
        from scipy.optimize import differential_evolution

        self._de = differential_evolution

    @override
    def solve(self, problem: PkProblem) -> SolveResult:
        """Solve P_k by differential evolution: scipy's best point, scored by the true J.

        ``info`` has ``generations`` and ``message``.
        """
        started = time.perf_counter()
        before = problem.evaluations
        opts = self.options
        m = problem.num_vehicles

        def negative_j(x: np.ndarray) -> np.ndarray | float:
            if x.ndim == 2:  # vectorized: x has shape (M, S)
                return -problem.objective_batch(x.T)
            return -problem.objective(x)

        res = self._de(
            negative_j,
            bounds=[(-np.pi, np.pi)] * m,
            popsize=opts.popsize,
            maxiter=opts.maxiter,
            tol=opts.tol,
            polish=opts.polish,
            rng=self.rng,
            vectorized=opts.vectorized,
            updating="deferred" if opts.vectorized else "immediate",
        )
        status = "ok" if res.success else f"failed: scipy-de: {res.message}"[:200]
        return make_result(
            problem,
            np.asarray(res.x, dtype=float),
            solver=self.name,
            started=started,
            evaluations=problem.evaluations - before,
            status=status,
            info={"generations": int(res.nit), "message": str(res.message)},
        )
