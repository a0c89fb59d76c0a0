"""The rest of the paper's mission model: moving and vanishing targets, teams of b, joiners.

Known answers where they are easy (a moving target met head-on, a target that vanishes before
anyone can reach it), a fine time-stepping reference for exact visits of moving disks, and the
promise that scenarios without these features give byte-identical results.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from conftest import make_doc, make_scenario, target, vehicle
from helpers.fixed import FixedHeadings

import crh_opt
from crh_opt.errors import ScenarioError
from crh_opt.model import parse
from crh_opt.model.capture import capture_probability
from crh_opt.objective import target_arrays
from crh_opt.objective.expected import evaluate_positions
from crh_opt.sim.result import result_from_dict
from crh_opt.sim.simulator import run_mission


def first_inside_by_stepping(sc: Any, headings: list[float], vehicle: int, target: int,
                             dt: float, t_max: float) -> float:
    """The first multiple of ``dt`` at which the vehicle is inside the moving disk."""
    p0 = sc.vehicle_positions[vehicle]
    v = sc.speeds[vehicle] * np.array([math.cos(headings[vehicle]), math.sin(headings[vehicle])])
    r = sc.targets[target].size
    for k in range(int(t_max / dt) + 1):
        t = k * dt
        if np.hypot(*(p0 + v * t - sc.target_positions_at(t)[target])) <= r:
            return t
    return math.inf


# -- moving targets ----------------------------------------------------------------------------


def test_head_on_moving_target_is_met_at_the_closing_time() -> None:
    """A target flying at the vehicle at speed 0.5 closes the 10-unit gap at 1.5: met at 9.9/1.5."""
    sc = make_scenario(targets=[target("t1", 10, 0, size=0.1, motion={"velocity": [-0.5, 0]})],
                       vehicles=[vehicle("v1", 0, 0), vehicle("v2", 0, 1)])
    res = run_mission(sc, FixedHeadings([0.0, 0.0]))
    (c,) = res.captures
    assert c.time == pytest.approx(9.9 / 1.5, abs=1e-12)
    # The helper is 1 above the lead; the target is at x = 10 - 0.5 t then.
    y = 10 - 0.5 * c.time
    assert c.distance == pytest.approx(math.hypot(y - c.time, 1.0), abs=1e-12)
    # The trajectory carries the target's track, where it was at every recorded instant.
    assert res.target_tracks[-1][0] == pytest.approx((y, 0.0), abs=1e-12)


@pytest.mark.parametrize("motion", [
    {"velocity": [-0.3, 0.45]},
    # Through v1's own path (heading 0.35) at t = 6, with a bend on the way.
    {"path": [{"time": 4.0, "position": [7.0, 3.0]}, {"time": 6.0, "position": [5.64, 2.06]},
              {"time": 30.0, "position": [2.0, -1.0]}]},
])
def test_moving_visit_matches_fine_time_stepping(motion: dict[str, Any]) -> None:
    """Exact first entry into a moving disk (relative-motion quadratic, split at waypoints)
    agrees with stepping time at 1e-4 to within one step."""
    sc = make_scenario(targets=[target("t1", 10, 0, size=0.4, motion=motion)],
                       vehicles=[vehicle("v1", 0, 0), vehicle("v2", 0, 8)])
    headings = [0.35, -0.5]
    res = run_mission(sc, FixedHeadings(headings))
    assert len(res.captures) == 1
    c = res.captures[0]
    lead = sc.vehicle_ids.index(c.lead)
    ref = first_inside_by_stepping(sc, headings, lead, 0, 1e-4, c.time + 1.0)
    other = first_inside_by_stepping(sc, headings, 1 - lead, 0, 1e-4, c.time + 1.0)
    assert ref - 1e-4 <= c.time <= ref + 1e-12
    assert other >= c.time - 1e-4  # the other vehicle was not inside earlier


def test_course_change_ends_a_step_and_the_controller_sees_the_new_position() -> None:
    """Each waypoint time of an active target ends a step (event ``course_change``), and the
    state handed to the policy carries where the target is then."""
    path = [{"time": 3.0, "position": [20.0, 10.0]}, {"time": 7.0, "position": [25.0, 10.0]}]
    sc = make_scenario(targets=[target("t1", 20, 20, motion={"path": path})])
    policy = FixedHeadings([math.pi, math.pi])  # fly away: nothing is ever captured
    res = run_mission(sc, policy)
    times = [s.time for s in policy.calls]
    assert times[:3] == [0.0, 3.0, 7.0]
    assert [s.trigger for s in res.steps[1:3]] == ["course_change", "course_change"]
    assert policy.calls[1].target_positions[0] == pytest.approx([20.0, 10.0])
    assert policy.calls[2].target_positions[0] == pytest.approx([25.0, 10.0])


def test_known_motion_poses_the_target_ahead_of_where_it_is() -> None:
    """With ``target_motion = "known"`` P_k poses a fleeing target where the nearest vehicle
    can meet it; ``observed`` poses it where it is."""
    doc = make_doc(targets=[target("t1", 10, 0, motion={"velocity": [0.5, 0.0]})])
    observed, _ = crh_opt.plan(parse(doc))
    doc["controller"] = {"target_motion": "known"}
    known, _ = crh_opt.plan(parse(doc))
    assert observed.targets.positions[0] == pytest.approx([10.0, 0.0])
    # The fixed point of t = |10 + 0.5 t| / 1 is t = 20 (x = 20); 4 iterations get close.
    assert 18.0 < known.targets.positions[0][0] <= 20.0


def test_crh_catches_a_moving_target() -> None:
    """The team formulation, planning on observed positions and replanning at every step,
    captures a target that moves across the field, with both vehicles together."""
    sc = make_scenario(targets=[target("t1", 15, 5, motion={"velocity": [-0.2, 0.1]}),
                                target("t2", 5, 10)])
    res = crh_opt.simulate(sc, formulation="team")
    assert {c.target for c in res.captures} == {"t1", "t2"}
    assert all(c.probability > 0.99 for c in res.captures)


# -- vanishing targets -------------------------------------------------------------------------


def test_target_vanishes_unvisited() -> None:
    """A target that disappears before anyone can reach it is worth nothing and is reported."""
    sc = make_scenario(targets=[target("t1", 10, 0, disappears_at=5.0), target("t2", 3, 0)])
    res = run_mission(sc, FixedHeadings([0.0, 0.0]))
    assert [c.target for c in res.captures] == ["t2"]
    assert res.vanished == {"t1": 5.0}
    # The disappearance ends the mission's last step: nothing is left.
    assert res.end_time == 5.0 and res.end_reason == "all_targets_visited"


def test_target_present_until_it_vanishes() -> None:
    """A target reached before ``disappears_at`` is captured as usual."""
    sc = make_scenario(targets=[target("t1", 10, 0, disappears_at=20.0)])
    res = run_mission(sc, FixedHeadings([0.0, 0.0]))
    assert [c.target for c in res.captures] == ["t1"] and res.vanished == {}


# -- teams of b ---------------------------------------------------------------------------------


def three_vehicles(**kw: Any) -> dict[str, Any]:
    """Three vehicles on a vertical line, flying right at the same speed."""
    return make_doc(vehicles=[vehicle("v1", 0, 0), vehicle("v2", 0, 1.5), vehicle("v3", 0, -4)],
                    targets=[target("t1", 10, 0, **kw)])


def test_team_of_three_takes_p_from_the_farthest_helper() -> None:
    """With b = 3, the two helpers nearest in travel time are v2 (1.5 away) and v3 (4 away);
    p is computed at v3's distance, and the capture lists all three."""
    sc = parse(three_vehicles(team_size=3))
    (c,) = run_mission(sc, FixedHeadings([0.0, 0.0, 0.0])).captures
    assert c.team == ("v1", "v2", "v3") and c.helper == "v3"
    d = math.hypot(0.1, 4.0)
    assert c.distance == pytest.approx(d, abs=1e-12)
    assert c.probability == pytest.approx(float(capture_probability(d, 2, 1, 0, 2)), rel=1e-12)
    assert c.to_dict()["team"] == ["v1", "v2", "v3"]


def test_team_of_two_is_today_exactly() -> None:
    """``team_size = 2`` written out gives the same capture as leaving it out."""
    plain = run_mission(parse(three_vehicles()), FixedHeadings([0.0, 0.0, 0.0]))
    two = run_mission(parse(three_vehicles(team_size=2)), FixedHeadings([0.0, 0.0, 0.0]))
    assert plain.captures == two.captures
    assert "team" not in plain.captures[0].to_dict()


def test_too_few_vehicles_for_the_team_gives_p_min() -> None:
    """A target needing 3 vehicles with 2 alive is captured with the target's p_min."""
    doc = three_vehicles(team_size=3)
    doc["vehicles"][2]["fails_at"] = 1.0
    doc["capture"]["p_min"] = 0.2
    (c,) = run_mission(parse(doc), FixedHeadings([0.0, 0.0, 0.0])).captures
    assert c.probability == pytest.approx(0.2) and c.helper is None


def test_objective_with_teams_of_three_matches_a_hand_computation() -> None:
    """J for b = 3 at one configuration: lead v1, helpers v2 and v3, p at the farther one."""
    doc = three_vehicles(team_size=3)
    sc = parse(doc)
    tg = target_arrays(sc, np.arange(1), np.arange(3))
    pos = sc.vehicle_positions
    value = float(evaluate_positions(pos, sc.speeds, 0.0, tg))
    # The lead covers 10 (capture at the centre); then v3 is at |(10, 4) - (10, 0)| - 0 ... its
    # distance along its own straight line: d_h - V_h * lead_travel = sqrt(116) - 10.
    gap = math.hypot(10, 4) - 10.0
    want = float(crh_opt.model.reward(10.0, 50, 30, 0.5, 0.1)) * float(
        capture_probability(gap, 2, 1, 0, 2))
    assert value == pytest.approx(want, rel=1e-12)
    # b = 2 on the same mission uses v2, the nearest helper, as (8) does.
    pair = target_arrays(parse(three_vehicles()), np.arange(1), np.arange(3))
    gap2 = math.hypot(10, 1.5) - 10.0
    assert float(evaluate_positions(pos, sc.speeds, 0.0, pair)) == pytest.approx(
        float(crh_opt.model.reward(10.0, 50, 30, 0.5, 0.1))
        * float(capture_probability(gap2, 2, 1, 0, 2)), rel=1e-12)


def test_team_formulation_serves_a_target_that_needs_three() -> None:
    """The team formulation forms teams of 3 for b = 3 targets and captures with p_max."""
    doc = make_doc(vehicles=[vehicle("v1", 0, 0), vehicle("v2", 0, 3), vehicle("v3", 3, 0)],
                   targets=[target("t1", 12, 8, team_size=3), target("t2", 2, 14, team_size=3)])
    res = crh_opt.simulate(parse(doc), formulation="team")
    assert len(res.captures) == 2
    assert all(len(c.team) == 3 and c.probability > 0.99 for c in res.captures)


# -- vehicles that join --------------------------------------------------------------------------


def test_vehicle_joins_under_way() -> None:
    """A vehicle with ``appears_at`` is absent (None in the trajectory) until then, then flies;
    its joining is an event and is reported."""
    doc = make_doc(vehicles=[vehicle("v1", 0, 0), vehicle("v2", 0, 1, appears_at=4.0)],
                   targets=[target("t1", 10, 0)])
    sc = parse(doc)
    policy = FixedHeadings([0.0, 0.0])
    res = run_mission(sc, policy)
    assert res.joins == {"v2": 4.0}
    assert res.positions[0][1] is None
    assert [s.time for s in policy.calls][:2] == [0.0, 4.0]
    assert not policy.calls[0].alive[1] and policy.calls[1].alive[1]
    assert res.steps[1].trigger == "join"
    (c,) = res.captures
    # v2 starts 4 behind v1: at the capture (t = 9.9) it is at (5.9, 1).
    assert c.helper == "v2" and c.distance == pytest.approx(math.hypot(4.1, 1.0), abs=1e-9)


def test_mission_waits_for_a_vehicle_that_will_join() -> None:
    """With nobody present at first, the mission does not end: it waits for the joiner."""
    doc = make_doc(vehicles=[vehicle("v1", 0, 0, appears_at=2.0), vehicle("v2", 0, 1)],
                   targets=[target("t1", 5, 0)])
    doc["vehicles"][1]["fails_at"] = 1.0
    doc["capture"]["p_min"] = 0.5  # a lone vehicle's capture is worth something
    res = crh_opt.simulate(parse(doc))
    assert res.joins == {"v1": 2.0} and res.failures == {"v2": 1.0}
    assert [c.target for c in res.captures] == ["t1"] and res.captures[0].time > 2.0


# -- files and errors ----------------------------------------------------------------------------


def test_new_fields_round_trip() -> None:
    """Every new field survives to_dict -> parse, and results round-trip through JSON."""
    doc = make_doc(vehicles=[vehicle("v1", 0, 0), vehicle("v2", 0, 1, appears_at=3.0)],
                   targets=[target("t1", 10, 0, disappears_at=50.0, team_size=2,
                                   motion={"path": [{"time": 5.0, "position": [9.0, 2.0]}]}),
                            target("t2", 4, 4, motion={"velocity": [0.1, 0.0]})],
                   team_size=2)
    doc["controller"] = {"target_motion": "known"}
    sc = parse(doc)
    assert parse(sc.to_dict()) == parse(parse(sc.to_dict()).to_dict())
    assert parse(sc.to_dict()).targets == sc.targets
    res = crh_opt.simulate(sc, formulation="team")
    back = result_from_dict(res.to_dict())
    assert back.target_tracks == res.target_tracks and back.joins == res.joins


def test_old_scenarios_write_no_new_fields(shipped: list[Any]) -> None:
    """Results of scenarios without the new features carry none of the new keys, so they are
    byte-identical to earlier versions'."""
    fig3 = next(p for p in shipped if p.name == "paper_fig3.json")
    res = crh_opt.simulate(crh_opt.load_scenario(fig3))
    doc = res.to_dict(timing=False)
    assert not {"joins", "vanished"} & set(doc)
    assert "targets" not in doc["trajectory"]
    assert all("team" not in c for c in doc["captures"])


@pytest.mark.parametrize(("patch", "field", "message"), [
    ({"motion": {"velocity": [1, 2], "path": []}}, "targets[0].motion", "exactly one"),
    ({"motion": {"speed": 1}}, "targets[0].motion", "unknown field"),
    ({"motion": {"path": []}}, "targets[0].motion.path", "at least one"),
    ({"motion": {"path": [{"time": 0, "position": [1, 1]}]}},
     "targets[0].motion.path[0].time", "must be after appears_at"),
    ({"motion": {"path": [{"time": 5, "position": [1, 1]}, {"time": 4, "position": [1, 1]}]}},
     "targets[0].motion.path[1].time", "previous waypoint"),
    ({"motion": {"velocity": [1]}}, "targets[0].motion.velocity", "[x, y]"),
    ({"disappears_at": 0.0}, "targets[0].disappears_at", "after appears_at"),
    ({"team_size": 1}, "targets[0].team_size", ">= 2"),
    ({"team_size": 2.5}, "targets[0].team_size", "whole number"),
    ({"team_size": "3"}, "targets[0].team_size", "whole number"),
])
def test_bad_new_target_fields_name_the_field(patch: dict[str, Any], field: str,
                                              message: str) -> None:
    """Each malformed new field gets one error naming its path and the problem."""
    doc = make_doc(targets=[target("t1", 10, 0, **patch)])
    with pytest.raises(ScenarioError) as err:
        parse(doc)
    assert field in str(err.value) and message in str(err.value)
    assert "\n" not in str(err.value)


@pytest.mark.parametrize(("patch", "field", "message"), [
    ({"vehicles": [vehicle("v1", 0, 0, appears_at=5.0, fails_at=3.0)]},
     "vehicles[0].fails_at", "after appears_at"),
    ({"vehicles": [vehicle("v1", 0, 0, appears_at=-1.0)]}, "vehicles[0].appears_at", ">= 0"),
    ({"team_size": 1}, "team_size", ">= 2"),
    ({"controller": {"target_motion": "psychic"}}, "controller.target_motion", "observed"),
])
def test_bad_new_fields_elsewhere_name_the_field(patch: dict[str, Any], field: str,
                                                 message: str) -> None:
    """Vehicle joins, the global team size and the motion knowledge are validated too."""
    with pytest.raises(ScenarioError) as err:
        parse(make_doc(**patch))
    assert field in str(err.value) and message in str(err.value)
