"""The completion-time lower bound (``bounds.timebound``): never above the exact minimum, and sharp.

The exact minimum completion time comes from the exhaustive search for pair models and, for
teams of b > 2 (which the exhaustive search refuses), from a brute-force depth-first
enumeration written here over `bounds.model.StepModel.visit`.
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest
from conftest import make_scenario, target, vehicle

from bounds import kernels as K
from bounds.exhaustive import exhaustive
from bounds.model import StepModel, step_model
from bounds.options import ExhaustiveOptions
from bounds.timebound import (
    MAX_WORK,
    completion_time_lower_bound,
    root_expansion_work,
    search_time_bound,
    tree_time_bound,
)
from crh_opt.model import parse

TOL = 1e-9


@pytest.fixture(scope="module", autouse=True)
def _compiled() -> None:
    """Compile (or load) the kernels once, outside every test's own work."""
    K.warm_up()


def random_model(rng: np.random.Generator, n: int, m: int, unequal: bool = False,
                 t0: float = 0.0, spread: float = 20.0) -> StepModel:
    """A seeded model: targets uniform in a 20 x 20 area, vehicles in a ``spread`` square at
    its corner, speed 1 (or U(0.5, 1.5) if ``unequal``), started at ``t0`` from random
    positions."""
    doc = {
        "format": "crh-scenario/1", "name": "tb", "mission_time": 200.0,
        "vehicles": [{"id": f"v{i}", "position": [float(x) for x in rng.uniform(0, spread, 2)],
                      "speed": float(rng.uniform(0.5, 1.5)) if unequal else 1.0}
                     for i in range(m)],
        "targets": [{"id": f"t{j}", "position": [float(x) for x in rng.uniform(0, 20, 2)],
                     "reward": float(rng.uniform(40, 60)), "deadline": 60.0, "alpha": 0.5,
                     "beta": 0.1, "size": 0.1} for j in range(n)],
        "capture": {"d_star": 2.0, "p_max": 1.0, "p_min": 0.0, "decay": 2.0},
    }
    sc = parse(doc)
    if t0 == 0.0:
        return step_model(sc)
    return step_model(sc, time=t0, positions=rng.uniform(0, 20, (m, 2)))


def exact_min_time(model: StepModel) -> float:
    """The exhaustive search's minimum completion time (pair models)."""
    res = exhaustive(model, ExhaustiveOptions())
    assert res.min_completion_time is not None, res.status
    return res.min_completion_time


def brute_min_time(model: StepModel) -> float:
    """Minimum completion time by enumerating every order, lead and helper set (any team size)."""
    m = model.num_vehicles
    best = math.inf

    def choices(j: int) -> list[tuple[int, tuple[int, ...]]]:
        b = model.team_size(j)
        if b > m:
            return [(a, ()) for a in range(m)]
        return [(a, hs) for a in range(m)
                for hs in itertools.combinations([i for i in range(m) if i != a], b - 1)]

    def dfs(pos: np.ndarray, t: float, left: frozenset[int]) -> None:
        nonlocal best
        if not left:
            best = min(best, t)
            return
        for j in sorted(left):
            for a, hs in choices(j):
                helper: int | tuple[int, ...] = hs[0] if len(hs) == 1 else hs
                v, new = model.visit(pos, t, j, a, helper)
                dfs(new, v.time, left - {j})

    dfs(np.array(model.vehicle_positions, dtype=float), model.start_time,
        frozenset(range(model.num_targets)))
    return best


# (seed, share of the 390 instances): a quarter by default, all of them with ``-m slow`` (the
# seeds differ, so the slow run adds instances rather than repeating the fast ones).
@pytest.mark.parametrize(("seed", "share"), [
    pytest.param(20240611, 0.25, id="98-instances"),
    pytest.param(20240610, 1.0, id="390-instances", marks=pytest.mark.slow)])
def test_never_above_the_exact_minimum_on_random_instances(seed: int, share: float) -> None:
    """On 390 seeded instances (98 in the default run; N = 1..7; M = 2 and 3; 80 with unequal
    speeds, 60 started at t0 > 0 from other positions, 60 with the vehicles within 2 of each
    other, where the separation tree binds at the root) the bound is <= the exhaustive
    search's minimum completion time and at least the spanning-tree bound; so are the root
    bound alone and searches stopped early on work or memory (which exercise the open-node
    minimum and the bounds of children dropped for lack of room)."""
    rng = np.random.default_rng(seed)
    cases: list[StepModel] = []
    for k in range(round(190 * share)):
        cases.append(random_model(rng, 1 + k % 7, 2 + k % 2))
    for k in range(round(80 * share)):
        cases.append(random_model(rng, 1 + k % 7, 2 + k % 2, unequal=True))
    for k in range(round(60 * share)):
        cases.append(random_model(rng, 1 + k % 7, 2 + k % 2, unequal=k % 3 == 0,
                                  t0=float(rng.uniform(1, 30))))
    for k in range(round(60 * share)):
        cases.append(random_model(rng, 1 + k % 7, 2 + k % 2 * (k % 5 == 0), spread=2.0))
    exact_hits = 0
    for model in cases:
        lb = completion_time_lower_bound(model)
        assert lb is not None
        t_min = exact_min_time(model)
        assert lb <= t_min + TOL * (1 + t_min), (lb, t_min)
        old = tree_time_bound(model)
        assert old is not None and lb >= old - TOL * (1 + old)
        exact_hits += abs(lb - t_min) <= TOL * (1 + t_min)
        for work, room in ((0, 1), (300, 1 << 10), (3000, 8), (30000, 64)):
            early = search_time_bound(model, max_work=work, capacity=room)
            assert early is not None and early[0] <= t_min + TOL * (1 + t_min), (early, t_min)
            if early[1]:
                assert early[0] == pytest.approx(t_min, rel=TOL)
    # Small models are solved within the budget: the bound is then the exact minimum.
    assert exact_hits >= 0.9 * len(cases)


def test_teams_of_three_fall_back_to_the_tree_bound_and_stay_valid() -> None:
    """With teams of b = 3 on M = 3 (some targets b = 3, others 2; 24 instances, N <= 4, some
    with unequal speeds and t0 > 0) the bound is the tree bound (the search scores pairs
    only) and <= the brute-force minimum completion time of the team model."""
    rng = np.random.default_rng(7)
    for k in range(24):
        n = 1 + k % 4
        base = random_model(rng, n, 3, unequal=k % 2 == 1, t0=5.0 if k % 3 == 0 else 0.0)
        sizes = np.where(rng.random(n) < 0.6, 3, 2).astype(np.int64)
        sizes[0] = 3
        model = dataclasses.replace(base, team_sizes=sizes)
        assert model.needs_teams and search_time_bound(model) is None
        lb = completion_time_lower_bound(model)
        assert lb == tree_time_bound(model)
        t_min = brute_min_time(model)
        assert lb is not None and lb <= t_min + TOL * (1 + t_min), (lb, t_min)


def test_known_answer_two_targets() -> None:
    """v1 at (0,0), v2 at (6,0); t1 at (3,0), t2 at (3,4). By hand: t1 first (either vehicle
    flies 3; the other meets it on t1), then t2 from t1 (4): 7. t2 first: 5, then t1 from t2
    (4): 9. So the minimum completion time is 7; the tree bound is max(max E = 5, MST 7 / W 2) =
    5; the search proves 7 exactly."""
    sc = make_scenario(vehicles=[vehicle("v1", 0, 0), vehicle("v2", 6, 0)],
                       targets=[target("t1", 3, 0), target("t2", 3, 4)])
    model = step_model(sc)
    assert tree_time_bound(model) == pytest.approx(5.0, abs=1e-12)
    assert completion_time_lower_bound(model) == pytest.approx(7.0, abs=1e-12)
    assert search_time_bound(model) == (pytest.approx(7.0, abs=1e-12), True)


def test_separation_tree_known_answer() -> None:
    """Two vehicles together at (15, 0) (separation 0), targets at x = 0, 10, 20, 30 on the x
    axis. MST of root + targets: 5 (root to x = 10) + 5 (root to x = 20) + 10 + 10 = 30, so
    the tree bound is max(30 / W = 15, max E = 15) = 15; the separation tree is the same tree
    over one speed, 30. Exact: together the vehicles stay together, so the lead walks a
    Hamiltonian path from x = 15, best 5 + 10 + 20 + 10 = 45, which the search proves."""
    sc = make_scenario(vehicles=[vehicle("v1", 15, 0), vehicle("v2", 15, 0)],
                       targets=[target(f"t{k}", 10.0 * k, 0) for k in range(4)])
    model = step_model(sc)
    assert tree_time_bound(model) == pytest.approx(15.0, abs=1e-12)
    root = search_time_bound(model, max_work=0)
    assert root is not None and root[0] == pytest.approx(30.0, abs=1e-12)
    assert exact_min_time(model) == pytest.approx(45.0, abs=1e-12)
    assert completion_time_lower_bound(model) == pytest.approx(45.0, abs=1e-12)


def test_no_targets_and_cache() -> None:
    """No targets: None. The bound is computed once per model object (the cached value)."""
    sc = make_scenario(vehicles=[vehicle("v1", 0, 0), vehicle("v2", 6, 0)],
                       targets=[target("t1", 3, 0, appears_at=5.0)])
    assert completion_time_lower_bound(step_model(sc)) is None
    model = random_model(np.random.default_rng(3), 5, 2)
    assert completion_time_lower_bound(model) == completion_time_lower_bound(model)


def test_large_model_skips_the_search_and_is_at_least_the_tree_bound() -> None:
    """N = 200, M = 10: expanding the root alone would exceed the work budget, so the search
    is skipped (the bound is the root's node bound, as with no budget at all, and not exact)
    and no lower than the tree bound. (Its time is printed by ``benchmarks.bench_bounds``.)"""
    assert root_expansion_work(200, 10) > MAX_WORK
    model = random_model(np.random.default_rng(11), 200, 10)
    found = search_time_bound(model)
    assert found is not None and found == search_time_bound(model, max_work=0)
    assert found[1] is False
    lb = completion_time_lower_bound(model)
    old = tree_time_bound(model)
    assert lb is not None and old is not None and lb >= old
