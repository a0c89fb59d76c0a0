"""Regrouping (`crh_opt.team.regroup`): the search over which vehicles form the teams."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from helpers.teams import family_arrays, random_arrays

import crh_opt
from crh_opt.api import initial_state, make_policy
from crh_opt.crh.formulations import get_formulation
from crh_opt.errors import OptionError
from crh_opt.model import parse
from crh_opt.model.reward import reward
from crh_opt.objective import target_arrays
from crh_opt.team.arrays import TeamArrays, team_arrays
from crh_opt.team.config import TeamConfig
from crh_opt.team.grouping import form_teams
from crh_opt.team.plan import plan_routes, plan_value
from crh_opt.team.regroup import regroup

# Two vehicles high up and two low down, each high one beside a low one: grouping by distance
# pairs each high vehicle with the low one beside it (80 apart, against 100 between the two
# high ones), and every pair then has one member 90 from its target. Grouped high with high and
# low with low, both members are 51 from theirs, well before the deadline.
CROSS_VEHICLES = [(0.0, 40.0), (0.0, -40.0), (100.0, 40.0), (100.0, -40.0)]
CROSS_TARGETS = [(50.0, 50.0), (50.0, -50.0)]


def _cross_arrays() -> TeamArrays:
    sc = _cross_scenario()
    targets = target_arrays(sc, np.arange(2), np.arange(4))
    return team_arrays(targets, sc.vehicle_positions, sc.speeds, 0.0, sc.mission_time)


def _cross_scenario() -> Any:
    return parse({
        "format": "crh-scenario/1", "name": "cross", "mission_time": 300.0,
        "vehicles": [{"id": f"v{i}", "position": list(p), "speed": 1.0}
                     for i, p in enumerate(CROSS_VEHICLES)],
        "targets": [{"id": f"t{j}", "position": list(p), "reward": 50.0, "deadline": 55.0,
                     "alpha": 0.5, "beta": 0.1, "size": 0.5} for j, p in enumerate(CROSS_TARGETS)],
        "capture": {"d_star": 2.0, "p_max": 1.0, "p_min": 0.0, "decay": 1.5},
    })


def _plan(a: TeamArrays, teams: np.ndarray) -> Any:
    return plan_routes(a, teams, None, TeamConfig(restarts=0, cold_restarts=0))


def _budget(evaluations: int, restarts: int = 0) -> TeamConfig:
    """The grouping search with ``evaluations`` candidates, pairs, no last whole-plan rounds."""
    return TeamConfig(size=2, regroup=evaluations, restarts=restarts)


def test_regroup_pairs_the_vehicles_that_share_a_target() -> None:
    """Known answer: high with high and low with low, worth both rewards before the deadline."""
    a = _cross_arrays()
    teams = form_teams(a.positions, a.speeds, 2)
    assert teams.tolist() == [[0, 1], [2, 3]]
    start = _plan(a, teams)
    out = regroup(a, start, _budget(50))
    assert sorted(map(sorted, out.teams.tolist())) == [[0, 2], [1, 3]]
    best = _plan(a, np.array([[0, 2], [1, 3]]))
    assert out.value == pytest.approx(best.value, rel=1e-12)
    assert out.value == pytest.approx(plan_value(a, out.teams, out.routes), rel=1e-12)
    # Both members of each pair reach their disk together at |(50, 10)| - 0.5, before the
    # deadline, with p_max 1.
    tau = float(np.hypot(50.0, 10.0)) - 0.5
    assert out.value == pytest.approx(2.0 * float(reward(tau, 50.0, 55.0, 0.5, 0.1)), rel=1e-9)
    assert start.value < 0.9 * out.value


@pytest.mark.parametrize("sizes", [[2, 2], [2, 2, 2], [3, 2], [2, 2, 2, 3], [3, 3]])
def test_regroup_never_worse_and_value_consistent(sizes: list[int]) -> None:
    """On random problems the result is at least the start and its value is its plan's value."""
    rng = np.random.default_rng(sum(sizes) * 7 + len(sizes))
    for _ in range(6):
        m, n = sum(sizes), int(rng.integers(4, 12))
        a = random_arrays(rng, m, n)
        perm = rng.permutation(m)
        teams = np.full((len(sizes), max(sizes)), -1, dtype=np.int64)
        start = 0
        for k, s in enumerate(sizes):
            teams[k, :s] = np.sort(perm[start:start + s])
            start += s
        plan = _plan(a, teams)
        out = regroup(a, plan, _budget(100, restarts=4))
        assert out.value >= plan.value - 1e-12 * abs(plan.value)
        assert out.value == pytest.approx(plan_value(a, out.teams, out.routes), rel=1e-10)
        members = sorted(int(i) for i in out.teams.ravel() if i >= 0)
        assert members == list(range(m))
        assert all((row >= 0).sum() >= 2 for row in out.teams)


def test_regroup_moves_a_spare_to_the_team_that_needs_it() -> None:
    """A third member far from its team's targets goes to the team it is beside."""
    rng = np.random.default_rng(3)
    a = random_arrays(rng, 5, 3)
    a = a._replace(
        positions=np.array([[0.0, 0.0], [1.0, 0.0], [60.0, 0.0], [61.0, 1.0], [61.0, -1.0]]),
        speeds=np.ones(5), y=np.array([[0.0, 5.0], [60.0, 5.0], [62.0, -8.0]]),
        deadline=np.full(3, 10.0), beta=np.full(3, 0.3), mission_time=200.0)
    teams = np.array([[0, 1, 2], [3, 4, -1]])
    plan = _plan(a, teams)
    out = regroup(a, plan, _budget(50))
    rows = [sorted(int(i) for i in r if i >= 0) for r in out.teams]
    assert [0, 1] in rows and [2, 3, 4] in rows
    assert out.value > plan.value


def test_regroup_zero_budget_one_team_and_bad_arguments() -> None:
    """No budget or a single team: the plan as given; negative budgets are refused."""
    a = family_arrays("m4n16", 0)
    plan = _plan(a, form_teams(a.positions, a.speeds, 2))
    assert regroup(a, plan, _budget(0)) is plan
    one = _plan(a, np.array([[0, 1, 2, 3]]))
    assert regroup(a, one, _budget(10)) is one
    with pytest.raises(ValueError, match="regroup must be >= 0"):
        regroup(a, plan, _budget(-1))
    with pytest.raises(ValueError, match="neighbours"):
        regroup(a, plan, _budget(10), neighbours=0)


def test_regroup_is_deterministic_and_bounded_by_its_budget() -> None:
    """The same input gives the same plan; a budget of one candidate changes at most one move."""
    a = family_arrays("m10n50", 2)
    plan = _plan(a, form_teams(a.positions, a.speeds, 2))
    one = regroup(a, plan, _budget(200))
    two = regroup(a, plan, _budget(200))
    assert np.array_equal(one.teams, two.teams) and np.array_equal(one.routes, two.routes)
    assert one.value == two.value and one.value > plan.value
    single = regroup(a, plan, _budget(1))
    moved = sum(not np.array_equal(x, y) for x, y in zip(single.teams, plan.teams, strict=True))
    assert moved in (0, 2)


def test_team_formulation_takes_the_better_grouping() -> None:
    """End to end: the team formulation's mission on the cross scenario flies the better pairs."""
    sc = _cross_scenario()
    team = get_formulation("team").team
    assert team is not None and team.regroup > 0
    with_search = crh_opt.simulate(sc, formulation="team")
    without = crh_opt.simulate(sc, formulation="team:team_regroup=0")
    assert with_search.total_reward > 1.1 * without.total_reward
    tau = float(np.hypot(50.0, 10.0)) - 0.5
    assert with_search.total_reward == pytest.approx(2.0 * float(reward(tau, 50.0, 55.0, 0.5, 0.1)),
                                                     rel=0.01)


def test_negative_regroup_budget_is_refused() -> None:
    with pytest.raises(OptionError, match="regroup must be >= 0"):
        get_formulation("team:team_regroup=-1")
    with pytest.raises(OptionError, match="regroup must be >= 0"):
        TeamConfig(regroup=-1)


def test_routing_baseline_can_fly_the_searched_grouping() -> None:
    """``routing:grouping=search`` takes the team formulation's grouping for its first teams."""
    sc = _cross_scenario()
    searched = crh_opt.simulate(sc, policy="routing:grouping=search")
    plain = crh_opt.simulate(sc, policy="routing")
    assert searched.total_reward > 1.1 * plain.total_reward
    policy = make_policy(sc, "routing:grouping=search", np.random.default_rng(0))
    decision = policy.decide(initial_state(sc))
    assert sorted(map(sorted, decision.stats.info["teams"])) == [["v0", "v2"], ["v1", "v3"]]
    with pytest.raises(OptionError, match="grouping must be 'distance' or 'search'"):
        crh_opt.simulate(sc, policy="routing:grouping=nearest")
