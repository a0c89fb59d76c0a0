"""Compiled (numba) kernels of the solvers, one module per evaluator.

- `solvers.kernels.factored`: the per-vehicle tables of the factored J and the walk over a
  product of candidate lists (`solvers.factored` tabulates and calls them);
- `solvers.kernels.pointwise`: J at single heading vectors and the bookkeeping of the batched
  pattern search (`solvers.pointwise`).

Kernels take their arrays as NamedTuples (numba types them as heterogeneous tuples), defined
next to the kernels that read them.
"""
