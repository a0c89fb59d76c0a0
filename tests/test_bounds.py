"""The step-model bounds (``bounds``): exactness, validity, and the derivations, tried to break.

Every check compares against something computed independently here: a plain-Python replay of
the step model written from the issue's definition (not `bounds.model`), and brute-force
enumeration of every sequence for small N.
"""

from __future__ import annotations

import itertools
import json
import math
from typing import Any

import numpy as np
import pytest
from conftest import make_scenario, target, vehicle
from helpers.bounds import plain_key

from bounds import kernels as K
from bounds.exhaustive import sequence_count
from bounds.model import step_model
from bounds.options import ExhaustiveOptions
from bounds.result import FORMAT
from crh_opt.errors import OptionError, ScenarioError
from crh_opt.model import Scenario, parse
from crh_opt.workflow.bounding import compute_all, compute_bound

TOL = 1e-9
FAST = {"feasible_time": 0.02}


@pytest.fixture(scope="module", autouse=True)
def _compiled() -> None:
    """Compile (or load) the kernels once, outside every test's own work."""
    K.warm_up()


# -- instances and an independent model ------------------------------------------------------


def random_doc(rng: np.random.Generator, n: int, m: int = 2, area: float = 20.0,
               rich: bool = True) -> dict[str, Any]:
    """A random scenario document: uniform points, Table-I-like rewards; ``rich`` adds
    heterogeneous speeds, per-target and per-pair capture overrides and p_min > 0."""
    vehicles = []
    together = rich and rng.random() < 0.25
    base = rng.uniform(0, area, 2)
    for i in range(m):
        p = base + rng.normal(0, 0.5, 2) if together else rng.uniform(0, area, 2)
        speed = float(rng.uniform(0.6, 1.6)) if rich and rng.random() < 0.5 else 1.0
        vehicles.append({"id": f"v{i}", "position": [float(p[0]), float(p[1])], "speed": speed})
    targets = []
    for j in range(n):
        t: dict[str, Any] = {
            "id": f"t{j}", "position": [float(x) for x in rng.uniform(0, area, 2)],
            "reward": float(rng.uniform(20, 60)), "deadline": float(rng.uniform(5, 60)),
            "alpha": float(rng.uniform(0.2, 1.0)), "beta": float(rng.uniform(0.02, 0.5)),
            "size": 0.1,
        }
        if rich and rng.random() < 0.3:
            t["capture"] = {"d_star": float(rng.uniform(0.2, 6.0))}
        targets.append(t)
    capture: dict[str, Any] = {"d_star": float(rng.uniform(0.5, 4.0)), "p_max": 1.0,
                               "p_min": 0.0, "decay": 2.0}
    if rich and rng.random() < 0.3:
        capture["p_min"] = float(rng.uniform(0.0, 0.5))
        capture["p_max"] = float(rng.uniform(capture["p_min"], 1.0))
    if rich and m >= 2 and rng.random() < 0.3:
        capture["pairs"] = [{"vehicles": ["v0", "v1"], "p_max": float(rng.uniform(0.5, 1.0)),
                             "d_star": float(rng.uniform(0.5, 5.0))}]
    return {"format": "crh-scenario/1", "name": "random", "mission_time": 120.0,
            "vehicles": vehicles, "targets": targets, "capture": capture}


def instances(seed: int, count: int, sizes: tuple[int, ...], vehicles: tuple[int, ...] = (2,),
              rich: bool = True) -> list[Scenario]:
    """``count`` seeded random scenarios cycling through the given sizes."""
    rng = np.random.default_rng(seed)
    return [parse(random_doc(rng, sizes[k % len(sizes)], vehicles[k % len(vehicles)],
                             rich=rich)) for k in range(count)]


Spec = tuple[int, int, tuple[int, ...], tuple[int, ...]]


def scale(fast: list[Spec], full: list[Spec]) -> Any:
    """Parametrize a randomised check over ``fast`` instance sets (the default run) and the
    larger ``full`` ones (``-m slow``); each spec is `instances`' (seed, count, sizes, vehicles).
    The seeds differ, so the slow run adds instances rather than repeating the fast ones."""
    return pytest.mark.parametrize("specs", [
        pytest.param(fast, id=f"{sum(c for _, c, _, _ in fast)}-instances"),
        pytest.param(full, id=f"{sum(c for _, c, _, _ in full)}-instances",
                     marks=pytest.mark.slow)])


def instance_sets(specs: list[Spec]) -> list[Scenario]:
    """The scenarios of every spec, in order."""
    return [sc for spec in specs for sc in instances(*spec)]


def reward_of(tg: Any, t: float) -> float:
    """Equation (2), written out."""
    if t <= tg.deadline:
        return tg.reward * (1.0 - tg.alpha * t / tg.deadline)
    return tg.reward * (1.0 - tg.alpha) * math.exp(-tg.beta * (t - tg.deadline))


def replay(sc: Scenario, seq: list[tuple[int, int, int]], start: float = 0.0,
           positions: Any = None) -> tuple[float, float]:
    """The issue's step model, step by step: total reward and last visit time.

    ``seq`` rows are scenario indices (target, lead, helper); the vehicles start at
    ``positions`` (default their initial positions) at time ``start``.
    """
    pos = [list(map(float, p)) for p in (positions if positions is not None
                                         else [v.position for v in sc.vehicles])]
    speeds = [v.speed for v in sc.vehicles]
    cap = sc.capture_table
    t, total = start, 0.0
    for j, a, b in seq:
        y = sc.targets[j].position
        flight = math.dist(pos[a], y) / speeds[a]
        tau = t + flight
        db = math.dist(pos[b], y)
        travel = speeds[b] * flight
        if db > travel:
            h = db - travel
            pos[b] = [pos[b][k] + (y[k] - pos[b][k]) * travel / db for k in range(2)]
        else:
            h = 0.0
            pos[b] = list(y)
        pos[a] = list(y)
        p = cap.p_max[j, a, b] if h < cap.d_star[j, a, b] else cap.p_min[j, a, b]
        total += reward_of(sc.targets[j], tau) * p
        t = tau
    return total, t


def enumerate_all(sc: Scenario, targets: Any = None, start: float = 0.0,
                  positions: Any = None) -> tuple[float, float]:
    """Brute force over every order of ``targets`` (default all) and every (lead, helper)
    choice: (best value, min time)."""
    m = len(sc.vehicles)
    targets = list(range(len(sc.targets))) if targets is None else list(targets)
    pairs = [(a, b) for a in range(m) for b in range(m) if a != b]
    best, fastest = -math.inf, math.inf
    for order in itertools.permutations(targets):
        for choice in itertools.product(pairs, repeat=len(targets)):
            seq = [(j, a, b) for j, (a, b) in zip(order, choice, strict=True)]
            value, end = replay(sc, seq, start, positions)
            best = max(best, value)
            fastest = min(fastest, end)
    return best, fastest


def scenario_sequence(sc: Scenario, result: Any) -> list[tuple[int, int, int]]:
    """A result's sequence as scenario indices."""
    ti = {tid: k for k, tid in enumerate(sc.target_ids)}
    vi = {vid: k for k, vid in enumerate(sc.vehicle_ids)}
    return [(ti[d["target"]], vi[d["lead"]], vi[d["helper"]])
            for d in (v.to_dict(result.model) for v in result.sequence)]


# -- exactness of the exhaustive search ------------------------------------------------------


@pytest.mark.parametrize(("seed", "sizes", "vehicles", "count"), [
    (101, (1, 2, 3, 4), (2,), 40),
    (102, (5,), (2,), 8),
    (103, (1, 2, 3), (3,), 18),
    (104, (2,), (4,), 6),
])
def test_exhaustive_matches_brute_force(seed: int, sizes: tuple[int, ...],
                                        vehicles: tuple[int, ...], count: int) -> None:
    """The search's optimum and minimum completion time equal brute-force enumeration of every
    sequence (every order, every ordered (lead, helper) pair), scored by the replay above."""
    for sc in instances(seed, count, sizes, vehicles):
        res = compute_bound(sc, "exhaustive", FAST)
        best, fastest = enumerate_all(sc)
        assert res.ok, res.status
        assert res.bound == pytest.approx(best, rel=TOL, abs=TOL)
        assert res.min_completion_time == pytest.approx(fastest, rel=TOL, abs=TOL)


def test_exhaustive_from_a_mid_mission_state() -> None:
    """From a later start time, given positions and a subset of targets (what a planning policy
    asks at an event), the search still equals brute force from that state."""
    rng = np.random.default_rng(105)
    for sc in instances(106, 24, (3, 4, 5), (2, 2, 3)):
        n = len(sc.targets)
        keep = sorted(rng.choice(n, size=int(rng.integers(1, min(n, 4) + 1)), replace=False))
        start = float(rng.uniform(0, 40))
        positions = rng.uniform(0, 20, (len(sc.vehicles), 2))
        model = step_model(sc, time=start, positions=positions, targets=np.array(keep))
        res = compute_bound(model, "exhaustive", FAST)
        best, fastest = enumerate_all(sc, keep, start, positions)
        assert res.bound == pytest.approx(best, rel=TOL, abs=TOL)
        assert res.min_completion_time == pytest.approx(fastest, rel=TOL, abs=TOL)
        assert compute_bound(model, "assignment", FAST).bound >= best - TOL * (1 + best)


@scale([(9, 20, (2, 3, 4, 5, 6), (2,)), (10, 8, (2, 3, 4), (3,))],
       [(7, 120, (2, 3, 4, 5, 6), (2,)), (8, 40, (2, 3, 4), (3,))])
def test_pruned_equals_plain_enumeration(specs: list[Spec]) -> None:
    """Branch and bound never changes either result: instances with N <= 6 (M = 2, 3; 28, or
    160 in the slow run) against the kernel's plain enumeration (``prune=False``), which
    scores every sequence."""
    for sc in instance_sets(specs):
        pruned = compute_bound(sc, "exhaustive", FAST)
        plain = compute_bound(sc, "exhaustive", {**FAST, "prune": False})
        n, m = len(sc.targets), len(sc.vehicles)
        assert plain.evaluations == 2 * sequence_count(n, m)   # both searches, every sequence
        assert pruned.bound == pytest.approx(plain.bound, rel=TOL, abs=TOL)
        assert pruned.min_completion_time == pytest.approx(plain.min_completion_time, rel=TOL,
                                                           abs=TOL)


def test_best_sequence_replays_to_reported_values() -> None:
    """The reported sequence, replayed independently, gives ``bound`` and
    ``completion_time_of_best``, and its per-visit rows add up; it visits every target once."""
    for sc in instances(11, 60, (1, 3, 5, 7, 8), (2, 2, 3)):
        res = compute_bound(sc, "exhaustive", FAST)
        seq = scenario_sequence(sc, res)
        assert sorted(j for j, _, _ in seq) == list(range(len(sc.targets)))
        assert all(a != b for _, a, b in seq)
        value, end = replay(sc, seq)
        assert value == pytest.approx(res.bound, rel=TOL, abs=TOL)
        assert end == pytest.approx(res.completion_time_of_best, rel=TOL, abs=TOL)
        assert math.fsum(v.reward for v in res.sequence) == pytest.approx(res.bound, rel=TOL)
        assert res.completion_time_of_best >= res.min_completion_time - TOL


def test_known_answer_one_target() -> None:
    """2 vehicles, 1 target, by hand: v1 leads (tau = 10, helper at sqrt(116) - 10 < 2, p = 1),
    R(10) = 50 (1 - 0.5 * 10 / 30) = 41.666...; v2 leading would arrive at sqrt(116)."""
    sc = make_scenario()
    res = compute_bound(sc, "exhaustive")
    assert res.bound == pytest.approx(50.0 * (1 - 0.5 * 10 / 30), abs=1e-12)
    (visit,) = res.sequence
    d = visit.to_dict(res.model)
    assert (d["target"], d["lead"], d["helper"]) == ("t1", "v1", "v2")
    assert visit.time == pytest.approx(10.0, abs=1e-12)
    assert visit.helper_distance == pytest.approx(math.sqrt(116) - 10, abs=1e-12)
    assert res.min_completion_time == pytest.approx(10.0, abs=1e-12)


def known_two_target() -> Scenario:
    """v1 at (0,0), v2 at (6,0); t1 at (3,0) (R 30, D 10), t2 at (3,4) (R 20, D 20)."""
    return make_scenario(
        vehicles=[vehicle("v1", 0, 0), vehicle("v2", 6, 0)],
        targets=[target("t1", 3, 0, reward=30.0, deadline=10.0),
                 target("t2", 3, 4, reward=20.0, deadline=20.0)],
    )


def test_known_answer_two_targets() -> None:
    """By hand: t1 first (tau 3, both vehicles meet on t1, 30 * 0.85 = 25.5), then t2 (tau 7,
    20 * 0.825 = 16.5): 42; t2 first gives 17.5 + 16.5 = 34. The time lower bound is the
    minimum, 7 (t1 first: both vehicles on t1 at 3, then 4 to t2; t2 first: 5 + 4 = 9), which
    its search proves (`bounds.timebound`); the assignment puts t1 at T_1 = 3 and t2 at T_2 = 5
    (E_t2 = 5): 25.5 + 17.5 = 43, and the LP's one useful row (one visit before 5) agrees."""
    sc = known_two_target()
    ex, asg, lp, *_ = compute_all(sc)
    assert ex.bound == pytest.approx(42.0, abs=1e-12)
    assert [v.to_dict(ex.model)["target"] for v in ex.sequence] == ["t1", "t2"]
    assert ex.completion_time_of_best == pytest.approx(7.0, abs=1e-12)
    assert ex.min_completion_time == pytest.approx(7.0, abs=1e-12)
    assert ex.time_lower_bound == pytest.approx(7.0, abs=1e-12)
    assert asg.bound == pytest.approx(43.0, abs=1e-9)
    assert asg.info["position_times"] == pytest.approx([3.0, 5.0])
    assert lp.bound == pytest.approx(43.0, abs=1e-6)


# -- validity of the relaxations and the time bound ------------------------------------------


@scale([(24, 32, (1, 2, 3, 4, 5, 6, 7, 8), (2,)), (25, 12, (2, 3, 4, 5), (3,)),
        (26, 6, (2, 3, 4), (4,))],
       [(21, 180, (1, 2, 3, 4, 5, 6, 7, 8), (2,)), (22, 80, (2, 3, 4, 5), (3,)),
        (23, 40, (2, 3, 4), (4,))])
def test_relaxations_bound_the_exhaustive_optimum(specs: list[Spec]) -> None:
    """On seeded instances (N <= 8, M = 2..4, rich capture parameters; 50, or 300 in the slow
    run): assignment and lp are >= the exhaustive optimum, lp <= assignment (it only adds
    rows), the time lower bound <= min_completion_time, and every feasible value <= the
    optimum."""
    tighter = 0
    for sc in instance_sets(specs):
        # The route bound is tried against the exact optimum in test_route_bound.
        shared: dict[str, Any] = {}
        ex, asg, lp = (compute_bound(sc, name, FAST, shared)
                       for name in ("exhaustive", "assignment", "lp"))
        assert ex.ok and asg.ok and lp.ok, (ex.status, asg.status, lp.status)
        opt = ex.bound
        assert asg.bound >= opt - TOL * (1 + opt)
        assert lp.bound >= opt - TOL * (1 + opt)
        assert lp.bound <= asg.bound + 1e-7 * (1 + asg.bound)
        assert asg.time_lower_bound <= ex.min_completion_time + TOL
        assert asg.feasible_value <= opt + TOL * (1 + opt)
        tighter += lp.bound < asg.bound - 1e-6 * (1 + asg.bound)
    assert tighter > 0  # the pair rows do bind on some instances


@scale([(33, 10, (3, 6, 9, 12, 20), (2,)), (34, 2, (40,), (3,))],
       [(31, 50, (3, 6, 9, 12, 20), (2,)), (32, 10, (40,), (3,))])
def test_lp_without_pairs_equals_assignment(specs: list[Spec]) -> None:
    """Cross-check: without pair rows the LP is totally unimodular and equals the assignment
    bound (module docstring of bounds.lp), on instances up to N = 40 (12, or 60 in the slow
    run)."""
    for sc in instance_sets(specs):
        model = step_model(sc)
        shared: dict[str, Any] = {}
        asg = compute_bound(model, "assignment", FAST, shared)
        lp = compute_bound(model, "lp", {**FAST, "pairs": False}, shared)
        assert lp.bound == pytest.approx(asg.bound, rel=1e-7)
        assert lp.info["primal"] == pytest.approx(lp.bound, rel=1e-7)


def test_lp_is_tighter_when_two_valuable_targets_need_one_vehicle() -> None:
    """v2 is far away; t1 and t2 lie on opposite sides of v1, so one vehicle must fly to both
    (pair time 15) while the cheap pair t3, t4 lets the position times stay small: the pair row
    cuts the assignment's plan of visiting t1 and t2 both by t = 5."""
    sc = make_scenario(
        vehicles=[vehicle("v1", 0, 0), vehicle("v2", 100, 0)],
        targets=[target("t1", 5, 0, reward=60.0, deadline=8.0),
                 target("t2", -5, 0, reward=60.0, deadline=8.0),
                 target("t3", 0, 3, reward=5.0, deadline=50.0),
                 target("t4", 0, 3.5, reward=5.0, deadline=50.0)],
        capture={"d_star": 200.0, "p_max": 1.0, "p_min": 0.0, "decay": 2.0},
    )
    ex, asg, lp, *_ = compute_all(sc)
    assert ex.bound <= lp.bound + TOL
    assert lp.bound < asg.bound - 1.0


@scale([(44, 20, (3, 4, 5, 6), (2,)), (45, 8, (3, 4, 5), (3,))],
       [(42, 120, (3, 4, 5, 6), (2,)), (43, 40, (3, 4, 5), (3,))])
def test_node_bounds_hold_from_mid_sequence_states(specs: list[Spec]) -> None:
    """The kernels' node bounds, evaluated at states reached after a random prefix (helpers
    stopped part-way), bound every completion: reward ceiling >= best completion value, time
    bound <= fastest completion (enumerating every completion of the remaining targets;
    28 instances, or 160 in the slow run)."""
    rng = np.random.default_rng(specs[0][0] - 1)
    for sc in instance_sets(specs):
        model = step_model(sc)
        arr = model.kernel_arrays()
        pairs = arr.pairs
        n = model.num_targets
        k = int(rng.integers(0, n - 1))
        order = rng.permutation(n)
        prefix = [(int(j), *map(int, pairs[rng.integers(len(pairs))])) for j in order[:k]]
        pos = np.array(model.vehicle_positions)
        t = 0.0
        for j, a, b in prefix:
            v, pos = model.visit(pos, t, j, a, b)
            t = v.time
        done = np.zeros(n, dtype=bool)
        done[[j for j, _, _ in prefix]] = True
        rest = np.flatnonzero(~done)
        sub = arr.restricted(pos, t, rest)
        # Plain enumeration of every completion from the state (checked against brute force in
        # test_exhaustive_matches_brute_force).
        best = plain_key(sub, K.REWARD)
        fastest = -plain_key(sub, K.COMPLETION)
        scratch = K.make_scratch(arr)
        for use in (0, 2):
            ub = K.remaining_bound(pos, t, done, arr, use, scratch)
            assert ub >= best - TOL * (1 + best)
        lb = K.remaining_time(pos, t, done, arr, scratch)
        assert lb <= fastest + TOL


def test_feasible_sequences_replay_to_their_value() -> None:
    """The heuristic's sequence (used as incumbent and as the tightness reference) visits every
    target once and replays to its reported value, also at N = 60."""
    from bounds.feasible import feasible_sequence

    for sc in instances(51, 12, (1, 4, 9, 20, 60), (2, 3)):
        f = feasible_sequence(step_model(sc), 0.05)
        seq = [(v.target, v.lead, v.helper) for v in f.visits]
        assert sorted(j for j, _, _ in seq) == list(range(len(sc.targets)))
        value, end = replay(sc, seq)
        assert value == pytest.approx(f.value, rel=TOL, abs=TOL)
        assert end == pytest.approx(f.completion_time, rel=TOL)


# -- results, statuses and bad input ---------------------------------------------------------


def test_result_json_contract() -> None:
    """to_dict() is crh-bound/1 JSON with the documented fields, strict JSON (no NaN)."""
    sc = known_two_target()
    for res in compute_all(sc):
        doc = res.to_dict()
        text = json.dumps(doc, allow_nan=False)
        assert json.loads(text)["format"] == FORMAT
        for key in ("method", "bound", "completion_time_of_best", "min_completion_time",
                    "sequence", "elapsed_s", "status", "evaluations", "time_lower_bound",
                    "feasible_value", "excluded_targets"):
            assert key in doc
        assert doc["method"] == res.method and doc["status"] == "ok"
        assert res.to_dict(timing=False)["elapsed_s"] is None
    row = compute_bound(sc, "exhaustive").to_dict()["sequence"][0]
    assert set(row) >= {"target", "lead", "helper", "time", "reward"}


def test_emerging_targets_are_excluded_and_named() -> None:
    """Targets appearing after t = 0 are not in the bound, and the status says so."""
    sc = make_scenario(targets=[target("t1", 10, 0), target("late", 5, 5, appears_at=3.0)])
    for res in compute_all(sc):
        assert res.model.target_ids == ("t1",)
        assert res.model.excluded_targets == ("late",)
        assert res.status == "ok: excludes emerging targets late"
        assert res.ok
    alone = compute_bound(make_scenario(), "exhaustive")
    assert compute_bound(sc, "exhaustive").bound == pytest.approx(alone.bound)


def test_no_target_present_gives_zero() -> None:
    """With every target emerging later there is nothing to visit: bound 0, empty sequence."""
    sc = make_scenario(targets=[target("t1", 10, 0, appears_at=1.0)])
    for res in compute_all(sc):
        assert res.bound == 0.0 and res.sequence == ()
        assert res.min_completion_time is None
        assert res.status.startswith("ok: no targets present")


def test_single_vehicle_is_a_clear_error() -> None:
    """The rendezvous model needs a lead and a helper: M = 1 (or one alive) is rejected."""
    with pytest.raises(ScenarioError, match=r"vehicles.*at least 2 vehicles"):
        compute_bound(make_scenario(vehicles=[vehicle("v1", 0, 0)]), "exhaustive")
    dead = make_scenario(vehicles=[vehicle("v1", 0, 0), vehicle("v2", 1, 0, fails_at=0.0)])
    with pytest.raises(ScenarioError, match="got 1"):
        compute_bound(dead, "assignment")


def test_failures_are_noted() -> None:
    """Later vehicle failures are ignored by the model, and the result says so."""
    sc = make_scenario(vehicles=[vehicle("v1", 0, 0), vehicle("v2", 0, 4, fails_at=50.0),
                                 vehicle("v3", 9, 9, fails_at=0.0)])
    res = compute_bound(sc, "exhaustive")
    assert res.model.vehicle_ids == ("v1", "v2")
    assert any("v3" in n for n in res.model.notes)
    assert any("ignored" in n and "v2" in n for n in res.model.notes)


def test_bad_method_and_options() -> None:
    """Unknown methods, unknown options and bad values raise OptionError naming them."""
    sc = make_scenario()
    with pytest.raises(OptionError, match="unknown bound method 'greedy'"):
        compute_bound(sc, "greedy")
    with pytest.raises(OptionError, match="unknown option 'limit'"):
        compute_bound(sc, "exhaustive", {"limit": 3})
    with pytest.raises(OptionError, match="time_limit"):
        compute_bound(sc, "exhaustive", {"time_limit": -1.0})
    with pytest.raises(OptionError, match="max_targets"):
        compute_bound(sc, "exhaustive", {"max_targets": 0})
    with pytest.raises(OptionError, match="max_grid"):
        compute_bound(sc, "lp", {"max_grid": 1})


def test_too_many_targets_is_refused_up_front() -> None:
    """Exhaustive search refuses N > max_targets before any work (status too_large, no bound,
    no node generated, no incumbent sought) and still reports the time lower bound; assignment
    handles the same model. (How long the refusal takes is printed by bench_bounds.)"""
    (sc,) = instances(61, 1, (30,))
    res = compute_bound(sc, "exhaustive", {"max_targets": 12})
    assert res.status.startswith("too_large: 30 targets exceed max_targets = 12")
    assert res.bound is None and not res.ok and res.time_lower_bound is not None
    assert res.evaluations == 0 and res.feasible_value is None
    assert "reward_nodes" not in res.info and "incumbent_s" not in res.info
    assert compute_bound(sc, "assignment", FAST).ok


def test_time_limit_stops_the_search_with_a_status() -> None:
    """A search that cannot finish in its time limit says so instead of hanging: no bound,
    the best sequence found so far kept as a feasible value."""
    (sc,) = instances(71, 1, (14,), rich=False)
    res = compute_bound(sc, "exhaustive", {"time_limit": 0.05, "max_targets": 14, **FAST})
    assert res.status.startswith("time_limit: the reward search stopped")
    assert res.bound is None and res.sequence == () and not res.ok
    assert res.feasible_value is not None and res.feasible_value > 0
    # Stopped by the clock, long before the work budget, and the time search never ran. (How
    # far past its limit it stops is printed by bench_bounds.)
    assert 0 < res.info["reward_nodes"] < ExhaustiveOptions().max_nodes
    assert "time_nodes" not in res.info and res.min_completion_time is None
