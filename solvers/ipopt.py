"""CasADi + IPOPT on the smoothed J of `solvers.smooth`, with temperature continuation.

One ``nlpsol`` is built per problem structure (M, N) and IPOPT settings, kept in a process-wide
cache, and reused for every problem of that shape: each solve only fills the parameter vector
(state, targets, temperatures). A solve runs ``stages`` IPOPT solves at temperatures falling
geometrically from ``temperature`` to ``final_temperature`` (in units of the problem's mean d*,
`solvers.smooth.length_scale`), each warm-started from the previous stage's headings. The first
starts from the current headings (the previous step's plan, ``start=headings``), the headings
toward the nearest targets (``toward``), the better of the two by the true J (``best``), or, by
default (``screen``), the best by true J of those two and of a coarse grid of ``screen``
headings per vehicle (the grid solver's compiled kernel: 256 cells for M = 2, well under a
millisecond), since IPOPT is a local method and P_k has many basins. The default is one stage at
``final_temperature`` = 0.03 d* followed by a short pattern search on the true J (``polish``):
on the benchmark instances it is as accurate as a two-stage continuation from 0.3 d* at half
the time (reports/solvers.md).

The smoothed J models (7)-(9), the capture offset and the turn cost; a problem whose formulation
uses more (``wait``, ``lookahead``) gets a failed status naming what is missing, so the
controller falls back to the grid rather than follow a surrogate of another objective.

The reported objective is always the true J at the returned headings. With ``keep_best`` the
solver returns the stage result (or the start) with the best true J, since a surrogate optimum
can score lower than the point it started from. ``info`` reports the smoothed value at the final
temperature, the true value and their gap. The status is ``ok`` only if the last stage converged
(IPOPT ``Solve_Succeeded`` or ``Solved_To_Acceptable_Level``) with finite numbers; otherwise it
names IPOPT's return status, so the controller falls back.
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from typing_extensions import override

from crh_opt.crh.formulations import Formulation
from crh_opt.crh.problem import PkProblem, wrap_angle
from crh_opt.crh.solving import Solver, SolveResult, make_result
from solvers import pointwise
from solvers.features import unsupported
from solvers.options import require

if TYPE_CHECKING:
    import casadi as ca

    from solvers.smooth import SmoothModel

START_CHOICES = ("headings", "toward", "best", "screen")
# What the smoothed J of solvers.smooth models besides (7)-(9).
SUPPORTED = frozenset({"turn_weight", "capture_offset"})


def ipopt_supports(formulation: Formulation) -> bool:
    """Whether the smoothed J models ``formulation``'s objective (so IPOPT optimises it).

    Parameters
    ----------
    formulation : Formulation
        The formulation.

    Returns
    -------
    bool
        False for waiting, lookahead, visits on the way and team formulations.
    """
    return (formulation.team is None and formulation.lookahead is None
            and not formulation.scoring.in_horizon and formulation.scoring.strategy != "wait")


POLISH_STEP = 0.02  # radians: a few times the smoothing's displacement of the optimum
SUCCESS = frozenset({"Solve_Succeeded", "Solved_To_Acceptable_Level"})


@dataclass(frozen=True)
class IpoptOptions:
    """Options of the ``ipopt`` solver.

    Attributes
    ----------
    temperature : float
        First smoothing temperature, in units of the mean d* (> 0).
    final_temperature : float
        Last temperature (> 0, <= temperature).
    stages : int
        Continuation stages (>= 1); temperatures fall geometrically.
    max_iter : int
        IPOPT iterations per stage (>= 1).
    tol : float
        IPOPT convergence tolerance (> 0).
    start : str
        ``headings`` (the current headings: the previous step's plan), ``toward`` (nearest
        targets), ``best`` (the better of the two by true J) or ``screen`` (the best of those two
        and of a coarse ``screen``-per-vehicle grid, scored by the grid solver's kernel).
    screen : int
        Headings per vehicle of the ``screen`` start's coarse grid (>= 4).
    polish : int
        Halvings of a pattern search on the true J after IPOPT (0: none; see
        `solvers.pointwise`); removes the smoothing bias where the optimum sits on a kink.
    keep_best : bool
        Return the best-by-true-J of the start and the stage results, not just the last stage.
    max_cpu_time : float
        IPOPT's CPU-time limit per stage, seconds (0: none). A stage that hits it returns
        ``Maximum_CpuTime_Exceeded``: the result is a failure and the controller falls back.
    """

    temperature: float = 0.3
    final_temperature: float = 0.03
    stages: int = 1
    max_iter: int = 100
    tol: float = 1e-7
    start: str = "screen"
    screen: int = 16
    polish: int = 8
    keep_best: bool = True
    max_cpu_time: float = 0.0

    def __post_init__(self) -> None:
        require(self.max_cpu_time >= 0.0 and math.isfinite(self.max_cpu_time), "ipopt",
                f"max_cpu_time must be >= 0, got {self.max_cpu_time}")
        require(self.temperature > 0.0 and math.isfinite(self.temperature), "ipopt",
                f"temperature must be a positive number, got {self.temperature}")
        require(0.0 < self.final_temperature <= self.temperature, "ipopt",
                "final_temperature must be in (0, temperature]")
        require(1 <= self.stages <= 20, "ipopt", f"stages must be in [1, 20], got {self.stages}")
        require(self.max_iter >= 1, "ipopt", f"max_iter must be >= 1, got {self.max_iter}")
        require(self.tol > 0.0, "ipopt", f"tol must be > 0, got {self.tol}")
        require(self.screen >= 4, "ipopt", f"screen must be >= 4, got {self.screen}")
        require(0 <= self.polish <= 40, "ipopt", f"polish must be in [0, 40], got {self.polish}")
        require(self.start in START_CHOICES, "ipopt",
                f"start must be one of {', '.join(START_CHOICES)}, got {self.start!r}")

    @property
    def temperatures(self) -> np.ndarray:
        """The continuation schedule, first to last."""
        if self.stages == 1:
            return np.array([self.final_temperature])
        return np.geomspace(self.temperature, self.final_temperature, self.stages)


@functools.lru_cache(maxsize=64)
def _compiled(m: int, n: int, max_iter: int, tol: float,
              max_cpu_time: float = 0.0) -> tuple[SmoothModel, ca.Function]:
    """The smoothed model and its nlpsol for one structure (built once per process)."""
    # CasADi is imported on first use: the command line loads every solver module.
    import casadi as ca

    from solvers.smooth import build_model

    model = build_model(m, n)
    opts: dict[str, Any] = {
        "print_time": False,
        "error_on_fail": False,
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "ipopt.max_iter": max_iter,
        "ipopt.tol": tol,
        "ipopt.acceptable_tol": max(tol, 1e-6),
    }
    if max_cpu_time > 0.0:
        opts["ipopt.max_cpu_time"] = max_cpu_time
    nlp = {"x": model.u, "p": model.p, "f": -model.value * model.scale}
    return model, ca.nlpsol(f"pk_ipopt_{m}x{n}", "ipopt", nlp, opts)


@dataclass(frozen=True)
class LocalRun:
    """One IPOPT continuation from one start (used by ``ipopt`` and ``multistart``)."""

    headings: np.ndarray
    status: str
    iterations: int
    calls: int
    smoothed: float
    stage_headings: tuple[np.ndarray, ...]


class IpoptSolver(Solver):
    """CasADi/IPOPT on the smoothed J (see the module docstring).

    Parameters
    ----------
    options : IpoptOptions, optional
        Temperatures, IPOPT limits, start rule.
    """

    name = "ipopt"

    def __init__(self, options: IpoptOptions | None = None) -> None:
        self.options = options or IpoptOptions()

    def structure(self, problem: PkProblem) -> tuple[SmoothModel, ca.Function, bool]:
        """The cached (model, nlpsol) of ``problem``'s shape and whether this call built it.

        Parameters
        ----------
        problem : PkProblem
            The problem (only M and N matter).

        Returns
        -------
        tuple
            ``(SmoothModel, casadi nlpsol Function, built)``.
        """
        key = (problem.num_vehicles, problem.num_targets, self.options.max_iter,
               self.options.tol, self.options.max_cpu_time)
        hits = _compiled.cache_info().hits
        model, solver = _compiled(*key)
        return model, solver, _compiled.cache_info().hits == hits

    def run(self, problem: PkProblem, start: np.ndarray) -> LocalRun:
        """Continuation from ``start``: one IPOPT solve per temperature.

        Parameters
        ----------
        problem : PkProblem
            The problem.
        start : numpy.ndarray
            Initial headings (M,).

        Returns
        -------
        LocalRun
            Final headings, status and IPOPT counters.
        """
        from solvers.smooth import length_scale

        missing = unsupported(problem, SUPPORTED)
        if missing:
            return LocalRun(headings=np.array(start, dtype=float),
                            status=f"failed: the smoothed J does not model "
                                   f"{', '.join(sorted(missing))}",
                            iterations=0, calls=0, smoothed=math.nan, stage_headings=())
        model, solver, _ = self.structure(problem)
        unit_d, unit_t = length_scale(problem)
        x = np.asarray(start, dtype=float)
        status, iterations, calls, smoothed = "ok", 0, 0, math.nan
        stages = []
        temps = self.options.temperatures
        for k, temp in enumerate(temps):
            params = model.parameters(problem, temp * unit_d, temp * unit_t)
            sol = solver(x0=x, p=params)
            stats = solver.stats()
            iterations += int(stats.get("iter_count", 0))
            calls += int(stats.get("n_call_nlp_f", 0))
            x_new = np.asarray(sol["x"], dtype=float).ravel()
            ret = str(stats.get("return_status", "unknown"))
            if not np.all(np.isfinite(x_new)):
                status = f"failed: ipopt {ret} (non-finite headings)"
                break
            x = x_new
            stages.append(x.copy())
            if k == len(temps) - 1:
                status = "ok" if ret in SUCCESS else f"failed: ipopt {ret}"
                smoothed = float(model.evaluate(x, params))
            elif ret in ("Invalid_Number_Detected", "Error_In_Step_Computation"):
                status = f"failed: ipopt {ret} at stage {k + 1}"
                break
        return LocalRun(headings=x, status=status, iterations=iterations, calls=calls,
                        smoothed=smoothed, stage_headings=tuple(stages))

    def start_point(self, problem: PkProblem) -> np.ndarray:
        """The first stage's start under the ``start`` option.

        Parameters
        ----------
        problem : PkProblem
            The problem.

        Returns
        -------
        numpy.ndarray
            Start headings (M,).
        """
        if self.options.start == "headings":
            return np.array(problem.headings, dtype=float)
        if self.options.start == "toward":
            return problem.toward_targets()
        cand = np.stack((problem.headings, problem.toward_targets()))
        values = problem.objective_batch(cand)
        k = int(np.argmax(values))
        if self.options.start == "screen":
            from solvers.grid import GridOptions, GridSolver

            coarse = GridSolver(GridOptions(resolution=self.options.screen)).solve(problem)
            if coarse.objective > values[k]:
                return coarse.headings
        return cand[k]

    @override
    def solve(self, problem: PkProblem) -> SolveResult:
        """Solve P_k by IPOPT on the smoothed J; the result holds the true J at its headings.

        ``info`` has ``iterations``, ``smoothed_objective``, ``smoothing_gap`` (smoothed minus
        true at the last stage's headings), ``built`` (whether this solve built the nlpsol) and
        ``ipopt_calls``.
        """
        started = time.perf_counter()
        missing = unsupported(problem, SUPPORTED)
        if missing:
            # Optimising a surrogate of a different J would be a silent wrong answer: say so,
            # and the controller falls back to the grid.
            return make_result(
                problem, problem.headings, solver=self.name, started=started, evaluations=0,
                status=f"failed: the smoothed J does not model {', '.join(sorted(missing))}",
            )
        _, _, built = self.structure(problem)
        before = problem.evaluations
        start = self.start_point(problem)
        extra = problem.evaluations - before
        if self.options.start == "screen":
            extra += self.options.screen**problem.num_vehicles
        run = self.run(problem, start)
        last = wrap_angle(run.headings)
        info: dict[str, Any] = {
            "iterations": run.iterations,
            "ipopt_calls": run.calls,
            "built": built,
            "temperatures": [float(t) for t in self.options.temperatures],
        }
        headings = last
        if np.all(np.isfinite(last)):
            before = problem.evaluations
            true_last = problem.objective(last)
            info["smoothed_objective"] = run.smoothed
            info["last_stage_objective"] = true_last
            info["smoothing_gap"] = run.smoothed - true_last
            value = true_last
            if self.options.keep_best:
                cand = np.stack((start, *run.stage_headings))
                values = problem.objective_batch(cand)
                k = int(np.argmax(values))
                if values[k] > true_last:
                    headings, value = cand[k], float(values[k])
                    info["kept"] = "start" if k == 0 else f"stage {k}"
            extra += problem.evaluations - before
            if self.options.polish:
                # Removes the smoothing bias where the optimum sits on a kink of the true J.
                u, v, count = pointwise.pattern_search(problem, headings, POLISH_STEP,
                                                        self.options.polish)
                extra += count
                if v[0] > value:
                    headings = u[0]
                    info["polished"] = True
        return make_result(
            problem,
            headings,
            solver=self.name,
            started=started,
            evaluations=run.calls + extra,
            status=run.status,
            info=info,
        )
