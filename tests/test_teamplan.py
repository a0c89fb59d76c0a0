"""Tests of `crh_opt.team.plan`: value model, local search, rollout, team forming."""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np
import pytest
from helpers.teams import family_arrays, random_arrays

from crh_opt.model import Scenario, parse
from crh_opt.model.capture import capture_probability
from crh_opt.model.geometry import first_entry_times
from crh_opt.model.reward import reward
from crh_opt.model.state import MissionState
from crh_opt.objective import target_arrays
from crh_opt.sim import Decision
from crh_opt.sim.simulator import run_mission
from crh_opt.team.arrays import TeamArrays, team_arrays
from crh_opt.team.config import TeamConfig
from crh_opt.team.grouping import form_teams
from crh_opt.team.plan import TeamPlan, plan_routes, plan_value, remap_routes
from crh_opt.team.rollout import member_targets, plan_headings, rollout_values

# ------------------------------------------------------------------------------------------
# helpers
# ------------------------------------------------------------------------------------------


def reference_value(a: TeamArrays, teams: np.ndarray, routes: np.ndarray) -> float:
    """The team-of-b wait model written out from the module docstring, in plain Python."""
    total = 0.0
    for team, route in zip(teams, routes, strict=True):
        mem = sorted(int(i) for i in team if i >= 0)
        if not mem:
            continue
        pos = {i: np.asarray(a.positions[i], dtype=float) for i in mem}
        avail = {i: float(a.time) for i in mem}
        for j in route:
            if j < 0:
                break
            arrive = {
                i: avail[i] + max(math.dist(pos[i], a.y[j]) - a.size[j], 0.0) / a.speeds[i]
                for i in mem
            }
            lead = min(mem, key=lambda i: (arrive[i], i))
            need = int(a.need[j])
            ready = {i: arrive[i] - a.d_star[j, lead, i] / a.speeds[i] for i in mem if i != lead}
            helpers = sorted(ready, key=lambda i: (ready[i], i))[: need - 1]
            if len(mem) < need:
                tau, p = arrive[lead], a.single_p_min[j]
            else:
                tau = max([arrive[lead]] + [ready[i] for i in helpers])
                p = min(a.p_max[j, lead, i] for i in helpers)
            if tau > a.mission_time:
                break
            r = float(reward(tau, a.r_max[j], a.deadline[j], a.alpha[j], a.beta[j]))
            total += r * p
            # A spare (a member beyond the b_j the capture needs) stays where it is.
            for i in mem if len(mem) <= need else [lead, *helpers]:
                avail[i] = max(arrive[i], tau)
                pos[i] = np.asarray(a.y[j], dtype=float)
    return total


def random_plan(rng: np.random.Generator, m: int, n: int, sizes: list[int]) -> tuple[Any, Any]:
    """Random teams of the given sizes over m vehicles, and random disjoint routes."""
    perm = rng.permutation(m)
    width = max(sizes)
    teams = np.full((len(sizes), width), -1, dtype=np.int64)
    start = 0
    for k, s in enumerate(sizes):
        teams[k, :s] = perm[start:start + s]
        start += s
    routes = np.full((len(sizes), n), -1, dtype=np.int64)
    owner = rng.integers(-1, len(sizes), n)
    for k in range(len(sizes)):
        mine = rng.permutation(np.flatnonzero(owner == k))
        routes[k, : mine.size] = mine
    return teams, routes


def close(a: float, b: float, rtol: float = 1e-9) -> bool:
    return abs(a - b) <= rtol * max(1.0, abs(a), abs(b))


# ------------------------------------------------------------------------------------------
# value model
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("mixed_need", [False, True])
@pytest.mark.parametrize("sizes", [[2, 2], [2, 3], [3, 3], [1, 2], [1], [4]])
def test_plan_value_matches_reference(sizes: list[int], mixed_need: bool) -> None:
    """plan_value equals the plain-Python model (to 1e-9) on random instances, with teams of
    1 to 4 members, heterogeneous speeds and pair tables, and mission times that cut routes;
    targets need 2 vehicles, or (``mixed_need``) 2 to 4, so that teams with spare members,
    exactly enough members and too few are all scored."""
    rng = np.random.default_rng(sum(sizes) * 100 + len(sizes) + 7 * mixed_need)
    cut = 0
    for _ in range(40):
        m, n = sum(sizes), int(rng.integers(1, 9))
        need = rng.integers(2, 5, n) if mixed_need else None
        a = random_arrays(rng, m, n, time=float(rng.uniform(0.0, 20.0)), need=need)
        teams, routes = random_plan(rng, m, n, sizes)
        got, want = plan_value(a, teams, routes), reference_value(a, teams, routes)
        assert close(got, want), (got, want)
        cut += want < reference_value(a._replace(mission_time=1e9), teams, routes) - 1e-9
    assert cut > 0  # some instances do stop at T, so that branch is exercised


def test_plan_value_on_family_scenario() -> None:
    """team_arrays from a real scenario's TargetArrays gives the same value as the reference."""
    a = family_arrays("m4n16", 3)
    teams = form_teams(a.positions, a.speeds)
    rng = np.random.default_rng(0)
    routes = np.full((teams.shape[0], 16), -1, dtype=np.int64)
    order = rng.permutation(16)
    routes[0, :8], routes[1, :8] = order[:8], order[8:]
    assert close(plan_value(a, teams, routes), reference_value(a, teams, routes))
    assert plan_value(a, teams, routes) > 0.0


# ------------------------------------------------------------------------------------------
# local search
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("sizes", [[2, 2, 2], [3, 2], [2, 2, 3]])
def test_search_never_worse_than_warm_start_or_construction(sizes: list[int]) -> None:
    """The searched plan is worth at least its warm start and its own construction (passes=0),
    and its reported value is plan_value of its routes; routes are disjoint."""
    rng = np.random.default_rng(len(sizes) + 10 * sizes[-1])
    for _ in range(15):
        m, n = sum(sizes), int(rng.integers(3, 25))
        a = random_arrays(rng, m, n)
        teams, warm = random_plan(rng, m, n, sizes)
        warm_value = plan_value(a, teams, warm)
        built = plan_routes(a, teams, warm, TeamConfig(passes=0))
        plan = plan_routes(a, teams, warm)
        assert built.value >= warm_value - 1e-9
        assert plan.value >= built.value - 1e-9
        assert close(plan.value, plan_value(a, teams, plan.routes))
        routed = plan.routes[plan.routes >= 0]
        assert routed.size == np.unique(routed).size
        cold = plan_routes(a, teams)
        assert cold.value >= plan_routes(a, teams, None, TeamConfig(passes=0)).value - 1e-9


def _best_route(a: TeamArrays, teams: np.ndarray, k: int, subset: tuple[int, ...]) -> float:
    routes = np.full((teams.shape[0], 5), -1, dtype=np.int64)
    best = 0.0
    for order in itertools.permutations(subset):
        routes[k, :] = -1
        routes[k, : len(order)] = order
        best = max(best, plan_value(a, teams, routes))
    return best


def test_search_near_enumerated_optimum() -> None:
    """On 2 teams of 2 and 5 targets (every assignment and order enumerated), the local search
    alone (no ruin-and-recreate rounds) is within 1 % of the optimum in most instances:
    measured 35 of 40 (34 of them exactly optimal), worst 92.2 %; with the default rounds it
    is exactly optimal on all 40. The test asserts at least 34 of 40 within 1 % and never
    worse than 85 % without rounds, and at least 38 of 40 exactly optimal with them."""
    teams = np.array([[0, 1], [2, 3]], dtype=np.int64)
    rng = np.random.default_rng(2024)
    within, worst, exact = 0, 1.0, 0
    for _ in range(40):
        a = random_arrays(rng, 4, 5, area=15.0, mission_time=float(rng.uniform(25.0, 60.0)))
        best = {(k, s): _best_route(a, teams, k, s)
                for k in range(2) for c in range(6) for s in itertools.combinations(range(5), c)}
        optimum = 0.0
        for label in itertools.product(range(3), repeat=5):
            s0 = tuple(j for j in range(5) if label[j] == 0)
            s1 = tuple(j for j in range(5) if label[j] == 1)
            optimum = max(optimum, best[(0, s0)] + best[(1, s1)])
        value = plan_routes(a, teams, None, TeamConfig(restarts=0, cold_restarts=0)).value
        assert value <= optimum + 1e-9
        ratio = value / optimum if optimum > 0 else 1.0
        within += ratio >= 0.99
        worst = min(worst, ratio)
        iterated = plan_routes(a, teams).value
        assert value - 1e-9 <= iterated <= optimum + 1e-9
        exact += iterated >= optimum * (1.0 - 1e-9)
    assert within >= 34, within
    assert worst >= 0.85, worst
    assert exact >= 38, exact


@pytest.mark.parametrize("sizes", [[2, 2, 2], [3, 2], [2, 2, 3]])
def test_iterated_search_never_worse_than_local_search(sizes: list[int]) -> None:
    """Ruin-and-recreate rounds never lose value against the plain local search from the same
    inputs (cold and warm-started), whatever the ruin size and acceptance threshold."""
    rng = np.random.default_rng(7 + len(sizes) + 10 * sizes[-1])
    for trial in range(12):
        m, n = sum(sizes), int(rng.integers(2, 25))
        a = random_arrays(rng, m, n)
        teams, warm = random_plan(rng, m, n, sizes)
        for w in (None, warm):
            plain = plan_routes(a, teams, w, TeamConfig(restarts=0, cold_restarts=0))
            ils = plan_routes(a, teams, w,
                              TeamConfig(restarts=6, cold_restarts=6, ruin=1 + trial % 5),
                              threshold=0.02 * (trial % 2))
            assert ils.value >= plain.value - 1e-9
            assert close(ils.value, plan_value(a, teams, ils.routes))
            routed = ils.routes[ils.routes >= 0]
            assert routed.size == np.unique(routed).size


def test_iterated_search_is_deterministic_and_improves_family_plan() -> None:
    """Same inputs, same plan with rounds; on m10n50 the rounds find a better plan."""
    a = family_arrays("m10n50", 1)
    teams = form_teams(a.positions, a.speeds)
    plain = plan_routes(a, teams, None, TeamConfig(restarts=0, cold_restarts=0))
    first = plan_routes(a, teams, None, TeamConfig(restarts=10, cold_restarts=10))
    second = plan_routes(a, teams, None, TeamConfig(restarts=10, cold_restarts=10))
    assert np.array_equal(first.routes, second.routes)
    assert first.value == second.value and first.evaluations == second.evaluations
    assert first.value >= plain.value - 1e-9
    with pytest.raises(ValueError):
        plan_routes(a, teams, None, TeamConfig(ruin=0))
    with pytest.raises(ValueError):
        plan_routes(a, teams, None, TeamConfig(restarts=-1))


def test_search_is_deterministic() -> None:
    """Same input, same plan: routes, value and work, cold and warm-started."""
    a = family_arrays("m10n50", 4)
    teams = form_teams(a.positions, a.speeds)
    first, second = plan_routes(a, teams), plan_routes(a, teams)
    assert np.array_equal(first.routes, second.routes)
    assert first.value == second.value and first.evaluations == second.evaluations
    warm1 = plan_routes(a, teams, first.routes[:, ::-1])
    warm2 = plan_routes(a, teams, first.routes[:, ::-1])
    assert np.array_equal(warm1.routes, warm2.routes) and warm1.value == warm2.value


def test_warm_start_drops_absent_targets_and_tolerance_skips() -> None:
    """Warm routes naming targets out of range or twice are cleaned; targets that can be worth
    at most `tolerance` are not inserted."""
    rng = np.random.default_rng(5)
    a = random_arrays(rng, 4, 6, mission_time=200.0)
    teams = np.array([[0, 1], [2, 3]], dtype=np.int64)
    warm = np.array([[7, 0, 0, -1], [9, 1, 0, 2]], dtype=np.int64)
    plan = plan_routes(a, teams, warm, TeamConfig(passes=0))
    routed = plan.routes[plan.routes >= 0]
    assert routed.size == np.unique(routed).size and routed.max() < 6
    # Long after the deadlines every reward is below 1e-3, except where beta is tiny.
    late = a._replace(time=400.0, mission_time=1000.0,
                      beta=np.where(np.arange(6) == 2, 1e-3, a.beta))
    plan = plan_routes(late, teams, None, TeamConfig(tolerance=1e-3))
    assert set(plan.routes[plan.routes >= 0].tolist()) == {2}


# ------------------------------------------------------------------------------------------
# rollout
# ------------------------------------------------------------------------------------------


def _quiet_step(a: TeamArrays, headings: np.ndarray) -> float:
    """Largest step (capped at 2) during which no vehicle enters any disk, with a margin."""
    v = np.stack((np.cos(headings), np.sin(headings)), axis=1) * a.speeds[:, None]
    first = first_entry_times(a.positions, v, a.y, a.size).min()
    return float(min(2.0, 0.5 * first))


@pytest.mark.parametrize(("family", "vehicles", "size"),
                         [("m10n50", None, 2), ("m10n50", 9, 2), ("m10n50", None, 3),
                          ("m4n16", None, 2)])
def test_rollout_sequential_consistency(family: str, vehicles: int | None, size: int) -> None:
    """Flying the plan's headings for a step in which no disk is entered gives the plan value
    (to 1e-9); a candidate set containing those headings scores at least that; other headings
    score differently (M odd via 9 vehicles, teams of 3)."""
    a = family_arrays(family, 1, vehicles)
    teams = form_teams(a.positions, a.speeds, team_size=size)
    plan = plan_routes(a, teams)
    heads = plan_headings(a, plan)
    step = _quiet_step(a, heads)
    assert step > 0.0
    rng = np.random.default_rng(1)
    cands = np.vstack([heads + rng.normal(0.0, 0.7, heads.size) for _ in range(5)] + [heads])
    values = rollout_values(a, plan.teams, plan.routes, cands, step)
    assert close(values[-1], plan.value), (values[-1], plan.value)
    assert values.max() >= plan.value - 1e-9 * plan.value
    assert np.all(np.abs(values[:-1] - plan.value) > 1e-6)


def test_rollout_consistency_on_random_instances() -> None:
    """Sequential consistency with heterogeneous speeds and pair tables, teams of 2 and 3."""
    rng = np.random.default_rng(77)
    checked = 0
    for _ in range(20):
        a = random_arrays(rng, 5, 12, mission_time=150.0)
        teams = np.array([[0, 3, -1], [1, 2, 4]], dtype=np.int64)
        plan = plan_routes(a, teams)
        heads = plan_headings(a, plan)
        step = _quiet_step(a, heads)
        if step <= 1e-6 or plan.value == 0.0:
            continue
        got = rollout_values(a, plan.teams, plan.routes, heads, step)[0]
        assert close(got, plan.value), (got, plan.value)
        checked += 1
    assert checked >= 10


def _scenario(targets: list[dict[str, Any]], vehicles: list[dict[str, Any]]) -> Scenario:
    return parse({
        "format": "crh-scenario/1", "name": "rollout", "mission_time": 100.0,
        "vehicles": vehicles, "targets": targets,
        "capture": {"d_star": 2.0, "p_max": 0.9, "p_min": 0.1, "decay": 1.5},
    })


class _Hold:
    """Fly fixed headings, replanning every ``duration``."""

    name = "hold"

    def __init__(self, headings: np.ndarray, duration: float) -> None:
        self.headings, self.duration = headings, duration

    def decide(self, state: MissionState) -> Decision:
        return Decision(headings=self.headings.copy(), duration=self.duration)


def test_rollout_in_step_captures_match_simulator_and_hand() -> None:
    """Vehicle 1 flies east through two disks within the step: each capture is worth
    R(t_e) p(d) with the helper's distance at the entry instant, as computed by hand and as
    the simulator reports; the continuation skips captured targets and scores the rest."""
    tg = {"reward": 50.0, "deadline": 30.0, "alpha": 0.5, "beta": 0.1, "size": 0.1}
    sc = _scenario(
        targets=[{"id": "a", "position": [3.0, 0.05], **tg},
                 {"id": "b", "position": [6.0, -0.02], **tg},
                 {"id": "c", "position": [-30.0, 20.0], **tg}],
        vehicles=[{"id": "v1", "position": [0.0, 0.0], "speed": 1.0},
                  {"id": "v2", "position": [0.0, 4.0], "speed": 1.5}],
    )
    targets = target_arrays(sc, np.arange(3), np.arange(2))
    a = team_arrays(targets, sc.vehicle_positions, sc.speeds, 0.0, sc.mission_time)
    heads = np.array([0.0, 0.0])
    step = 8.0
    teams = np.array([[0, 1]], dtype=np.int64)

    # By hand: entry where |(t, 0) - c| = s, the helper at (1.5 t, 4) then.
    expected = 0.0
    for cx, cy in ((3.0, 0.05), (6.0, -0.02)):
        te = cx - math.sqrt(0.1**2 - cy**2)
        d = math.hypot(1.5 * te - cx, 4.0 - cy)
        p = 0.1 + 0.8 * math.exp(-1.5 * (d - 2.0)) if d >= 2.0 else 0.9
        expected += 50.0 * (1.0 - 0.5 * te / 30.0) * p
    in_step = rollout_values(a, teams, np.full((1, 3), -1), heads, step)[0]
    assert close(in_step, expected)

    result = run_mission(sc, _Hold(heads, step))
    caught = [c for c in result.captures if c.time <= step]
    assert [c.target for c in caught] == ["a", "b"]
    assert close(sum(c.reward for c in caught), in_step)
    for c in caught:
        assert c.lead == "v1" and c.helper == "v2" and c.distance is not None
        assert close(c.probability,
                     float(capture_probability(c.distance, 2.0, 0.9, 0.1, 1.5)))

    # Continuation: route [a, c, b] becomes [c] from the reached state at t = step.
    routes = np.array([[0, 2, 1]], dtype=np.int64)
    reached = a._replace(positions=a.positions + np.array([[step, 0.0], [1.5 * step, 0.0]]),
                         time=step)
    rest = plan_value(reached, teams, np.array([[2]]))
    assert rest > 0.0
    total = rollout_values(a, teams, routes, heads, step)[0]
    assert close(total, in_step + rest)


def test_rollout_single_vehicle_uses_single_p_min() -> None:
    """With M = 1 an in-step capture is worth R(t_e) * single_p_min."""
    rng = np.random.default_rng(3)
    a = random_arrays(rng, 1, 1)._replace(positions=np.array([[0.0, 0.0]]),
                                          y=np.array([[2.0, 0.0]]), size=np.array([0.5]),
                                          speeds=np.array([1.0]))
    got = rollout_values(a, np.array([[0]]), np.array([[-1]]), np.array([[0.0]]), 3.0)[0]
    want = float(reward(1.5, a.r_max[0], a.deadline[0], a.alpha[0], a.beta[0])) * a.single_p_min[0]
    assert close(got, want)


# ------------------------------------------------------------------------------------------
# teams
# ------------------------------------------------------------------------------------------


def _matchings(items: list[int]) -> list[list[tuple[int, int]]]:
    if not items:
        return [[]]
    first, rest = items[0], items[1:]
    out = []
    for k, other in enumerate(rest):
        for tail in _matchings(rest[:k] + rest[k + 1:]):
            out.append([(first, other), *tail])
    return out


def _cost(pos: np.ndarray, pairs: Any) -> float:
    return float(sum(np.hypot(*(pos[a] - pos[b])) for a, b in pairs))


@pytest.mark.parametrize("seed", range(5))
def test_form_teams_is_min_total_distance_matching(seed: int) -> None:
    """Pairs of 6 vehicles: the total distance equals the brute-force minimum over all 15
    perfect matchings; with 7 the best vehicle to leave out is left out and joins the team
    with the member nearest to it."""
    rng = np.random.default_rng(seed)
    pos = rng.uniform(0.0, 10.0, (7, 2))
    teams = form_teams(pos[:6], np.ones(6))
    assert teams.shape == (3, 2)
    assert sorted(teams.ravel().tolist()) == list(range(6))
    best = min(_cost(pos, mt) for mt in _matchings(list(range(6))))
    assert math.isclose(_cost(pos, [tuple(t) for t in teams]), best, rel_tol=1e-12)

    odd = form_teams(pos, np.ones(7))
    sizes = sorted(int((t >= 0).sum()) for t in odd)
    assert sizes == [2, 2, 3]
    best_odd = min(_cost(pos, mt) for out in range(7)
                   for mt in _matchings([i for i in range(7) if i != out]))
    trio = next(t for t in odd if (t >= 0).sum() == 3)
    pairs = [tuple(t[:2]) for t in odd if (t >= 0).sum() == 2]
    # The trio is a matched pair plus the left-over vehicle: find which split matches best.
    splits = [(x, [i for i in trio if i != x]) for x in trio]
    costs = [_cost(pos, [*pairs, tuple(rest)]) for _, rest in splits]
    assert math.isclose(min(costs), best_odd, rel_tol=1e-12)
    left, rest = splits[int(np.argmin(costs))]
    nearest_team = min([list(rest), *[list(p) for p in pairs]],
                       key=lambda t: min(np.hypot(*(pos[left] - pos[i])) for i in t))
    assert sorted(nearest_team) == sorted(rest)


def test_form_teams_keeps_previous_and_regroups_broken_teams() -> None:
    """Teams whose members are all present are kept first and in order; a team that lost a
    member (marked -1) is dissolved and its survivor regrouped."""
    rng = np.random.default_rng(9)
    pos = rng.uniform(0.0, 10.0, (6, 2))
    previous = np.array([[4, 1], [0, 5], [2, 3]], dtype=np.int64)
    assert np.array_equal(form_teams(pos, np.ones(6), previous=previous),
                          np.array([[1, 4], [0, 5], [2, 3]]))
    broken = np.array([[4, 1], [0, -1], [2, 3]], dtype=np.int64)
    teams = form_teams(pos[:5], np.ones(5), previous=broken)
    rows = [set(t[t >= 0].tolist()) for t in teams]
    assert len(rows) == 2 and {1, 4} <= rows[0] and {2, 3} <= rows[1]
    assert sum(0 in r for r in rows) == 1
    nearest = min((0, 1), key=lambda k: min(math.dist(pos[0], pos[i])
                                            for i in ((1, 4), (2, 3))[k]))
    assert 0 in rows[nearest]


def _three_on_a_line() -> TeamArrays:
    """A and B near target 0, C near target 1: unit speeds, d* = 2, p_max = 1, s = 0.1."""
    n, m = 2, 3
    return TeamArrays(
        positions=np.array([[0.0, 0.0], [1.0, 0.0], [20.0, 0.0]]), speeds=np.ones(m),
        time=0.0, mission_time=200.0, y=np.array([[5.0, 0.0], [20.0, 10.0]]),
        r_max=np.array([50.0, 60.0]), deadline=np.array([100.0, 100.0]),
        alpha=np.array([0.5, 0.5]), beta=np.array([0.1, 0.1]), size=np.full(n, 0.1),
        d_star=np.full((n, m, m), 2.0), p_max=np.ones((n, m, m)), p_min=np.zeros((n, m, m)),
        decay=np.full((n, m, m), 2.0), single_p_min=np.zeros(n), need=np.full(n, 2),
        vanish=np.full(n, np.inf))


def test_spare_member_goes_ahead() -> None:
    """Known answer: a team of three visiting [0, 1]. B leads target 0 at 3.9 with helper A
    (ready at 4.9 - 2); C, not needed there, flies from its start straight to target 1 (at
    9.9), where B, now ready first (3.9 + |y0 - y1| - 0.1 - 2), helps. So the second capture is
    at 3.9 + sqrt(325) - 2.1, not after C has trailed its pair to target 0; C heads for target
    1 (straight up), A and B for target 0, and flying those headings for a step keeps the
    plan's value."""
    a = _three_on_a_line()
    teams, routes = np.array([[0, 1, 2]]), np.array([[0, 1]])
    t0, t1 = 3.9, 3.9 + math.sqrt(325.0) - 2.1
    want = 50.0 * (1 - 0.5 * t0 / 100.0) + 60.0 * (1 - 0.5 * t1 / 100.0)
    assert close(plan_value(a, teams, routes), want)
    assert close(reference_value(a, teams, routes), want)
    plan = TeamPlan(teams=teams, routes=routes, value=want, evaluations=0)
    assert member_targets(a, plan).tolist() == [0, 0, 1]
    heads = plan_headings(a, plan)
    assert np.allclose(heads, [0.0, 0.0, math.pi / 2])
    # Sequential consistency with the spare flying on: no disk is entered within 1 time unit.
    assert close(rollout_values(a, teams, routes, heads, 1.0)[0], want)


def test_form_teams_of_three() -> None:
    """b = 3 on 8 vehicles: two greedy groups of 3 and two left-overs joining nearest teams;
    every vehicle in exactly one team; plans and values work on such teams."""
    a = family_arrays("m10n50", 2, vehicles=8)
    teams = form_teams(a.positions, a.speeds, team_size=3)
    members = teams[teams >= 0]
    assert sorted(members.tolist()) == list(range(8))
    assert sorted(int((t >= 0).sum()) for t in teams) in ([3, 5], [4, 4])
    plan = plan_routes(a, teams)
    assert plan.value > 0 and close(plan.value, reference_value(a, teams, plan.routes))
    nxt = plan.next_targets()
    for k in range(teams.shape[0]):
        r = plan.route(k)
        if r.size:
            assert np.all(nxt[teams[k][teams[k] >= 0]] == r[0])


def test_remap_routes_follows_members() -> None:
    """A new team inherits the re-indexed route of the previous team of its lowest member."""
    prev_teams = np.array([[0, 1], [2, 3]])
    prev_routes = np.array([[4, 0, -1], [1, 3, 2]])
    target_map = np.array([0, -1, 1, 2, 3])  # old target 1 is gone, the rest shift down
    out = remap_routes(prev_teams, prev_routes, np.array([[2, 3], [0, 1]]), target_map)
    assert out[0].tolist() == [2, 1, -1] and out[1].tolist() == [3, 0, -1]


def test_vanished_targets_are_worth_nothing_in_the_plan() -> None:
    """A visit at or after a target's disappearance adds 0 to the plan value; the visits after
    it are timed as if the team went there (it does not know better in the model), and a
    target that vanishes after the capture is unaffected."""
    rng = np.random.default_rng(11)
    a = random_arrays(rng, 2, 3, mission_time=1e6)
    teams = np.array([[0, 1]], dtype=np.int64)
    routes = np.array([[0, 1, 2]], dtype=np.int64)
    full = plan_value(a, teams, routes)
    alone = plan_value(a, teams, np.array([[0, -1, -1]], dtype=np.int64))
    late = plan_value(a._replace(vanish=np.array([1e6, 1e6, 1e6])), teams, routes)
    gone = plan_value(a._replace(vanish=np.array([0.0, 1e6, 1e6])), teams, routes)
    assert late == full
    assert close(gone, full - alone) and gone < full
