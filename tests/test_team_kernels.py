"""The team kernels: compiled without numba's runtime where the module says so."""

from __future__ import annotations

from typing import NamedTuple

import numba as nb
import numpy as np

from crh_opt.team import _kernels as kern


class _Pair(NamedTuple):
    a: np.ndarray
    b: np.ndarray


def _inner(p: _Pair, i: int) -> float:
    return float(p.a[i] + p.b[i])


def _llvm(**options: object) -> str:
    """The IR of a kernel that passes a named tuple of arrays to another, like the search."""
    inner = nb.njit(**options)(_inner)

    def outer(p: _Pair) -> float:
        s = 0.0
        for i in range(p.a.shape[0]):
            s += inner(p, i)
        return s

    compiled = nb.njit(**options)(outer)
    assert compiled(_Pair(np.ones(3), np.ones(3))) == 6.0
    return "\n".join(compiled.inspect_llvm().values())


def test_hot_kernels_do_not_count_references() -> None:
    """The search's inner kernels are declared `hot` (compiled with `kern.NO_NRT`), and numba
    honours that flag: a kernel passing a named tuple of arrays to another calls no
    NRT_incref/NRT_decref under it, where the same kernel compiled with the runtime does (the
    control). If numba stopped honouring ``_nrt``, the search would count references at every
    call again (about 2.6x the time, `benchmarks/bench_nrt.py`) and this fails."""
    for kernel in (kern._refresh, kern._eval_from, kern._visit_gain, kern.seq_value,
                   kern.plan_value_kernel, kern._insert_pass, kern._tails_pass):
        assert kernel.targetoptions.get("_nrt") is False, kernel.__name__
    without = _llvm(**kern.NO_NRT)
    assert "NRT_incref" not in without and "NRT_decref" not in without
    with_nrt = _llvm()
    assert "NRT_incref" in with_nrt and "NRT_decref" in with_nrt
