"""Helpers for the offline planner's tests: tiny hand-made missions, plans searched and flown."""

from __future__ import annotations

from typing import Any

import numpy as np

from crh_opt.model import Scenario, parse
from crh_opt.sim import MissionResult, RunLabel, run_mission
from policies.offline import OfflineOptions, OfflinePolicy
from policies.offline.flight import Flight, flight
from policies.offline.plan import Plan, evaluate
from policies.offline.planner import Planned
from policies.offline.problem import OfflineProblem, build
from policies.offline.search import SearchConfig, SearchResult, search


def mission(vehicles: list[dict[str, Any]], targets: list[dict[str, Any]],
            mission_time: float = 200.0, **extra: Any) -> Scenario:
    """A validated scenario from short vehicle/target dicts (paper defaults filled in)."""
    return parse(mission_doc(vehicles, targets, mission_time, **extra))


def mission_doc(vehicles: list[dict[str, Any]], targets: list[dict[str, Any]],
                mission_time: float = 200.0, **extra: Any) -> dict[str, Any]:
    """The scenario document of `mission` (for a file)."""
    vs = [{"id": f"v{i + 1}", "speed": 1.0, **v} for i, v in enumerate(vehicles)]
    ts = [{"id": f"t{j + 1}", "reward": 50.0, "deadline": 30.0, "alpha": 0.5, "beta": 0.1,
           "size": 0.1, **t} for j, t in enumerate(targets)]
    doc = {"format": "crh-scenario/1", "name": extra.pop("name", "test"),
           "mission_time": mission_time, "vehicles": vs, "targets": ts,
           "capture": {"d_star": 2.0, "p_max": 1.0, "p_min": 0.0, "decay": 2.0}, **extra}
    return doc


def random_mission(m: int, n: int, seed: int) -> Scenario:
    """M vehicles and N targets uniform in a 30 x 30 square, deadlines in [20, 60]."""
    rng = np.random.default_rng(seed)
    vs = [{"position": [float(x) for x in rng.uniform(0, 30, 2)]} for _ in range(m)]
    ts = [{"position": [float(x) for x in rng.uniform(0, 30, 2)],
           "deadline": float(rng.uniform(20, 60))} for _ in range(n)]
    return mission(vs, ts, mission_time=300.0)


def plan_of(sc: Scenario, iterations: int = 30, teams: list[list[int]] | None = None,
            seed: int = 0) -> tuple[OfflineProblem, SearchResult]:
    """The problem of ``sc`` and a searched plan (no warm starts, one chain)."""
    problem = build(sc, teams)
    cfg = SearchConfig(iterations=iterations, chains=1)
    return problem, search(problem, [], cfg, np.random.default_rng(seed))


def fixed_result(problem: OfflineProblem, plan: Plan) -> SearchResult:
    """A given plan as a search result (its evaluation, no search)."""
    s = evaluate(problem, plan)
    return SearchResult(plan=plan, schedule=s, start_value=s.value, evaluations=1, seconds=0.0)


def fly(sc: Scenario, problem: OfflineProblem, result: SearchResult
        ) -> tuple[MissionResult, Flight]:
    """The simulated mission flying ``result``'s plan, and the plan's flight (re-timed)."""
    policy = OfflinePolicy(sc, OfflineOptions(clairvoyant=True), np.random.default_rng(0))
    fl = flight(problem, result.plan, result.schedule)
    policy.planned = Planned(problem=problem, result=result, flight=fl, info={})
    return run_mission(sc, policy), fl


def simulate_offline(sc: Scenario, seed: int = 0, **options: Any) -> MissionResult:
    """``crh_opt.simulate(sc, policy="offline:...", seed=seed)`` without the entry point.

    The policy gets the generator ``simulate`` would give it (the first child of the seed),
    and the result the same label.
    """
    rng, _ = np.random.default_rng(seed).spawn(2)
    policy = OfflinePolicy(sc, OfflineOptions(**options), rng)
    name = "offline" + (":" + ",".join(f"{k}={v}" for k, v in options.items()) if options else "")
    return run_mission(sc, policy, label=RunLabel(solver={"name": name}, formulation="-",
                                                  seed=seed))
