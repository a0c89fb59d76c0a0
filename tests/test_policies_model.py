"""The estimate-and-plan baselines (``assignment``, ``routing``) on the rest of the mission model.

On small missions each policy must capture a moving target (observed and known motion, and
re-plan when it changes course), leave a target alone once it has vanished, use a vehicle that
joins, and serve targets needing b = 3 vehicles with three vehicles together (p = p_max). Their
results on missions without these features are the committed code's, to the last bit.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import SCENARIOS, make_doc, target, vehicle
from helpers.policies import Recorder

import crh_opt
from crh_opt.model import Scenario, parse
from crh_opt.sim import Decision
from crh_opt.sim.result import MissionResult
from crh_opt.sim.simulator import run_mission
from crh_opt.workflow.families import get_family
from policies.assignment import AssignmentPolicy
from policies.routing import RoutingPolicy
from policies.routing.teams import team_of_b

POLICIES = {"assignment": AssignmentPolicy, "routing": RoutingPolicy}


def fly(sc: Scenario, name: str) -> tuple[MissionResult, Recorder]:
    """Run one mission under the named baseline, recorded."""
    rec = Recorder(POLICIES[name](sc))
    return run_mission(sc, rec), rec  # type: ignore[arg-type]


def planned_targets(name: str, decision: Decision) -> set[str]:
    """The targets a decision's plan sends vehicles to (goals, or the routes of a new plan)."""
    info = decision.stats.info
    if name == "assignment":
        return set(info.get("goals", {}).values())
    return {t for route in info.get("routes", []) for t in route}


# -- moving targets -----------------------------------------------------------------------------


def moving(motion: str, velocity: tuple[float, float] = (0.0, 0.6)) -> Scenario:
    """One target crossing in front of two vehicles, at 0.6 of their speed by default."""
    return parse(make_doc(targets=[target("t1", 12, 2, motion={"velocity": list(velocity)})],
                          controller={"target_motion": motion}))


@pytest.mark.parametrize("name", list(POLICIES))
def test_moving_target_is_captured_observed_and_known(name: str) -> None:
    """A crossing target is captured with p_max under both kinds of motion knowledge, and
    knowing the motion (heading for the interception point) captures it sooner than chasing
    where it is seen."""
    times = {}
    for motion in ("observed", "known"):
        res, _ = fly(moving(motion), name)
        (c,) = res.captures
        assert c.target == "t1" and c.probability == 1.0
        times[motion] = c.time
    assert times["known"] < times["observed"] - 1.0


@pytest.mark.parametrize("name", list(POLICIES))
def test_course_change_triggers_a_replan_on_the_new_position(name: str) -> None:
    """A target that turns at t = 5 and t = 12 is re-planned at each turn (the masks do not
    change there), planned where it is then, and captured with p_max."""
    path = [{"time": 5.0, "position": [12.0, 8.0]}, {"time": 12.0, "position": [4.0, 8.0]}]
    sc = parse(make_doc(targets=[target("t1", 12, 0, motion={"path": path})]))
    res, rec = fly(sc, name)
    (c,) = res.captures
    assert c.probability == 1.0
    turns = [t for t in (5.0, 12.0) if t < c.time]
    assert turns and all(t in rec.plan_times for t in turns)
    assert any("course_change" in s.trigger.split("+") for s in res.steps)
    at_turn = rec.plans[rec.plan_times.index(5.0)]
    assert at_turn.target_positions[0] == pytest.approx([12.0, 8.0])


# -- vanishing targets --------------------------------------------------------------------------


@pytest.mark.parametrize("name", list(POLICIES))
def test_vanished_target_is_left_alone(name: str) -> None:
    """t1 vanishes at t = 5, before anyone can reach it: from then on no plan goes there (a
    plan is made at the disappearance), and t2 is captured with p_max."""
    sc = parse(make_doc(targets=[target("t1", 10, 0, disappears_at=5.0), target("t2", 0, 15)]))
    res, rec = fly(sc, name)
    assert res.vanished == {"t1": 5.0}
    assert [(c.target, c.probability) for c in res.captures] == [("t2", 1.0)]
    assert 5.0 in rec.plan_times
    after = [d for t, d in rec.decisions if t >= 5.0]
    assert after and all("t1" not in planned_targets(name, d) for d in after)


# -- vehicles that join -------------------------------------------------------------------------


@pytest.mark.parametrize("name", list(POLICIES))
def test_joining_vehicle_is_used(name: str) -> None:
    """v1 alone could only capture with p_min = 0; v2 joins at t = 3, is in the plan made then,
    and both captures are made with it, at p_max."""
    sc = parse(make_doc(vehicles=[vehicle("v1", 0, 0), vehicle("v2", 0, 2, appears_at=3.0)],
                        targets=[target("t1", 10, 0), target("t2", 12, 10)]))
    res, rec = fly(sc, name)
    assert res.joins == {"v2": 3.0}
    assert 3.0 in rec.plan_times and rec.plans[rec.plan_times.index(3.0)].alive[1]
    first = next(d for t, d in rec.decisions if t == 3.0)
    info = first.stats.info
    assert "v2" in (info["goals"] if name == "assignment"
                    else [v for team in info["teams"] for v in team])
    assert len(res.captures) == 2
    assert all(c.probability == 1.0 and "v2" in (c.lead, c.helper) for c in res.captures)


# -- teams of b ---------------------------------------------------------------------------------


LAYOUTS = {
    # v3 starts far behind: the two others must wait for it at each target.
    "three": [(0, 0), (0, 3), (-12, -4)],
    # Four vehicles: pairs would never make a team of three.
    "four": [(0, 0), (0, 3), (-12, -4), (20, 0)],
}


@pytest.mark.parametrize("layout", list(LAYOUTS))
@pytest.mark.parametrize("name", list(POLICIES))
def test_teams_of_three_capture_together(name: str, layout: str) -> None:
    """Both targets need b = 3: every capture is made by three vehicles, converged (the
    farthest helper within d*), so p = p_max."""
    vs = [vehicle(f"v{i + 1}", x, y) for i, (x, y) in enumerate(LAYOUTS[layout])]
    sc = parse(make_doc(vehicles=vs, targets=[target("t1", 12, 8, team_size=3),
                                              target("t2", 2, 14, team_size=3)]))
    res, _ = fly(sc, name)
    assert len(res.captures) == 2
    for c in res.captures:
        assert len(set(c.team)) == 3
        assert c.probability == 1.0 and c.distance < 2.0


@pytest.mark.parametrize("name", list(POLICIES))
def test_no_team_target_is_taken_alone_while_its_team_is_busy(name: str) -> None:
    """Four vehicles, four b = 3 targets and one pair's: whoever is not in the first visit
    heads for its next one, a team's, and must hold there for its team mates rather than
    capture it alone (p = p_min = 0): every capture has p_max."""
    vs = [vehicle("v1", 0, 0), vehicle("v2", 3, 0), vehicle("v3", 0, 3), vehicle("v4", 18, 18)]
    tg = [target("t1", 8, 6, reward=60.0, deadline=40.0), target("t2", 14, 14, reward=80.0,
                                                                 deadline=60.0),
          target("t3", 4, 16, deadline=50.0), target("t4", 17, 3, reward=45.0, deadline=70.0),
          target("t5", 19, 10, reward=40.0, team_size=2)]
    sc = parse(make_doc(vehicles=vs, targets=tg, team_size=3, mission_time=150.0))
    res, _ = fly(sc, name)
    assert len(res.captures) == 5
    assert all(c.probability == 1.0 for c in res.captures)
    assert all(len(c.team) == 3 for c in res.captures if c.target != "t5")


@pytest.mark.parametrize("name", list(POLICIES))
def test_mixed_team_sizes(name: str) -> None:
    """Four vehicles, one b = 3 target among pairs' targets: the b = 3 capture has a team of
    three at p_max, the others p_max pairs; routing forms teams of at least three."""
    sc = parse(make_doc(vehicles=[vehicle("v1", 0, 0), vehicle("v2", 0, 3), vehicle("v3", 3, -2),
                                  vehicle("v4", 10, 10)],
                        targets=[target("t1", 12, 8, team_size=3), target("t2", 2, 14),
                                 target("t3", 20, 0)]))
    res, rec = fly(sc, name)
    assert {c.target for c in res.captures} == {"t1", "t2", "t3"}
    assert all(c.probability == 1.0 for c in res.captures)
    assert [len(c.team) for c in res.captures if c.target == "t1"] == [3]
    if name == "routing":
        teams = rec.decisions[0][1].stats.info["teams"]
        assert all(len(t) >= 3 for t in teams)


@pytest.mark.parametrize("name", list(POLICIES))
def test_team_larger_than_the_fleet_gets_single_p_min(name: str) -> None:
    """A b = 3 target with two vehicles: it is still captured, with the single p_min, and at
    once (v1 flies straight in, 9.9 away: waiting for v2, far behind, would gain nothing)."""
    doc = make_doc(vehicles=[vehicle("v1", 0, 0), vehicle("v2", -10, 4)],
                   targets=[target("t1", 10, 0, team_size=3)])
    doc["capture"]["p_min"] = 0.3
    res, _ = fly(parse(doc), name)
    (c,) = res.captures
    assert c.probability == pytest.approx(0.3) and c.helper is None
    assert c.lead == "v1" and c.time == pytest.approx(9.9, abs=1e-9)


def test_routing_team_data_counts_b_members() -> None:
    """The routing model's convergence on a b = 3 target: the lead's arrival and both nearest
    helpers within (1 - margin) d*; a team of two gets the first arrival and single p_min."""
    doc = make_doc(vehicles=[vehicle("v1", 0, 0), vehicle("v2", 0, 3), vehicle("v3", 0, -6)],
                   targets=[target("t1", 10, 0, team_size=3)])
    doc["capture"]["p_min"] = 0.25
    sc = parse(doc)
    pol = RoutingPolicy(sc)
    d = np.hypot(*(sc.vehicle_positions - [10.0, 0.0]).T)
    edge = np.maximum(d - 0.1, 0.0)
    margin = pol.options.margin
    conv, p = team_of_b(pol.arrays, (0, 1, 2), 0, d, edge, np.ones(3), margin)
    # v1 leads (edge 9.9); v3 is the last helper ready: sqrt(136) - 1.5 (margin 0.25 of 2).
    assert conv == pytest.approx(max(9.9, math.hypot(10, 6) - 1.5))
    assert p == 1.0
    conv2, p2 = team_of_b(pol.arrays, (0, 1), 0, d[:2], edge[:2], np.ones(2), margin)
    assert conv2 == pytest.approx(9.9) and p2 == 0.25


# -- unchanged where the features are absent ------------------------------------------------------


def test_results_without_the_features_are_unchanged() -> None:
    """paper_fig4 and m4n16 mission 0 give the committed code's results, to the last bit."""
    sc = crh_opt.load_scenario(SCENARIOS / "paper_fig4.json")
    want = {
        "assignment": (344.6365467697452, [4.999019513592785, 10.562732480270768,
                                           16.82252524086618, 25.021610137448338,
                                           32.04376756468448, 36.95769012585513,
                                           45.01940823053119, 52.89236424829033], 17),
        "routing": (344.6365467697453, [4.999019513592778, 10.56273248027076, 16.82252524086615,
                                        25.02161013744829, 32.04376756468445, 36.95769012585507,
                                        45.01940823053116, 52.892364248290335], 10),
    }
    for name, (total, times, steps) in want.items():
        r = crh_opt.simulate(sc, policy=name, seed=0)
        assert math.fsum(c.reward for c in r.captures) == total
        assert [c.target for c in r.captures] == ["t1", "t7", "t4", "t5", "t6", "t3", "t2", "t8"]
        assert [float(c.time) for c in r.captures] == times and len(r.steps) == steps
    m4 = get_family("m4n16").generate(0)
    for name, (total, end, steps) in {"assignment": (333.1249368596918, 84.31403113302457, 54),
                                      "routing": (401.387616758333, 96.1772623473043, 39)}.items():
        r = crh_opt.simulate(m4, policy=name, seed=0)
        assert (math.fsum(c.reward for c in r.captures), float(r.end_time), len(r.steps)) == (
            total, end, steps)
