"""Multistart: seeded Sobol screening, then a local method from the best distinct starts.

1. **Screen**: ``samples`` scrambled Sobol points in [-pi, pi)^M (scrambled by the solver's
   generator: one seed, one sequence; a scrambled Halton sequence past Sobol's
   `scipy.stats.qmc.Sobol.MAXDIM` dimensions), plus the current headings (the previous step's plan),
   and the headings toward the nearest targets, all scored by the true J (compiled,
   `solvers.pointwise.evaluate`).
2. **Local**: from the ``starts`` best screened points that are at least ``separation`` radians
   apart (max over vehicles of the wrapped difference, so starts are not spent twice on one
   basin), plus the best cell of a coarse product grid (``coarse`` headings per vehicle, scored
   by the grid's factored kernel; it finds narrow basins, such as a helper sitting exactly at d*
   of two targets, that an even cover of [-pi, pi)^M of this size can miss), run the local
   method (the grid has at least 2^M cells, so past ``M = 16`` there is no such start and
   ``info["coarse"]`` says so):

   - ``pattern`` (default): the compiled pattern search of `solvers.pointwise` on the true J
     (initial step ``step``, ``halvings`` halvings), all starts in one compiled call. Its
     stencil has 3^M - 1 points, so past ``PATTERN_MAX_VEHICLES`` vehicles the same search
     runs on the 2 M points of the compass stencil (one heading at a time) instead;
   - ``ipopt``: the ``ipopt`` solver's continuation on the smoothed J (one reused nlpsol per
     (M, N)), then a ``polish`` pattern search on the true J from the best point, which removes
     the smoothing bias where the optimum sits on a kink of J.

The budget is ``starts`` (local solves), ``samples`` (screening points) and ``coarse``. The
result is the best true J of everything scored. Status is ``ok`` when at least one local solve
converged; ``info`` counts the converged ones and says where the best point came from.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from typing_extensions import override

from crh_opt.crh.problem import TWO_PI, PkProblem, wrap_angle
from crh_opt.crh.solving import Solver, SolveResult, make_result
from crh_opt.errors import OptionError
from solvers import pointwise
from solvers.ipopt import IpoptOptions, IpoptSolver
from solvers.options import require

LOCAL_CHOICES = ("pattern", "ipopt")
# Most cells of the coarse product grid. Two headings per vehicle is the coarsest grid, so it
# exists only for 2^M <= COARSE_CELLS; past that M (and numpy cannot even build a grid of more
# than 32 dimensions) the coarse start is left out rather than enumerating 2^M cells.
COARSE_CELLS = 65536
# Most vehicles for the full 3^M - 1 point stencil of the pattern search: at 10 it is 59,048
# points per start and step (tens of MB for all starts), and it triples with every vehicle.
PATTERN_MAX_VEHICLES = 10


@dataclass(frozen=True)
class MultistartOptions:
    """Options of the ``multistart`` solver.

    Attributes
    ----------
    starts : int
        Local solves (the budget), in [1, 10000].
    samples : int
        Sobol screening points, a power of 2 (>= 2).
    coarse : int
        Add one start: the best cell of the product grid of ``coarse`` headings per vehicle
        (at most 65536 cells, fewer headings per vehicle when M is large), scored by the grid's
        factored kernel; 0: none.
    local : str
        Local method: ``pattern`` (derivative-free, true J) or ``ipopt`` (smoothed J).
    separation : float
        Minimum distance between starts, radians (max over vehicles), >= 0.
    step : float
        Initial step of the ``pattern`` local method, radians, in (0, pi].
    halvings : int
        Step halvings of the ``pattern`` local method (its precision: step / 2**halvings).
    polish : int
        Halvings of the pattern search on the true J after the ``ipopt`` local method (0: none).
    polish_step : float
        Initial step of that polish, radians, in (0, pi].
    temperature, final_temperature : float
        Smoothing schedule of the ``ipopt`` local method (see the ``ipopt`` solver).
    stages : int
        Continuation stages of the ``ipopt`` local method.
    max_iter : int
        IPOPT iterations per stage.
    """

    starts: int = 16
    samples: int = 1024
    coarse: int = 16
    local: str = "pattern"
    separation: float = 0.3
    step: float = 0.2
    halvings: int = 10
    polish: int = 8
    polish_step: float = 0.01
    temperature: float = 0.3
    final_temperature: float = 0.01
    stages: int = 2
    max_iter: int = 100

    def __post_init__(self) -> None:
        require(1 <= self.starts <= 10_000, "multistart",
                f"starts must be in [1, 10000], got {self.starts}")
        require(self.samples >= 2 and self.samples & (self.samples - 1) == 0, "multistart",
                f"samples must be a power of 2 (>= 2), got {self.samples}")
        require(self.coarse == 0 or self.coarse >= 2, "multistart",
                f"coarse must be 0 or >= 2, got {self.coarse}")
        require(self.local in LOCAL_CHOICES, "multistart",
                f"local must be one of {', '.join(LOCAL_CHOICES)}, got {self.local!r}")
        require(self.separation >= 0.0, "multistart",
                f"separation must be >= 0, got {self.separation}")
        require(0.0 < self.step <= np.pi, "multistart", f"step must be in (0, pi], got {self.step}")
        require(0 <= self.halvings <= 40, "multistart",
                f"halvings must be in [0, 40], got {self.halvings}")
        require(0 <= self.polish <= 40, "multistart",
                f"polish must be in [0, 40], got {self.polish}")
        require(0.0 < self.polish_step <= np.pi, "multistart",
                f"polish_step must be in (0, pi], got {self.polish_step}")
        try:  # the IPOPT settings are checked by IpoptOptions, under this solver's name
            self.ipopt_options()
        except OptionError as exc:
            raise OptionError(str(exc).replace("solver ipopt", "solver multistart")) from None

    def ipopt_options(self) -> IpoptOptions:
        """The ``ipopt`` local method's options."""
        return IpoptOptions(temperature=self.temperature,
                            final_temperature=self.final_temperature, stages=self.stages,
                            max_iter=self.max_iter, keep_best=False)


class MultistartSolver(Solver):
    """Seeded multistart (see the module docstring).

    Parameters
    ----------
    options : MultistartOptions, optional
        Budget and local method.
    rng : numpy.random.Generator, optional
        Scrambles the Sobol sequence; each solve draws from it.
    """

    name = "multistart"

    def __init__(self, options: MultistartOptions | None = None,
                 rng: np.random.Generator | None = None) -> None:
        self.options = options or MultistartOptions()
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.local = IpoptSolver(self.options.ipopt_options())
        # Heavy import and compiled-code load here, when the solver is built, not in a solve
        # (the command line imports every solver module, so nothing heavy at module level).
        from scipy.stats import qmc

        self._sobol = qmc.Sobol
        pointwise.warm_up()

    @override
    def solve(self, problem: PkProblem) -> SolveResult:
        """Solve P_k by multistart: the best true J found.

        ``info`` has ``starts``, ``converged``, ``screened`` and ``best_from`` (``screen``,
        ``local`` or ``polish``).
        """
        started = time.perf_counter()
        opts = self.options
        points = -np.pi + TWO_PI * self._screen(problem.num_vehicles, opts.samples)
        cand = np.vstack((problem.headings[None, :], problem.toward_targets()[None, :], points))
        values = pointwise.evaluate(problem, cand)
        spent = cand.shape[0]
        chosen = distinct_best(cand, values, opts.starts, opts.separation)
        info: dict[str, Any] = {}
        grid_k = coarse_headings(problem.num_vehicles, opts.coarse)
        if opts.coarse and not grid_k:
            info["coarse"] = (f"skipped: the coarsest product grid of {problem.num_vehicles} "
                              f"vehicles has more than {COARSE_CELLS} cells")
        if grid_k:
            # One extra start: the coarse grid's best cell (a start of its own rather than a
            # pool to pick from, so its many good cells do not crowd out the Sobol starts).
            cells, cell_values = coarse_grid(problem, grid_k)
            spent += cells.shape[0]
            k = int(np.argmax(cell_values))
            cand = np.vstack((cand, cells[k]))
            values = np.append(values, cell_values[k])
            chosen.append(cand.shape[0] - 1)
        best_u, best_v, best_from = cand[chosen[0]], float(values[chosen[0]]), "screen"
        converged, failures = 0, []
        if opts.local == "pattern":
            u, found, count = local_pattern(problem, cand[chosen], opts.step, opts.halvings)
            spent += count
            converged = len(chosen)
            k = int(np.argmax(found))
            if found[k] > best_v:
                best_u, best_v, best_from = u[k], float(found[k]), "local"
        else:
            for k in chosen:
                run = self.local.run(problem, cand[k])
                spent += run.calls
                if run.status != "ok":
                    failures.append(run.status)
                    continue
                converged += 1
                value = float(pointwise.evaluate(problem, run.headings)[0])
                spent += 1
                if value > best_v:
                    best_u, best_v, best_from = run.headings, value, "local"
            if opts.polish:
                u, v, count = local_pattern(problem, best_u, opts.polish_step, opts.polish)
                spent += count
                if v[0] > best_v:
                    best_u, best_v, best_from = u[0], float(v[0]), "polish"
        info.update(starts=len(chosen), converged=converged, screened=int(cand.shape[0]),
                    best_from=best_from)
        if failures:
            info["local_failures"] = sorted(set(failures))[:5]
        status = "ok" if converged else f"failed: no local solve converged ({failures[0]})"
        return make_result(
            problem,
            best_u,
            solver=self.name,
            started=started,
            evaluations=spent,
            status=status,
            info=info,
        )


    def _screen(self, m: int, samples: int) -> np.ndarray:
        """``samples`` scrambled low-discrepancy points in [0, 1)^m, drawn from the solver's rng.

        Sobol where scipy has direction numbers for ``m`` dimensions, else Halton (any ``m``).
        """
        from scipy.stats import qmc

        if m <= self._sobol.MAXDIM:
            sobol = self._sobol(d=m, scramble=True, rng=self.rng)
            return np.asarray(sobol.random_base2(int(np.log2(samples))))
        return np.asarray(qmc.Halton(d=m, scramble=True, rng=self.rng).random(samples))


def local_pattern(problem: PkProblem, starts: np.ndarray, step: float, halvings: int
                  ) -> tuple[np.ndarray, np.ndarray, int]:
    """Pattern search from each start: the full stencil up to `PATTERN_MAX_VEHICLES`, else compass.

    Parameters
    ----------
    problem : PkProblem
        The problem.
    starts : numpy.ndarray
        Start headings (S, M) or (M,).
    step : float
        Initial step, radians.
    halvings : int
        Step halvings before a search stops.

    Returns
    -------
    tuple
        ``(headings (S, M), objective values (S,), evaluations)``.
    """
    stencil = "full" if problem.num_vehicles <= PATTERN_MAX_VEHICLES else "compass"
    return pointwise.pattern_search(problem, starts, step, halvings, stencil=stencil)


def coarse_headings(m: int, k: int) -> int:
    """Headings per vehicle of the coarse grid for ``m`` vehicles (0: no grid).

    Parameters
    ----------
    m : int
        Vehicles.
    k : int
        Requested headings per vehicle (0: no grid).

    Returns
    -------
    int
        ``k``, reduced so that ``k^m <= COARSE_CELLS``; 0 when ``k`` is 0 or even 2 per
        vehicle would exceed `COARSE_CELLS`.
    """
    if k == 0 or m < 1 or 2**m > COARSE_CELLS:
        return 0
    while k > 2 and k**m > COARSE_CELLS:
        k -= 1
    return k


def distinct_best(points: np.ndarray, values: np.ndarray, count: int, separation: float
                  ) -> list[int]:
    """Indices of up to ``count`` best points, each ``separation`` from those before it.

    Parameters
    ----------
    points : numpy.ndarray
        Heading vectors (P, M).
    values : numpy.ndarray
        Their objective values (P,).
    count : int
        How many to pick.
    separation : float
        Minimum max-norm distance of wrapped heading differences between picks.

    Returns
    -------
    list of int
        Indices into ``points``, best first (never empty when ``points`` is not).
    """
    chosen: list[int] = []
    for k in np.argsort(-values, kind="stable"):
        if len(chosen) == count:
            break
        if not chosen or np.all(
            np.abs(wrap_angle(points[chosen] - points[k])).max(axis=1) >= separation
        ):
            chosen.append(int(k))
    return chosen


def coarse_grid(problem: PkProblem, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Every cell of a product grid of ``k`` headings per vehicle (fewer if k^M > 65536).

    Parameters
    ----------
    problem : PkProblem
        The problem (at most 16 vehicles: `coarse_headings`).
    k : int
        Headings per vehicle (>= 2).

    Returns
    -------
    tuple
        ``(cells (K^M, M), true objective values (K^M,))``.
    """
    from solvers.factored import factor_terms, product_best

    m = problem.num_vehicles
    k = coarse_headings(m, k)
    if not k:
        raise ValueError(f"no coarse grid of {m} vehicles fits in {COARSE_CELLS} cells")
    angles = -np.pi + TWO_PI * np.arange(k) / k
    cells = np.stack(np.meshgrid(*([angles] * m), indexing="ij"), axis=-1).reshape(-1, m)
    terms = factor_terms(problem, angles)
    if not terms.supported:
        return cells, pointwise.evaluate(problem, cells)
    choice = np.tile(np.arange(k, dtype=np.int64), (m, 1))
    _, _, _, values = product_best(terms, choice, np.full(m, k, dtype=np.int64), store=True)
    return cells, values
