"""Time-indexed LP relaxation (cvxpy): an upper bound on the step model, tighter than assignment.

Formulation
-----------
Cut time at a sorted grid ``G_0 < G_1 < ... < G_{K-1}`` containing every position time ``T_k``
and every earliest arrival ``E_j`` (`bounds.relaxation`), plus, while the grid has room, the pair
times ``P_jj'`` below. Slot g is ``[G_g, G_{g+1})`` (the last one unbounded); ``G_0 = T_1`` is the
earliest any visit can happen. The variables ``Z[j, g]`` in [0, 1] (g < K - 1) stand for
"target j is visited before ``G_{g+1}``", so ``Z[j, .]`` is non-decreasing and ``Z[j, K-1] = 1``.
For any sequence, setting Z to these 0/1 values satisfies:

- *earliest arrival*: ``Z[j, g] = 0`` when ``G_{g+1} <= E_j``;
- *positions*: at most ``K_g = #{k : T_k < G_{g+1}}`` visits happen before ``G_{g+1}`` (the k-th
  visit is not before ``T_k``), so ``sum_j Z[j, g] <= K_g``;
- *pairs*: targets j and j' cannot both be visited before ``P_jj'``, the lower bound on the
  later of their two visit times of `bounds.relaxation` (one lead flying to both, or two leads
  each flying to its own, or the spanning tree of {root, j, j'} over ``W``). So
  ``Z[j, g] + Z[j', g] <= 1`` for the last slot g with ``G_{g+1} <= P_jj'`` (earlier slots follow
  by monotonicity);

and a target visited in slot g collects at most ``F_j(G_g)``, so the sequence's value is at most
``sum_j sum_g F_j(G_g) (Z[j, g] - Z[j, g-1])``. The LP maximum of this is therefore an upper
bound on the exhaustive-search optimum.

Without the pair rows the LP equals the assignment bound exactly: its constraint matrix (one row
per target over its slots, and nested prefix rows over the slots) is the incidence matrix of two
laminar families, hence totally unimodular, so the LP optimum is an integer point; an exchange
argument (move the i-th visited target to position i; ``F`` is non-increasing) shows the integer
optimum is the assignment optimum. ``pairs=False`` is that cross-check (both bounds use the same
``T_k``, which already include the smallest pair times); the pair rows can only lower the
value, and do when two valuable targets are close to one vehicle and far from the others, so
that either one vehicle must fly to both or the other must come a long way.

Certified value
---------------
The reported bound is not the solver's primal objective but a *safe dual bound*: with the
solver's multipliers ``y >= 0`` of ``A z <= b`` (clipped at 0) and the box ``0 <= z <= u``,
weak duality gives ``c z <= y b + sum_i max(0, (c - A^T y)_i) u_i`` for every feasible z, whatever
the solver's tolerances. It is at least the LP optimum and usually equal to it to ~1e-9.

Teams of b > 2 (`bounds.model`): every row above holds for the team model with its ``E_j``,
``T_k``, ``P_jj'`` and ``F_j`` (`bounds.relaxation`), so the LP bounds it too. Moving targets are
refused (status ``unsupported``, no bound).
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
from bounds.result import BoundResult, unsupported_status, with_model_status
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


def build_lp(model: StepModel, pairs: bool = True, max_grid: int = 400) -> dict[str, Any]:
    """The LP of the module docstring in matrix form.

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
    base = np.unique(np.concatenate([t, e]))
    if pairs:
        pj, pk, pt = pair_times(model)
    else:
        pj = pk = np.zeros(0, dtype=np.int64)
        pt = np.zeros(0)
    extra = np.setdiff1d(np.unique(pt), base)
    room = max_grid - base.size
    if room > 0 and extra.size:
        if extra.size > room:
            extra = extra[np.linspace(0, extra.size - 1, room).round().astype(np.int64)]
        grid = np.unique(np.concatenate([base, extra]))
    else:
        grid = base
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
    rows, cols, vals, rhs = [], [], [], []
    r0 = 0
    # Monotone: Z[j, g] - Z[j, g+1] <= 0.
    if ns > 1:
        a = idx[:, :-1].ravel()
        b_ = idx[:, 1:].ravel()
        m_rows = np.arange(a.size) + r0
        rows += [m_rows, m_rows]
        cols += [a, b_]
        vals += [np.ones(a.size), -np.ones(a.size)]
        rhs.append(np.zeros(a.size))
        r0 += a.size
    # Positions: sum_j Z[j, g] <= K_g, where it binds.
    cap = np.searchsorted(np.sort(t), grid[1:], side="left")        # #{k: T_k < G_{g+1}}
    for g in np.flatnonzero(cap < n):
        rows.append(np.full(n, r0))
        cols.append(idx[:, g])
        vals.append(np.ones(n))
        rhs.append(np.array([float(cap[g])]))
        r0 += 1
    # Pairs: Z[j, g*] + Z[j', g*] <= 1 with g* the last slot ending at or before P.
    pair_rows = 0
    if pairs and pt.size:
        gstar = np.searchsorted(grid, pt, side="right") - 2
        ok = (gstar >= 0) & (gstar <= ns - 1)
        pj, pk, gstar = pj[ok], pk[ok], gstar[ok]
        live = (u[idx[pj, gstar]] > 0) & (u[idx[pk, gstar]] > 0)
        pj, pk, gstar = pj[live], pk[live], gstar[live]
        pair_rows = int(pj.size)
        pr = np.arange(pair_rows) + r0
        rows += [pr, pr]
        cols += [idx[pj, gstar], idx[pk, gstar]]
        vals += [np.ones(pair_rows), np.ones(pair_rows)]
        rhs.append(np.ones(pair_rows))
        r0 += pair_rows
    a_mat = sp.csr_matrix(
        (np.concatenate(vals) if vals else np.zeros(0),
         (np.concatenate(rows) if rows else np.zeros(0, dtype=np.int64),
          np.concatenate(cols) if cols else np.zeros(0, dtype=np.int64))),
        shape=(r0, n * ns))
    b = np.concatenate(rhs) if rhs else np.zeros(0)
    return {"c": c, "c0": c0, "A": a_mat, "b": b, "u": u, "grid": grid, "pair_rows": pair_rows}


def safe_bound(c: np.ndarray, c0: float, a_mat: Any, b: np.ndarray, u: np.ndarray,
               y: np.ndarray) -> float:
    """Weak-duality upper bound valid for any multipliers (module docstring, *Certified value*).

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
    """Solve the LP relaxation (module docstring) with cvxpy and certify its value.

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
    refused = unsupported_status(model)
    if refused is not None:
        return BoundResult("lp", model, None, refused, time.perf_counter() - started, 0)
    if n == 0:
        return BoundResult("lp", model, 0.0,
                           with_model_status("ok: no targets present at the start", model),
                           time.perf_counter() - started, 0)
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
