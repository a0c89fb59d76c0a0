"""The certified bound itself: the least Lagrangian value over a column generation (Step 4).

For any row multipliers ``lam >= 0`` the Lagrangian ``L(lam)`` is a bound; the pricing DP
(`bounds.kernels.certified_dp`) computes it exactly over the relaxed paths, and the restricted
master LP (HiGHS) proposes the next multipliers. The result is the least ``L`` seen plus the
tail, capped by the simple bound (docs/bounds.md, *The certified bound*, Step 4).
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from bounds.certified.problem import Relaxation, relaxation
from bounds.model import StepModel
from bounds.options import CertifiedOptions
from bounds.result import BoundResult
from crh_opt.model import Scenario

# The bound is raised by this relative amount against floating-point rounding (docs/bounds.md).
ROUND_UP = 1e-9
# Guards a ratio against a zero denominator.
TINY = 1e-300


@dataclass
class _Columns:
    """The master's columns: value, visits per row and vehicle of each, without repeats."""

    values: list[float] = field(default_factory=list)
    rows: list[np.ndarray] = field(default_factory=list)
    vehicles: list[int] = field(default_factory=list)
    seen: set[tuple[int, bytes]] = field(default_factory=set)

    def add(self, new: list[tuple[int, float, np.ndarray, float]]) -> int:
        """Add the priced columns with a positive reduced value not seen before; how many."""
        added = 0
        for i, val, row, credit_sum in new:
            key = (i, row.tobytes())
            if key in self.seen or val <= 0:
                continue
            self.seen.add(key)
            self.values.append(credit_sum)
            self.rows.append(row)
            self.vehicles.append(i)
            added += 1
        return added


class _Outcome(NamedTuple):
    """What the column generation found."""

    best: float
    master: float
    iterations: int
    evaluations: int
    columns: int
    history: list[float]


def certified(scenario: Scenario, options: CertifiedOptions | None = None,
              shared: dict[str, Any] | None = None) -> BoundResult:
    """The certified bound of a scenario (docs/bounds.md, *The certified bound*).

    Parameters
    ----------
    scenario : Scenario
        The mission, from t = 0.
    options : CertifiedOptions, optional
        Slots, helper levels, tail tolerance, column generation budget.
    shared : dict, optional
        Unused (kept for the registry's signature).

    Returns
    -------
    BoundResult
        ``bound`` (None for moving targets), ``info`` with the Lagrangian and LP values, the
        simple bound, the tail, the slot length and the iterations.
    """
    opts = options or CertifiedOptions()
    started = time.perf_counter()
    model = _result_model(scenario)
    if scenario.moving:
        moving = [t.id for t in scenario.targets if t.motion is not None]
        return BoundResult("certified", model, None,
                           f"unsupported: moving targets {', '.join(moving)} (the certified "
                           f"bound's flight times are between fixed points)",
                           time.perf_counter() - started, 0)
    rel = relaxation(scenario, opts)
    info: dict[str, Any] = {"slot": rel.delta, "cut": rel.cut, "tail": rel.tail,
                            "simple": rel.simple, "nodes": int(rel.node_target.size),
                            "classes": len(rel.classes)}
    if rel.node_target.size == 0 or not rel.classes:
        bound = min(rel.simple, rel.tail)
        info.update(iterations=0, lagrangian=0.0, master=0.0)
        return BoundResult("certified", model, bound, "ok", time.perf_counter() - started, 0,
                           info=info)
    out = _column_generation(rel, opts)
    # Exact in real arithmetic; floating point (the DP's sums, and the simulator computing the
    # same capture time by another route) can land either side: the simple bound is reached
    # exactly by a pair flying straight in.
    bound = min(out.best + rel.tail, rel.simple) * (1.0 + ROUND_UP)
    info.update(iterations=out.iterations, lagrangian=out.best, master=out.master,
                columns=out.columns, lagrangian_history=[round(h, 6) for h in out.history])
    converged = out.best - out.master <= opts.gap_tolerance * out.best
    status = "ok" if converged else (
        f"ok: column generation stopped at max_iterations = {opts.max_iterations} "
        f"(LP gap {out.best / max(out.master, TINY) - 1:.3g}; the bound is valid, looser)")
    return BoundResult("certified", model, float(bound), status, time.perf_counter() - started,
                       out.evaluations, info=info)


def _column_generation(rel: Relaxation, opts: CertifiedOptions) -> _Outcome:
    """Minimise the Lagrangian over the multipliers, from 0, with smoothed duals.

    Every iterate's value is a bound; the least is kept. The pricing point is the smoothed
    combination of the best point so far and the master's duals; a pricing that adds no column
    there is mispriced, and the next one prices at the master's duals.
    """
    from bounds.kernels.certified_dp import best_paths, price

    cap = rel.row_cap
    m = sum(c.vehicles.size for c in rel.classes)
    vehicle_row = {int(i): r for r, i in enumerate(np.concatenate([c.vehicles
                                                                   for c in rel.classes]))}
    pool = _Columns()
    duals = np.zeros(cap.size)
    center = duals.copy()
    best_l, master = math.inf, 0.0
    evaluations = 0
    iterations = 0
    history = []
    for it in range(1, opts.max_iterations + 1):
        iterations = it
        lam = (opts.smoothing * center + (1.0 - opts.smoothing) * duals
               if math.isfinite(best_l) else duals)
        value, new = _price_all(rel, lam, price, best_paths, opts.columns_per_vehicle)
        evaluations += len(rel.classes)
        lag = math.fsum([float(cap @ lam), *value.values()])
        if lag < best_l:
            best_l, center = lag, lam.copy()
        added = pool.add(new)
        history.append(lag)
        if pool.values:
            lp = _master(pool, vehicle_row, m, cap)
            if lp is None:
                break
            master, duals = lp
        if best_l - master <= opts.gap_tolerance * best_l or (added == 0 and
                                                              opts.smoothing == 0.0):
            break
        if added == 0:
            # A mispriced smoothed point: price at the master's multipliers next.
            center = duals.copy()
    return _Outcome(best_l, master, iterations, evaluations, len(pool.values), history)


def _price_all(rel: Relaxation, lam: np.ndarray, price: Any, best_paths: Any, count: int
               ) -> tuple[dict[int, float], list[tuple[int, float, np.ndarray, float]]]:
    """Every vehicle's best relaxed path value at ``lam`` (per row), and the columns found.

    A column is ``(vehicle, reduced value, visits per row, credit)``: each vehicle's best
    paths from its ``count`` best first visits (more columns per pricing: fewer master rounds).
    """
    values: dict[int, float] = {}
    new: list[tuple[int, float, np.ndarray, float]] = []
    for cls in rel.classes:
        sv, ss, hn, hm, hs = price(rel.credit, rel.node_target, lam[rel.node_row], cls,
                                   rel.memory)
        for r, i in enumerate(cls.vehicles):
            val, visits, cut = best_paths(sv, ss, hn, hm, hs, cls.starts[r], count)
            values[int(i)] = float(val)
            for a, b in itertools.pairwise(cut):
                path = visits[a:b]
                row = np.bincount(rel.node_row[path[:, 1]],
                                  minlength=rel.row_cap.size).astype(float)
                credit_sum = math.fsum(float(rel.credit[s, q]) for s, q in path)
                new.append((int(i), credit_sum - float(lam[rel.node_row[path[:, 1]]].sum()),
                            row, credit_sum))
    return values, new


def _master(pool: _Columns, vehicle_row: dict[int, int], m: int, rhs: np.ndarray
            ) -> tuple[float, np.ndarray] | None:
    """The restricted master LP; its value and the row multipliers (None on failure)."""
    from scipy import sparse
    from scipy.optimize import linprog

    ncol = len(pool.values)
    a_t = sparse.csc_matrix(np.stack(pool.rows, axis=1))              # (rows, ncol)
    a_v = sparse.csc_matrix((np.ones(ncol), ([vehicle_row[i] for i in pool.vehicles],
                                              np.arange(ncol))), shape=(m, ncol))
    res = linprog(-np.asarray(pool.values), A_ub=sparse.vstack([a_t, a_v]).tocsc(),
                  b_ub=np.concatenate([rhs, np.ones(m)]), bounds=(0, None), method="highs")
    if res.status != 0:
        return None
    duals = -np.asarray(res.ineqlin.marginals)
    return float(-res.fun), np.maximum(duals[: rhs.size], 0.0)


def _result_model(scenario: Scenario) -> StepModel:
    """A model naming every target and vehicle of the scenario, for the result's ids."""
    sc = scenario
    cap = sc.capture_table
    return StepModel(
        start_time=0.0, vehicle_positions=np.array(sc.vehicle_positions),
        speeds=np.array(sc.speeds), target_positions=np.array(sc.target_positions),
        r_max=np.array(sc.target_array("reward")), deadline=np.array(sc.target_array("deadline")),
        alpha=np.array(sc.target_array("alpha")), beta=np.array(sc.target_array("beta")),
        d_star=np.array(cap.d_star), p_max=np.array(cap.p_max), p_min=np.array(cap.p_min),
        vehicle_ids=sc.vehicle_ids, target_ids=sc.target_ids,
        notes=("certified bound: the simulator's exact model (continuous g, disk entries, any "
               "paths, every target and event known in hindsight)",))
