"""The ``exact`` bound: the simulator's optimum on small missions, with a proven gap.

A branch and bound over visit sequences and roles (target, lead, helper) of the simulator's
model returns an upper bound U, valid for **every** controller, and an incumbent L: its best
plan flown in the simulator. With two vehicles it closes ``U / L - 1 <= 1e-3`` on every m2n4
and m2n8 mission; with three and four it stops at its node limit with a valid, looser bound.
Scope: static targets present at t = 0, teams of two, no failures or joins (anything else is
refused as ``unsupported``). Derivation: docs/bounds.md, *The exact search*.

- `bounds.exact.mission`: the scenario's arrays and what is refused;
- `bounds.exact.kernels`: compiled scalars, travel tables, the future table, node bounds;
- `bounds.exact.tables`: the per-mission tables (`Tables`);
- `bounds.exact.cheap`: the cheap bound of a whole sequence;
- `bounds.exact.envelope`, `bounds.exact.socp`, `bounds.exact.leaf`: one sequence solved by a
  spatial branch and bound of SOCPs;
- `bounds.exact.search`: the branch and bound over sequences (`solve`);
- `bounds.exact.flight`: a plan flown in the simulator; `bounds.exact.warm`: the first
  incumbent, from the team formulation;
- `bounds.exact.method`: `exact`, the registered method.
"""

from bounds.exact.method import exact

__all__ = ["exact"]
