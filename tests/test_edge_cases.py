"""Edge cases that must work and terminate, each with its outcome asserted."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import make_doc, make_scenario, target, vehicle
from helpers.fixed import FixedHeadings

from crh_opt import expected_reward, parse, plan, simulate
from crh_opt.model.reward import reward
from crh_opt.sim import RunControl
from crh_opt.sim.simulator import run_mission


def _translated(doc: dict, dx: float, dy: float) -> dict:
    for item in doc["vehicles"] + doc["targets"]:
        item["position"] = [item["position"][0] + dx, item["position"][1] + dy]
    return doc


def test_two_vehicles_at_the_same_point() -> None:
    """Coincident vehicles: ties go to the first listed; the mission still visits everything."""
    sc = make_scenario(vehicles=[vehicle("v1", 1, 1), vehicle("v2", 1, 1)],
                       targets=[target("a", 8, 2), target("b", -3, 6)])
    res = simulate(sc)
    assert res.all_visited
    problem, _ = plan(sc)
    assert problem is not None
    u = np.random.default_rng(0).uniform(-np.pi, np.pi, size=(40, 2))
    # Coincident, equal vehicles: J is symmetric under swapping their headings.
    assert np.allclose(problem.objective_batch(u), problem.objective_batch(u[:, ::-1]))


def test_targets_at_the_same_point_are_captured_together() -> None:
    """Two targets at one point: the vehicle entering both disks captures both at that instant."""
    sc = make_scenario(targets=[target("a", 10, 0), target("b", 10, 0)])
    res = simulate(sc)
    assert [c.target for c in res.captures] == ["a", "b"]
    assert res.captures[0].time == res.captures[1].time
    assert res.captures[0].lead == res.captures[1].lead


def _scaled_doc(scale: float, shift: float = 0.0) -> dict:
    """The same mission with space scaled by ``scale`` (speeds too) and shifted by ``shift``."""
    return _translated(make_doc(
        vehicles=[vehicle("v1", 0, 0, speed=scale), vehicle("v2", 0, 4 * scale, speed=scale)],
        targets=[target("a", 10 * scale, 0, size=0.1 * scale),
                 target("b", 3 * scale, 9 * scale, size=0.1 * scale)],
        capture={"d_star": 2 * scale, "p_max": 1.0, "p_min": 0.0, "decay": 2 / scale},
        controller={"commit_range": 0.3 * scale},
    ), shift, -shift)


@pytest.mark.parametrize(("scale", "shift", "rtol"), [(1e-6, 0.0, 1e-9), (1.0, 1e6, 1e-6)])
def test_extreme_coordinates(scale: float, shift: float, rtol: float) -> None:
    """Coordinates of 1e-6 (space scaled) and 1e6 (shifted): J, P_0 and the first capture are
    those of the unit mission, and the mission still visits every target.

    Later captures are not compared: P_k's argmax is discontinuous, so rounding differences
    of 1e-16 can pick a different grid cell once two cells tie to the last digits.
    """
    unit, other = parse(_scaled_doc(1.0)), parse(_scaled_doc(scale, shift))
    rng = np.random.default_rng(3)
    for _ in range(50):
        x = rng.uniform(-5, 15, size=(2, 2))
        t = rng.uniform(0, 40)
        assert expected_reward(other, t, x * scale + [shift, -shift]) == pytest.approx(
            expected_reward(unit, t, x), rel=rtol, abs=1e-9)
    r0, r1 = simulate(unit), simulate(other)
    assert r1.steps[0].headings == pytest.approx(r0.steps[0].headings)
    c0, c1 = r0.captures[0], r1.captures[0]
    assert (c1.target, c1.lead, c1.helper) == (c0.target, c0.lead, c0.helper)
    assert c1.time == pytest.approx(c0.time, rel=1e-6)
    assert c1.reward == pytest.approx(c0.reward, rel=1e-6)
    assert r1.all_visited


def test_deadlines_already_past_at_start() -> None:
    """Tiny deadlines (past long before the visits) give the exponential tail's reward."""
    sc = make_scenario(targets=[target("a", 10, 0, deadline=1e-3), target("b", 3, 9, deadline=0.5)])
    res = simulate(sc)
    assert res.all_visited
    for c in res.captures:
        t = next(t for t in sc.targets if t.id == c.target)
        assert c.target_reward == pytest.approx(
            float(reward(c.time, t.reward, t.deadline, t.alpha, t.beta)))
        assert c.target_reward < t.reward * (1 - t.alpha)


def test_vehicles_fail_one_by_one() -> None:
    """Failures down to one vehicle (p_min captures), then none: the mission ends at the last."""
    sc = make_scenario(
        vehicles=[vehicle("v1", 0, 0, fails_at=30.0), vehicle("v2", 0, 4, fails_at=1.0),
                  vehicle("v3", 0, -4, fails_at=2.0)],
        targets=[target("a", 5, 0), target("b", 60, 0)],
        capture={"d_star": 2.0, "p_max": 1.0, "p_min": 0.4, "decay": 2.0},
    )
    res = simulate(sc)
    assert res.failures == {"v2": 1.0, "v3": 2.0, "v1": 30.0}
    assert [c.target for c in res.captures] == ["a"]
    assert res.captures[0].helper is None and res.captures[0].probability == 0.4
    assert res.end_reason == "no_vehicles" and res.end_time == 30.0


def test_vehicle_failing_at_time_zero_never_moves() -> None:
    """fails_at = 0: the vehicle is out of the mission from the start."""
    sc = make_scenario(vehicles=[vehicle("v1", 0, 0), vehicle("v2", 0, 4, fails_at=0.0)],
                       capture={"d_star": 2.0, "p_max": 1.0, "p_min": 0.2, "decay": 2.0})
    res = simulate(sc)
    assert res.failures == {"v2": 0.0}
    assert all(row[1] is None for row in res.positions[1:])
    assert res.captures[0].helper is None


def test_horizon_shrinking_near_a_target_takes_few_steps() -> None:
    """Approaching a target, H_k shrinks towards s_j / V, yet the step count stays small."""
    sc = make_scenario(
        vehicles=[vehicle("v1", 0, 0), vehicle("v2", 0, 0.5)],
        targets=[target("a", 3, 0, size=1e-4)],
        controller={"commit_range": 0.3},
    )
    res = simulate(sc)
    assert res.all_visited
    # Halving from H = 3 down to r = 0.3 takes ~log2(10) steps, then one committed step.
    assert len(res.steps) <= 10
    assert min(s.applied for s in res.steps) > 1e-4 / 1.0 - 1e-12


def test_mission_time_cuts_a_long_mission() -> None:
    """A mission too short to finish ends exactly at mission_time with what was captured."""
    sc = make_scenario(targets=[target("a", 5, 0), target("b", 50, 50)], mission_time=20.0)
    res = simulate(sc)
    assert res.end_reason == "mission_time" and res.end_time == 20.0
    assert [c.target for c in res.captures] == ["a"]


def test_target_appearing_under_a_vehicle_is_captured_at_appearance() -> None:
    """A target that appears with a vehicle already inside its disk is visited at appears_at."""
    sc = make_scenario(
        vehicles=[vehicle("v1", 0, 0, heading=0.0), vehicle("v2", 0, 4)],
        targets=[target("far", 40, 0), target("here", 2.0, 0.0, appears_at=2.2, size=0.5)],
    )
    res = run_mission(sc, FixedHeadings([0.0, 0.0]))
    here = next(c for c in res.captures if c.target == "here")
    assert here.time == 2.2 and here.lead == "v1"
    assert math.isfinite(res.total_reward)


def test_step_limit_is_reported() -> None:
    """--max-steps caps a mission and says so."""
    sc = make_scenario(targets=[target("a", 30, 30)])
    res = simulate(sc, control=RunControl(max_steps=2))
    assert len(res.steps) == 2 and res.end_reason == "step_limit"
    assert np.isfinite(res.end_time)


@pytest.mark.parametrize("formulation", ["paper", "team"])
def test_a_late_target_worth_nothing_is_skipped_to_exactly(formulation: str) -> None:
    """mission_time 1e12 with a target appearing at 5e11, long after its reward is spent: the
    controller has nothing to plan for (every active reward exactly 0 from then on), holds its
    headings, and the simulator jumps event to event to the end in a few steps."""
    doc = make_doc(targets=[target("t1", 10, 0), target("t2", 5, 5, appears_at=5e11)])
    doc["mission_time"] = 1e12
    res = simulate(parse(doc), formulation=formulation)
    assert res.end_reason == "mission_time" and res.end_time == 1e12
    assert len(res.steps) < 200, len(res.steps)
    assert [c.target for c in res.captures] == ["t1"]
    late = [s for s in res.steps if s.time >= 5e11]
    assert late and all(s.status == "idle" for s in late)
