"""The route bound: the least Lagrangian value over a column generation, combined with assignment.

For every multiplier vector ``lambda >= 0``, ``sum lambda + max(Z(lambda), 0)`` bounds the step
model's optimum, ``Z`` the best walk value of the pricing DP; the master LP over the walks found
(HiGHS) gives the next multipliers. The result is the least value seen, raised against rounding,
and at most the assignment bound (docs/bounds.md, *The route bound*).
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from bounds.assignment import assignment_weights, solve_assignment
from bounds.feasible import shared_feasible
from bounds.model import StepModel
from bounds.options import RouteOptions
from bounds.result import BoundResult, early_result, with_model_status
from bounds.route.problem import (
    Labels,
    RouteProblem,
    build_problem,
    label_dims,
    pooled,
    pooled_tables,
)
from bounds.timebound import completion_time_lower_bound

# Relative and absolute amount added to the reported bound: covers the floating-point rounding
# of the DP's sums (about 1e-13 relative), so the bound never sits below the optimum by an ulp.
ROUND_UP = 1e-9
# Columns whose values agree to this many decimals (and visit the same targets) are one column.
COLUMN_DECIMALS = 9


def route(model: StepModel, options: RouteOptions | None = None,
          shared: dict[str, Any] | None = None) -> BoundResult:
    """The route upper bound (docs/bounds.md, *The route bound*), with a feasible value beside it.

    Parameters
    ----------
    model : StepModel
        The model.
    options : RouteOptions, optional
        Grid, iteration and size limits.
    shared : dict, optional
        Cache shared between methods on the same model.

    Returns
    -------
    BoundResult
        ``bound`` = min(route bound, assignment bound); ``info`` has both.
    """
    opts = options or RouteOptions()
    shared = shared if shared is not None else {}
    started = time.perf_counter()
    n = model.num_targets
    early = early_result("route", model, started)
    if early is not None:
        return early
    feas = shared_feasible(model, opts.feasible_time, shared)
    started = time.perf_counter()
    _t, c = assignment_weights(model)
    asg, _mate = solve_assignment(c)
    info: dict[str, Any] = {"assignment_bound": float(asg), "feasible_s": feas.elapsed_s}
    status = "ok"
    why = _not_run(model, opts)
    if why is not None:
        status = f"ok: {why}, so the route DP does not run; the bound is the assignment bound"
        bound = float(asg)
        info["route_bound"] = None
        evaluations = n * n
    else:
        from bounds.kernels.route_dp import price  # noqa: F401  (compile before timing)

        prob = build_problem(model, opts, feas.completion_time)
        raw, cg = _column_generation(model, prob, opts, started)
        raw = raw * (1.0 + ROUND_UP) + ROUND_UP
        info.update(cg)
        info.update(route_bound=raw, grid_slots=prob.slots, grid_step=prob.dt,
                    layers=prob.steps)
        bound = min(raw, float(asg))
        evaluations = len(cg["history"])
        if cg["stop"] == "time_limit":
            status = ("ok: the column generation stopped at its wall-clock limit (the bound "
                      "is valid; not reproducible)")
    elapsed = time.perf_counter() - started
    return BoundResult(
        method="route", model=model, bound=float(bound),
        status=with_model_status(status, model), elapsed_s=elapsed, evaluations=evaluations,
        time_lower_bound=completion_time_lower_bound(model), feasible_value=feas.value,
        feasible_completion_time=feas.completion_time, info=info)


def _not_run(model: StepModel, opts: RouteOptions) -> str | None:
    """Why the DP does not run on ``model`` (teams, too many vehicles or targets), or None."""
    n, m = model.num_targets, model.num_vehicles
    if model.needs_teams:
        return "targets need teams of b > 2"
    if m > opts.max_vehicles:
        kind = ", with interchangeable vehicles" if pooled(model) else ""
        return (f"M = {m} exceeds max_vehicles = {opts.max_vehicles} (the option "
                f"max_vehicles={m} runs it{kind})")
    if n > opts.max_targets:
        return f"N = {n} exceeds max_targets = {opts.max_targets}"
    return None


def _master(columns: list[np.ndarray], values: list[float], n: int
            ) -> tuple[np.ndarray, float, float] | None:
    """Dual of the restricted master LP: min sum lam + mu s.t. a_r lam + mu >= c_r, >= 0."""
    from scipy.optimize import linprog

    a = np.array(columns, dtype=float)
    c = np.array(values, dtype=float)
    a_ub = -np.hstack([a, np.ones((a.shape[0], 1))])
    res = linprog(np.ones(n + 1), A_ub=a_ub, b_ub=-c, bounds=[(0, None)] * (n + 1),
                  method="highs")
    if res.status != 0 or res.x is None:
        return None
    x = np.maximum(res.x, 0.0)
    return x[:n], float(x[n]), float(res.fun)


def _pricing(model: StepModel, prob: RouteProblem, opts: RouteOptions
             ) -> tuple[Labels, Any]:
    """The label arrays, and the pricing ``lam, tail -> (best value, layer, index)``."""
    from bounds.kernels.route_dp import price, price_idle
    from bounds.kernels.route_pooled import price_pooled

    pdim, dd = label_dims(model, opts)
    shape = (prob.steps, model.num_targets, pdim, dd, prob.slots)
    labels = Labels(np.empty(shape), np.empty(shape, dtype=np.int32), np.empty(shape))
    if pooled(model):
        tables = pooled_tables(model, prob, min(opts.ng_size, model.num_targets))
        return labels, lambda lam, tail: price_pooled(labels, lam, tail, prob, tables)
    kernel = price_idle if model.num_vehicles >= 3 else price
    return labels, lambda lam, tail: kernel(labels, lam, tail, prob)


def _column_generation(model: StepModel, prob: RouteProblem, opts: RouteOptions,
                       started: float) -> tuple[float, dict[str, Any]]:
    """Minimise the Lagrangian bound over the multipliers; return the least value seen."""
    from bounds.kernels.route_dp import backtrack, best_ends

    n = model.num_targets
    labels, pricing = _pricing(model, prob, opts)
    lam = np.zeros(n)
    columns: list[np.ndarray] = []
    values: list[float] = []
    seen: set[bytes] = set()
    best = math.inf
    history = []
    master_value = math.nan
    stop = "max_iterations"
    deadline = math.inf if opts.time_limit is None else started + opts.time_limit
    for _it in range(opts.max_iterations):
        tail = np.maximum(prob.ceiling - lam[:, None], 0.0).sum(axis=0)
        z, _layer, _idx = pricing(lam, tail)
        bound = math.fsum(lam) + max(z, 0.0)
        history.append(bound)
        best = min(best, bound)
        ends_v, ends_l, ends_i = best_ends(labels.val, tail)
        added = 0
        for k in np.argsort(-ends_v):
            if not math.isfinite(ends_v[k]) or ends_v[k] <= 0.0:
                break
            walk = backtrack(labels.pred, int(ends_l[k]), int(ends_i[k]))
            col = np.bincount(walk, minlength=n).astype(float)
            tail_part = tail[int(ends_i[k]) % prob.slots] if ends_l[k] == prob.steps - 1 else 0.0
            # The walk's own value (the tail, when the layers stop early, is not a walk and
            # stays out of the column; any columns give valid multipliers).
            value = float(ends_v[k]) - tail_part + float(col @ lam)
            key = col.tobytes() + np.float64(round(value, COLUMN_DECIMALS)).tobytes()
            if key in seen:
                continue
            seen.add(key)
            columns.append(col)
            values.append(value)
            added += 1
        if not columns:
            stop = "converged"
            break
        sol = _master(columns, values, n)
        if sol is None:
            stop = "master_failed"
            break
        lam, _mu, master_value = sol
        if best <= master_value * (1.0 + opts.tolerance) + 1e-12 or added == 0:
            stop = "converged"
            break
        if time.perf_counter() > deadline:
            stop = "time_limit"
            break
    info = {"iterations": len(history), "stop": stop, "master_value": master_value,
            "history": [float(x) for x in history]}
    return best, info
