"""Known-answer tests of J (7)-(9), the proximity set (3)-(4), H_k (11), h_k (13) and P_k."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import make_scenario, target, vehicle

from crh_opt import expected_reward, expected_reward_terms
from crh_opt.api import initial_state
from crh_opt.crh import FORMULATIONS
from crh_opt.crh.formulations import Formulation, Scoring
from crh_opt.crh.problem import build_problem, planning_horizon
from crh_opt.model.reward import reward


def test_j_known_answer_equal_speeds() -> None:
    """Lead 4 away, helper 7 away: tau = T + 4, helper at 7 - 4 = 3, p = exp(-2 (3 - 2))."""
    sc = make_scenario()
    j = expected_reward(sc, 5.0, [[6.0, 0.0], [10.0, 7.0]])
    assert j == pytest.approx(reward(9.0, 50, 30, 0.5, 0.1) * math.exp(-2.0), rel=1e-13)
    (term,) = expected_reward_terms(sc, 5.0, [[6.0, 0.0], [10.0, 7.0]])
    assert (term.lead, term.helper) == (0, 1)
    assert term.tau == pytest.approx(9.0)
    assert term.distance == pytest.approx(3.0)


def test_j_proximity_by_travel_time_not_distance() -> None:
    """(3) orders by d/V: the farther but faster vehicle leads; (8) scales by V_helper."""
    sc = make_scenario(vehicles=[vehicle("v1", 0, 0, speed=2.0), vehicle("v2", 0, 4)])
    # v1 at distance 6 with speed 2 (3 s); v2 at distance 4 with speed 1 (4 s).
    (term,) = expected_reward_terms(sc, 0.0, [[4.0, 0.0], [10.0, 4.0]])
    assert (term.lead, term.helper) == (0, 1)
    assert term.tau == pytest.approx(3.0)
    assert term.distance == pytest.approx(4.0 - 1.0 * 3.0)
    assert term.probability == 1.0
    assert term.value == pytest.approx(reward(3.0, 50, 30, 0.5, 0.1))


def test_j_ties_go_to_vehicle_listed_first() -> None:
    """Equal travel times: the vehicle listed first is kappa^1."""
    sc = make_scenario()
    (term,) = expected_reward_terms(sc, 0.0, [[10.0, 4.0], [10.0, -4.0]])
    assert (term.lead, term.helper) == (0, 1)
    assert term.distance == pytest.approx(0.0)


def test_j_sums_targets_and_skips_targets_not_yet_present() -> None:
    """(7) sums J_j over present targets; a target appearing later is not in J."""
    sc = make_scenario(targets=[target("a", 10, 0), target("b", 0, 10, appears_at=20.0)])
    x = [[6.0, 0.0], [10.0, 7.0]]
    only_a = expected_reward(sc, 5.0, x)
    both = expected_reward(sc, 25.0, x)
    terms = expected_reward_terms(sc, 25.0, x)
    assert len(expected_reward_terms(sc, 5.0, x)) == 1
    assert both == pytest.approx(sum(t.value for t in terms))
    assert only_a != both


def test_j_single_vehicle_uses_p_min() -> None:
    """With one vehicle there is no helper: p = p_min."""
    sc = make_scenario(
        vehicles=[vehicle("v1", 0, 0)],
        capture={"d_star": 2.0, "p_max": 1.0, "p_min": 0.25, "decay": 2.0},
    )
    (term,) = expected_reward_terms(sc, 0.0, [[6.0, 0.0]])
    assert term.helper is None
    assert term.probability == 0.25
    assert term.value == pytest.approx(0.25 * reward(4.0, 50, 30, 0.5, 0.1))


def test_capture_parameter_precedence() -> None:
    """pairs beat the target's capture, which beats the global capture, field by field."""
    sc = make_scenario(
        vehicles=[vehicle("v1", 0, 0), vehicle("v2", 0, 4), vehicle("v3", 0, 8)],
        targets=[target("a", 10, 0, capture={"d_star": 3.0, "p_max": 0.8}), target("b", 20, 0)],
        capture={
            "d_star": 2.0,
            "p_max": 1.0,
            "p_min": 0.1,
            "decay": 2.0,
            "pairs": [{"vehicles": ["v3", "v1"], "p_max": 0.5}],
        },
    )
    t = sc.capture_table
    assert t.d_star[0, 0, 1] == 3.0 and t.p_max[0, 0, 1] == 0.8  # target override
    assert t.p_max[0, 0, 2] == t.p_max[0, 2, 0] == 0.5  # pair beats target
    assert t.d_star[0, 0, 2] == 3.0  # field falls through
    assert t.p_max[1, 0, 1] == 1.0 and t.p_min[1, 1, 2] == 0.1  # global
    assert t.p_max[1, 2, 0] == 0.5


def test_planning_horizon_11() -> None:
    """H_k is the least travel time of any vehicle to any target point."""
    h = planning_horizon(
        np.array([[0.0, 0.0], [5.0, 5.0]]),
        np.array([1.0, 2.0]),
        np.array([[3.0, 4.0], [5.0, 11.0]]),
    )
    assert h == pytest.approx(min(5.0, math.hypot(2, 1) / 2.0, 6.0 / 2.0))


@pytest.mark.parametrize(("horizon", "expected"), [(4.0, 2.0), (0.3, 0.15), (0.29, 0.29)])
def test_action_horizon_13(horizon: float, expected: float) -> None:
    """h_k = H_k / 2 if H_k >= r, else H_k (r = 0.3)."""
    assert FORMULATIONS["paper"].action_horizon(horizon, 0.3) == pytest.approx(expected)


def test_problem_objective_is_j_at_projected_positions() -> None:
    """P_k's objective at headings u is J at x(t_k + H_k) with the targets active at t_k."""
    sc = make_scenario(targets=[target("a", 10, 0), target("b", 3, 9)])
    problem = build_problem(sc, initial_state(sc), FORMULATIONS["paper"], 0.3)
    assert problem is not None
    assert problem.horizon == pytest.approx(math.hypot(3, 5))
    rng = np.random.default_rng(1)
    for u in rng.uniform(-np.pi, np.pi, size=(20, 2)):
        w = problem.project(u)
        assert np.allclose(np.hypot(*(w - problem.positions).T), problem.horizon)
        assert problem.objective(u) == pytest.approx(
            expected_reward(sc, problem.horizon, w), rel=1e-13
        )
    batch = rng.uniform(-np.pi, np.pi, size=(50, 2))
    assert np.allclose(problem.objective_batch(batch), [problem.objective(u) for u in batch])


def test_boundary_timing_and_turn_cost() -> None:
    """capture_timing='boundary' times tau at d - s; turn_weight subtracts w (1 - cos du)."""
    sc = make_scenario(targets=[target("a", 10, 0, size=0.5)])
    state = initial_state(sc)
    base = build_problem(sc, state, FORMULATIONS["paper"], 0.3)
    edge = build_problem(sc, state, FORMULATIONS["consistent"], 0.3)
    turn = build_problem(sc, state, Formulation("t", "turn", scoring=Scoring(turn_weight=3.0)), 0.3)
    assert base is not None and edge is not None and turn is not None
    u = np.array([0.6, -0.3])
    (tb,), (te,) = base.terms(u), edge.terms(u)
    assert te.tau == pytest.approx(tb.tau - 0.5)  # speed 1: s_j / V earlier
    assert te.distance == pytest.approx(tb.distance + 0.5)  # helper has 0.5 less time
    assert turn.objective(u) == pytest.approx(
        base.objective(u) - 3.0 * ((1 - math.cos(0.6)) + (1 - math.cos(-0.3)))
    )
