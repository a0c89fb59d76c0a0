"""Compiled insertion: the best way to add one capture to a plan, and greedy re-creation.

`best_insertion` chooses a capture's lead, its helper(s) and their positions in their
sequences among all vehicles (or among a fixed team): every (vehicle, position) *slot* is
screened by a surrogate, the best are combined into teams, and the best teams are evaluated
exactly (`policies.offline.kernels.timing.evaluate_delta`). `recreate` inserts unplanned targets
one by one where that gains; `cleanup` drops captures worth nothing.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from policies.offline.kernels.edits import add_capture, position_of, remove_capture, uniform
from policies.offline.kernels.timing import (
    APPEAR_EPS,
    NEG_INF,
    allowed,
    evaluate,
    evaluate_delta,
    hyp,
    reward_at,
    slope_at,
)


class Slots(NamedTuple):
    """Every (vehicle, position) where capture j could be inserted, screened (kernel-internal).

    Attributes
    ----------
    vehicle, position : numpy.ndarray
        int64 the slot's vehicle and the sequence position the appointment would take.
    early_lead, early_help : numpy.ndarray
        Earliest time the vehicle can be ready at j as lead (disk boundary) or helper.
    late_lead, late_help : numpy.ndarray
        Latest such time that does not delay its next appointment (inf: none after).
    weight : numpy.ndarray
        Reward slope summed over the vehicle's remaining valued appointments.
    score_lead, score_help : numpy.ndarray
        Surrogate value of the slot as lead or helper (-inf: infeasible).
    """

    vehicle: np.ndarray
    position: np.ndarray
    early_lead: np.ndarray
    early_help: np.ndarray
    late_lead: np.ndarray
    late_help: np.ndarray
    weight: np.ndarray
    score_lead: np.ndarray
    score_help: np.ndarray


class Candidates(NamedTuple):
    """Teams for capture j built from slots, with their surrogate values (kernel-internal).

    Attributes
    ----------
    estimate : numpy.ndarray
        Surrogate value per team.
    lead : numpy.ndarray
        int64 lead slot per team.
    helpers : numpy.ndarray
        (C, B - 1) int64 helper slots per team.
    """

    estimate: np.ndarray
    lead: np.ndarray
    helpers: np.ndarray


@njit(cache=True)
def helper_radius(P, j):
    """The smallest d* - margin of target j over all pairs (the screening radius)."""
    m = P.vpos.shape[0]
    rj = np.inf
    for a in range(m):
        for c in range(m):
            if a != c:
                rj = min(rj, P.dstar[j, a, c])
    return rj - P.margin


@njit(cache=True)
def screen_slots(P, plan, S, j, rj):
    """Every slot of capture j with its surrogate (`Slots`)."""
    m = plan.seq.shape[0]
    total = 0
    for i in range(m):
        total += plan.slen[i] + 1
    out = Slots(np.empty(total, dtype=np.int64), np.empty(total, dtype=np.int64),
                np.empty(total), np.empty(total), np.empty(total), np.empty(total),
                np.empty(total), np.empty(total), np.empty(total))
    yx, yy, s = P.y[j, 0], P.y[j, 1], P.size[j]
    t_app = P.appear[j] + APPEAR_EPS
    u = 0
    for i in range(m):
        # suffix sums of the reward slopes of the vehicle's chain
        w = 0.0
        ws = np.zeros(plan.slen[i] + 1)
        for q in range(plan.slen[i] - 1, -1, -1):
            k = plan.seq[i, q]
            if S.val[k] > 0.0:
                w += slope_at(P, k, S.tau[k])
            ws[q] = w
        for p in range(plan.slen[i] + 1):
            if p == 0:
                px, py, t0 = P.vpos[i, 0], P.vpos[i, 1], P.vstart[i]
            else:
                px, py = S.postx[i, p - 1], S.posty[i, p - 1]
                t0 = S.tau[plan.seq[i, p - 1]]
            d = hyp(px - yx, py - yy)
            el = max(t0 + max(d - s, 0.0) / P.vspeed[i], t_app)
            eh = max(t0 + max(d - rj, 0.0) / P.vspeed[i], t_app)
            ll, lh, wi = np.inf, np.inf, 0.0
            if p < plan.slen[i]:
                k = plan.seq[i, p]
                off = P.size[k] if plan.mem[k, 0] == i else rj
                dk = hyp(P.y[k, 0] - yx, P.y[k, 1] - yy)
                ll = S.tau[k] - max(dk - off, 0.0) / P.vspeed[i]
                lh = S.tau[k] - max(dk - rj - off, 0.0) / P.vspeed[i]
                wi = ws[p]
            out.vehicle[u], out.position[u] = i, p
            out.early_lead[u], out.early_help[u] = el, eh
            out.late_lead[u], out.late_help[u], out.weight[u] = ll, lh, wi
            ok_l = el <= P.mission_time and el < P.vfail[i] and el < P.vanish[j]
            ok_h = eh <= P.mission_time and eh < P.vfail[i] and eh < P.vanish[j]
            out.score_lead[u] = (reward_at(P, j, el) - wi * max(el - ll, 0.0)) if ok_l else NEG_INF
            out.score_help[u] = (reward_at(P, j, eh) - wi * max(eh - lh, 0.0)) if ok_h else NEG_INF
            u += 1
    return out


@njit(cache=True)
def _pair_candidates(P, j, sl, ol, oh, nl, nh, width):
    """Every (lead slot, helper slot) pair of the best ``nl`` x ``nh`` (b_j = 2)."""
    out = Candidates(np.full(nl * nh, NEG_INF), np.full(nl * nh, -1, dtype=np.int64),
                     np.full((nl * nh, max(width - 1, 1)), -1, dtype=np.int64))
    nc = 0
    for x in range(nl):
        a = ol[x]
        if sl.score_lead[a] == NEG_INF:
            break
        la = sl.vehicle[a]
        for z in range(nh):
            c = oh[z]
            if sl.score_help[c] == NEG_INF:
                break
            lh = sl.vehicle[c]
            if lh == la:
                continue
            t = max(sl.early_lead[a], sl.early_help[c])
            if not (t <= P.mission_time and t < P.vfail[la] and t < P.vfail[lh]
                    and t < P.vanish[j] and allowed(P, la, lh, t)):
                continue
            out.estimate[nc] = (reward_at(P, j, t) * P.pmax[j, la, lh]
                                - sl.weight[a] * max(t - sl.late_lead[a], 0.0)
                                - sl.weight[c] * max(t - sl.late_help[c], 0.0))
            out.lead[nc] = a
            out.helpers[nc, 0] = c
            nc += 1
    return Candidates(out.estimate[:nc], out.lead[:nc], out.helpers[:nc])


@njit(cache=True)
def _group_candidates(P, j, sl, ol, oh, nl, nh, width):
    """Each of the best ``nl`` lead slots with its best distinct helper slots (b_j > 2)."""
    b = P.need[j]
    out = Candidates(np.full(nl, NEG_INF), np.full(nl, -1, dtype=np.int64),
                     np.full((nl, max(width - 1, 1)), -1, dtype=np.int64))
    nc = 0
    for x in range(nl):
        a = ol[x]
        if sl.score_lead[a] == NEG_INF:
            break
        la = sl.vehicle[a]
        got = 0
        t = sl.early_lead[a]
        pmin_ = 1.0
        for z in range(nh):
            c = oh[z]
            if sl.score_help[c] == NEG_INF:
                break
            vh = sl.vehicle[c]
            if vh == la:
                continue
            dup = False
            for g in range(got):
                if sl.vehicle[out.helpers[nc, g]] == vh:
                    dup = True
            if dup or not allowed(P, la, vh, max(t, sl.early_help[c])):
                continue
            out.helpers[nc, got] = c
            got += 1
            t = max(t, sl.early_help[c])
            pmin_ = min(pmin_, P.pmax[j, la, vh])
            if got == b - 1:
                break
        if got < b - 1:
            continue
        ok = t <= P.mission_time and t < P.vanish[j] and t < P.vfail[la]
        for g in range(got):
            ok = ok and t < P.vfail[sl.vehicle[out.helpers[nc, g]]]
        if not ok:
            continue
        est = reward_at(P, j, t) * pmin_ - sl.weight[a] * max(t - sl.late_lead[a], 0.0)
        for g in range(got):
            c = out.helpers[nc, g]
            est -= sl.weight[c] * max(t - sl.late_help[c], 0.0)
        out.estimate[nc] = est
        out.lead[nc] = a
        nc += 1
    return Candidates(out.estimate[:nc], out.lead[:nc], out.helpers[:nc])


@njit(cache=True)
def best_insertion(P, plan, S, base, j, cfg, work):
    """Best way to add capture j to the plan: ``(value, members, positions)``.

    Every slot is screened by a surrogate (`screen_slots`): the earliest time the vehicle can
    be ready at j from the appointment before, and the delay it then causes to its next
    appointment weighted by the reward slopes of its remaining chain; the ``cfg.k_lead`` best
    lead slots and ``cfg.k_help`` best helper slots are combined into teams (for b_j = 2
    every pair; for more, each lead with the best distinct helpers), teams are ranked by the
    surrogate and the ``cfg.n_exact`` best (each kept with probability 1 - ``cfg.blink``) are
    evaluated exactly. ``S`` must hold the current plan's evaluation (value ``base``); the
    exact evaluations are incremental and leave it as it is, and the plan is restored.

    Returns the new plan value (-inf: no feasible insertion), the members (B,) lead first
    (-1: none) and their sequence positions (B,).
    """
    m = plan.seq.shape[0]
    b = P.need[j]
    width = plan.mem.shape[1]
    sl = screen_slots(P, plan, S, j, helper_radius(P, j))
    ol = np.argsort(-sl.score_lead)
    oh = np.argsort(-sl.score_help)
    nl = min(cfg.k_lead, sl.vehicle.shape[0])
    nh = min(cfg.k_help, sl.vehicle.shape[0])
    if b == 2:
        cands = _pair_candidates(P, j, sl, ol, oh, nl, nh, width)
    else:
        cands = _group_candidates(P, j, sl, ol, oh, nl, nh, width)
    best = NEG_INF
    best_members = np.full(max(width, 1), -1, dtype=np.int64)
    best_pos = np.full(max(width, 1), -1, dtype=np.int64)
    if cands.lead.shape[0] == 0 or b > m:
        return best, best_members, best_pos
    order = np.argsort(-cands.estimate)
    members = np.empty(b, dtype=np.int64)
    positions = np.empty(b, dtype=np.int64)
    seeds_p = np.empty(b, dtype=np.int64)
    no_removed = np.empty(0, dtype=np.int64)
    tried = 0
    for x in range(order.shape[0]):
        if tried >= cfg.n_exact:
            break
        cidx = order[x]
        if cfg.blink > 0.0 and uniform(work) < cfg.blink:
            continue
        tried += 1
        a = cands.lead[cidx]
        members[0], positions[0] = sl.vehicle[a], sl.position[a]
        for g in range(b - 1):
            c = cands.helpers[cidx, g]
            members[g + 1], positions[g + 1] = sl.vehicle[c], sl.position[c]
        add_capture(plan, j, members, positions, b)
        for g in range(b):
            seeds_p[g] = positions[g] - 1
        v = evaluate_delta(P, plan, S, base, members, seeds_p, no_removed)
        work.evaluations[0] += 1
        if v > best:
            best = v
            best_members[:b] = members
            best_pos[:b] = positions
        remove_capture(plan, j)
    return best, best_members, best_pos


@njit(cache=True)
def recreate(P, plan, S, order, cfg, work):
    """Insert the targets of ``order`` one by one at their best place when that gains.

    Returns the plan's value after the insertions (``S`` holds its evaluation).
    """
    cur = evaluate(P, plan, S)
    work.evaluations[0] += 1
    for x in range(order.shape[0]):
        j = order[x]
        if plan.nmem[j] > 0:
            continue
        v, members, positions = best_insertion(P, plan, S, cur, j, cfg, work)
        if members[0] >= 0 and v > cur + 1e-9 * (1.0 + abs(cur)):
            add_capture(plan, j, members, positions, P.need[j])
            cur = v
        evaluate(P, plan, S)
        work.evaluations[0] += 1
    return cur


@njit(cache=True)
def cleanup(P, plan, S, work):
    """Drop captures worth nothing (after T, after a failure, disallowed) unless that loses.

    Returns the plan's value (``S`` holds its evaluation).
    """
    n, bm = plan.mem.shape
    cur = evaluate(P, plan, S)
    work.evaluations[0] += 1
    keep_m = np.empty(bm, dtype=np.int64)
    keep_p = np.empty(bm, dtype=np.int64)
    for j in range(n):
        if plan.nmem[j] == 0 or S.val[j] > 0.0:
            continue
        k_n = plan.nmem[j]
        for k in range(k_n):
            keep_m[k] = plan.mem[j, k]
            keep_p[k] = position_of(plan, plan.mem[j, k], j)
        remove_capture(plan, j)
        v = evaluate(P, plan, S)
        work.evaluations[0] += 1
        if v >= cur - 1e-9 * (1.0 + abs(cur)):
            cur = v
        else:
            add_capture(plan, j, keep_m, keep_p, k_n)
            cur = evaluate(P, plan, S)
    evaluate(P, plan, S)
    return cur
