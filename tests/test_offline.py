"""The offline whole-mission planner (`policies.offline`): known answers, the timing model
against the simulator, and the policy's contract (refusals, clairvoyance, determinism)."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from helpers.offline import (
    fixed_result,
    fly,
    mission,
    mission_doc,
    plan_of,
    random_mission,
    simulate_offline,
)

from crh_opt import initial_state
from crh_opt.cli import main
from crh_opt.errors import OptionError, ScenarioError
from crh_opt.options import build_options
from crh_opt.sim import run_mission
from crh_opt.workflow.families import FAMILIES
from policies.offline import SPEC, OfflineOptions, check_scenario
from policies.offline.geometry import clear_path, path_length
from policies.offline.kernels import edits as KE
from policies.offline.kernels.timing import APPEAR_EPS, evaluate_delta, nearest_in_two_disks
from policies.offline.plan import Plan, evaluate
from policies.offline.problem import HELPER_MARGIN, build
from policies.offline.search import SearchConfig, search

R_HELP = 2.0 - HELPER_MARGIN  # d* - margin
SIZE = 0.1


def _reward(t: float, r: float = 50.0, d: float = 30.0, a: float = 0.5, b: float = 0.1) -> float:
    return r * (1 - a * t / d) if t <= d else r * (1 - a) * math.exp(-b * (t - d))


# -- known answers ------------------------------------------------------------------------------
@pytest.mark.parametrize(("d1", "d2"), [(10.0, 11.0), (25.0, 7.0), (40.0, 40.5)])
def test_two_vehicles_one_target(d1: float, d2: float) -> None:
    """tau = min over who leads of max((d_lead - s) / V, (d_help - (d* - margin)) / V)."""
    sc = mission([{"position": [-d1, 0.0]}, {"position": [0.0, d2]}], [{"position": [0.0, 0.0]}])
    tau = min(max(d1 - SIZE, d2 - R_HELP), max(d2 - SIZE, d1 - R_HELP))
    problem, res = plan_of(sc, iterations=20)
    assert res.value == pytest.approx(_reward(tau), rel=1e-12)
    result, _ = fly(sc, problem, res)
    assert result.total_reward == pytest.approx(res.value, rel=1e-9)
    (cap,) = result.captures
    assert cap.time == pytest.approx(tau, abs=1e-9)
    assert cap.distance <= R_HELP + 1e-9
    assert cap.probability == 1.0


def test_team_of_three() -> None:
    """b_j = 3: the lead waits for two helpers within d* (the farthest sets tau)."""
    sc = mission([{"position": [-10.0, 0.0]}, {"position": [0.0, 12.0]},
                  {"position": [0.0, -15.0]}], [{"position": [0.0, 0.0]}], team_size=3)
    d = [10.0, 12.0, 15.0]
    tau = min(max([d[lead] - SIZE] + [d[h] - R_HELP for h in range(3) if h != lead])
              for lead in range(3))
    problem, res = plan_of(sc, iterations=20)
    assert res.value == pytest.approx(_reward(tau), rel=1e-12)
    result, _ = fly(sc, problem, res)
    assert result.total_reward == pytest.approx(res.value, rel=1e-9)
    (cap,) = result.captures
    assert len(cap.team) == 3


def test_after_mission_time_is_worth_nothing() -> None:
    """A target no team can reach by T is not planned."""
    sc = mission([{"position": [-50.0, 0.0]}, {"position": [50.0, 0.0]}],
                 [{"position": [0.0, 0.0]}], mission_time=20.0)
    _, res = plan_of(sc, iterations=10)
    assert res.value == 0.0
    assert res.plan.planned().size == 0


def _crossed_pairs() -> object:
    # t1 at (0, 10) between v1 (0, 9) and v2 (0, 11); t2 at (0, -10) between v3 and v4. The
    # fixed teams {v1, v3} and {v2, v4} each have one member ~20 away from either target;
    # re-paired, (v1, v2) and (v3, v4) capture both targets at once.
    return mission([{"position": [0.0, 9.0]}, {"position": [0.0, 11.0]},
                    {"position": [0.0, -9.0]}, {"position": [0.0, -11.0]}],
                   [{"position": [0.0, 10.0], "deadline": 10.0},
                    {"position": [0.0, -10.0], "deadline": 10.0}])


def test_free_re_pairing_beats_fixed_pairs() -> None:
    sc = _crossed_pairs()
    pf, free = plan_of(sc, iterations=60, seed=1)
    px, fixed = plan_of(sc, iterations=60, seed=1, teams=[[0, 2], [1, 3]])
    # free: both leads enter at 0.9 (their disk boundary), the helpers already within d*
    assert free.value == pytest.approx(2 * 50.0 * (1 - 0.5 * 0.9 / 10.0), rel=1e-9)
    assert {tuple(sorted(m)) for _, m in free.plan.captures()} == {(0, 1), (2, 3)}
    for _, members in fixed.plan.captures():
        assert tuple(sorted(members)) in {(0, 2), (1, 3)}
    assert fixed.value < 0.5 * free.value
    result, _ = fly(sc, pf, free)
    assert result.total_reward == pytest.approx(free.value, rel=1e-9)
    # fixed: a far helper flies past the other target's disk and detours around it
    result, fl = fly(sc, px, fixed)
    assert fl.detour > 0.0
    assert result.total_reward == pytest.approx(fl.value, rel=1e-9)
    assert fixed.value * (1 - 1e-3) <= fl.value <= fixed.value


def test_orphan_may_re_pair() -> None:
    """Under fixed teams, a vehicle whose mate has failed captures with anyone."""
    sc = mission([{"position": [0.0, 0.0]}, {"position": [0.0, 1.0], "fails_at": 0.5},
                  {"position": [20.0, 0.0]}, {"position": [20.0, 1.0]}],
                 [{"position": [10.0, 0.0], "deadline": 50.0}], mission_time=100.0)
    _, res = plan_of(sc, iterations=30, teams=[[0, 1], [2, 3]])
    (_, members), = res.plan.captures()
    assert 1 not in members and 0 in members
    assert res.value > 0.0


# -- the timing model against the simulator ---------------------------------------------------
def test_plan_without_waits_equals_simulator() -> None:
    """A pair on a route where the helper is always ready first: no waits, no detours."""
    sc = mission([{"position": [0.0, 0.0]}, {"position": [-1.0, 0.0]}],
                 [{"position": [10.0, 0.0]}, {"position": [10.0, 10.0]},
                  {"position": [0.0, 10.0]}], mission_time=100.0)
    problem = build(sc)
    plan = Plan.from_captures(2, 3, 2, [(0, [0, 1]), (1, [0, 1]), (2, [0, 1])])
    res = fixed_result(problem, plan)
    s = res.schedule
    for p in range(3):  # nobody waits: every capture is at the lead's arrival
        assert s.arr[0, p] == pytest.approx(s.tau[plan.seq[0, p]], abs=1e-12)
        assert s.arr[1, p] <= s.tau[plan.seq[1, p]] + 1e-12
    assert s.tau[0] == pytest.approx(9.9, abs=1e-12)
    result, fl = fly(sc, problem, res)
    assert fl.detour == 0.0
    assert result.total_reward == pytest.approx(res.value, rel=1e-12)
    assert np.allclose(sorted(c.time for c in result.captures), np.sort(s.tau), atol=1e-9)


def test_waiting_plan_equals_simulator() -> None:
    """The lead waits (shuttling) for a helper coming from far away."""
    sc = mission([{"position": [0.0, 0.0]}, {"position": [30.0, 0.0]}],
                 [{"position": [3.0, 0.0]}, {"position": [3.0, 5.0]}], mission_time=100.0)
    problem, res = plan_of(sc, iterations=30)
    s, plan = res.schedule, res.plan
    first = int(plan.seq[0, 0])
    assert s.arr[0, 0] < s.tau[first] - 1.0  # a real wait
    result, _ = fly(sc, problem, res)
    assert result.total_reward == pytest.approx(res.value, rel=1e-9)
    assert {c.target: c.time for c in result.captures} == pytest.approx(
        {sc.target_ids[j]: s.tau[j] for j in plan.planned()}, abs=1e-9)


def test_detour_keeps_clear_of_a_later_target() -> None:
    """A target later in the plan sits on the straight path to an earlier one."""
    sc = mission([{"position": [0.0, 0.0]}, {"position": [0.0, 1.0]}],
                 [{"position": [10.0, 0.0], "deadline": 20.0},
                  {"position": [5.0, 0.0], "reward": 1.0, "deadline": 200.0}])
    problem = build(sc)
    res = fixed_result(problem, Plan.from_captures(2, 2, 2, [(0, [0, 1]), (1, [0, 1])]))
    result, fl = fly(sc, problem, res)
    assert fl.detour > 0.0
    assert [c.target for c in result.captures] == ["t1", "t2"]  # t2 not captured on the way
    assert result.total_reward == pytest.approx(fl.value, rel=1e-9)
    assert fl.value <= res.value and fl.value == pytest.approx(res.value, rel=1e-4)


def test_paths_clear_every_disk() -> None:
    rng = np.random.default_rng(2)
    centers = rng.uniform(0, 20, (30, 2))
    radii = np.full(30, 0.3)
    checked = 0
    for _ in range(100):
        a, b = rng.uniform(0, 20, 2), rng.uniform(0, 20, 2)
        if (np.hypot(*(centers - a).T) < 0.4).any() or (np.hypot(*(centers - b).T) < 0.4).any():
            continue
        pts = clear_path(a, b, centers, radii)
        prev = a
        for p in pts:
            ab = p - prev
            s = np.clip((centers - prev) @ ab / max(ab @ ab, 1e-300), 0, 1)
            assert (np.hypot(*(prev + s[:, None] * ab - centers).T) >= 0.3 - 1e-9).all()
            prev = p
        assert np.allclose(pts[-1], b)
        assert path_length(a, pts) >= np.hypot(*(b - a)) - 1e-12
        checked += 1
    assert checked > 30


def test_helper_point_is_nearest_in_both_disks() -> None:
    rng = np.random.default_rng(5)
    for _ in range(300):
        c1, c2, n = rng.normal(size=2) * 3, rng.normal(size=2) * 3, rng.normal(size=2) * 5
        r1 = rng.uniform(0.5, 3)
        r2 = max(float(np.hypot(*(c2 - c1))) - r1, 0.0) + rng.uniform(0, 3)
        q = np.array(nearest_in_two_disks(c1[0], c1[1], r1, c2[0], c2[1], r2, n[0], n[1]))
        assert np.hypot(*(q - c1)) <= r1 + 1e-9 and np.hypot(*(q - c2)) <= r2 + 1e-9
        a = rng.uniform(0, 2 * np.pi, 200)
        pts = c1 + r1 * np.sqrt(rng.random((200, 1))) * np.stack([np.cos(a), np.sin(a)], axis=1)
        ok = np.hypot(*(pts - c2).T) <= r2
        if ok.any():
            assert np.hypot(*(q - n)) <= np.hypot(*(pts[ok] - n).T).min() + 1e-9


def test_cross_wait_is_a_deadlock() -> None:
    sc = mission([{"position": [0.0, 0.0]}, {"position": [5.0, 0.0]}],
                 [{"position": [2.0, 2.0]}, {"position": [3.0, -2.0]}])
    plan = Plan.empty(2, 2, 2)
    # vehicle 0 visits t1 then t2, vehicle 1 t2 then t1: each capture waits for the other
    plan.seq[0, :2] = [0, 1]
    plan.seq[1, :2] = [1, 0]
    plan.slen[:] = 2
    plan.mem[0] = [0, 1]
    plan.mem[1] = [1, 0]
    plan.nmem[:] = 2
    assert plan.consistent()
    assert evaluate(build(sc), plan).value == -math.inf
    # the same appointments in one order for both are fine
    plan.seq[1, :2] = [0, 1]
    assert evaluate(build(sc), plan).value > 0.0


def test_incremental_equals_full_evaluation() -> None:
    sc = random_mission(6, 14, 3)
    problem, res = plan_of(sc, iterations=20)
    plan = res.plan
    rng = np.random.default_rng(0)
    none = np.empty(0, dtype=np.int64)
    checked = deadlocks = 0
    for _ in range(300):
        s = evaluate(problem, plan)
        q = plan.copy()
        j = int(rng.choice(q.planned()))
        k = int(rng.integers(2))
        i, w = int(q.mem[j, k]), int(rng.integers(6))
        if w in q.mem[j, :2]:
            continue
        pi = KE.position_of(q, i, j)
        KE.delete_at(q, i, pi)
        qq = int(rng.integers(q.slen[w] + 1))
        KE.insert_at(q, w, qq, j)
        q.mem[j, k] = w
        full = evaluate(problem, q).value
        delta = evaluate_delta(problem, q, s, s.value, np.array([i, w]),
                               np.array([pi - 1, qq - 1]), none)
        assert (full == delta == -math.inf) or delta == pytest.approx(full, abs=1e-8)
        deadlocks += full == -math.inf
        checked += 1
        if math.isfinite(full) and rng.random() < 0.5:
            plan = q
    assert checked > 100 and 0 < deadlocks < checked


def test_search_starts_from_the_best_warm_start() -> None:
    """A warm start better than the greedy construction is where the search starts."""
    sc = random_mission(6, 14, 3)
    problem, good = plan_of(sc, iterations=40)
    cfg = SearchConfig(iterations=1, chains=1)
    greedy = search(problem, [], cfg, np.random.default_rng(1)).start_value
    assert good.value > greedy + 1e-6
    warm = search(problem, [good.plan], cfg, np.random.default_rng(1))
    assert warm.start_value >= good.value - 1e-9
    assert warm.value >= warm.start_value - 1e-9


# -- emerging targets and failures (clairvoyant) ------------------------------------------------
def test_target_not_captured_before_it_appears() -> None:
    sc = mission([{"position": [0.0, 0.0]}, {"position": [0.0, 1.0]}],
                 [{"position": [3.0, 0.0], "appears_at": 10.0}], mission_time=50.0)
    problem, res = plan_of(sc, iterations=20)
    assert res.schedule.tau[0] == pytest.approx(10.0 + APPEAR_EPS, abs=1e-9)
    result, _ = fly(sc, problem, res)
    (cap,) = result.captures
    assert cap.time >= 10.0
    assert result.total_reward == pytest.approx(res.value, rel=1e-9)


def test_failed_vehicle_does_nothing() -> None:
    """v1 is nearest but fails at 5: the capture at ~9.9 must be made by v2 and v3."""
    sc = mission([{"position": [0.0, 0.0], "fails_at": 5.0}, {"position": [0.0, 10.0]},
                  {"position": [0.0, -12.0]}], [{"position": [10.0, 0.0]}], mission_time=100.0)
    problem, res = plan_of(sc, iterations=30)
    (_, members), = res.plan.captures()
    assert 0 not in members
    # counting on v1 after its failure is worth nothing (its capture would be at ~9.9)
    assert evaluate(problem, Plan.from_captures(3, 1, 2, [(0, [0, 1])])).value == 0.0
    result, _ = fly(sc, problem, res)
    assert result.total_reward == pytest.approx(res.value, rel=1e-9) and res.value > 0.0
    (cap,) = result.captures
    assert "v1" not in (cap.lead, cap.helper)


# -- the policy: options, refusals, clairvoyance, determinism -------------------------------------
def test_options_from_strings_and_validation() -> None:
    opts = build_options(SPEC.options, {"iterations": "40", "pairing": "fixed",
                                        "clairvoyant": "true", "warm": "off", "t_start": "0.05",
                                        "polish": "cheap", "warm_routing": "fast"},
                         "policy offline")
    assert opts == OfflineOptions(iterations=40, pairing="fixed", clairvoyant=True, warm=False,
                                  t_start=0.05, polish="cheap", warm_routing="fast")
    cfg = opts.search_config()
    assert (cfg.iterations, cfg.t_start, cfg.polish_full) == (40, 0.05, False)
    for bad in ({"pairing": "loose"}, {"iterations": 0}, {"chains": 0}, {"ruin_max": 0},
                {"t_start": 0.0}, {"polish": "some"}, {"warm_routing": "slow"}):
        with pytest.raises(OptionError, match=next(iter(bad))):
            OfflineOptions(**bad)


def _cli(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse errors exit from inside the parser
        code = int(exc.code or 0)
    return code, capsys.readouterr().err


@pytest.mark.parametrize(("target", "policy", "says"), [
    ({"appears_at": 5.0}, "offline", r"emerging targets \(t1\).*offline:clairvoyant=true"),
    ({"motion": {"velocity": [0.1, 0.0]}}, "offline:clairvoyant=true", "moving targets"),
    ({}, "offline:pairing=loose", "pairing must be"),
])
def test_cli_refuses_in_one_line(target: dict[str, object], policy: str, says: str,
                                 tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "m.json"
    path.write_text(json.dumps(mission_doc([{"position": [0.0, 0.0]}, {"position": [0.0, 3.0]}],
                                           [{"position": [6.0, 0.0], **target}])))
    code, err = _cli(["simulate", str(path), "--policy", policy, "--no-progress"], capsys)
    assert code != 0
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err
    assert re.search(says, lines[0]), lines[0]
    # the same mission, static and known from the start, is flown
    path.write_text(json.dumps(mission_doc([{"position": [0.0, 0.0]}, {"position": [0.0, 3.0]}],
                                           [{"position": [6.0, 0.0]}])))
    code, err = _cli(["simulate", str(path), "--policy", "offline:iterations=5,warm=off",
                      "--no-progress"], capsys)
    assert code == 0, err


@pytest.mark.parametrize(("vehicle", "target", "feature"), [
    ({}, {"appears_at": 5.0}, "emerging targets"),
    ({"fails_at": 5.0}, {}, "failures"),
    ({"appears_at": 5.0}, {}, "joining vehicles"),
])
def test_hindsight_is_refused_unless_clairvoyant(vehicle: dict[str, float],
                                                  target: dict[str, float], feature: str) -> None:
    sc = mission([{"position": [0.0, 0.0]}, {"position": [0.0, 3.0], **vehicle}],
                 [{"position": [6.0, 0.0], **target}], mission_time=60.0)
    rng = np.random.default_rng(0)
    with pytest.raises(OptionError, match=f"{feature}.*clairvoyant=true") as err:
        SPEC.factory(sc, SPEC.options(), rng)
    assert "\n" not in str(err.value)
    policy = SPEC.factory(sc, OfflineOptions(clairvoyant=True, warm=False, iterations=10), rng)
    result = run_mission(sc, policy)
    assert result.steps[0].objective is not None
    assert policy.planned is not None and policy.planned.info["clairvoyant"] is True
    assert feature in policy.planned.info["hindsight"]


def test_clairvoyant_refuses_only_moving_targets() -> None:
    """Every registered family the simulator flies with static targets is accepted."""
    accepted = 0
    for name, family in FAMILIES.items():
        sc = family.generate(0)
        if any(t.motion is not None for t in sc.targets):
            with pytest.raises(ScenarioError, match="moving targets"):
                check_scenario(sc, OfflineOptions(clairvoyant=True))
            continue
        check_scenario(sc, OfflineOptions(clairvoyant=True))
        accepted += 1
        if "emerging" in name or "failures" in name or "joining" in name:
            with pytest.raises(OptionError, match="clairvoyant=true"):
                check_scenario(sc, OfflineOptions())
    assert accepted > 5


def test_clairvoyant_plan_flies_as_planned() -> None:
    """Emerging targets, failures and joining vehicles at once: the simulator agrees."""
    sc = mission([{"position": [0.0, 0.0]}, {"position": [0.0, 2.0], "fails_at": 30.0},
                  {"position": [5.0, 5.0], "appears_at": 8.0}, {"position": [10.0, 0.0]}],
                 [{"position": [6.0, 0.0]}, {"position": [3.0, 8.0], "appears_at": 12.0},
                  {"position": [12.0, 6.0]}, {"position": [-4.0, 6.0], "appears_at": 20.0}],
                 mission_time=120.0)
    policy = SPEC.factory(sc, OfflineOptions(clairvoyant=True, warm=False, iterations=40),
                          np.random.default_rng(1))
    result = run_mission(sc, policy)
    assert policy.planned is not None
    info = policy.planned.info
    assert set(info["hindsight"]) == {"emerging targets", "failures", "joining vehicles"}
    assert result.total_reward == pytest.approx(info["flown"], rel=1e-9)
    assert len(result.captures) == len(info["plan"]) >= 3


def test_fixed_pairing_keeps_the_initial_pairs() -> None:
    sc = random_mission(4, 8, 6)
    policy = SPEC.factory(sc, OfflineOptions(pairing="fixed", iterations=30),
                          np.random.default_rng(2))
    result = run_mission(sc, policy)
    assert policy.planned is not None
    teams = [set(t) for t in policy.planned.info["teams"]]
    assert sorted(len(t) for t in teams) == [2, 2]
    assert result.captures
    for cap in result.captures:
        assert any({cap.lead, cap.helper} <= t for t in teams), (cap, teams)
    assert result.total_reward == pytest.approx(policy.planned.info["flown"], rel=1e-9)


def test_fixed_start_is_never_worse_on_paper() -> None:
    """``fixed_start``: the free search starts also from a fixed plan searched first."""
    sc = _crossed_pairs()
    opts = OfflineOptions(iterations=20, chains=1, warm=False, fixed_start=True)
    policy = SPEC.factory(sc, opts, np.random.default_rng(0))
    first = policy.decide(initial_state(sc))
    assert policy.planned is not None
    info = policy.planned.info
    fixed = info["fixed"]
    assert info["planner"] >= fixed["planner"] - 1e-9
    assert info["start"] >= fixed["planner"] - 1e-9  # the fixed plan was a start
    assert first.stats.evaluations == policy.planned.result.evaluations + fixed["evaluations"]
    assert fixed["teams"] is not None and info["teams"] is None


def test_moving_targets_are_refused() -> None:
    sc = mission([{"position": [0.0, 0.0]}, {"position": [0.0, 3.0]}],
                 [{"position": [6.0, 0.0], "motion": {"velocity": [0.1, 0.0]}}])
    with pytest.raises(ScenarioError, match="moving targets"):
        SPEC.factory(sc, OfflineOptions(clairvoyant=True), np.random.default_rng(0))


def test_first_decision_reports_the_plan() -> None:
    """The objective is the planner's value; info compares the flown one; static: causal."""
    sc = random_mission(3, 5, 1)
    policy = SPEC.factory(sc, OfflineOptions(iterations=20, warm=False), np.random.default_rng(0))
    first = policy.decide(initial_state(sc))
    assert policy.planned is not None
    info, value = first.stats.info, policy.planned.result.value
    assert first.stats.objective == value and first.stats.solver == "offline"
    assert first.stats.evaluations == policy.planned.result.evaluations > 0
    assert info["clairvoyant"] is False and info["planner"] == value
    assert info["flown_minus_planner"] == pytest.approx(info["flown"] - value)
    assert len(info["plan"]) == policy.planned.result.plan.planned().size
    later = policy.decide(initial_state(sc))
    assert later.stats.objective is None and later.stats.info == {"clairvoyant": False}


def test_same_seed_same_bytes_and_better_than_warm_starts() -> None:
    """Warm starts (team, routing) and search: one seed, byte-identical missions."""
    sc = random_mission(4, 6, 4)
    runs = [simulate_offline(sc, seed=3, iterations=40, chains=2) for _ in range(2)]
    assert runs[0].to_json(timing=False) == runs[1].to_json(timing=False)
    assert runs[0].policy == "offline" and runs[0].steps[0].objective is not None
    policy = SPEC.factory(sc, OfflineOptions(iterations=40), np.random.default_rng(3))
    result = run_mission(sc, policy)
    assert policy.planned is not None
    info = policy.planned.info
    assert set(info["warm"]) == {"team", "routing", "routing-search"}
    assert info["planner"] >= max(w["planned"] for w in info["warm"].values()) - 1e-9
    assert result.total_reward == pytest.approx(info["flown"], rel=1e-9)
