"""`plan_mission`: the offline planner's whole procedure, from scenario to the plan to fly.

1. the fixed teams (``pairing=fixed``: `policies.offline.teams`) and the problem's arrays
   (`policies.offline.problem`);
2. the warm starts (`policies.offline.warm`) from simulated causal controllers, and any further
   starts (with ``fixed_start``: the plan of a ``pairing=fixed`` search made first);
3. the search (`policies.offline.search`) and the flight on paper (`policies.offline.flight`).

`OfflinePolicy` calls it at its first decision; benchmarks call it directly to share the
simulated warm-start sources between runs.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from crh_opt.model import Scenario
from crh_opt.sim import MissionResult
from policies.offline.flight import Flight, flight
from policies.offline.options import OfflineOptions
from policies.offline.plan import Plan, evaluate
from policies.offline.problem import OfflineProblem, build
from policies.offline.search import SearchResult, search
from policies.offline.teams import initial_teams
from policies.offline.warm import simulate_sources, warm_plans


@dataclass(frozen=True)
class Planned:
    """The plan being flown and its figures.

    Attributes
    ----------
    problem : OfflineProblem
        The mission's arrays.
    result : SearchResult
        The searched plan and its schedule.
    flight : Flight
        Its trajectories and re-timed value.
    info : dict
        The plan's details (`plan_mission`).
    """

    problem: OfflineProblem
    result: SearchResult
    flight: Flight
    info: dict[str, Any]


def plan_mission(scenario: Scenario, options: OfflineOptions, rng: np.random.Generator, *,
                 warm_seed: int, sources: dict[str, MissionResult] | None = None,
                 starts: Sequence[Plan] = ()) -> Planned:
    """Plan the whole mission (module docstring).

    Parameters
    ----------
    scenario : Scenario
        The mission (checked by the caller: `policies.offline.policy.check_scenario`).
    options : OfflineOptions
        The planner's settings.
    rng : numpy.random.Generator
        The search's randomness (with ``fixed_start``, the fixed search's is spawned first).
    warm_seed : int
        Seed of the team formulation's simulated run (a warm-start source).
    sources : dict, optional
        The simulated warm-start sources already flown (`policies.offline.warm.SOURCES` ->
        mission); default: simulated here when ``options.warm``.
    starts : sequence of Plan
        Further starts, after the warm ones.

    Returns
    -------
    Planned
        The problem, the search result, its flight and ``info``: the planner's, flown and
        warm-start values, evaluations, seconds (``pose_s``: teams, problem and warm starts;
        ``search_s``; ``fixed_s``: the fixed plan's, with ``fixed_start``), the teams, the
        plan's captures and the options.
    """
    t0 = time.perf_counter()
    sc = scenario
    if options.warm and sources is None:
        sources = simulate_sources(sc, warm_seed, options.warm_routing == "fast")
    extra = list(starts)
    fixed_info: dict[str, Any] | None = None
    fixed_s = 0.0
    if options.pairing == "free" and options.fixed_start:
        t1 = time.perf_counter()
        fixed_opts = replace(options, pairing="fixed", fixed_start=False)
        fixed = plan_mission(sc, fixed_opts, rng.spawn(1)[0], warm_seed=warm_seed,
                             sources=sources, starts=starts)
        extra.append(fixed.result.plan)
        fixed_s = time.perf_counter() - t1
        fixed_info = {k: fixed.info[k] for k in ("planner", "flown", "evaluations", "pose_s",
                                                 "search_s", "teams")}
    teams = initial_teams(sc) if options.pairing == "fixed" else None
    problem = build(sc, teams)
    warm = warm_plans(sc, teams, sources) if options.warm and sources is not None else {}
    pose_s = time.perf_counter() - t0 - fixed_s
    result = search(problem, [*(plan for plan, _ in warm.values()), *extra],
                    options.search_config(), rng)
    fl = flight(problem, result.plan, result.schedule)
    info: dict[str, Any] = {
        "planner": result.value,
        "flown": float(fl.value),
        "flown_minus_planner": float(fl.value) - result.value,
        "detour": float(fl.detour),
        "start": result.start_value,
        "warm": {name: {"simulated": value, "planned": evaluate(problem, plan).value}
                 for name, (plan, value) in warm.items()},
        "evaluations": result.evaluations,
        "pose_s": pose_s,
        "search_s": result.seconds,
        "fixed_s": fixed_s,
        "pairing": options.pairing,
        "teams": None if teams is None else [[sc.vehicle_ids[i] for i in row]
                                             for row in teams],
        "plan": _plan_rows(sc, result.plan, fl),
        "options": options.as_info(),
    }
    if fixed_info is not None:
        info["fixed"] = fixed_info
    return Planned(problem=problem, result=result, flight=fl, info=info)


def _plan_rows(scenario: Scenario, plan: Plan, fl: Flight) -> list[dict[str, Any]]:
    """The plan's captures by flown time: target, members (lead first), time, value."""
    rows = [{"target": scenario.target_ids[j],
             "team": [scenario.vehicle_ids[i] for i in members],
             "time": float(fl.tau[j]), "value": float(fl.val[j])}
            for j, members in plan.captures()]
    return sorted(rows, key=lambda r: (r["time"], r["target"]))
