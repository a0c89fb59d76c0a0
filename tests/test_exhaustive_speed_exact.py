"""The faster exhaustive search stays exact: dominance between partial sequences, identical
vehicles, and the separation bounds of two equal-speed vehicles, each checked against plain
enumeration (``prune=False``, itself checked against an independent brute force in
``tests/test_bounds.py``) on small instances built to exercise them.
"""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from helpers.bounds import bench_mission, plain_key
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bounds import kernels as K
from bounds.exhaustive import exhaustive, memo_bits
from bounds.kernels.memo import canonical, make_memo, vehicle_classes
from bounds.kernels.node_bounds import path_table
from bounds.model import KernelArrays, StepModel, step_model
from bounds.options import ExhaustiveOptions
from crh_opt.model import parse

TOL = 1e-9
DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="module", autouse=True)
def _compiled() -> None:
    """Compile (or load) the kernels once, outside every test's own work."""
    K.warm_up()


def doc(rng: np.random.Generator, n: int, m: int, *, equal_speeds: bool = False,
        grid: bool = False, rich: bool = True) -> dict[str, Any]:
    """A random scenario document. ``grid`` puts vehicles and targets on a coarse lattice (so
    that states coincide, vehicles start together and targets share points); ``rich`` adds
    per-target and per-pair capture overrides and p_min > 0."""
    def point() -> list[float]:
        if grid:
            return [float(x) for x in rng.integers(0, 4, 2) * 3.0]
        return [float(x) for x in rng.uniform(0, 20, 2)]

    speed = float(rng.uniform(0.7, 1.5))
    vehicles = [{"id": f"v{i}", "position": point(),
                 "speed": speed if equal_speeds else float(rng.choice([speed, 1.0]))}
                for i in range(m)]
    targets = []
    for j in range(n):
        t: dict[str, Any] = {"id": f"t{j}", "position": point(),
                             "reward": float(rng.uniform(20, 60)),
                             "deadline": float(rng.uniform(5, 60)),
                             "alpha": float(rng.uniform(0.2, 1.0)),
                             "beta": float(rng.uniform(0.02, 0.5)), "size": 0.1}
        if rich and rng.random() < 0.3:
            t["capture"] = {"d_star": float(rng.uniform(0.2, 6.0))}
        targets.append(t)
    capture: dict[str, Any] = {"d_star": float(rng.uniform(0.5, 4.0)), "p_max": 1.0,
                               "p_min": 0.0, "decay": 2.0}
    if rich and rng.random() < 0.3:
        capture["p_min"] = float(rng.uniform(0.0, 0.5))
    if rich and rng.random() < 0.3:
        capture["pairs"] = [{"vehicles": ["v0", "v1"], "p_max": float(rng.uniform(0.5, 1.0))}]
    return {"format": "crh-scenario/1", "name": "random", "mission_time": 120.0,
            "vehicles": vehicles, "targets": targets, "capture": capture}


def pruned(arrays: KernelArrays, mode: int, bits: int, memo_min: int = 1) -> tuple[float, int]:
    """The optimum key and the states dropped, by the pruned search with a dominance table."""
    none = np.zeros((arrays.targets.shape[0], 2), np.int64)
    out = K.search(arrays, K.SearchOptions(mode, True, 2 if mode == K.REWARD else 0,
                                           memo_bits=bits, memo_min=memo_min), -np.inf, none)
    return float(out.best), int(out.dominated)


def close(a: float, b: float) -> bool:
    return math.isclose(a, b, rel_tol=TOL, abs_tol=TOL)


def test_dominance_keeps_both_optima() -> None:
    """With the dominance table on in both searches (every depth, also in the completion-time
    search, where `exhaustive` leaves it off), the optimum reward and the minimum completion
    time equal plain enumeration on 300 small instances: M = 2, 3, 4, equal and unequal
    speeds, points on a lattice (coinciding states) and in general position; the table
    really drops states."""
    rng = np.random.default_rng(2031)
    dropped = 0
    for k in range(300):
        m = (2, 2, 3, 4)[k % 4]
        n = int(rng.integers(2, 7 if m == 2 else (5 if m == 3 else 4)))
        sc = parse(doc(rng, n, m, equal_speeds=k % 3 != 0, grid=k % 2 == 0, rich=k % 5 != 0))
        arrays = step_model(sc).kernel_arrays()
        for mode in (0, 1):
            value, drops = pruned(arrays, mode, memo_bits(n))
            dropped += drops
            assert close(value, plain_key(arrays, mode)), (k, mode)
    assert dropped > 3000


def test_a_tiny_table_stays_exact() -> None:
    """A table of 4 slots (one bucket: entries are overwritten all the time) loses pruning, not
    exactness."""
    rng = np.random.default_rng(2032)
    for k in range(30):
        m = 2 + k % 2
        sc = parse(doc(rng, 5 if m == 2 else 4, m, equal_speeds=True, grid=True))
        arrays = step_model(sc).kernel_arrays()
        for mode in (0, 1):
            assert close(pruned(arrays, mode, 2)[0], plain_key(arrays, mode))


def test_identical_vehicles_starting_together_are_merged() -> None:
    """Two identical vehicles at one point: visiting a target with lead 0 or with lead 1 leaves
    states that differ by swapping the vehicles; the table merges them (drops states) and the
    result is still the plain optimum."""
    sc = parse({
        "format": "crh-scenario/1", "name": "twins", "mission_time": 100.0,
        "vehicles": [{"id": "a", "position": [0.0, 0.0], "speed": 1.0},
                     {"id": "b", "position": [0.0, 0.0], "speed": 1.0}],
        "targets": [{"id": f"t{j}", "position": [float(3 * j), float(j % 2)],
                     "reward": 50.0, "deadline": 40.0, "alpha": 0.5, "beta": 0.1,
                     "size": 0.1} for j in range(1, 6)],
        "capture": {"d_star": 2.0, "p_max": 1.0, "p_min": 0.0, "decay": 2.0},
    })
    arrays = step_model(sc).kernel_arrays()
    assert list(vehicle_classes(arrays)) == [0, 0]
    for mode in (0, 1):
        value, drops = pruned(arrays, mode, 10)
        assert drops > 0
        assert close(value, plain_key(arrays, mode))


def swap_is_symmetry(arrays: KernelArrays, u: int, v: int) -> bool:
    """Whether exchanging vehicles u and v leaves speeds and capture tables unchanged (numpy)."""
    m = arrays.speeds.shape[0]
    perm = np.arange(m)
    perm[[u, v]] = [v, u]
    off = ~np.eye(m, dtype=bool)
    return bool(arrays.speeds[u] == arrays.speeds[v] and all(
        np.array_equal(x[:, off], x[:, perm][:, :, perm][:, off])
        for x in (arrays.d_star, arrays.p_max, arrays.p_min)))


def test_vehicle_classes_are_exact_symmetries() -> None:
    """`vehicle_classes` puts two vehicles in one class exactly when swapping them leaves the
    speeds and every capture table unchanged (checked here with numpy on the model's arrays)."""
    rng = np.random.default_rng(2033)
    seen = set()
    for k in range(40):
        m = 3 + k % 2
        d = doc(rng, 3, m, equal_speeds=k % 2 == 0, rich=True)
        if k % 4 == 1:
            d["capture"]["pairs"] = [{"vehicles": ["v0", "v1"], "p_max": 0.7}]
        arrays = step_model(parse(d)).kernel_arrays()
        cls = vehicle_classes(arrays)

        for v in range(m):
            for u in range(v):
                assert (cls[u] == cls[v]) == swap_is_symmetry(arrays, u, v)
        seen.add(tuple(cls))
    assert len(seen) > 1


def test_canonical_key_ignores_the_order_of_identical_vehicles_only() -> None:
    """Swapping two identical vehicles' positions gives the same key and hash; swapping two
    vehicles of different speeds does not (their states are not equivalent)."""
    base = doc(np.random.default_rng(2034), 3, 3, equal_speeds=True, rich=False)
    pos = np.array([[1.0, 2.0], [5.0, 1.0], [3.0, 7.0]])
    arrays = step_model(parse(base)).kernel_arrays()
    memo = make_memo(arrays, 4)
    h = canonical(memo, pos, 5)
    key = memo.buf.copy()
    assert canonical(memo, pos[[2, 0, 1]], 5) == h
    assert np.array_equal(memo.buf, key)
    assert canonical(memo, pos, 6) != h
    base["vehicles"][2]["speed"] = 2.0 * base["vehicles"][0]["speed"]
    arrays = step_model(parse(base)).kernel_arrays()
    assert list(vehicle_classes(arrays)) == [0, 0, 2]
    memo = make_memo(arrays, 4)
    key = canonical_buf(memo, pos)
    assert np.array_equal(canonical_buf(memo, pos[[1, 0, 2]]), key)
    assert not np.array_equal(canonical_buf(memo, pos[[2, 1, 0]]), key)


def canonical_buf(memo: Any, pos: np.ndarray) -> np.ndarray:
    """The canonical key of ``pos`` (a copy)."""
    canonical(memo, pos, 5)
    return np.array(memo.buf)


def random_state(model: StepModel, rng: np.random.Generator) -> tuple[np.ndarray, float,
                                                                      np.ndarray]:
    """A state after a random prefix of visits (helpers stopped part-way): positions, time,
    visited mask."""
    pairs = model.pairs
    n = model.num_targets
    k = int(rng.integers(0, n - 1))
    order = rng.permutation(n)
    pos = np.array(model.vehicle_positions)
    t = model.start_time
    for j in order[:k]:
        a, b = pairs[rng.integers(len(pairs))]
        v, pos = model.visit(pos, t, int(j), int(a), int(b))
        t = v.time
    done = np.zeros(n, dtype=bool)
    done[order[:k]] = True
    return pos, t, done


def test_separation_bounds_hold_from_mid_sequence_states() -> None:
    """Two vehicles of equal speed (the separation bounds apply): from states after a random
    prefix, the time bound is at most the fastest completion and the reward bounds (with and
    without the position assignment) at least the best completion, both by plain enumeration
    of every completion; the separation bound is the binding one often."""
    rng = np.random.default_rng(2035)
    binding = 0
    for k in range(120):
        sc = parse(doc(rng, int(rng.integers(3, 7)), 2, equal_speeds=True, grid=k % 3 == 0,
                       rich=k % 2 == 0))
        model = step_model(sc)
        arr = model.kernel_arrays()
        pos, t, done = random_state(model, rng)
        sub = arr.restricted(pos, t, np.flatnonzero(~done))
        best, fastest = plain_key(sub, 0), -plain_key(sub, 1)
        scratch = K.make_scratch(arr)
        for use in (0, 2):
            assert K.remaining_bound(pos, t, done, arr, use, scratch) >= best - TOL * (1 + best)
        lb = K.remaining_time(pos, t, done, arr, scratch)
        assert lb <= fastest + TOL
        # Without the separation tree (unequal speeds by an ulp), the bound is no higher.
        other = arr._replace(speeds=np.array([arr.speeds[0], np.nextafter(arr.speeds[0], 9)]))
        if lb > K.remaining_time(pos, t, done, other, scratch) + 1e-9:
            binding += 1
    assert binding > 20


def test_path_table_is_the_shortest_hamiltonian_path() -> None:
    """`path_table` (Held-Karp) holds, for every subset U and j in U, the shortest path through U
    ending at j, as enumerating every order finds; it is empty where the separation bound does
    not apply (unequal speeds, M = 3)."""
    rng = np.random.default_rng(2036)
    for n in (1, 2, 4, 6):
        arrays = step_model(parse(doc(rng, n, 2, equal_speeds=True))).kernel_arrays()
        hp = path_table(arrays)
        assert hp.shape[1:] == (1 << n, n)
        d = arrays.target_distances
        for u in range(1, 1 << n):
            members = [j for j in range(n) if u >> j & 1]
            for j in range(n):
                if j not in members:
                    assert hp[0, u, j] == np.inf
                    continue
                rest = [k for k in members if k != j]
                best = min((sum(d[a, b] for a, b in itertools.pairwise((*p, j)))
                            for p in itertools.permutations(rest)), default=0.0)
                assert hp[0, u, j] == pytest.approx(best, rel=1e-12, abs=1e-12)
    unequal = doc(rng, 3, 2, equal_speeds=True)
    unequal["vehicles"][1]["speed"] = 2.0 * unequal["vehicles"][0]["speed"]
    assert path_table(step_model(parse(unequal)).kernel_arrays()).size == 0
    assert path_table(step_model(parse(doc(rng, 3, 3, equal_speeds=True))).kernel_arrays()
                      ).size == 0


def test_benchmark_family_equals_plain_enumeration() -> None:
    """On the benchmark family (`benchmarks.bench_bounds.mission`: identical vehicles, the
    table's best case), `exhaustive` with its defaults and with ``prune=False`` agree on the
    optimum and the minimum completion time; the best sequence replays to the optimum."""
    for seed, n, m in ((2024, 6, 2), (2025, 7, 2), (2026, 4, 3), (2027, 5, 3)):
        model = step_model(parse(bench_mission(np.random.default_rng(seed), n, m)))
        fast = exhaustive(model, ExhaustiveOptions())
        slow = exhaustive(model, ExhaustiveOptions(prune=False))
        assert fast.ok and slow.ok
        assert close(fast.bound, slow.bound)
        assert close(fast.min_completion_time, slow.min_completion_time)
        assert close(math.fsum(v.reward for v in fast.sequence), fast.bound)
        assert fast.info["reward_dominated"] > 0


@settings(max_examples=150, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 5), m=st.integers(2, 3),
       equal=st.booleans(), grid=st.booleans())
def test_property_exhaustive_equals_plain_enumeration(seed: int, n: int, m: int, equal: bool,
                                                      grid: bool) -> None:
    """Property: for any small model (N <= 5, M <= 3; N <= 4 for M = 3), `exhaustive` with the
    default pruning (node bounds, dominance table, separation bounds) returns the plain
    enumeration's optimum and minimum completion time."""
    if m == 3:
        n = min(n, 4)
    model = step_model(parse(doc(np.random.default_rng(seed), n, m, equal_speeds=equal,
                                 grid=grid)))
    fast = exhaustive(model, ExhaustiveOptions(feasible_moves=200))
    arrays = model.kernel_arrays()
    assert close(fast.bound, plain_key(arrays, 0))
    assert close(fast.min_completion_time, -plain_key(arrays, 1))



def test_a_state_reached_at_two_times_keeps_the_earlier() -> None:
    """A mission (`tests/data/memo_two_times.json`, found by searching random missions of the
    benchmark family) where the search meets one state first late with more reward collected,
    then early with less, and only the early one leads to the optimum: the table must compare
    times as well as rewards. A rule that drops an earlier state for a later one with at least
    its reward returns 217.00 here instead of 219.47."""
    sc = parse(json.loads((DATA / "memo_two_times.json").read_text()))
    arrays = step_model(sc).kernel_arrays()
    value, drops = pruned(arrays, 0, memo_bits(len(sc.targets)))
    assert drops > 0
    assert close(value, plain_key(arrays, 0))
    assert math.isclose(value, 219.46797100526373, rel_tol=1e-9)
