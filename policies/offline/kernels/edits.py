"""Compiled plan edits: insert and delete appointments, take a capture out; the kernels' RNG.

Every edit keeps the two views of a `policies.offline.plan.Plan` consistent when it is applied
as documented (an appointment inserted in each member's sequence, and ``mem``/``nmem`` set).
"""

from __future__ import annotations

import numpy as np
from numba import njit

_MASK = np.uint64(0xFFFFFFFFFFFFFFFF)


@njit(cache=True)
def insert_at(plan, i, p, j):
    """Insert target j in vehicle i's sequence before position p."""
    seq, slen = plan.seq, plan.slen
    for q in range(slen[i], p, -1):
        seq[i, q] = seq[i, q - 1]
    seq[i, p] = j
    slen[i] += 1


@njit(cache=True)
def delete_at(plan, i, p):
    """Delete position p of vehicle i's sequence."""
    seq, slen = plan.seq, plan.slen
    for q in range(p, slen[i] - 1):
        seq[i, q] = seq[i, q + 1]
    slen[i] -= 1
    seq[i, slen[i]] = -1


@njit(cache=True)
def position_of(plan, i, j):
    """Index of target j in vehicle i's sequence, -1 if absent."""
    for q in range(plan.slen[i]):
        if plan.seq[i, q] == j:
            return q
    return -1


@njit(cache=True)
def remove_capture(plan, j):
    """Take target j out of the plan (from every member's sequence)."""
    for k in range(plan.nmem[j]):
        i = plan.mem[j, k]
        p = position_of(plan, i, j)
        if p >= 0:
            delete_at(plan, i, p)
        plan.mem[j, k] = -1
    plan.nmem[j] = 0


@njit(cache=True)
def add_capture(plan, j, members, positions, b):
    """Give capture j to ``members[:b]`` (lead first), each at its sequence position.

    ``positions[k]`` is where member k's appointment goes, counted before any of these
    insertions (members are distinct vehicles, so the insertions do not interact).
    """
    for g in range(b):
        insert_at(plan, members[g], positions[g], j)
        plan.mem[j, g] = members[g]
    plan.nmem[j] = b


@njit(cache=True)
def uniform(work):
    """A uniform draw in [0, 1) from the xorshift state ``work.rng[0]`` (advanced)."""
    x = work.rng[0]
    x ^= (x << np.uint64(13)) & _MASK
    x ^= x >> np.uint64(7)
    x ^= (x << np.uint64(17)) & _MASK
    work.rng[0] = x
    return (x >> np.uint64(11)) * (1.0 / 9007199254740992.0)
