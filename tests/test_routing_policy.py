"""The team-orienteering baseline policy `policies.routing.RoutingPolicy`."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import make_scenario, target, vehicle

from crh_opt.controller import Decision
from crh_opt.families import get_family
from crh_opt.result import MissionResult
from crh_opt.scenario import Scenario
from crh_opt.simulator import _Mission, run_mission
from crh_opt.solving import SolveResult
from crh_opt.state import MissionState
from policies.assignment import AssignmentPolicy
from policies.routing import RoutingPolicy


def _run(sc: Scenario, policy: object | None = None) -> MissionResult:
    return run_mission(sc, policy or RoutingPolicy(sc), sample=False)  # type: ignore[arg-type]


class _Convoy:
    """Trivial baseline: every vehicle heads for the target nearest to the first alive one."""

    name = "convoy"

    def __init__(self, scenario: Scenario) -> None:
        self.y = scenario.target_positions

    def decide(self, state: MissionState) -> Decision:
        headings = np.array(state.headings, dtype=float)
        alive, active = np.flatnonzero(state.alive), np.flatnonzero(state.active)
        if alive.size and active.size:
            lead = state.positions[alive[0]]
            j = active[int(np.argmin(np.hypot(*(self.y[active] - lead).T)))]
            for i in alive:
                delta = self.y[j] - state.positions[i]
                if np.any(delta != 0.0):
                    headings[i] = math.atan2(delta[1], delta[0])
        return Decision(headings=headings, duration=math.inf)


def test_same_mission_same_bytes() -> None:
    """Two runs of one m10n50 mission give byte-identical results (work limits, no wall time)."""
    sc = get_family("m10n50").generate(0)
    docs = [
        run_mission(sc, RoutingPolicy(sc), rng=np.random.default_rng(0), sample=False,
                    solver_info={"name": "routing"}, formulation="-", seed=0
                    ).to_json(timing=False)
        for _ in range(2)
    ]
    assert docs[0] == docs[1]
    assert '"captures": []' not in docs[0]


def test_result_carries_the_plan() -> None:
    """The first decision's result: exact plan score, work, teams and routes by id."""
    sc = get_family("m4n16").generate(1)
    policy = RoutingPolicy(sc)
    decision = policy.decide(_Mission(sc, None).state())
    res = decision.result
    assert isinstance(res, SolveResult) and res.ok and res.solver == "routing"
    assert res.objective > 0.0 and res.evaluations > 0
    teams, routes = res.info["teams"], res.info["routes"]
    assert sorted(v for t in teams for v in t) == list(sc.vehicle_ids)
    assert all(len(t) == 2 for t in teams) and len(routes) == len(teams)
    visited = [j for r in routes for j in r]
    assert len(visited) == len(set(visited)) and set(visited) <= set(sc.target_ids)
    assert res.info["options"]["solution_limit"] == policy.solution_limit
    assert res.info["ortools_status"]


def test_odd_vehicle_joins_a_team() -> None:
    """Five vehicles make one pair and one team of three, the lone one next to its team."""
    sc = make_scenario(
        vehicles=[vehicle("v1", 0, 0), vehicle("v2", 0, 1), vehicle("v3", 30, 0),
                  vehicle("v4", 30, 1), vehicle("v5", 31, 3)],
        targets=[target("a", 5, 5), target("b", 25, 5)],
    )
    res = RoutingPolicy(sc).decide(_Mission(sc, None).state()).result
    assert res is not None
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
def test_beats_a_trivial_baseline_on_m4n16(seed: int) -> None:
    """On m4n16 missions it collects at least what the all-to-one convoy collects."""
    sc = get_family("m4n16").generate(seed)
    ours = _run(sc).total_reward
    assert ours >= _run(sc, _Convoy(sc)).total_reward
    assert ours > 0.0


def test_close_to_assignment_on_m2n4() -> None:
    """On m2n4 (where the assignment baseline plans exactly) it gets at least 95% of it."""
    ours = theirs = 0.0
    for seed in range(4):
        sc = get_family("m2n4").generate(seed)
        ours += _run(sc).total_reward
        theirs += _run(sc, AssignmentPolicy(sc)).total_reward
    assert ours >= 0.95 * theirs


def test_rejects_bad_options() -> None:
    """Nonsense options fail at construction, not mid-mission."""
    sc = make_scenario()
    with pytest.raises(ValueError):
        RoutingPolicy(sc, team_size=1)
    with pytest.raises(ValueError):
        RoutingPolicy(sc, solution_limit=0)
    with pytest.raises(ValueError):
        RoutingPolicy(sc, first_solution="NO_SUCH_STRATEGY")
