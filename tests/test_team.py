"""The team formulation (rollout over a warm-started team plan) and the rollout solver."""

from __future__ import annotations

import math

import numpy as np
import pytest

import crh_opt
from crh_opt.api import initial_state
from crh_opt.cli import main
from crh_opt.crh.controller import CRHController
from crh_opt.crh.formulations import get_formulation
from crh_opt.crh.problem import build_problem
from crh_opt.crh.solving import make_solver
from crh_opt.errors import OptionError
from crh_opt.model import parse
from crh_opt.model.reward import reward
from crh_opt.sim.simulator import run_mission
from crh_opt.workflow.families import get_family

TEAM = get_formulation("team")


def _doc(vehicles: list[tuple[float, float]], targets: list[tuple[float, float]],
         deadline: float = 100.0) -> dict:
    return {
        "format": "crh-scenario/1", "name": "team-test", "mission_time": 200.0,
        "vehicles": [{"id": f"v{i}", "position": list(p), "speed": 1.0}
                     for i, p in enumerate(vehicles)],
        "targets": [{"id": f"t{j}", "position": list(p), "reward": 50.0, "deadline": deadline,
                     "alpha": 0.5, "beta": 0.1, "size": 0.1} for j, p in enumerate(targets)],
    }


def test_known_answer_one_target_two_vehicles() -> None:
    """Two vehicles 1 apart, one target 10 away: the pair flies in together, the helper is
    within d* at the lead's entry, so p = 1 and the reward is R at the entry time 9.9."""
    sc = parse(_doc([(0.0, 0.0), (0.0, 1.0)], [(10.0, 0.0)]))
    r = crh_opt.simulate(sc, formulation="team")
    (cap,) = r.captures
    assert cap.probability == 1.0
    assert cap.time == pytest.approx(9.9, abs=1e-6)
    assert r.total_reward == pytest.approx(float(reward(9.9, 50.0, 100.0, 0.5, 0.1)), rel=1e-9)


def test_early_lead_waits_for_its_helper() -> None:
    """A lead 2 from the target and a helper 12 away: flying straight in would capture alone
    (p ~ e^-16); the rollout holds the lead off until the helper is near and captures with
    p = 1 later, which is worth far more."""
    sc = parse(_doc([(8.0, 0.0), (-2.0, 0.0)], [(10.0, 0.0)]))
    r = crh_opt.simulate(sc, formulation="team")
    (cap,) = r.captures
    assert cap.probability == pytest.approx(1.0)
    assert cap.time > 8.0  # the helper needs about 10 - 2 (d*) = 8 time units to come within d*


def test_base_plan_scores_its_own_value_when_nobody_arrives() -> None:
    """Sequential consistency through the whole stack: at the start of team-scale missions
    (no vehicle within one step of a disk) the rollout objective of the plan's headings equals
    the plan's value, and the solver's answer is never below it."""
    checked = 0
    for fam, seed in (("m4n16", 0), ("m4n16", 1), ("m10n50", 0)):
        sc = get_family(fam).generate(seed)
        problem = build_problem(sc, initial_state(sc), TEAM, 0.3)
        assert problem is not None and problem.team is not None
        d = np.hypot(*(problem.positions[:, None, :]
                       - problem.targets.positions[None, :, :]).transpose(2, 0, 1))
        if (d - problem.targets.size).min() <= problem.speeds.max() * problem.team.step:
            continue
        base = problem.team.plan_headings(problem.toward_targets())
        assert problem.objective(base) == pytest.approx(problem.team.plan.value, rel=1e-9)
        result = make_solver("rollout").solve(problem)
        assert result.objective >= problem.team.plan.value * (1 - 1e-12)
        assert result.info["base_objective"] == pytest.approx(problem.team.plan.value, rel=1e-9)
        checked += 1
    assert checked >= 2


def test_teams_are_kept_while_nobody_fails() -> None:
    """From step to step, while nobody fails, the teams stay the same."""
    sc = get_family("m4n16").generate(3)
    ctl = CRHController(sc, make_solver("rollout"), TEAM)
    seen = []

    class Spy:
        name = "crh"

        def decide(self, state):
            d = ctl.decide(state)
            problem = ctl.problem
            if d.status != "idle" and problem is not None and problem.team is not None:
                teams = problem.team.plan.teams
                vi = problem.vehicle_index
                seen.append(sorted(tuple(sorted(int(vi[x]) for x in row if x >= 0))
                                   for row in teams))
            return d

    run_mission(sc, Spy())
    assert len(seen) > 5 and all(t == seen[0] for t in seen)


def test_failures_regroup_the_survivors() -> None:
    """After a failure the team of the failed vehicle is dissolved and its partner joins
    another team, so captures after the failure still get a helper nearby."""
    sc = get_family("m4n16-failures").generate(0)
    r = crh_opt.simulate(sc, formulation="team")
    (fail_time,) = r.failures.values()
    late = [c for c in r.captures if c.time > fail_time]
    assert late and all(c.helper is not None for c in late)
    assert sum(c.probability > 0.99 for c in late) >= 0.8 * len(late)


@pytest.mark.parametrize("family", [
    "m4n16-emerging-failures",
    pytest.param("m10n50-emerging-failures", marks=pytest.mark.slow)])
def test_same_seed_same_result_at_team_scale(family: str) -> None:
    """Two runs of a whole mission with emerging targets and failures give byte-identical
    results (no timing): at 4 vehicles, 16 targets, and at 10 x 50 in the slow run."""
    sc = get_family(family).generate(2)
    a = crh_opt.simulate(sc, formulation="team", seed=5).to_json(timing=False)
    b = crh_opt.simulate(sc, formulation="team", seed=5).to_json(timing=False)
    assert a == b


def test_solvers_that_do_not_fit_are_refused_up_front(capsys: pytest.CaptureFixture[str]
                                                      ) -> None:
    """IPOPT cannot optimise the team objective and the rollout solver only serves the team
    formulation: both pairings are refused in one line before any work."""
    sc = get_family("m4n16").generate(0)
    with pytest.raises(OptionError, match="solver ipopt does not support formulation 'team'"):
        crh_opt.simulate(sc, solver="ipopt", formulation="team")
    with pytest.raises(OptionError, match=r"solvers that do: .*rollout"):
        crh_opt.simulate(sc, solver="ipopt", formulation="team")
    with pytest.raises(OptionError, match="solver rollout does not support"):
        crh_opt.plan(sc, solver="rollout", formulation="paper")
    with pytest.raises(OptionError, match="solver ipopt does not support formulation 'wait'"):
        crh_opt.simulate(sc, solver="ipopt", formulation="wait")
    assert main(["simulate", "scenarios/paper_fig4.json", "--formulation", "team",
                 "--solver", "ipopt"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "does not support" in err


def test_the_default_solver_follows_the_formulation() -> None:
    """With no solver named, the team formulation runs the rollout solver and the others the
    grid; the result names the solver that ran."""
    sc = get_family("m2n4").generate(0)
    assert crh_opt.simulate(sc, formulation="team").solver["name"] == "rollout"
    assert crh_opt.simulate(sc, formulation="paper").solver["name"] == "grid"


def test_grid_solves_the_team_objective_at_two_vehicles() -> None:
    """The grid scores the team objective through the problem (no kernel models it): at
    M = 2 its best cell is at least the rollout's answer minus the grid's resolution loss,
    and both are at least the plan's value when nobody arrives in the step."""
    sc = get_family("m2n8").generate(1)
    problem = build_problem(sc, initial_state(sc), TEAM, 0.3)
    assert problem is not None and problem.team is not None
    g = make_solver("grid", {"resolution": 180}).solve(problem)
    r = make_solver("rollout").solve(problem)
    assert g.ok and r.ok and math.isfinite(g.objective)
    assert g.objective >= r.objective - 0.01 * abs(r.objective)


def test_the_next_step_starts_from_the_previous_plan() -> None:
    """With no search (construction only), the next step's routes are the previous step's
    routes carried over, not a fresh construction: reversing every route of the previous plan
    shows up reversed in the next one."""
    import dataclasses

    from crh_opt.team.config import TeamConfig
    from crh_opt.team.context import team_context
    from crh_opt.team.plan import TeamPlan

    sc = get_family("m4n16").generate(0)
    form = TEAM.derive("team-construction", team_passes=0, team_restarts=0, team_cold_restarts=0)
    first = build_problem(sc, initial_state(sc), form, 0.3)
    assert first is not None and first.team is not None
    plan = first.team.plan
    flipped = np.full_like(plan.routes, -1)
    for k in range(plan.routes.shape[0]):
        r = plan.route(k)
        flipped[k, : r.size] = r[::-1]
    previous = dataclasses.replace(first.team, plan=TeamPlan(
        teams=plan.teams, routes=flipped, value=plan.value, evaluations=0))
    config = TeamConfig(size=2, step=1.0, passes=0, restarts=0, cold_restarts=0, regroup=0)
    again = team_context(first.team.arrays, first.vehicle_index, first.target_index, config,
                         previous=previous)
    fresh = team_context(first.team.arrays, first.vehicle_index, first.target_index, config)
    kept = [tuple(again.plan.route(k)) for k in range(again.plan.routes.shape[0])]
    assert kept == [tuple(flipped[k][flipped[k] >= 0]) for k in range(flipped.shape[0])]
    assert kept != [tuple(fresh.plan.route(k)) for k in range(fresh.plan.routes.shape[0])]
