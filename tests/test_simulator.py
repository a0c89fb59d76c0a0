"""Event simulator: exact capture times, events forcing replans, edge cases that must end."""

from __future__ import annotations

import math

import pytest
from conftest import make_scenario, target, vehicle
from helpers.fixed import FixedHeadings

from crh_opt import simulate
from crh_opt.model.capture import capture_probability
from crh_opt.model.reward import reward
from crh_opt.sim import RunControl
from crh_opt.sim.simulator import run_mission


def test_capture_time_and_probability_exact() -> None:
    """Lead enters the disk at (d - s) / V; p is taken at the helper's distance then."""
    sc = make_scenario(targets=[target("t1", 10, 0, size=0.5)])
    res = run_mission(sc, FixedHeadings([0.0, 0.0]))
    (c,) = res.captures
    assert c.time == pytest.approx(9.5, abs=1e-12)
    assert (c.lead, c.helper) == ("v1", "v2")
    d = math.hypot(0.5, 4.0)
    assert c.distance == pytest.approx(d, abs=1e-12)
    assert c.probability == pytest.approx(float(capture_probability(d, 2, 1, 0, 2)), rel=1e-12)
    assert c.reward == pytest.approx(float(reward(9.5, 50, 30, 0.5, 0.1)) * c.probability)
    assert res.end_reason == "all_targets_visited"
    assert res.completion_time == c.time == res.end_time


def test_grazing_visit_is_found() -> None:
    """A vehicle whose path only touches the disk visits at the touching instant."""
    sc = make_scenario(targets=[target("t1", 5, 1.0, size=1.0)])
    res = run_mission(sc, FixedHeadings([0.0, 0.0]))
    assert [c.time for c in res.captures] == [pytest.approx(5.0, abs=1e-9)]


def test_vehicle_starting_inside_disk_captures_at_zero() -> None:
    """A vehicle inside a target's disk at t = 0 visits it at once."""
    sc = make_scenario(targets=[target("t1", 0.05, 0.0, size=0.1), target("t2", 10, 0)])
    res = simulate(sc)
    assert res.captures[0].target == "t1" and res.captures[0].time == 0.0
    assert res.all_visited


def test_appearance_forces_replan_at_that_instant() -> None:
    """A target appearing mid-step ends the step: the next P_k is solved at appears_at."""
    sc = make_scenario(targets=[target("a", 30, 0), target("b", 0, -20, appears_at=3.7)])
    res = simulate(sc)
    starts = {s.time: s.trigger for s in res.steps}
    assert 3.7 in starts and "appearance" in starts[3.7]
    assert res.steps[0].applied <= 3.7


def test_capture_forces_replan_at_capture_instant() -> None:
    """After a capture the controller replans at the capture time."""
    sc = make_scenario(targets=[target("a", 10, 0), target("b", 10, 20)])
    res = simulate(sc)
    first = res.captures[0]
    after = [s for s in res.steps if s.time == first.time]
    assert after and "capture" in after[0].trigger


def test_failure_forces_replan_and_leaves_one_vehicle() -> None:
    """A failing vehicle leaves at fails_at; a replan happens then; captures use p_min after."""
    sc = make_scenario(
        vehicles=[vehicle("v1", 0, 0), vehicle("v2", 0, 4, fails_at=2.5)],
        targets=[target("a", 10, 0)],
        capture={"d_star": 2.0, "p_max": 1.0, "p_min": 0.3, "decay": 2.0},
    )
    res = simulate(sc)
    assert res.failures == {"v2": 2.5}
    assert any(s.time == 2.5 and "failure" in s.trigger for s in res.steps)
    idx = res.times.index(2.5)
    assert res.positions[idx][1] is not None and res.positions[idx + 1][1] is None
    (c,) = res.captures
    assert c.helper is None and c.probability == 0.3


def test_all_vehicles_failing_ends_mission() -> None:
    """When the last vehicle fails the mission ends then."""
    sc = make_scenario(
        vehicles=[vehicle("v1", 0, 0, fails_at=1.0), vehicle("v2", 0, 4, fails_at=2.0)],
        targets=[target("a", 50, 0)],
    )
    res = simulate(sc)
    assert res.end_reason == "no_vehicles" and res.end_time == 2.0 and not res.captures


def test_no_targets_ends_at_once() -> None:
    """No targets at all: nothing to do, the mission ends at t = 0 with zero reward."""
    res = simulate(make_scenario(targets=[]))
    assert (res.end_time, res.end_reason, res.total_reward) == (0.0, "all_targets_visited", 0.0)


def test_idle_until_first_target_appears() -> None:
    """With every target appearing later, vehicles hold their headings until the appearance."""
    sc = make_scenario(
        vehicles=[vehicle("v1", 0, 0, heading=math.pi / 2), vehicle("v2", 0, 4)],
        targets=[target("a", 10, 0, appears_at=5.0)],
    )
    res = simulate(sc)
    first = res.steps[0]
    assert first.horizon is None and first.status == "idle" and first.applied == 5.0
    assert res.positions[1][0] == pytest.approx((0.0, 5.0))  # flew north at speed 1
    assert res.positions[1][1] == pytest.approx((5.0, 4.0))  # heading 0: east
    assert res.all_visited


def test_mission_time_reached_mid_step() -> None:
    """The mission stops exactly at mission_time, mid-step, and counts what was visited."""
    sc = make_scenario(targets=[target("a", 100, 0)], mission_time=7.25)
    res = simulate(sc)
    assert res.end_time == 7.25 and res.end_reason == "mission_time"
    assert res.times[-1] == 7.25 and not res.captures


def test_sampling_draws_success_and_realised_reward() -> None:
    """--sample draws success per capture; realised reward sums R over successes."""
    sc = make_scenario(
        targets=[target(f"t{k}", 5 + 3 * k, (-1) ** k * 3.0) for k in range(5)],
        capture={"d_star": 0.5, "p_max": 0.9, "p_min": 0.2, "decay": 0.5},
    )
    a = simulate(sc, sample=True, seed=11)
    b = simulate(sc, sample=True, seed=11)
    assert [c.success for c in a.captures] == [c.success for c in b.captures]
    assert all(c.success is not None for c in a.captures)
    assert a.realized_reward == pytest.approx(sum(c.target_reward for c in a.captures if c.success))
    assert simulate(sc).realized_reward is None


FOUR_TARGETS = [target(f"t{k}", 4 * k, 7 - k) for k in range(4)]


@pytest.mark.parametrize("min_step", [0.5, 2.0])
def test_min_step_floors_every_step_not_ended_by_an_event(min_step: float) -> None:
    """Every step ends at an event or lasts at least the formulation's ``min_step``, so a
    mission has at most 2N + M + T / min_step + 1 steps. ``min_step`` is set far above its
    default (1e-6, whose bound of ~1e8 steps no test can reach) so that the floor binds."""
    sc = make_scenario(targets=FOUR_TARGETS)
    res = simulate(sc, formulation=f"paper:min_step={min_step}")
    assert res.all_visited
    tol = 1e-9 * min_step
    cut_short = [(s.index, s.applied) for s, nxt in zip(res.steps, res.steps[1:], strict=False)
                 if nxt.trigger == "action_horizon" and s.applied < min_step - tol]
    assert not cut_short, cut_short
    assert any(abs(s.applied - min_step) <= tol for s in res.steps), "the floor never bound"
    assert len(res.steps) <= 2 * 4 + 2 + sc.mission_time / min_step + 1


def test_max_steps_caps_the_mission() -> None:
    """``max_steps`` stops a mission after that many steps, with its own end reason."""
    sc = make_scenario(targets=FOUR_TARGETS)
    assert len(simulate(sc).steps) > 5
    res = simulate(sc, control=RunControl(max_steps=5))
    assert len(res.steps) == 5 and res.end_reason == "step_limit" and not res.all_visited


def test_short_steps_end_at_events_under_the_paper_rules() -> None:
    """Under (11) and (13) a step is short only because an event ended it."""
    sc = make_scenario(targets=FOUR_TARGETS)
    res = simulate(sc)
    assert res.all_visited
    # Paper rules: a step shorter than min(r / 2, s / V) = 0.1 only ever ends at an event.
    for step, nxt in zip(res.steps, res.steps[1:], strict=False):
        if step.applied < 0.1 - 1e-12:
            assert nxt.trigger != "action_horizon", (step, nxt)
