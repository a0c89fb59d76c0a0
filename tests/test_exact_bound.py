"""The ``exact`` bound (`bounds.exact`): known answers, attempts to break it, its contract.

U must bound every controller's expected reward in the simulator; L (the flown plan's simulated
reward) must be reproducible and within the proven gap of U. Missions are tiny (1-3 targets).
"""

from __future__ import annotations

import itertools
import json
import math
import subprocess
import sys

import numpy as np
import pytest
from helpers.exact import RandomHeadings, random_scenario

from bounds.exact.flight import FlightPolicy, build_flight, simulate_plan
from bounds.exact.kernels.scalars import FREE, probability, reward
from bounds.exact.leaf import LeafLimits, solve_sequence
from bounds.exact.mission import mission_of
from bounds.exact.search import _Bounder, root_node, solve
from bounds.exact.socp import Plan, plan_value, retime
from bounds.exact.tables import build_tables
from bounds.options import ExactOptions
from crh_opt.api import simulate
from crh_opt.errors import OptionError
from crh_opt.model import capture_probability
from crh_opt.model import reward as toolkit_reward
from crh_opt.sim import run_mission
from crh_opt.workflow.bounding import BOUNDS, bound_names, compute_bound
from crh_opt.workflow.families import FAMILIES

QUICK = {"warm_start": False}


def test_scalars_match_the_toolkit():
    rng = np.random.default_rng(1)
    for _ in range(200):
        t, rmax, dl = rng.uniform(0, 80), rng.uniform(10, 90), rng.uniform(5, 40)
        assert reward(t, rmax, dl, 0.5, 0.1) == pytest.approx(
            float(toolkit_reward(t, rmax, dl, 0.5, 0.1)), rel=1e-14)
        d, ds = rng.uniform(0, 6), rng.uniform(0.5, 3)
        assert probability(d, ds, 0.9, 0.05, 2.0) == pytest.approx(
            float(capture_probability(d, ds, 0.9, 0.05, 2.0)), rel=1e-14)


def _one_target_optimum(sc) -> float:
    """N = 1, M = 2: max over the lead a and t >= t_a of R(t) p((|x_h - y| - V t)^+).

    The lead can be in the disk from t_a = (|x_a - y| - s)^+ / V on (waiting outside until t),
    the helper flies straight in, so at t it is at (|x_h - y| - V t)^+ and no closer: the exact
    optimum of the simulator for one target (a fine grid, then refined around its best).
    """
    ms = mission_of(sc)
    y, s = ms.y[0], ms.size[0]
    best = 0.0
    for a in range(2):
        h = 1 - a
        ta = max(float(np.hypot(*(ms.x0[a] - y))) - s, 0.0) / ms.speed[a]
        dh = float(np.hypot(*(ms.x0[h] - y)))
        ts = np.linspace(ta, min(ta + 40.0, ms.mission_time), 200_001)
        vals = [ms.reward_at(0, t) * ms.prob(0, a, h, max(dh - ms.speed[h] * t, 0.0))
                for t in ts[::100]]
        k = int(np.argmax(vals)) * 100
        fine = [ms.reward_at(0, t) * ms.prob(0, a, h, max(dh - ms.speed[h] * t, 0.0))
                for t in ts[max(0, k - 200):k + 201]]
        best = max(best, max(vals), max(fine))
    return best


@pytest.mark.parametrize("seed", range(4))
def test_one_target_closed_form(seed):
    rng = np.random.default_rng(100 + seed)
    sc = random_scenario(rng, 2, 1, area=float(rng.uniform(3, 20)))
    r = compute_bound(sc, "exact", QUICK)
    opt = _one_target_optimum(sc)
    assert r.bound >= opt - 1e-9
    assert r.feasible_value >= opt * (1 - 1e-4)
    assert r.info["outcome"] == "optimal" and r.gap <= 1e-3


def _random_plans(ms, rng, sequences, samples: int) -> float:
    """Best value of random plans of (R): random points in and near the disks, retimed."""
    best = 0.0
    for _ in range(samples):
        seq = sequences[rng.integers(len(sequences))]
        k = len(seq)
        y = np.array([ms.y[j] for j, _, _ in seq])
        ang = rng.uniform(0, 2 * math.pi, (k, 2))
        lead = y + (ms.size[[j for j, _, _ in seq]] * np.sqrt(rng.uniform(0, 1, k)))[:, None] * \
            np.stack([np.cos(ang[:, 0]), np.sin(ang[:, 0])], axis=1)
        helper = y + rng.uniform(0, 3.5, k)[:, None] * np.stack(
            [np.cos(ang[:, 1]), np.sin(ang[:, 1])], axis=1)
        best = max(best, plan_value(ms, seq, retime(ms, seq, lead, helper), helper))
    return best


def _sequences(n: int, m: int, roles=None):
    roles = roles or [(a, h) for a in range(m) for h in range(m) if a != h]
    return [tuple((j, a, h) for j, (a, h) in zip(perm, rr, strict=True))
            for k in range(1, n + 1) for perm in itertools.permutations(range(n), k)
            for rr in itertools.product(roles, repeat=k)]


@pytest.mark.parametrize("seed", range(2))
def test_two_targets_sandwich_random_plans(seed):
    """Every plan of the relaxed model sampled is <= U, and L is within the gap of the best."""
    rng = np.random.default_rng(200 + seed)
    sc = random_scenario(rng, 2, 2, area=10.0)
    ms = mission_of(sc)
    r = compute_bound(sc, "exact", QUICK)
    best = _random_plans(ms, rng, _sequences(2, 2), 2000)
    assert best <= r.bound + 1e-9
    assert best <= r.feasible_value * (1 + 1e-3) + 1e-9


def test_every_node_bound_covers_every_sequence():
    """Brute force over all classified sequences of 2 targets (FREE roles included)."""
    rng = np.random.default_rng(305)
    sc = random_scenario(rng, 2, 2, area=4.0)  # a tight cluster: corner cutting, FREE events
    ms = mission_of(sc)
    tables = build_tables(ms)
    bounder = _Bounder(ms, tables)
    best = 0.0
    for seq in _sequences(2, 2, [(0, 1), (1, 0), (0, FREE), (1, FREE)]):
        node, bounds = root_node(ms, tables), []
        for event in seq:
            node = bounder.child(node, event)
            bounds.append(node.bound)
        leaf = solve_sequence(ms, seq, LeafLimits(rel_tol=1e-6, max_boxes=300))
        if leaf.plan is None:
            continue
        best = max(best, leaf.plan.value)
        # Within this sequence's class a FREE event is worth at most pfree R(t).
        value = 0.0
        for k, (j, a, h) in enumerate(seq):
            t = float(leaf.plan.times[k])
            d = float(np.hypot(*(leaf.plan.helper_pos[k] - ms.y[j])))
            v = ms.reward_at(j, t) * ms.prob(j, a, leaf.plan.events[k][2], d)
            value += min(v, ms.reward_at(j, t) * tables.pfree[j]) if h == FREE else v
        assert min(bounds) >= value - 1e-7, seq
        assert leaf.upper >= value - 1e-9
    res = solve(ms, ExactOptions())
    assert res.upper >= best - 1e-9


@pytest.mark.parametrize("m,n,seed", [(2, 3, 0), (3, 2, 1)])
def test_no_controller_beats_the_bound(m, n, seed):
    """CRH (paper, team), routing and random heading policies all score <= U (and <= L + gap)."""
    rng = np.random.default_rng(400 + seed)
    sc = random_scenario(rng, m, n, area=8.0, mission_time=60.0)
    r = compute_bound(sc, "exact", QUICK)
    values = [simulate(sc, formulation=f, seed=0).total_reward for f in ("paper", "team")]
    values.append(simulate(sc, seed=0, policy="routing").total_reward)
    values += [run_mission(sc, RandomHeadings(sc, rng)).total_reward for _ in range(25)]
    assert max(values) <= r.bound + 1e-9
    if r.info["outcome"] == "optimal":
        assert max(values) <= r.feasible_value * (1 + 1e-3) + 1e-9


def test_incumbent_is_reproduced_by_flying_its_plan():
    rng = np.random.default_rng(9)
    sc = random_scenario(rng, 2, 2, area=8.0, mission_time=40.0)
    r = compute_bound(sc, "exact", QUICK)
    ms = mission_of(sc)
    tid, vid = list(sc.target_ids), list(sc.vehicle_ids)
    doc = r.info["plan"]
    plan = Plan(events=tuple((tid.index(e["target"]), vid.index(e["lead"]),
                              FREE if e["helper"] is None else vid.index(e["helper"]))
                             for e in doc),
                times=np.array([e["time"] for e in doc]),
                lead_pos=np.array([e["lead_point"] for e in doc]),
                helper_pos=np.array([e["helper_point"] or [0.0, 0.0] for e in doc]), value=0.0)
    flown, result, _ = simulate_plan(sc, ms, plan)
    assert flown == r.feasible_value
    assert len(result.captures) == len(doc)
    assert sum(v.reward for v in r.sequence) == pytest.approx(flown, rel=1e-12)
    # The simulator's recorded positions lie on the planned tracks.
    flight = build_flight(ms, plan)
    out = run_mission(sc, FlightPolicy(flight))
    for t, row in zip(out.times, out.positions, strict=True):
        for i, pos in enumerate(row):
            tr = flight.tracks[i]
            k = min(max(int(np.searchsorted(tr.times, t, side="right")) - 1, 0),
                    len(tr.times) - 2)
            w = (t - tr.times[k]) / max(tr.times[k + 1] - tr.times[k], 1e-300)
            expect = tr.points[k] + min(max(w, 0.0), 1.0) * (tr.points[k + 1] - tr.points[k])
            assert np.hypot(*(np.asarray(pos) - expect)) < 1e-7


def test_same_bytes_twice():
    sc = FAMILIES["m2n1"].generate(3)
    a, b = (json.dumps(compute_bound(sc, "exact").to_dict(timing=False), sort_keys=True)
            for _ in range(2))
    assert a == b
    assert json.loads(a)["status"].startswith("ok: optimal")


@pytest.mark.parametrize("family,word", [
    ("m2n6-emerging", "emerging targets"), ("m3n6-failures", "vehicle failures"),
    ("m4n16-moving", "moving targets"), ("m6n16-b3", "teams of b != 2"),
    ("m4n16-vanishing", "vanishing targets"), ("m4n16-joining", "vehicles joining later")])
def test_unsupported_missions_are_refused_in_one_line(family, word):
    r = compute_bound(FAMILIES[family].generate(0), "exact")
    assert r.bound is None and not r.ok
    assert r.status.startswith("unsupported: ") and word in r.status and "\n" not in r.status


def test_refusal_compiles_nothing():
    """A refusal happens before the search's kernels are even imported."""
    code = ("import sys; from crh_opt.workflow.bounding import compute_bound; "
            "from crh_opt.workflow.families import FAMILIES; "
            "r = compute_bound(FAMILIES['m2n6-emerging'].generate(0), 'exact'); "
            "print(r.status.split(':')[0], any(k.startswith('bounds.exact.kernels') "
            "for k in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == ["unsupported", "False"]


def test_options_are_validated():
    for bad in ({"gap": 0.0}, {"gap": 1.5}, {"node_limit": 0}, {"strategy": "bfs"},
                {"leaf_tol": 0.01}, {"time_limit": -1}, {"max_table_mb": 0},
                {"max_targets": 63}):
        with pytest.raises(OptionError, match="bound exact"):
            ExactOptions(**bad)
    assert ExactOptions(time_limit="none").time_limit is None


def test_a_time_limit_still_expands_the_root():
    """A limit that has passed before the first node stops after it, with a finite bound."""
    sc = random_scenario(np.random.default_rng(7), 2, 2, area=8.0)
    r = compute_bound(sc, "exact", {**QUICK, "time_limit": 1e-9})
    assert r.info["outcome"] == "time_limit" and r.info["nodes"] == 1
    assert r.ok and "not reproducible" in r.status
    assert math.isfinite(r.bound) and r.bound >= r.feasible_value


def test_too_large_is_refused_without_searching():
    r = compute_bound(FAMILIES["m2n12"].generate(0), "exact", {"max_targets": 12})
    assert r.bound is None and r.status.startswith("too_large: ") and "MB" in r.status
    r = compute_bound(FAMILIES["m4n16"].generate(0), "exact")
    assert r.bound is None and r.status.startswith("too_large: 16 targets")


def test_registered_as_a_simulator_bound_not_in_all():
    assert "exact" in BOUNDS and BOUNDS.lookup("exact").model == "simulator"
    assert "exact" not in bound_names("step")


def test_cli_bound_method_exact(tmp_path, capsys):
    from crh_opt.cli import main
    from crh_opt.fileio import dumps

    path = tmp_path / "m2n1.json"
    path.write_text(dumps(FAMILIES["m2n1"].generate(1).to_dict()))
    assert main(["bound", str(path), "--method", "exact", "--json", "--no-timing",
                 "--opt", "node_limit=50"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["method"] == "exact" and doc["status"].startswith("ok")
    assert doc["bound"] >= doc["feasible_value"] > 0
    assert main(["bound", str(path), "--method", "exact", "--opt", "gap=2"]) != 0
    assert "gap" in capsys.readouterr().err
