"""The team-orienteering baseline policy `policies.routing.RoutingPolicy`."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import make_scenario, target, vehicle
from helpers.policies import Convoy, run

from crh_opt.errors import OptionError
from crh_opt.model import Scenario
from crh_opt.sim import RunControl, RunLabel
from crh_opt.sim.result import MissionResult
from crh_opt.sim.simulator import _Mission, run_mission
from crh_opt.workflow.families import get_family
from policies.assignment import AssignmentPolicy
from policies.routing import RoutingOptions, RoutingPolicy


def _run(sc: Scenario) -> MissionResult:
    return run(sc, RoutingPolicy(sc))


def _result_bytes(sc: Scenario, max_steps: int) -> str:
    return run_mission(sc, RoutingPolicy(sc), rng=np.random.default_rng(0), sample=False,
                       label=RunLabel(solver={"name": "routing"}, formulation="-", seed=0),
                       control=RunControl(max_steps=max_steps)).to_json(timing=False)


@pytest.mark.parametrize(("family", "max_steps"), [
    # The first plan of 50 targets (descent and guided local search from scratch), then
    # warm-started re-plans at captures.
    ("m10n50", 12),
    # A whole mission with appearances and failures: explored re-plans and regrouped teams.
    ("m4n16-emerging-failures", 100_000),
])
def test_same_mission_same_bytes(family: str, max_steps: int) -> None:
    """Two runs of one mission give byte-identical results (work limits, no wall time)."""
    sc = get_family(family).generate(0)
    docs = [_result_bytes(sc, max_steps) for _ in range(2)]
    assert docs[0] == docs[1]
    assert '"captures": []' not in docs[0]


def test_result_carries_the_plan() -> None:
    """The first decision's stats: exact plan score, work, teams and routes by id."""
    sc = get_family("m4n16").generate(1)
    policy = RoutingPolicy(sc)
    decision = policy.decide(_Mission(sc, None).state())
    res = decision.stats
    assert decision.status == "ok" and res.solver == "routing"
    assert res.objective is not None and res.objective > 0.0 and res.evaluations > 0
    teams, routes = res.info["teams"], res.info["routes"]
    assert sorted(v for t in teams for v in t) == list(sc.vehicle_ids)
    assert all(len(t) == 2 for t in teams) and len(routes) == len(teams)
    visited = [j for r in routes for j in r]
    assert len(visited) == len(set(visited)) and set(visited) <= set(sc.target_ids)
    assert res.info["options"] == policy.options.as_info()
    assert res.info["ortools_status"]


def test_odd_vehicle_joins_a_team() -> None:
    """Five vehicles make one pair and one team of three, the lone one next to its team."""
    sc = make_scenario(
        vehicles=[vehicle("v1", 0, 0), vehicle("v2", 0, 1), vehicle("v3", 30, 0),
                  vehicle("v4", 30, 1), vehicle("v5", 31, 3)],
        targets=[target("a", 5, 5), target("b", 25, 5)],
    )
    res = RoutingPolicy(sc).decide(_Mission(sc, None).state()).stats
    assert sorted(res.info["teams"]) == [["v1", "v2"], ["v3", "v4", "v5"]]


def test_early_vehicle_waits_for_its_partner() -> None:
    """A vehicle next to the only target loiters until the far one is close: capture at p_max."""
    sc = make_scenario(vehicles=[vehicle("v1", 3.5, 0), vehicle("v2", -15, 0)],
                       targets=[target("a", 5, 0)])
    res = _run(sc)
    (c,) = res.captures
    assert c.probability == 1.0 and c.distance is not None and c.distance < 2.0
    assert c.time > 15.0


def test_emerging_target_is_planned_and_captured() -> None:
    """A target that appears mid-mission triggers a new plan and is captured at p_max."""
    sc = make_scenario(
        vehicles=[vehicle("v1", 0, 0), vehicle("v2", 0, 2)],
        targets=[target("a", 8, 1), target("b", 20, 1), target("c", 4, 12, appears_at=3.0)],
    )
    res = _run(sc)
    assert res.all_visited
    assert any("appearance" in s.trigger for s in res.steps)
    assert {c.target for c in res.captures} == {"a", "b", "c"}
    assert all(c.probability == 1.0 for c in res.captures)


def test_failures_down_to_one_vehicle() -> None:
    """Teams re-form after failures; the last vehicle goes on alone and captures at p_min."""
    sc = make_scenario(
        vehicles=[vehicle("v1", 0, 0), vehicle("v2", 0, 2, fails_at=6.0),
                  vehicle("v3", 1, 1, fails_at=9.0)],
        targets=[target("a", 5, 1), target("b", 30, 1, deadline=80.0),
                 target("c", 30, 20, deadline=80.0)],
        capture={"d_star": 2.0, "p_max": 1.0, "p_min": 0.3, "decay": 2.0},
    )
    res = _run(sc)
    assert res.all_visited and set(res.failures) == {"v2", "v3"}
    assert res.captures[0].probability == 1.0
    alone = [c for c in res.captures if c.time > 9.0]
    assert alone and all(c.helper is None and c.probability == 0.3 for c in alone)


def test_all_vehicles_fail() -> None:
    """With every vehicle failed the mission ends cleanly (no_vehicles), keeping what it got."""
    sc = make_scenario(
        vehicles=[vehicle("v1", 0, 0, fails_at=7.0), vehicle("v2", 0, 2, fails_at=8.0)],
        targets=[target("a", 5, 1), target("b", 40, 1)],
    )
    res = _run(sc)
    assert res.end_reason == "no_vehicles"
    assert [c.target for c in res.captures] == ["a"]


def test_single_target() -> None:
    """One target, two vehicles (family m2n1): captured once, at p_max."""
    for seed in range(3):
        sc = get_family("m2n1").generate(seed)
        res = _run(sc)
        (c,) = res.captures
        assert c.probability == 1.0


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_delivers_its_first_plan_on_m4n16(seed: int) -> None:
    """On m4n16 every capture is made by a converged pair (p_max of the pair), and the mission
    collects at least the first plan's exact score: a re-plan keeps the previous plan unless it
    finds a better one, and the flights converge as the plan assumes. It also collects more
    than twice what the all-to-one convoy collects."""
    sc = get_family("m4n16").generate(seed)
    planned = RoutingPolicy(sc).decide(_Mission(sc, None).state()).stats.objective
    res = _run(sc)
    table, vid, tid = sc.capture_table, sc.vehicle_ids, sc.target_ids
    for c in res.captures:
        assert c.helper is not None
        p_max = table.p_max[tid.index(c.target), vid.index(c.lead), vid.index(c.helper)]
        assert c.probability == p_max, c
    assert planned is not None and res.total_reward >= planned
    assert res.total_reward > 2.0 * run(sc, Convoy(sc)).total_reward


@pytest.mark.parametrize("seed", range(4))
def test_at_least_the_assignment_baseline_on_m2n4(seed: int) -> None:
    """On each m2n4 mission, where the assignment baseline plans exactly on the step model, it
    collects at least as much (to rounding)."""
    sc = get_family("m2n4").generate(seed)
    theirs = run(sc, AssignmentPolicy(sc)).total_reward
    assert _run(sc).total_reward >= theirs * (1.0 - 1e-12)


def test_rejects_bad_options() -> None:
    """Nonsense options fail when the options are built, naming the policy and the option."""
    for bad, word in [({"team_size": 1}, "team_size"), ({"solution_limit": 0}, "solution_limit"),
                      ({"first_solution": "NO_SUCH_STRATEGY"}, "first_solution"),
                      ({"variants": ()}, "variants"), ({"margin": 1.0}, "margin"),
                      ({"grouping": "random"}, "grouping")]:
        with pytest.raises(OptionError, match=f"policy routing: .*{word}"):
            RoutingOptions(**bad)
    assert RoutingOptions(variants="0.5/2").variants == (0.5, 2.0)  # type: ignore[arg-type]
