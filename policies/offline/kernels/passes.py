"""Compiled local passes over a plan: first-improvement moves, each never lowering the value.

Each pass takes the plan, its evaluation ``S`` (value ``base``) and the work counter, tries
its moves with incremental evaluation (`policies.offline.kernels.timing.evaluate_delta`), keeps
a move when it gains more than a relative 1e-9, and returns the value reached with ``S``
holding the final plan's evaluation.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from policies.offline.kernels.edits import delete_at, insert_at, position_of
from policies.offline.kernels.timing import evaluate, evaluate_delta


@njit(cache=True, inline="always")
def _gains(v, cur):
    return v > cur + 1e-9 * (1.0 + abs(cur))


@njit(cache=True)
def role_pass(P, plan, S, base, work):
    """Exchange the lead and a helper of each capture."""
    n = plan.mem.shape[0]
    cur = base
    si = np.empty(2, dtype=np.int64)
    sp = np.empty(2, dtype=np.int64)
    no_removed = np.empty(0, dtype=np.int64)
    for j in range(n):
        for k in range(1, plan.nmem[j]):
            a, c = plan.mem[j, 0], plan.mem[j, k]
            plan.mem[j, 0], plan.mem[j, k] = c, a
            si[0], sp[0] = a, position_of(plan, a, j)
            si[1], sp[1] = c, position_of(plan, c, j)
            v = evaluate_delta(P, plan, S, cur, si, sp, no_removed)
            work.evaluations[0] += 1
            if _gains(v, cur):
                cur = evaluate(P, plan, S)
            else:
                plan.mem[j, 0], plan.mem[j, k] = a, c
    evaluate(P, plan, S)
    return cur


@njit(cache=True)
def relocate_pass(P, plan, S, base, window, work):
    """Move one appointment within its vehicle's sequence, up to ``window`` places away."""
    m = plan.seq.shape[0]
    cur = base
    si = np.empty(1, dtype=np.int64)
    sp = np.empty(1, dtype=np.int64)
    no_removed = np.empty(0, dtype=np.int64)
    for i in range(m):
        p = 0
        while p < plan.slen[i]:
            j = plan.seq[i, p]
            moved = False
            for q in range(max(0, p - window), min(plan.slen[i], p + window + 1)):
                if q == p:
                    continue
                delete_at(plan, i, p)
                insert_at(plan, i, q, j)
                si[0], sp[0] = i, min(p, q) - 1
                v = evaluate_delta(P, plan, S, cur, si, sp, no_removed)
                work.evaluations[0] += 1
                if _gains(v, cur):
                    cur = evaluate(P, plan, S)
                    moved = True
                    break
                delete_at(plan, i, q)
                insert_at(plan, i, p, j)
            if not moved:
                p += 1
    evaluate(P, plan, S)
    return cur


@njit(cache=True)
def swap_pass(P, plan, S, base, work):
    """Exchange two adjacent appointments of one vehicle."""
    m = plan.seq.shape[0]
    cur = base
    si = np.empty(1, dtype=np.int64)
    sp = np.empty(1, dtype=np.int64)
    no_removed = np.empty(0, dtype=np.int64)
    seq = plan.seq
    for i in range(m):
        for p in range(plan.slen[i] - 1):
            a, c = seq[i, p], seq[i, p + 1]
            seq[i, p], seq[i, p + 1] = c, a
            si[0], sp[0] = i, p - 1
            v = evaluate_delta(P, plan, S, cur, si, sp, no_removed)
            work.evaluations[0] += 1
            if _gains(v, cur):
                cur = evaluate(P, plan, S)
            else:
                seq[i, p], seq[i, p + 1] = a, c
    evaluate(P, plan, S)
    return cur


@njit(cache=True)
def _member_of(plan, j, w):
    for g in range(plan.nmem[j]):
        if plan.mem[j, g] == w:
            return True
    return False


@njit(cache=True)
def _try_handover(P, plan, S, cur, j, k, w, q, work):
    """Give member k's appointment at j to vehicle w at position q; keep it if it gains."""
    si = np.empty(2, dtype=np.int64)
    sp = np.empty(2, dtype=np.int64)
    no_removed = np.empty(0, dtype=np.int64)
    i = plan.mem[j, k]
    pi = position_of(plan, i, j)
    delete_at(plan, i, pi)
    insert_at(plan, w, q, j)
    plan.mem[j, k] = w
    si[0], sp[0] = i, pi - 1
    si[1], sp[1] = w, q - 1
    v = evaluate_delta(P, plan, S, cur, si, sp, no_removed)
    work.evaluations[0] += 1
    if _gains(v, cur):
        return evaluate(P, plan, S), True
    delete_at(plan, w, q)
    insert_at(plan, i, pi, j)
    plan.mem[j, k] = i
    return cur, False


@njit(cache=True)
def exchange_pass(P, plan, S, base, near, work):
    """Give a member's appointment to another vehicle.

    For each capture j and member i, each vehicle w that is a member of one of j's ``near``
    nearest targets' captures (and not of j's) takes i's role in j, inserted next to that
    target in w's sequence (before or after it); i loses the appointment. Covers "change a
    capture's lead or helper" with the new member's position searched locally.
    """
    n = plan.mem.shape[0]
    cur = base
    for j in range(n):
        for k in range(plan.nmem[j]):
            improved = False
            for g in range(near.shape[1]):
                if improved:
                    break
                t2 = near[j, g]
                for g2 in range(plan.nmem[t2]):
                    if improved:
                        break
                    w = plan.mem[t2, g2]
                    if _member_of(plan, j, w):
                        continue
                    pos = position_of(plan, w, t2)
                    for side in range(2):
                        cur, improved = _try_handover(P, plan, S, cur, j, k, w, pos + side,
                                                      work)
                        if improved:
                            break
    evaluate(P, plan, S)
    return cur
