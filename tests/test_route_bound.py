"""The route bound (``bounds.route``): never below the exact optimum, and known answers.

Every instance is bounded by the route method and by the exhaustive search of
`bounds.exhaustive` (the step model's exact optimum); the route bound must never be below it.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from bounds import kernels as K
from bounds.exhaustive import exhaustive
from bounds.model import step_model
from bounds.route import RouteOptions, pooled, route
from crh_opt.errors import OptionError
from crh_opt.model import load_scenario, parse

DATA = Path(__file__).parent / "data"

# Small grids and few rounds keep 300+ instances quick; any options give a valid bound.
FAST = RouteOptions(slots=48, max_iterations=6)


def chunks(fast: list[tuple[int, int]], full: list[tuple[int, int]]) -> Any:
    """Parametrize a randomised check over (chunk, count) pairs: ``fast`` ones run by default,
    ``full`` ones with ``-m slow``. A chunk seeds its own generator and the fast chunks are not
    among the full ones, so the slow run adds instances rather than repeating them."""
    return pytest.mark.parametrize(("chunk", "count"), [
        *[pytest.param(c, n, id=f"{c}-{n}") for c, n in fast],
        *[pytest.param(c, n, id=f"{c}-{n}", marks=pytest.mark.slow) for c, n in full]])


@pytest.fixture(scope="module", autouse=True)
def _compiled() -> None:
    """Compile (or load) the kernels once, outside every test's own work."""
    K.warm_up()


def random_doc(rng: np.random.Generator, n: int, m: int) -> dict[str, Any]:
    """A random scenario: uniform or clustered points, unequal speeds, per-target and per-pair
    capture overrides, p_min > 0 (each with some probability)."""
    area = float(rng.choice([8.0, 20.0]))
    together = rng.random() < 0.25
    base = rng.uniform(0, area, 2)
    vehicles = []
    for i in range(m):
        p = base + rng.normal(0, 0.5, 2) if together else rng.uniform(0, area, 2)
        speed = float(rng.uniform(0.5, 1.8)) if rng.random() < 0.5 else 1.0
        vehicles.append({"id": f"v{i}", "position": [float(p[0]), float(p[1])], "speed": speed})
    cluster = rng.random() < 0.25
    centre = rng.uniform(0, area, 2)
    targets = []
    for j in range(n):
        y = centre + rng.normal(0, 1.0, 2) if cluster else rng.uniform(0, area, 2)
        t: dict[str, Any] = {
            "id": f"t{j}", "position": [float(y[0]), float(y[1])],
            "reward": float(rng.uniform(20, 60)), "deadline": float(rng.uniform(5, 60)),
            "alpha": float(rng.uniform(0.2, 1.0)), "beta": float(rng.uniform(0.02, 0.5)),
            "size": 0.1,
        }
        if rng.random() < 0.3:
            t["capture"] = {"d_star": float(rng.uniform(0.2, 6.0))}
        targets.append(t)
    capture: dict[str, Any] = {"d_star": float(rng.uniform(0.5, 4.0)), "p_max": 1.0,
                               "p_min": 0.0, "decay": 2.0}
    if rng.random() < 0.35:
        capture["p_min"] = float(rng.uniform(0.0, 0.5))
        capture["p_max"] = float(rng.uniform(capture["p_min"], 1.0))
    if rng.random() < 0.3:
        capture["pairs"] = [{"vehicles": ["v0", "v1"], "p_max": float(rng.uniform(0.5, 1.0)),
                             "d_star": float(rng.uniform(0.5, 5.0))}]
    return {"format": "crh-scenario/1", "name": "random", "mission_time": 120.0,
            "vehicles": vehicles, "targets": targets, "capture": capture}


def random_model(rng: np.random.Generator, n: int, m: int) -> Any:
    """A step model of a random scenario, from t = 0 or from a later state (t0 > 0)."""
    sc = parse(random_doc(rng, n, m))
    if rng.random() < 0.35:
        t0 = float(rng.uniform(0.5, 20.0))
        pos = sc.vehicle_positions + rng.normal(0, 3.0, sc.vehicle_positions.shape)
        return step_model(sc, time=t0, positions=pos)
    return step_model(sc)


@chunks([(4, 30)], [(0, 80), (1, 80)])
def test_never_below_exact_optimum(chunk: int, count: int) -> None:
    """On random small instances (N <= 7, M = 2 and 3; unequal speeds, t0 > 0, per-pair
    capture overrides, p_min > 0, clustered targets; 30, and 160 more in the slow run) the
    route bound is at least the exact optimum of the exhaustive search, both with the small
    test grid and with defaults."""
    rng = np.random.default_rng(1000 + chunk)
    checked = 0
    for k in range(count):
        m = 2 if k % 3 else 3
        n = int(rng.integers(1, 8 if m == 2 else 7))
        model = random_model(rng, n, m)
        shared: dict[str, Any] = {}
        exact = exhaustive(model, None, shared)
        assert exact.ok, exact.status
        opts = FAST if k % 10 else None
        res = route(model, opts, shared)
        assert res.ok, res.status
        assert res.bound is not None and exact.bound is not None
        assert res.bound >= exact.bound * (1 - 1e-12) - 1e-12, (chunk, k, res.bound, exact.bound)
        raw = res.info["route_bound"]
        assert raw >= exact.bound * (1 - 1e-12) - 1e-12, (chunk, k, raw, exact.bound)
        for value in res.info["history"]:
            # Every round's Lagrangian value is a bound by itself.
            assert value * (1 + 1e-9) + 1e-9 >= exact.bound, (chunk, k, value, exact.bound)
        assert res.bound <= res.info["assignment_bound"]
        checked += 1
    assert checked == count



def assert_dp_at_least_exact(model: Any, opts: RouteOptions, tag: tuple[int, ...]) -> None:
    """The route DP's bound, and the Lagrangian value of every round, is at least the exact
    optimum of the exhaustive search."""
    shared: dict[str, Any] = {}
    exact = exhaustive(model, None, shared)
    assert exact.ok and exact.bound is not None, exact.status
    res = route(model, opts, shared)
    assert res.ok, res.status
    raw = res.info["route_bound"]
    assert raw is not None
    assert raw >= exact.bound * (1 - 1e-12) - 1e-12, (tag, raw, exact.bound)
    for value in res.info["history"]:
        assert value * (1 + 1e-9) + 1e-9 >= exact.bound, (tag, value, exact.bound)


@chunks([(1, 6), (3, 14)], [(0, 30), (2, 50)])
def test_idle_vehicles_never_below_exact_optimum(chunk: int, count: int) -> None:
    """M >= 3, where the labels track the vehicles outside the pair: on random instances
    (chunks 0, 1: M = 3 and N = 5 to 8, where pairs rotate through several visits; chunks 2,
    3: M = 4 and 5, N = 3 to 5, most with unequal speeds, where idle facts are merged; 20,
    and 80 more in the slow run) the route bound, and every round of it, is at least the
    exact optimum. On this coarse grid a wrong idle-vehicle rule seldom shows:
    `test_idle_vehicles_known_answers` pins those found so far, at the default grid."""
    rng = np.random.default_rng(2000 + chunk)
    opts = RouteOptions(slots=48, max_iterations=6, max_vehicles=5)
    for k in range(count):
        m = 3 if chunk < 2 else 4 + k % 2
        n = int(rng.integers(5, 9) if m == 3 else rng.integers(3, 6))
        assert_dp_at_least_exact(random_model(rng, n, m), opts, (chunk, k, m, n))


def interchangeable_model(rng: np.random.Generator, n: int, m: int) -> Any:
    """A random step model whose vehicles share one speed and whose capture parameters do not
    depend on the pair (per-target overrides and p_min > 0 allowed), from t = 0 or later."""
    doc = random_doc(rng, n, m)
    speed = float(rng.choice([1.0, float(rng.uniform(0.5, 1.8))]))
    for v in doc["vehicles"]:
        v["speed"] = speed
    doc["capture"].pop("pairs", None)
    sc = parse(doc)
    if rng.random() < 0.35:
        pos = sc.vehicle_positions + rng.normal(0, 3.0, sc.vehicle_positions.shape)
        return step_model(sc, time=float(rng.uniform(0.5, 20.0)), positions=pos)
    return step_model(sc)


@chunks([(2, 12)], [(0, 40), (1, 40)])
def test_interchangeable_vehicles_never_below_exact_optimum(chunk: int, count: int) -> None:
    """M = 4 to 6 vehicles of one speed (`bounds.route.pooled`: moved vehicles are pooled as
    a multiset of facts, ng-route memory, earliest times per label): on random instances
    with N = 3 to 6 (M = 4), 3 to 5 (M = 5) and 3 to 4 (M = 6), ng_size 1 to 4 (12, every
    pairing of M and ng_size once, and 80 more in the slow run), the route bound, and every
    round of it, is at least the exact optimum."""
    rng = np.random.default_rng(3000 + chunk)
    for k in range(count):
        m = 4 + k % 3
        n = int(rng.integers(3, 7 if m == 4 else 6 if m == 5 else 5))
        model = interchangeable_model(rng, n, m)
        assert pooled(model)
        opts = RouteOptions(slots=int(rng.choice([48, 120])), max_iterations=6, max_vehicles=6,
                            ng_size=1 + k % 4)
        assert_dp_at_least_exact(model, opts, (chunk, k, m, n))


def test_pooled_known_answer() -> None:
    """A mission of the benchmark family (4 vehicles of speed 1, 6 targets, d* = 2), exact
    optimum 250.84366: the pooled labels bound it within 5 % (1.0375 at the default grid; the
    merged idle facts gave 1.062), and never below it."""
    model = step_model(load_scenario(DATA / "route_pooled_m4n6.json"))
    assert pooled(model)
    exact = exhaustive(model, None, {})
    res = route(model, RouteOptions(max_vehicles=5), {})
    assert exact.bound == pytest.approx(250.84366, abs=1e-4)
    assert exact.bound <= res.info["route_bound"] <= exact.bound * 1.05


def test_pooled_only_for_interchangeable_vehicles() -> None:
    """The pooled labels need one speed and pair-independent capture parameters (and M >= 4);
    otherwise the per-pair kernel runs."""
    rng = np.random.default_rng(5)
    doc = random_doc(rng, 5, 4)
    for v in doc["vehicles"]:
        v["speed"] = 1.0
    doc["capture"].pop("pairs", None)
    assert pooled(step_model(parse(doc)))
    doc["vehicles"][2]["speed"] = 1.5
    assert not pooled(step_model(parse(doc)))
    doc["vehicles"][2]["speed"] = 1.0
    doc["capture"]["pairs"] = [{"vehicles": ["v0", "v1"], "d_star": 0.3}]
    assert not pooled(step_model(parse(doc)))
    doc["capture"].pop("pairs")
    doc["vehicles"] = doc["vehicles"][:3]
    assert not pooled(step_model(parse(doc)))


@pytest.mark.parametrize(("name", "optimum"), [("route_idle_helper", 36.51512),
                                               ("route_idle_start", 39.01851)])
def test_idle_vehicles_known_answers(name: str, optimum: float) -> None:
    """Two missions found by running deliberately wrong idle-vehicle rules against the exact
    search (the default grid is within 1 % of the optimum on both, so a wrong rule shows):

    - ``route_idle_helper`` (3 vehicles, d* = 7.5): in its optimum a helper stops 4.8 short of
      its target, sits out the next visit and then leads from there; a kernel that puts it on
      the target instead of within d* of it returns 36.28;
    - ``route_idle_start`` (4 vehicles): two vehicles sit out the first two visits, then one of
      them leads the third from its start; a kernel that forgets they never moved returns 39.00.
    """
    model = step_model(load_scenario(DATA / f"{name}.json"))
    exact = exhaustive(model, None, {})
    res = route(model, RouteOptions(max_vehicles=5), {})
    assert exact.bound == pytest.approx(optimum, abs=1e-4)
    assert res.info["route_bound"] >= exact.bound * (1 - 1e-12)
    assert res.info["route_bound"] <= exact.bound * 1.01


def test_known_answer_two_targets_on_a_line() -> None:
    """Both vehicles at the origin, targets at x = 4 and x = 8 (d* = 1, speed 1): the best
    sequence flies together, 4 then 8, collecting R(4) + R(8); the route bound equals it up to
    the grid step (no saving is possible: the helper is exactly on the lead)."""
    doc = {
        "format": "crh-scenario/1", "name": "line", "mission_time": 100.0,
        "vehicles": [{"id": "a", "position": [0.0, 0.0], "speed": 1.0},
                     {"id": "b", "position": [0.0, 0.0], "speed": 1.0}],
        "targets": [{"id": "t1", "position": [4.0, 0.0], "reward": 50.0, "deadline": 40.0,
                     "alpha": 0.5, "beta": 0.1, "size": 0.1},
                    {"id": "t2", "position": [8.0, 0.0], "reward": 50.0, "deadline": 40.0,
                     "alpha": 0.5, "beta": 0.1, "size": 0.1}],
        "capture": {"d_star": 1.0, "p_max": 1.0, "p_min": 0.0, "decay": 2.0},
    }
    model = step_model(parse(doc))
    exact = 50.0 * (1 - 0.5 * 4 / 40) + 50.0 * (1 - 0.5 * 8 / 40)
    assert exhaustive(model).bound == pytest.approx(exact)
    res = route(model, RouteOptions(slots=2000))
    assert res.ok
    # Slot rounding loses at most two grid steps of reward slope (50 * 0.5 / 40 per unit).
    step = res.info["grid_step"]
    assert exact <= res.info["route_bound"] <= exact + 2 * 2 * step * 50 * 0.5 / 40 + 1e-6


def test_tighter_than_assignment_on_the_benchmark_family() -> None:
    """On a benchmark instance (N = 6, M = 2) the route bound is within 5 % of the optimum
    while the assignment bound is not."""
    rng = np.random.default_rng(0)
    n, m, area = 6, 2, 20.0
    tour = 0.7124 * math.sqrt(n * area * area)
    doc = {  # `benchmarks.bench_bounds.mission`'s family, seed 0
        "format": "crh-scenario/1", "name": "bench", "mission_time": 4 * tour,
        "vehicles": [{"id": f"v{i}", "position": [float(x) for x in rng.uniform(0, area, 2)],
                      "speed": 1.0} for i in range(m)],
        "targets": [{"id": f"t{j}", "position": [float(x) for x in rng.uniform(0, area, 2)],
                     "reward": float(rng.uniform(40, 60)),
                     "deadline": float(rng.uniform(1, 2) * tour), "alpha": 0.5, "beta": 0.1,
                     "size": 0.1} for j in range(n)],
        "capture": {"d_star": 2.0, "p_max": 1.0, "p_min": 0.0, "decay": 2.0},
    }
    model = step_model(parse(doc))
    shared: dict[str, Any] = {}
    exact = exhaustive(model, None, shared).bound
    res = route(model, None, shared)
    assert exact is not None and res.bound is not None
    assert exact <= res.bound <= 1.05 * exact
    assert res.info["assignment_bound"] > 1.1 * exact


def test_falls_back_to_assignment_for_many_vehicles_and_teams() -> None:
    """With M above max_vehicles the DP does not run: the bound is the assignment bound and
    the status says so."""
    rng = np.random.default_rng(7)
    model = step_model(parse(random_doc(rng, 5, 4)))
    res = route(model)
    assert res.ok
    assert res.info["route_bound"] is None
    assert res.bound == res.info["assignment_bound"]
    assert "assignment bound" in res.status


def test_empty_and_options() -> None:
    """No targets gives 0; invalid options are refused with OptionError."""
    doc = random_doc(np.random.default_rng(3), 1, 2)
    doc["targets"][0]["appears_at"] = 5.0
    res = route(step_model(parse(doc)))
    assert res.bound == 0.0
    for bad in ({"slots": 1}, {"max_iterations": 0}, {"horizon": 0.5},
                {"tolerance": math.nan}, {"max_vehicles": 1}, {"time_limit": -1.0}):
        with pytest.raises(OptionError):
            RouteOptions(**bad)
