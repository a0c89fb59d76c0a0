"""Formulations: each variant of J does what its docstring says, on hand-checkable cases."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import make_scenario, target, vehicle

from crh_opt import expected_reward
from crh_opt.api import initial_state, simulate
from crh_opt.crh import FORMULATIONS
from crh_opt.crh.formulations import Lookahead, Scoring, get_formulation
from crh_opt.crh.problem import build_problem
from crh_opt.errors import OptionError
from crh_opt.model.reward import reward
from crh_opt.objective.continuation import continuation, pair_p_max


def _problem(sc, name):  # type: ignore[no-untyped-def]
    problem = build_problem(sc, initial_state(sc), FORMULATIONS[name], 0.3)
    assert problem is not None
    return problem


def test_paper_is_the_default_and_poses_the_papers_j() -> None:
    """A scenario naming no formulation is flown under `paper`, whose P_k objective is J (7)-(9)
    itself (`expected_reward`: capture timed at the target point, no turn cost, a sum over the
    targets) at the projected positions; another formulation flies differently."""
    sc = make_scenario(vehicles=[vehicle("v1", 0, 0, heading=1.0),
                                 vehicle("v2", 0, 4, heading=-2.0)],
                       targets=[target("a", 10, 0), target("b", 3, 9)])
    problem = _problem(sc, sc.controller.formulation)
    for u in np.random.default_rng(4).uniform(-np.pi, np.pi, size=(20, 2)):
        assert problem.objective(u) == pytest.approx(
            expected_reward(sc, problem.horizon, problem.project(u)), rel=1e-13)
    default, paper = simulate(sc), simulate(sc, formulation="paper")
    assert default.formulation == "paper"
    flown = [(c.target, c.time) for c in default.captures]
    assert flown == [(c.target, c.time) for c in paper.captures]
    other = simulate(sc, formulation="consistent")
    assert flown != [(c.target, c.time) for c in other.captures]


def test_lookahead_with_one_target_is_consistent_j() -> None:
    """With a single target there is nothing after it: lookahead J equals consistent J."""
    sc = make_scenario()
    u = np.random.default_rng(2).uniform(-np.pi, np.pi, size=(64, 2))
    assert np.allclose(_problem(sc, "lookahead").objective_batch(u),
                       _problem(sc, "consistent").objective_batch(u), rtol=1e-13)


def test_lookahead_scores_best_first_target_plus_continuation() -> None:
    """J = max_j (J_j + V_j(t_j)); V_j is the best order of the rest, visited together."""
    sc = make_scenario(targets=[target("a", 10, 0), target("b", 10, 10), target("c", 0, 20)])
    look = _problem(sc, "lookahead")
    cons = _problem(sc, "consistent")
    u = np.array([0.1, -0.2])
    terms = cons.terms(u)
    cont = look.targets.continuation
    assert cont is not None
    h = look.speeds
    together = np.array([t.tau + t.distance / h[t.helper] for t in terms])
    expected = max(t.value + v for t, v in zip(terms, cont.at(together), strict=True))
    assert look.objective(u) == pytest.approx(expected, rel=1e-12)
    # V_a at time t: best of a->b->c and a->c->b, entering disks at their boundary, speed 1.
    t0 = 30.0
    legs_bc = [10 - 0.1, np.hypot(10, 10) - 0.1]
    legs_cb = [np.hypot(10, 20) - 0.1, np.hypot(10, 10) - 0.1]
    def value(legs: list[float]) -> float:
        return float(sum(reward(t, 50, 30, 0.5, 0.1) for t in t0 + np.cumsum(legs)))

    va = max(value(legs_bc), value(legs_cb))
    k = np.searchsorted(cont.times, t0)
    grid_t = cont.times[k]
    exact_at_grid = max(
        float(sum(reward(grid_t + c, 50, 30, 0.5, 0.1) for c in np.cumsum(legs_bc))),
        float(sum(reward(grid_t + c, 50, 30, 0.5, 0.1) for c in np.cumsum(legs_cb))))
    assert cont.values[0, k] == pytest.approx(exact_at_grid, rel=1e-12)
    assert cont.at(np.array([t0, t0, t0]))[0] == pytest.approx(va, rel=1e-3)


def test_pair_p_max_and_single_vehicle() -> None:
    """The continuation uses each target's best pair p_max; with one vehicle, p_min."""
    sc = make_scenario(
        vehicles=[vehicle("v1", 0, 0), vehicle("v2", 0, 4), vehicle("v3", 4, 0)],
        capture={"d_star": 2.0, "p_max": 0.6, "p_min": 0.1, "decay": 2.0,
                 "pairs": [{"vehicles": ["v2", "v3"], "p_max": 0.9}]},
    )
    assert pair_p_max(_problem(sc, "lookahead").targets) == pytest.approx([0.9])
    solo = make_scenario(vehicles=[vehicle("v1", 0, 0)],
                         capture={"d_star": 2.0, "p_max": 0.6, "p_min": 0.1, "decay": 2.0})
    assert pair_p_max(_problem(solo, "lookahead").targets) == pytest.approx([0.1])


def test_wait_never_scores_below_straight() -> None:
    """The waiting strategy takes the better of capturing on arrival and waiting for p_max."""
    sc = make_scenario(targets=[target("a", 10, 0), target("b", 0, 15)])
    u = np.random.default_rng(5).uniform(-np.pi, np.pi, size=(200, 2))
    wait = _problem(sc, "wait").objective_batch(u)
    straight = _problem(sc, "consistent").objective_batch(u)
    assert np.all(wait >= straight - 1e-12)
    assert np.any(wait > straight + 1e-6)


def test_wait_known_answer() -> None:
    """Helper 5 from the target, lead 1: waiting 3 s for the helper to reach d* = 2 pays."""
    sc = make_scenario(vehicles=[vehicle("v1", 0, 0), vehicle("v2", 0, 0)],
                       targets=[target("a", 10, 0, size=1e-9)])
    p = build_problem(sc, initial_state(sc),
                      FORMULATIONS["wait"].derive("wait-center", capture_timing="center"), 0.3)
    assert p is not None
    (term,) = p.terms(np.array([0.0, np.pi]))  # lead ends at 10-0, helper at -10 (20 away)
    # lead arrives at T = 10 exactly; helper needs (20 - 2) / 1 = 18 s to reach d*.
    straight = reward(10.0, 50, 30, 0.5, 0.1) * np.exp(-2 * (20 - 2))
    waited = reward(28.0, 50, 30, 0.5, 0.1)
    assert term.value == pytest.approx(max(straight, waited))
    assert term.tau == pytest.approx(28.0)


def test_continuation_exact_limit_and_validation() -> None:
    """Options are validated; `exact` caps the enumerated targets."""
    with pytest.raises(OptionError, match="lookahead_exact"):
        Lookahead(exact=0)
    with pytest.raises(OptionError, match="discount"):
        Lookahead(discount=1.5)
    with pytest.raises(OptionError, match="strategy"):
        Scoring(strategy="hover")  # type: ignore[arg-type]
    with pytest.raises(OptionError, match="lookahead_exact must be in"):
        get_formulation("lookahead:lookahead_exact=9")
    with pytest.raises(OptionError, match="needs the lookahead part"):
        get_formulation("consistent:lookahead_exact=3")
    sc = make_scenario(targets=[target(f"t{k}", 3 * k, 5) for k in range(5)])
    p = _problem(sc, "consistent")
    few = continuation(p.targets, p.positions, p.speeds, p.horizon, p.reach, exact=1)
    many = continuation(p.targets, p.positions, p.speeds, p.horizon, p.reach, exact=4)
    assert np.all(many.values >= few.values - 1e-12)
    assert np.any(many.values > few.values + 1e-9)


def test_overrides_derive_a_validated_formulation() -> None:
    """NAME:key=value derives a formulation; bad keys and values are one-line errors."""
    from crh_opt.crh.formulations import get_formulation

    f = get_formulation("turn-cost:turn_weight=3,action_fraction=0.25")
    assert (f.name, f.scoring.turn_weight, f.horizons.action_fraction) == (
        "turn-cost:turn_weight=3,action_fraction=0.25", 3.0, 0.25)
    assert f.scoring.capture_timing == "boundary"  # the rest of the part is kept
    assert get_formulation("lookahead:lookahead=false").lookahead is None
    assert get_formulation("consistent:lookahead=true").lookahead == Lookahead()
    team = get_formulation("team:team_regroup=0,team_size=3")
    assert team.team is not None and (team.team.regroup, team.team.size) == (0, 3)
    for bad, words in [("paper:nope=1", "bad override"), ("paper:turn_weight=x", "not a valid"),
                       ("paper:turn_weight=-1", "turn_weight must be >= 0"),
                       ("nosuch", "unknown formulation")]:
        with pytest.raises(OptionError, match=words):
            get_formulation(bad)
    sc = make_scenario(controller={"formulation": "wait:capture_timing=center"})
    assert sc.controller.formulation == "wait:capture_timing=center"


def test_in_horizon_visit_forces_the_first_target() -> None:
    """A route through another target's disk captures it first; lookahead-visits scores that."""
    # v2 flies east through target "on_the_way" (p there is ~0: v1 is far) towards "goal".
    sc = make_scenario(
        vehicles=[vehicle("v1", 0, 30), vehicle("v2", 0, 0)],
        targets=[target("on_the_way", 6, 0, size=0.5), target("goal", 40, 0)],
    )
    plain, visits = _problem(sc, "lookahead"), _problem(sc, "lookahead-visits")
    u = np.array([-np.pi / 2, 0.0])
    ends = visits.project(u[None, :])
    assert visits.entered(ends).tolist() == [[True, False]]
    terms = _problem(sc, "consistent").terms(u)
    cont = visits.targets.continuation
    assert cont is not None
    together = np.array([t.tau + t.distance / 1.0 for t in terms])
    first = terms[0].value + cont.at(together)[0]
    assert visits.objective(u) == pytest.approx(first, rel=1e-12)
    assert plain.objective(u) >= visits.objective(u)
    # Headings that miss every disk score the same under both.
    v = np.array([-np.pi / 2, 0.3])
    assert not visits.entered(visits.project(v[None, :])).any()
    assert visits.objective(v) == pytest.approx(plain.objective(v), rel=1e-12)
