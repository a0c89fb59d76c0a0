"""The ``exact`` bound method: the simulator's optimum, bracketed by a bound and a flown plan.

`exact` refuses what the search does not model (status ``unsupported``, from the scenario alone,
before anything is compiled) and missions whose future table would not fit (``too_large``);
otherwise it runs the search (`bounds.exact.search.solve`), flies its best plan in the simulator
(`bounds.exact.flight`) and returns a `bounds.result.BoundResult` whose ``bound`` is U (valid
for every controller, whatever the status) and whose ``feasible_value`` is L, the flown plan's
simulated expected reward.

Status: ``ok: optimal ...`` when U / L - 1 <= gap is proven; ``ok: node_limit ...``,
``ok: time_limit ...`` (not reproducible) or ``ok: gap_not_closed ...`` otherwise. The bound is
established in every ``ok`` case; ``info["outcome"]`` holds the code word alone.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from bounds.exact.mission import Mission, mission_of, table_bytes, unsupported_features
from bounds.model import StepModel, Visit
from bounds.options import ExactOptions
from bounds.result import BoundResult
from crh_opt.model import Scenario

NOTE = ("exact: the simulator's model (continuous g, capture on entering the disk, any paths at "
        "the vehicles' speeds); static targets present at t = 0, pairs, no failures or joins")


def exact(scenario: Any, options: ExactOptions | None = None,
          shared: dict[str, Any] | None = None) -> BoundResult:
    """The exact search's bound U and flown incumbent L of a scenario (module docstring).

    Parameters
    ----------
    scenario : Scenario
        The mission, from t = 0 (a step model is refused: the method bounds the simulator).
    options : ExactOptions, optional
        Gap, node limit, leaf budget, search order, warm start, opt-in time limit.
    shared : dict, optional
        Unused (kept for the registry's signature).

    Returns
    -------
    BoundResult
        ``bound`` U, ``feasible_value`` L, ``evaluations`` the nodes expanded, ``sequence`` the
        flown plan's captures, ``info`` the plan, the gap, the outcome and the work counters.
    """
    opts = options or ExactOptions()
    started = time.perf_counter()
    if isinstance(scenario, StepModel):
        return BoundResult("exact", scenario, None, "unsupported: the exact search needs the "
                           "scenario, not a step model (it bounds the simulator)", 0.0, 0)
    model = _result_model(scenario)
    refusal = _refusal(scenario, opts)
    if refusal is not None:
        return BoundResult("exact", model, None, refusal, time.perf_counter() - started, 0)
    if not scenario.targets:
        return BoundResult("exact", model, 0.0, "ok: optimal (no targets)",
                           time.perf_counter() - started, 0, feasible_value=0.0)
    return _run(scenario, mission_of(scenario), model, opts, started)


def _refusal(scenario: Scenario, opts: ExactOptions) -> str | None:
    """The ``unsupported`` or ``too_large`` status of a scenario, or None if it is solved."""
    reasons = unsupported_features(scenario)
    if reasons:
        return ("unsupported: " + "; ".join(reasons) + " (the exact search models static "
                "targets present at t = 0, pairs, no failures or joins)")
    n, m = len(scenario.targets), len(scenario.vehicles)
    if n > opts.max_targets:
        return (f"too_large: {n} targets > max_targets = {opts.max_targets} (the exact search "
                f"is for small missions; --opt max_targets=N, at most 62, to try anyway)")
    need = table_bytes(m, n, float(scenario.mission_time)) / 1e6
    if need > opts.max_table_mb:
        return (f"too_large: the future table of M = {m}, N = {n}, T = "
                f"{scenario.mission_time:g} needs about {need:.0f} MB > max_table_mb = "
                f"{opts.max_table_mb:g}")
    return None


def _run(scenario: Scenario, mission: Mission, model: StepModel, opts: ExactOptions,
         started: float) -> BoundResult:
    """Warm start, search, flight; the result."""
    from bounds.exact.flight import simulate_plan
    from bounds.exact.search import solve
    from bounds.exact.warm import team_incumbent

    info: dict[str, Any] = {}
    warm = None
    if opts.warm_start:
        t0 = time.perf_counter()
        warm, info["team_reward"] = team_incumbent(scenario, mission)
        info["warm_s"] = time.perf_counter() - t0
    res = solve(mission, opts, warm)
    lower, flown_s = 0.0, 0.0
    visits: tuple[Visit, ...] = ()
    if res.plan is not None:
        t0 = time.perf_counter()
        lower, result, _ = simulate_plan(scenario, mission, res.plan)
        flown_s = time.perf_counter() - t0
        visits = tuple(_visit(model, c) for c in result.captures)
        info["plan"] = _plan_doc(model, res.plan)
    gap = res.upper / lower - 1.0 if lower > 0 else math.inf
    outcome = res.outcome
    if outcome == "optimal" and not gap <= opts.gap:
        outcome = "gap_not_closed"  # proven in (R), but the flown plan lost a little
    s = res.stats
    info.update(outcome=outcome, incumbent=lower, incumbent_relaxed=res.lower,
                gap=None if not math.isfinite(gap) else gap, nodes=s.nodes, children=s.children,
                leaves=s.leaves, socps=s.socps, pruned=s.pruned, far_slack=res.info["far_slack"],
                tables_s=s.tables_s, search_s=res.wall_s, fly_s=flown_s)
    if not math.isfinite(res.upper):  # no node expanded: nothing is established
        return BoundResult("exact", model, None, f"failed: the search expanded no node "
                           f"({outcome})", time.perf_counter() - started, s.nodes,
                           feasible_value=lower, info=info)
    return BoundResult("exact", model, float(res.upper), _status(outcome, gap, opts, s.nodes),
                       time.perf_counter() - started, s.nodes, sequence=visits,
                       completion_time_of_best=visits[-1].time if visits else None,
                       feasible_value=lower, info=info)


def _status(outcome: str, gap: float, opts: ExactOptions, nodes: int) -> str:
    """The result's status line: the code word ``ok`` (U is established) and the outcome."""
    g = f"gap {gap:.3g}"
    if outcome == "optimal":
        return f"ok: optimal ({g} <= {opts.gap:g}, proven)"
    if outcome == "node_limit":
        return f"ok: node_limit = {nodes} reached ({g}; the bound is valid, looser)"
    if outcome == "time_limit":
        return (f"ok: time_limit = {opts.time_limit:g} s reached ({g}; the bound is valid; "
                f"not reproducible)")
    return f"ok: gap_not_closed ({g} > {opts.gap:g}; the bound is valid)"


def _visit(model: StepModel, capture: Any) -> Visit:
    """A simulated capture as a `bounds.model.Visit` (ids to indices; -1: no helper)."""
    helper = -1 if capture.helper is None else model.vehicle_ids.index(capture.helper)
    return Visit(target=model.target_ids.index(capture.target),
                 lead=model.vehicle_ids.index(capture.lead), helper=helper,
                 time=float(capture.time),
                 helper_distance=-1.0 if capture.distance is None else float(capture.distance),
                 probability=float(capture.probability),
                 reward_at_time=float(capture.target_reward), reward=float(capture.reward))


def _plan_doc(model: StepModel, plan: Any) -> list[dict[str, Any]]:
    """The plan of (R) as JSON: per event its target, roles, time and the two points."""
    out = []
    for k, (j, a, h) in enumerate(plan.events):
        out.append({"target": model.target_ids[j], "lead": model.vehicle_ids[a],
                    "helper": None if h < 0 else model.vehicle_ids[h],
                    "time": float(plan.times[k]),
                    "lead_point": [float(v) for v in plan.lead_pos[k]],
                    "helper_point": None if h < 0 else [float(v) for v in plan.helper_pos[k]]})
    return out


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
        vehicle_ids=sc.vehicle_ids, target_ids=sc.target_ids, notes=(NOTE,))
