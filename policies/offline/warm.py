"""Warm starts: plans from the capture lists of simulated missions.

A simulated mission's captures (target, lead, helper(s), time) are a feasible appointment list:
each vehicle takes the captures it was in, in time order, so the plan cannot deadlock. The
planner starts from those of three causal controllers flown on the same scenario: the team
formulation (``crh_opt.simulate(sc, formulation="team")``), the ``routing`` baseline, and
``routing:grouping=search``. Under fixed teams every capture is given to the lead's own team
(its mates still alive then), or kept as simulated when the lead is an orphan.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

from crh_opt import simulate
from crh_opt.model import Scenario
from crh_opt.sim import Capture, MissionResult, run_mission
from policies.offline.plan import Plan
from policies.routing import RoutingOptions, RoutingPolicy

#: The simulated missions the warm starts come from, as they are named in the decision's info
#: (in the order the search considers them: a tie between starts goes to the first).
SOURCES = ("routing", "routing-search", "team")
#: The routing settings of ``fast`` warm starts (``solution_limit``, ``gls_solutions``,
#: ``neighbors``: benchmarks/bench_scale.py's first-solution setting at m50n200).
FAST_ROUTING = (1, 0, 10)


def simulated(scenario: Scenario, source: str, seed: int, fast: bool = False) -> MissionResult:
    """The mission ``scenario`` flown by the causal controller ``source`` (`SOURCES`).

    Parameters
    ----------
    scenario : Scenario
        The mission.
    source : str
        One of `SOURCES`.
    seed : int
        The controller's seed (the team formulation's rollout solver; routing takes none).
    fast : bool
        Routing with `FAST_ROUTING`.

    Returns
    -------
    MissionResult
        The simulated mission (expected rewards, no draws).
    """
    if source == "team":
        return simulate(scenario, formulation="team", seed=seed)
    grouping = "search" if source == "routing-search" else "distance"
    options = RoutingOptions(grouping=grouping)
    if fast:
        limit, gls, near = FAST_ROUTING
        options = replace(options, solution_limit=limit, gls_solutions=gls, neighbors=near)
    return run_mission(scenario, RoutingPolicy(scenario, options))


def _members(capture: Capture) -> list[str]:
    """The capture's vehicles, lead first."""
    if capture.team:
        return list(capture.team)
    return [capture.lead] + ([capture.helper] if capture.helper else [])


def plan_from_captures(scenario: Scenario, captures: Sequence[Capture],
                       teams: Sequence[Sequence[int]] | None = None) -> Plan:
    """The plan of a simulated capture list.

    Parameters
    ----------
    scenario : Scenario
        The mission.
    captures : sequence of Capture
        The simulated captures.
    teams : sequence of sequence of int, optional
        Fixed teams (vehicle indices): captures are re-assigned to the lead's team.

    Returns
    -------
    Plan
        The plan (appointments in capture-time order; captures with fewer than b_j vehicles
        are left out).
    """
    vid = {v: i for i, v in enumerate(scenario.vehicle_ids)}
    tid = {t: j for j, t in enumerate(scenario.target_ids)}
    m, n = len(vid), len(tid)
    fail = scenario.fail_times
    width = int(max(scenario.team_sizes.max() if n else 2, 2))
    team_of = {i: k for k, row in enumerate(teams or ()) for i in row}
    rows = []
    for c in sorted(captures, key=lambda c: (c.time, c.target)):
        members = [vid[x] for x in _members(c)]
        lead = members[0]
        need = int(scenario.team_sizes[tid[c.target]])
        if teams is not None:
            mates = [i for i in teams[team_of[lead]] if i != lead and fail[i] > c.time]
            if len(mates) >= need - 1:
                members = [lead, *mates[: need - 1]]
        if len(members) < need:
            continue
        rows.append((tid[c.target], members[:need]))
    return Plan.from_captures(m, n, width, rows)


def simulate_sources(scenario: Scenario, seed: int, fast: bool = False
                     ) -> dict[str, MissionResult]:
    """Every source of `SOURCES` flown on ``scenario``.

    Parameters
    ----------
    scenario : Scenario
        The mission.
    seed : int
        The team formulation's seed (`simulated`).
    fast : bool
        Routing with `FAST_ROUTING`.

    Returns
    -------
    dict
        Source name -> its simulated mission.
    """
    return {source: simulated(scenario, source, seed, fast) for source in SOURCES}


def warm_plans(scenario: Scenario, teams: Sequence[Sequence[int]] | None,
               sources: dict[str, MissionResult]) -> dict[str, tuple[Plan, float]]:
    """Every warm start: each source's plan and its simulated reward.

    Parameters
    ----------
    scenario : Scenario
        The mission.
    teams : sequence of sequence of int, optional
        Fixed teams (`plan_from_captures`).
    sources : dict
        Source name -> simulated mission (`simulate_sources`).

    Returns
    -------
    dict
        Source name -> (plan, the simulated total expected reward), in the order of
        ``sources``.
    """
    return {name: (plan_from_captures(scenario, result.captures, teams),
                   float(result.total_reward)) for name, result in sources.items()}
