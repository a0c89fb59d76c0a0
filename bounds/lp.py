"""Time-indexed LP relaxation (cvxpy): an upper bound on the step model, tighter than assignment.

Variables ``Z[j, g]`` ("target j is visited before grid time ``G_{g+1}``") with earliest-arrival,
position and pair rows; a target visited in slot g collects at most ``F_j(G_g)``. Without the
pair rows the LP equals the assignment bound. The reported bound is a safe dual bound, valid
for any multipliers whatever the solver's tolerances. Teams of b are bounded too; moving targets
are refused. Derivation: docs/bounds.md, *The LP relaxation*.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import time
from collections.abc import Iterator
from typing import Any

import numpy as np

from bounds.feasible import shared_feasible
from bounds.model import StepModel
from bounds.options import LPOptions
from bounds.relaxation import pair_time_matrix, position_times, value_ceiling
from bounds.result import BoundResult, early_result, with_model_status
from bounds.timebound import completion_time_lower_bound


def pair_times(model: StepModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pairs (j < j') whose pair time exceeds both earliest arrivals, and that time.

    Parameters
    ----------
    model : StepModel
        The model.

    Returns
    -------
    tuple of numpy.ndarray
        ``j``, ``j'`` and ``P_jj'`` (`bounds.relaxation.pair_time_matrix`), only for pairs whose
        row is not implied by the earliest-arrival bounds.
    """
    e = model.earliest_arrival
    p = pair_time_matrix(model)
    iu, ju = np.triu_indices(model.num_targets, 1)
    pt = p[iu, ju]
    keep = pt > np.maximum(e[iu], e[ju])
    return iu[keep], ju[keep], pt[keep]


def build_lp(model: StepModel, pairs: bool = True, max_grid: int = LPOptions.max_grid
             ) -> dict[str, Any]:
    """The LP of docs/bounds.md, *The LP relaxation*, in matrix form.

    Maximise ``c z + c0`` subject to ``A z <= b``, ``0 <= z <= u``.

    Parameters
    ----------
    model : StepModel
        The model (N >= 1).
    pairs : bool
        Include the pair rows.
    max_grid : int
        Most grid points.

    Returns
    -------
    dict
        ``c``, ``c0``, ``A`` (scipy CSR), ``b``, ``u``, ``grid``, ``pair_rows``.
    """
    import scipy.sparse as sp

    n = model.num_targets
    t = position_times(model)
    e = model.earliest_arrival
    if pairs:
        pj, pk, pt = pair_times(model)
    else:
        pj = pk = np.zeros(0, dtype=np.int64)
        pt = np.zeros(0)
    grid = lp_grid(np.unique(np.concatenate([t, e])), pt, max_grid)
    kk = grid.size
    f = value_ceiling(model, grid)                       # (N, K), non-increasing along K
    ns = kk - 1                                          # variable slots per target
    if ns == 0:
        # One grid point: every visit is at or after G_0 and collects at most F_j(G_0).
        return {"c": np.zeros(0), "c0": float(f[:, 0].sum()), "A": sp.csr_matrix((0, 0)),
                "b": np.zeros(0), "u": np.zeros(0), "grid": grid, "pair_rows": 0}
    idx = np.arange(n * ns).reshape(n, ns)
    c = (f[:, :-1] - f[:, 1:]).ravel()
    c0 = float(f[:, -1].sum())
    u = (grid[None, 1:] > e[:, None]).astype(float).ravel()
    rows = _Rows()
    # Monotone: Z[j, g] - Z[j, g+1] <= 0.
    if ns > 1:
        a = idx[:, :-1].ravel()
        rows.add([a, idx[:, 1:].ravel()], [np.ones(a.size), -np.ones(a.size)], np.zeros(a.size))
    # Positions: sum_j Z[j, g] <= K_g, where it binds.
    cap = np.searchsorted(np.sort(t), grid[1:], side="left")        # #{k: T_k < G_{g+1}}
    for g in np.flatnonzero(cap < n):
        rows.add_row(idx[:, g], np.ones(n), float(cap[g]))
    # Pairs: Z[j, g*] + Z[j', g*] <= 1 with g* the last slot ending at or before P.
    pair_rows = 0
    if pairs and pt.size:
        gstar = np.searchsorted(grid, pt, side="right") - 2
        ok = (gstar >= 0) & (gstar <= ns - 1)
        pj, pk, gstar = pj[ok], pk[ok], gstar[ok]
        live = (u[idx[pj, gstar]] > 0) & (u[idx[pk, gstar]] > 0)
        pj, pk, gstar = pj[live], pk[live], gstar[live]
        pair_rows = int(pj.size)
        rows.add([idx[pj, gstar], idx[pk, gstar]], [np.ones(pair_rows), np.ones(pair_rows)],
                 np.ones(pair_rows))
    a_mat, b = rows.matrix(n * ns)
    return {"c": c, "c0": c0, "A": a_mat, "b": b, "u": u, "grid": grid, "pair_rows": pair_rows}


def lp_grid(base: np.ndarray, candidates: np.ndarray, max_grid: int) -> np.ndarray:
    """The LP's time grid: ``base`` plus, while there is room, candidate times spread evenly.

    Parameters
    ----------
    base : numpy.ndarray
        Sorted unique times every grid holds (position times, earliest arrivals).
    candidates : numpy.ndarray
        Extra times (the pair times).
    max_grid : int
        Most grid points.

    Returns
    -------
    numpy.ndarray
        The sorted grid.
    """
    extra = np.setdiff1d(np.unique(candidates), base)
    room = max_grid - base.size
    if room <= 0 or not extra.size:
        return base
    if extra.size > room:
        extra = extra[np.linspace(0, extra.size - 1, room).round().astype(np.int64)]
    return np.unique(np.concatenate([base, extra]))


class _Rows:
    """Rows of ``A z <= b`` collected in order, as coordinate lists."""

    def __init__(self) -> None:
        self.rows: list[np.ndarray] = []
        self.cols: list[np.ndarray] = []
        self.vals: list[np.ndarray] = []
        self.rhs: list[np.ndarray] = []
        self.count = 0

    def add(self, cols: list[np.ndarray], vals: list[np.ndarray], rhs: np.ndarray) -> None:
        """Add ``rhs.size`` rows; row i has the entries ``cols[t][i]``, ``vals[t][i]``."""
        r = np.arange(rhs.size) + self.count
        self.rows += [r] * len(cols)
        self.cols += cols
        self.vals += vals
        self.rhs.append(rhs)
        self.count += rhs.size

    def add_row(self, cols: np.ndarray, vals: np.ndarray, rhs: float) -> None:
        """Add one row with the entries ``cols``, ``vals``."""
        self.rows.append(np.full(cols.size, self.count))
        self.cols.append(cols)
        self.vals.append(vals)
        self.rhs.append(np.array([rhs]))
        self.count += 1

    def matrix(self, width: int) -> tuple[Any, np.ndarray]:
        """``A`` (scipy CSR, ``width`` columns) and ``b``."""
        import scipy.sparse as sp

        a_mat = sp.csr_matrix(
            (np.concatenate(self.vals) if self.vals else np.zeros(0),
             (np.concatenate(self.rows) if self.rows else np.zeros(0, dtype=np.int64),
              np.concatenate(self.cols) if self.cols else np.zeros(0, dtype=np.int64))),
            shape=(self.count, width))
        return a_mat, np.concatenate(self.rhs) if self.rhs else np.zeros(0)


def safe_bound(c: np.ndarray, c0: float, a_mat: Any, b: np.ndarray, u: np.ndarray,
               y: np.ndarray) -> float:
    """Weak-duality upper bound valid for any multipliers (docs/bounds.md, *Certified value*).

    Parameters
    ----------
    c : numpy.ndarray
        Objective coefficients.
    c0 : float
        Objective constant.
    a_mat : scipy.sparse matrix
        Inequality matrix A.
    b : numpy.ndarray
        Right-hand side.
    u : numpy.ndarray
        Upper bounds of the variables (lower bounds are 0).
    y : numpy.ndarray
        Multipliers of ``A z <= b`` (negative entries are clipped to 0).

    Returns
    -------
    float
        ``c0 + y b + sum max(0, c - A^T y) u``.
    """
    y = np.maximum(np.asarray(y, dtype=float).ravel(), 0.0)
    reduced = c - a_mat.T @ y
    return float(c0 + math.fsum(y * b) + math.fsum(np.maximum(reduced, 0.0) * u))


def lp(model: StepModel, options: LPOptions | None = None,
       shared: dict[str, Any] | None = None) -> BoundResult:
    """Solve the LP relaxation (docs/bounds.md, *The LP relaxation*); certify its value.

    Parameters
    ----------
    model : StepModel
        The model.
    options : LPOptions, optional
        Pair rows, grid size, solver, time limit.
    shared : dict, optional
        Cache shared between methods on the same model.

    Returns
    -------
    BoundResult
        ``bound`` (the certified value), ``info`` with the primal objective and LP size.
    """
    opts = options or LPOptions()
    shared = shared if shared is not None else {}
    started = time.perf_counter()
    n = model.num_targets
    early = early_result("lp", model, started)
    if early is not None:
        return early
    if n > opts.max_targets:
        return BoundResult("lp", model, None,
                           with_model_status(f"too_large: {n} targets exceed max_targets = "
                                             f"{opts.max_targets}; use assignment", model),
                           time.perf_counter() - started, 0,
                           time_lower_bound=completion_time_lower_bound(model))
    data = build_lp(model, opts.pairs, opts.max_grid)
    c, c0, a_mat, b, u = data["c"], data["c0"], data["A"], data["b"], data["u"]
    info: dict[str, Any] = {"grid_points": int(data["grid"].size), "variables": int(c.size),
                            "rows": int(a_mat.shape[0]), "pair_rows": data["pair_rows"],
                            "solver": opts.solver}
    status = "ok"
    bound: float | None
    if c.size == 0 or a_mat.shape[0] == 0:
        # No rows: the box alone, maximised in closed form.
        bound = float(c0 + np.maximum(c, 0.0) @ u)
        info["primal"] = bound
    else:
        bound, status = _solve(c, c0, a_mat, b, u, opts, info)
    elapsed = time.perf_counter() - started
    time_lb = completion_time_lower_bound(model)
    feas = shared_feasible(model, opts.feasible_time, shared)
    info["feasible_s"] = feas.elapsed_s
    return BoundResult(
        method="lp", model=model, bound=bound, status=with_model_status(status, model),
        elapsed_s=elapsed, evaluations=int(a_mat.nnz), time_lower_bound=time_lb,
        feasible_value=feas.value, feasible_completion_time=feas.completion_time, info=info)


def _solve(c: np.ndarray, c0: float, a_mat: Any, b: np.ndarray, u: np.ndarray,
           opts: LPOptions, info: dict[str, Any]) -> tuple[float | None, str]:
    """Solve with cvxpy; return the certified bound (None if the solver gave no duals)."""
    import cvxpy as cp

    z = cp.Variable(c.size)
    row = a_mat @ z <= b
    prob = cp.Problem(cp.Maximize(c @ z + c0), [row, z >= 0, z <= u])
    kwargs: dict[str, Any] = (
        {"time_limit": opts.time_limit, "output_flag": False} if opts.solver == "HIGHS" else {})
    try:
        with _quiet_stdout():
            prob.solve(solver=opts.solver, **kwargs)
    except cp.error.SolverError as exc:
        return None, f"failed: {opts.solver}: {' '.join(str(exc).split())}"
    info["lp_status"] = prob.status
    if prob.status in ("optimal", "optimal_inaccurate") and row.dual_value is not None:
        # Any multipliers certify a bound; the solver's only make it tight.
        info["primal"] = float(prob.value)
        return safe_bound(c, c0, a_mat, b, u, row.dual_value), "ok"
    if "limit" in str(prob.status) or "inaccurate" in str(prob.status):
        return None, f"time_limit: {opts.solver} stopped at {opts.time_limit:g} s ({prob.status})"
    return None, f"failed: {opts.solver} returned {prob.status}"


@contextlib.contextmanager
def _quiet_stdout() -> Iterator[None]:
    # HiGHS prints its banner on file descriptor 1 whatever the options, which would corrupt
    # `crh-opt bound --json`; send fd 1 to /dev/null for the solve only.
    sys.stdout.flush()
    try:
        saved = os.dup(1)
    except OSError:
        yield
        return
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 1)
            yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)
