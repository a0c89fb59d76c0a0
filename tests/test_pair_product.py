"""Proposed for tests/test_solvers.py: the M = 2 fast walk equals the general one bit for bit."""

import numpy as np
import pytest

from benchmarks.bench_solvers_instances import make_instances
from solvers.factored import factor_terms
from solvers.kernels.factored import pair_product, product


@pytest.mark.parametrize("k", [5, 36])
def test_pair_product_equals_product_bitwise(k: int) -> None:
    """Every cell's value, the best value and the best cell are the same bytes."""
    for inst in make_instances(1, 2, 4, 2):
        angles = -np.pi + 2 * np.pi * np.arange(k) / k
        arrays = factor_terms(inst.problem, angles).arrays
        choice = np.tile(np.arange(k, dtype=np.int64), (2, 1))
        choice[0] = np.random.default_rng(k).permutation(k)  # any list for vehicle 0
        counts = np.full(2, k, dtype=np.int64)
        out_a, out_b = np.empty(k * k), np.empty(k * k)
        idx_a, idx_b = np.zeros(2, dtype=np.int64), np.zeros(2, dtype=np.int64)
        best_a = pair_product(choice, counts, arrays, idx_a, out_a)
        best_b = product(choice, counts, arrays, idx_b, out_b)
        assert out_a.tobytes() == out_b.tobytes()
        assert (best_a, idx_a.tolist()) == (best_b, idx_b.tolist())


def test_pair_product_declines_other_lists() -> None:
    """Vehicle 1's list not 0..K-1 in order: NaN, nothing written (the caller runs product)."""
    inst = make_instances(1, 2, 4, 1)[0]
    arrays = factor_terms(inst.problem, np.linspace(-3, 3, 6)).arrays
    choice = np.tile(np.arange(6, dtype=np.int64), (2, 1))[:, ::-1].copy()
    idx = np.full(2, -7, dtype=np.int64)
    assert np.isnan(pair_product(choice, np.full(2, 6, dtype=np.int64), arrays, idx,
                                 np.empty(0)))
    assert idx.tolist() == [-7, -7]
