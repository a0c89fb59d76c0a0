"""The bounds on the rest of the mission model: moving and vanishing targets, joins, teams of b.

Every registered bound method either refuses a mission it cannot model (status
``unsupported``, no number) or returns a number that is a bound: above what the CRH controller
and the routing policy achieve on the same mission, and, for teams of b > 2, above the optimum
of the team step model found by brute force from its definition (written out here, not taken
from `bounds.model`). The committed results on a shipped scenario are unchanged.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from typing import Any

import numpy as np
import pytest
from conftest import SCENARIOS, make_doc, make_scenario, target, vehicle

import crh_opt
from bounds import kernels as K
from bounds.model import step_model
from crh_opt.model import Scenario, load_scenario, parse
from crh_opt.workflow.bounding import BOUNDS, compute_all, compute_bound

TOL = 1e-9


@pytest.fixture(scope="module", autouse=True)
def _compiled() -> None:
    """Compile (or load) the kernels once, outside every test's own work."""
    K.warm_up()


# -- the four features, each on a small mission ------------------------------------------------

FEATURES: dict[str, dict[str, Any]] = {
    # t1 drifts across the field; t2 stays.
    "moving": make_doc(targets=[target("t1", 15, 5, motion={"velocity": [-0.3, 0.2]}),
                                target("t2", 5, 12)]),
    # t1 would be the first visit but is gone at t = 5; t2 is left.
    "vanishing": make_doc(targets=[target("t1", 10, 0, disappears_at=5.0),
                                   target("t2", 0, 15)]),
    # v2 joins at t = 3 just behind v1: the captures need it.
    "joining": make_doc(vehicles=[vehicle("v1", 0, 0), vehicle("v2", 0, 2, appears_at=3.0)],
                        targets=[target("t1", 10, 0), target("t2", 12, 10)]),
    # Both targets need all three vehicles.
    "team3": make_doc(vehicles=[vehicle("v1", 0, 0), vehicle("v2", 0, 3), vehicle("v3", 3, -2)],
                      targets=[target("t1", 12, 8, team_size=3),
                               target("t2", 2, 14, team_size=3)]),
}
# Which methods refuse each mission (the rest must return a bound).
STEP_METHODS = {n for n in BOUNDS if BOUNDS.lookup(n).model == "step"}
UNSUPPORTED = {"moving": STEP_METHODS, "vanishing": set(), "joining": set(),
               "team3": {"exhaustive"}}


def achieved(sc: Scenario) -> dict[str, float]:
    """Expected reward of the CRH controller, the routing and the assignment policies."""
    return {p: math.fsum(c.reward for c in crh_opt.simulate(sc, policy=p).captures)
            for p in ("crh", "routing", "assignment")}


@pytest.mark.parametrize("name", list(FEATURES))
def test_every_bound_is_unsupported_or_above_what_controllers_achieve(name: str) -> None:
    """On a mission with each feature, every registered method either says ``unsupported``
    (no bound) or returns a bound >= the reward CRH and both baselines collect there.

    The step model times a capture at the lead's arrival at the target's centre, not at the
    disk's edge as the simulator does; the missions have two targets so that this known
    idealisation (worth about ``R' s_j`` per capture) is not what the comparison measures."""
    sc = parse(FEATURES[name])
    got = achieved(sc)
    assert all(v > 0 for v in got.values()), got  # each controller does capture something
    refused = set()
    for res in compute_all(sc):
        if res.status.startswith("unsupported"):
            refused.add(res.method)
            assert res.bound is None and not res.ok
            assert res.to_dict()["bound"] is None
        else:
            assert res.ok, res.status
            assert res.bound >= max(got.values()) - TOL, (res.method, res.bound, got)
    assert refused == UNSUPPORTED[name]


def test_moving_targets_are_refused_and_named() -> None:
    """A moving target makes every method refuse, naming the target; a mission whose moving
    target only emerges later is bounded over the others, as emerging targets are today."""
    sc = parse(FEATURES["moving"])
    for res in compute_all(sc):
        assert res.status == "unsupported: moving targets t1 (the step model visits fixed points)"
        assert res.time_lower_bound is None and res.feasible_value is None
    late = make_scenario(targets=[target("t1", 10, 0),
                                  target("m", 5, 5, appears_at=3.0, motion={"velocity": [1, 0]})])
    for res in compute_all(late):
        assert res.ok and res.status == "ok: excludes emerging targets m"


def test_relaxed_features_are_named_and_relax() -> None:
    """A disappearance and a join are relaxed, and the status says so: the bound equals that of
    the mission without the disappearance, and with the joiner present from t = 0 (valid: both
    only add sequences or value)."""
    doc = make_doc(vehicles=[vehicle("v1", 0, 0), vehicle("v2", 0, 4, appears_at=3.0)],
                   targets=[target("t1", 10, 0, disappears_at=5.0), target("t2", 3, 9),
                            target("late", 5, 5, appears_at=2.0)])
    plain = make_doc(vehicles=[vehicle("v1", 0, 0), vehicle("v2", 0, 4)],
                     targets=[target("t1", 10, 0), target("t2", 3, 9),
                              target("late", 5, 5, appears_at=2.0)])
    want = ("ok: excludes emerging targets late; ignores disappearances of t1 (a looser bound); "
            "counts joining vehicles v2 from t = 0 (a looser bound)")
    for res, ref in zip(compute_all(parse(doc)), compute_all(parse(plain)), strict=True):
        assert res.status == want
        assert res.bound == ref.bound and res.feasible_value == ref.feasible_value


def test_shipped_scenario_results_are_unchanged() -> None:
    """paper_fig4 (2 vehicles, 6 targets present, 2 emerging) gives the values the committed
    code gave before this change, to the last bit (lp: to its solver's 1e-9)."""
    sc = load_scenario(SCENARIOS / "paper_fig4.json")
    ex, asg, lp, _route = compute_all(sc)
    status = "ok: excludes emerging targets t7, t8"
    assert (ex.status, asg.status, lp.status) == (status, status, status)
    assert ex.bound == 217.91752781199185 and ex.feasible_value == 217.91752781199185
    assert ex.min_completion_time == 41.09432943085604
    # The time bound's search finishes on N = 6, M = 2: it is the exact minimum.
    assert ex.time_lower_bound == 41.09432943085604 == asg.time_lower_bound
    assert len(ex.sequence) == 6
    assert asg.bound == 238.8640566769881 and asg.feasible_value == 217.91752781199185
    assert lp.bound == pytest.approx(238.79805743630607, rel=1e-9)


def test_team_size_two_written_out_is_the_pair_model() -> None:
    """``team_size = 2`` on every target, in the file or as the model's ``team_sizes`` array,
    gives the same documents as the pair model."""
    base = make_doc(vehicles=[vehicle("v1", 0, 0), vehicle("v2", 0, 3), vehicle("v3", 4, 1)],
                    targets=[target("t1", 10, 0), target("t2", 4, 9)])
    two = make_doc(vehicles=base["vehicles"],
                   targets=[dict(t, team_size=2) for t in base["targets"]])
    pair = step_model(parse(base))
    assert pair.team_sizes is None
    explicit = dataclasses.replace(pair, team_sizes=np.full(2, 2))
    for model in (step_model(parse(two)), explicit):
        for a, b in zip(compute_all(pair), compute_all(model), strict=True):
            assert a.to_dict(timing=False) == b.to_dict(timing=False)


# -- the team step model, written out, and brute force ---------------------------------------


def team_replay(sc: Scenario, seq: list[tuple[int, int, tuple[int, ...]]]) -> float:
    """The team step model from its definition: rows (target, lead, helpers), start at t = 0.

    The lead flies to the target; every helper flies towards it for the same time, stopping
    on it; p is the step probability at the farthest helper (first of equals) with the (lead,
    that helper) parameters; a target needing more vehicles than there are gets single p_min.
    """
    pos = [list(map(float, v.position)) for v in sc.vehicles]
    speeds = [v.speed for v in sc.vehicles]
    cap = sc.capture_table
    t, total = 0.0, 0.0
    for j, a, helpers in seq:
        tg = sc.targets[j]
        y = tg.position
        flight = math.dist(pos[a], y) / speeds[a]
        t += flight
        far, h_far = -1, -math.inf
        for h in helpers:
            d = math.dist(pos[h], y)
            travel = speeds[h] * flight
            if d > travel:
                gap = d - travel
                pos[h] = [pos[h][k] + (y[k] - pos[h][k]) * travel / d for k in range(2)]
            else:
                gap, pos[h] = 0.0, list(y)
            if gap > h_far:
                far, h_far = h, gap
        pos[a] = list(y)
        if far < 0:
            p = cap.single_p_min[j]
        else:
            p = cap.p_max[j, a, far] if h_far < cap.d_star[j, a, far] else cap.p_min[j, a, far]
        r = (tg.reward * (1 - tg.alpha * t / tg.deadline) if t <= tg.deadline
             else tg.reward * (1 - tg.alpha) * math.exp(-tg.beta * (t - tg.deadline)))
        total += r * p
    return total


def team_brute_force(sc: Scenario) -> float:
    """The team model's optimum over every order, lead and ordered helper choice."""
    m = len(sc.vehicles)
    options = []
    for b in sc.team_sizes:
        opts = []
        for a in range(m):
            others = [i for i in range(m) if i != a]
            if b > m:
                opts.append((a, ()))
            else:
                opts.extend((a, hs) for hs in itertools.permutations(others, int(b) - 1))
        options.append(opts)
    best = -math.inf
    for order in itertools.permutations(range(len(sc.targets))):
        for choice in itertools.product(*(options[j] for j in order)):
            seq = [(j, a, hs) for j, (a, hs) in zip(order, choice, strict=True)]
            best = max(best, team_replay(sc, seq))
    return best


def team_instance(rng: np.random.Generator) -> Scenario:
    """A random small mission with some b > 2 targets (some beyond M), heterogeneous speeds,
    per-target and per-pair capture overrides, sometimes p_min > 0."""
    m = int(rng.integers(2, 5))
    n = int(rng.integers(1, 4 if m <= 3 else 3))
    vehicles = [vehicle(f"v{i}", *map(float, rng.uniform(0, 12, 2)),
                        speed=float(rng.uniform(0.6, 1.6))) for i in range(m)]
    targets = []
    for j in range(n):
        b = m + 1 if rng.random() < 0.15 else int(rng.integers(2, m + 1))
        t = target(f"t{j}", *map(float, rng.uniform(0, 12, 2)),
                   reward=float(rng.uniform(20, 60)), deadline=float(rng.uniform(4, 30)),
                   alpha=float(rng.uniform(0.2, 1.0)), beta=float(rng.uniform(0.05, 0.5)),
                   team_size=b)
        if rng.random() < 0.4:
            t["capture"] = {"d_star": float(rng.uniform(0.5, 6.0))}
        targets.append(t)
    p_min = float(rng.uniform(0.05, 0.4)) if rng.random() < 0.7 else 0.0
    capture: dict[str, Any] = {"d_star": float(rng.uniform(1.0, 5.0)), "p_max": 1.0,
                               "p_min": p_min, "decay": 2.0}
    if rng.random() < 0.5:
        capture["pairs"] = [{"vehicles": ["v0", "v1"], "p_max": float(rng.uniform(0.5, 1.0)),
                             "d_star": float(rng.uniform(0.5, 5.0))}]
    return parse(make_doc(vehicles=vehicles, targets=targets, capture=capture))


def test_team_bounds_hold_against_brute_force() -> None:
    """On 60 random team missions (N <= 3, M = 2..4, b in 2..M + 1): assignment and lp
    are >= the brute-force optimum of the team model, the feasible value is <= it and is what
    its own sequence replays to, and the time lower bound is <= that sequence's last visit."""
    rng = np.random.default_rng(2026)
    checked = 0
    while checked < 60:
        sc = team_instance(rng)
        if not (sc.team_sizes > 2).any():
            continue
        best = team_brute_force(sc)
        shared: dict[str, Any] = {}
        ex = compute_bound(sc, "exhaustive", None, shared)
        assert ex.status.startswith("unsupported: targets needing more than 2 vehicles")
        for method in ("assignment", "lp"):
            res = compute_bound(sc, method, None, shared)
            assert res.ok, res.status
            assert res.bound >= best - TOL * (1 + best), (method, res.bound, best)
        feas = shared["feasible"]
        assert feas.value <= best + TOL * (1 + best)
        seq = [(v.target, v.lead, v.helpers or ((v.helper,) if v.helper >= 0 else ()))
               for v in feas.visits]
        assert sorted(j for j, _, _ in seq) == list(range(len(sc.targets)))
        assert team_replay(sc, seq) == pytest.approx(feas.value, rel=TOL, abs=TOL)
        assert res.time_lower_bound <= feas.completion_time + TOL
        checked += 1


def test_team_visit_known_answer() -> None:
    """One b = 3 visit by hand: v1 leads 10 to t1 (tau 10); v2 (1.5 above) ends
    sqrt(100 + 2.25) - 10 = 0.112 away, v3 (5 below) sqrt(125) - 10 = 1.18 away: p is set
    by v3, p_max inside d* = 2 but p_min beyond d* = 1 (the pair's override)."""
    doc = make_doc(vehicles=[vehicle("v1", 0, 0), vehicle("v2", 0, 1.5), vehicle("v3", 0, -5)],
                   targets=[target("t1", 10, 0, team_size=3)])
    doc["capture"]["p_min"] = 0.1
    model = step_model(parse(doc))
    v, pos = model.visit(model.vehicle_positions, 0.0, 0, 0, (1, 2))
    assert v.helper == 2 and v.helpers == (1, 2)
    assert v.helper_distance == pytest.approx(math.sqrt(125) - 10, abs=1e-12)
    assert v.probability == 1.0 and v.time == pytest.approx(10.0)
    assert np.allclose(pos[0], [10, 0])
    doc["capture"]["pairs"] = [{"vehicles": ["v1", "v3"], "d_star": 1.0}]
    v, _ = step_model(parse(doc)).visit(model.vehicle_positions, 0.0, 0, 0, (1, 2))
    assert v.probability == 0.1
    with pytest.raises(ValueError, match="needs 2 distinct helpers"):
        model.visit(model.vehicle_positions, 0.0, 0, 0, (1,))


def test_team_beyond_the_fleet_bounds_single_p_min_exactly() -> None:
    """One target needing 3 vehicles with 2 in the mission: any visit is the lead alone for
    single p_min, so both relaxations give exactly 0.2 R(10) (v1 is 10 away)."""
    doc = make_doc(targets=[target("t1", 10, 0, team_size=3)])
    doc["capture"]["p_min"] = 0.2
    want = 0.2 * 50.0 * (1 - 0.5 * 10 / 30)
    for res in compute_all(parse(doc)):
        if res.method == "exhaustive":
            assert res.status.startswith("unsupported") and res.bound is None
            continue
        assert res.bound == pytest.approx(want, rel=1e-9)
        assert res.feasible_value == pytest.approx(want, rel=1e-12)
