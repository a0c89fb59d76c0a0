"""Compiled (numba) kernels of the exact search (`bounds.exact`), one job per module.

- `bounds.exact.kernels.scalars`: R_j(t) of (2) and p(d) of (5)/(12), scalar;
- `bounds.exact.kernels.geometry`: the certified ball-to-ball travel tables L1 and L2;
- `bounds.exact.kernels.future`: the two- and three-vehicle future table W;
- `bounds.exact.kernels.nodes`: event times, the helper-excess (Delta) DP and the node bounds.

They take the per-mission tables as one `bounds.exact.tables.Tables` and a node's vehicle
states as one `bounds.exact.kernels.nodes.Balls` (NamedTuples, which numba types as
heterogeneous tuples). Derivations: docs/bounds.md, *The exact search*.
"""
