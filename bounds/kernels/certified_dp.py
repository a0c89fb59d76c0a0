"""The pricing problem of the certified bound (`bounds.certified`): a time-expanded path DP.

One vehicle's *relaxed path* is a sequence of visits ``(node, slot)``; a node is a target at one
radius level (inside its disk, or a helper ring), a slot an interval ``[theta_t, theta_t +
delta)``. A visit earns ``credit[slot, node] - penalty[node]``; from ``(n, t)`` the next visit is
to a node of another target, in a slot ``t' >= t + offset[n, n']``, and a next visit in the
*same* slot must be to a target of higher index (visits within one slot may be taken in any
order, docs/bounds.md proves it, and this order keeps the graph acyclic). The DP runs
backwards over slots and returns, for every ``(slot, node)``, the best value of a path that
starts there or later; a vehicle's best path is then read off at its own start slots.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numba as nb
import numpy as np

if TYPE_CHECKING:
    from bounds.certified.classes import NgMemory, VehicleClass

NEG = -np.inf


@nb.njit(cache=True)
def price(credit: np.ndarray, node_target: np.ndarray, penalty: np.ndarray,
          vehicle_class: VehicleClass, memory: NgMemory) -> tuple[np.ndarray, ...]:
    """Backward DP over slots and ng-memories for one class of vehicles.

    ng-route relaxation: each target j has a neighbourhood ``ng[j]`` (its g nearest other
    targets). A label's memory is the set of neighbours of its target visited "recently"; a
    move to a target in the memory is forbidden (it would revisit it), and the memory after a
    move to k is ``{j} | memory`` restricted to ``ng[k]``. Moves to a target outside ``ng[j]``
    forget all but j (a smaller memory forbids less: still a relaxation). A real vehicle never
    revisits a target, so every real path is an ng-path.

    Parameters
    ----------
    credit : numpy.ndarray
        Credit of a visit, float64 (K, Nn); ``-inf`` where the node cannot be visited.
    node_target : numpy.ndarray
        Target of each node, int64 (Nn,); nodes are sorted by target.
    penalty : numpy.ndarray
        What a visit to each node pays (its row's multiplier), float64 (Nn,).
    vehicle_class : VehicleClass
        The class (`bounds.certified.classes.VehicleClass`): ``offsets``, the least slot offset
        from node n to node n', int64 (Nn, Nn); ``order``, for each node the nodes sorted by
        offset (itself last); ``end_slot``, slots ``t >= end_slot`` are not available to it
        (failure or mission end).
    memory : NgMemory
        The ng-route data (`bounds.certified.classes.NgMemory`): ``ng``, neighbourhoods, int64
        (N, g) (-1 pads); ``trans[j, q, r]``, where target ``ng[ng[j, q], r]`` sits in j's
        memory: its bit in ``ng[j]``, -2 if it is j itself, -1 if neither, int64 (N, g, g);
        ``far_mask``, the memory at k after a move from j to k outside ``ng[j]``: j's bit in
        ``ng[k]`` or 0, int64 (N, N); ``first_node``, the nodes of target j are
        ``first_node[j]`` to ``first_node[j + 1] - 1``, int64 (N + 1,).

    Returns
    -------
    tuple of numpy.ndarray
        ``sv`` (K + 1, Nn, 2^g): best value of a path whose first visit is to n with that
        memory at slot t or later (``-inf`` if none); ``ss``: that first slot; ``hn``, ``hm``,
        ``hs`` (K, Nn, 2^g): the next visit's node (-1: stop), memory and slot.
    """
    offsets, order, end_slot = vehicle_class.offsets, vehicle_class.order, vehicle_class.end_slot
    ng, trans, far_mask, first_node = memory
    k, nn = credit.shape
    g = ng.shape[1]
    nmask = 1 << g
    sv = np.full((k + 1, nn, nmask), NEG)
    ss = np.full((k + 1, nn, nmask), -1, dtype=np.int64)
    hn = np.full((k, nn, nmask), -1, dtype=np.int64)
    hm = np.zeros((k, nn, nmask), dtype=np.int64)
    hs = np.full((k, nn, nmask), -1, dtype=np.int64)
    here = np.full((nn, nmask), NEG)
    last = min(end_slot, k)
    # Most far moves read memory 0: a compact copy of those values keeps the reads, scattered
    # over up to K slots, within cache (the DP is bound by memory latency, not arithmetic).
    sv0 = np.full((k + 1, nn), NEG)
    nt = far_mask.shape[0]
    near_to = np.zeros((nt, nt), dtype=np.bool_)
    for j in range(nt):
        for q in range(g):
            if ng[j, q] >= 0:
                near_to[j, ng[j, q]] = True
    for t in range(last - 1, -1, -1):
        for n in range(nn - 1, -1, -1):
            for mu in range(nmask):
                here[n, mu] = NEG
            c = credit[t, n]
            if c == NEG:
                continue
            j = node_target[n]
            # Far moves: the memory at the next node does not depend on this one's.
            fv, fn, fm, fs = 0.0, -1, 0, -1
            row = order[n]
            for qq in range(nn - 1):
                m = row[qq]
                o = offsets[n, m]
                if t + o >= last:
                    break  # sorted by offset: every later node is out of reach too
                jm = node_target[m]
                if jm == j or near_to[j, jm]:
                    continue
                mk = far_mask[j, jm]
                if o == 0 and jm > j and here[m, mk] > fv:
                    fv, fn, fm, fs = here[m, mk], m, mk, t
                tt = t + o if o > 0 else t + 1
                v = sv0[tt, m] if mk == 0 else sv[tt, m, mk]
                if v > fv:
                    fv, fn, fm, fs = v, m, mk, ss[tt, m, mk]
            for mu in range(nmask):
                bv, bn, bm, bs = fv, fn, fm, fs
                for q in range(g):
                    jq = ng[j, q]
                    if jq < 0 or (mu >> q) & 1:
                        continue
                    # Memory at jq: {j} and mu's members, as bits of ng[jq].
                    mk = 0
                    for r in range(g):
                        src = trans[j, q, r]
                        if src == -2 or (src >= 0 and (mu >> src) & 1):
                            mk |= 1 << r
                    for m in range(first_node[jq], first_node[jq + 1]):
                        o = offsets[n, m]
                        if t + o >= last:
                            continue
                        if o == 0 and jq > j and here[m, mk] > bv:
                            bv, bn, bm, bs = here[m, mk], m, mk, t
                        tt = t + o if o > 0 else t + 1
                        if sv[tt, m, mk] > bv:
                            bv, bn, bm, bs = sv[tt, m, mk], m, mk, ss[tt, m, mk]
                here[n, mu] = c - penalty[n] + bv
                hn[t, n, mu], hm[t, n, mu], hs[t, n, mu] = bn, bm, bs
        for n in range(nn):
            for mu in range(nmask):
                if here[n, mu] > sv[t + 1, n, mu]:
                    sv[t, n, mu], ss[t, n, mu] = here[n, mu], t
                else:
                    sv[t, n, mu], ss[t, n, mu] = sv[t + 1, n, mu], ss[t + 1, n, mu]
            sv0[t, n] = sv[t, n, 0]
    return sv, ss, hn, hm, hs


@nb.njit(cache=True)
def best_paths(sv: np.ndarray, ss: np.ndarray, hn: np.ndarray, hm: np.ndarray, hs: np.ndarray,
               start: np.ndarray, count: int) -> tuple[float, np.ndarray, np.ndarray]:
    """One vehicle's best relaxed paths, from its earliest slot at each node.

    Parameters
    ----------
    sv, ss, hn, hm, hs : numpy.ndarray
        The output of `price` for the vehicle's class.
    start : numpy.ndarray
        The vehicle's earliest slot at each node, int64 (Nn,) (``>= K``: unreachable).
    count : int
        Most paths to return: the best path of each of the ``count`` best first visits.

    Returns
    -------
    tuple
        The best path's value (``max(0, ...)``: the empty path is worth 0); the paths' visits
        as one int64 array (V, 2) of ``(slot, node)``; and where each path begins in it, int64
        (P + 1,), best path first (P = 0 when no path is worth more than the empty one).
    """
    k = sv.shape[0] - 1
    nn = sv.shape[1]
    first = np.full(nn, NEG)
    for n in range(nn):
        s = start[n]
        if s < k:
            first[n] = sv[s, n, 0]
    rank = np.argsort(-first)
    value = max(0.0, first[rank[0]]) if nn else 0.0
    out = []
    bounds = [0]
    for r in range(min(count, nn)):
        n0 = rank[r]
        if not first[n0] > 0.0:
            break
        n, mu, t = n0, 0, ss[start[n0], n0, 0]
        while n >= 0:
            out.append((t, n))
            n, mu, t = hn[t, n, mu], hm[t, n, mu], hs[t, n, mu]
        bounds.append(len(out))
    path = np.empty((len(out), 2), dtype=np.int64)
    for i in range(len(out)):
        path[i, 0] = out[i][0]
        path[i, 1] = out[i][1]
    return value, path, np.array(bounds, dtype=np.int64)
