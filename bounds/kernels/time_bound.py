"""The completion-time lower bound's compiled parts: a node bound and a budgeted best-first search.

Derivations are in `bounds.timebound`; this module only computes them.

- `node_time_bound`: a lower bound on the last visit time of every completion of a state
  (vehicle positions, time, targets still to visit): the earliest arrivals, the spanning tree
  over ``W``, and, for two vehicles of equal speed, the *separation tree* (spanning tree with
  target-to-target edges shortened by the vehicles' separation, over one speed).
- `best_first`: best-first search over the exact step model (`bounds.kernels.visit.apply_visit`)
  whose open nodes are ranked by `node_time_bound`; stopped on a work budget, the smallest
  bound among the open nodes is a lower bound on the minimum completion time.
"""

from __future__ import annotations

import heapq
import math

import numba as nb
import numpy as np

from bounds.kernels.spanning_tree import shifted_tree_length
from bounds.kernels.visit import apply_visit
from bounds.model import KernelArrays

INF = np.inf


@nb.njit(cache=True)
def node_time_bound(pos: np.ndarray, t: float, visited: np.ndarray, arrays: KernelArrays,
                    equal_pair: bool, rr: np.ndarray, idx: np.ndarray, key: np.ndarray,
                    done: np.ndarray) -> float:
    """Lower bound on the last visit time of every completion of the state (`bounds.timebound`).

    Parameters
    ----------
    pos : numpy.ndarray
        Vehicle positions, (M, 2).
    t : float
        Time of the state.
    visited : numpy.ndarray
        True for targets already visited, (N,).
    arrays : KernelArrays
        The model (pairs only).
    equal_pair : bool
        The model has two vehicles of equal speed: add the separation tree.
    rr, idx, key, done : numpy.ndarray
        Scratch of length >= N (float, int64, float, bool).

    Returns
    -------
    float
        The bound (``t`` when nothing remains).
    """
    n = arrays.targets.shape[0]
    m = pos.shape[0]
    nr = 0
    best = t
    for j in range(n):
        if visited[j]:
            continue
        rmin = INF
        emin = INF
        for i in range(m):
            dx = pos[i, 0] - arrays.targets[j, 0]
            dy = pos[i, 1] - arrays.targets[j, 1]
            d = math.sqrt(dx * dx + dy * dy)
            if d < rmin:
                rmin = d
            e = t + d / arrays.speeds[i]
            if e < emin:
                emin = e
        if emin > best:
            best = emin
        idx[nr] = j
        rr[nr] = rmin
        nr += 1
    if nr == 0:
        return t
    dtt = arrays.target_distances
    tm = t + shifted_tree_length(rr, dtt, idx, nr, 0.0, key, done) / arrays.pair_speed
    if tm > best:
        best = tm
    if equal_pair:
        dx = pos[0, 0] - pos[1, 0]
        dy = pos[0, 1] - pos[1, 1]
        sep = math.sqrt(dx * dx + dy * dy)
        ts = t + shifted_tree_length(rr, dtt, idx, nr, sep, key, done) / arrays.speeds[0]
        if ts > best:
            best = ts
    return best


@nb.njit(cache=True)
def best_first(arrays: KernelArrays, equal_pair: bool, incumbent: float, max_work: int,
               capacity: int) -> tuple[float, bool, int, int]:
    """Best-first search of the minimum completion time, stopped on work (`bounds.timebound`).

    Parameters
    ----------
    arrays : KernelArrays
        The model (pairs only, N >= 1).
    equal_pair : bool
        Passed to `node_time_bound`.
    incumbent : float
        Completion time of some sequence (``inf``: none); nodes bounded at or above it are
        dropped (they cannot lower the result).
    max_work : int
        Stop expanding once this much work (sum over generated children of the targets left,
        squared) is spent.
    capacity : int
        Most nodes stored; children that do not fit are dropped and their bounds kept.

    Returns
    -------
    tuple
        (lower bound, whether the search finished (the bound is then the exact minimum),
        expansions, work spent).
    """
    n = arrays.targets.shape[0]
    m = arrays.positions.shape[0]
    pairs = arrays.pairs
    npairs = pairs.shape[0]
    parent = np.empty(capacity, np.int64)
    tgt = np.empty(capacity, np.int32)
    prq = np.empty(capacity, np.int32)
    depth = np.empty(capacity, np.int32)
    rr = np.empty(n)
    key = np.empty(n)
    idx = np.empty(n, np.int64)
    done = np.empty(n, np.bool_)
    visited = np.zeros(n, np.bool_)
    pos = arrays.positions.copy()
    tmp = np.empty((m, 2))
    child = np.empty((m, 2))
    path = np.empty(n, np.int64)
    best = incumbent
    lost = INF
    root_lb = node_time_bound(pos, arrays.start_time, visited, arrays, equal_pair, rr, idx, key,
                              done)
    parent[0] = -1
    depth[0] = 0
    tgt[0] = -1
    prq[0] = -1
    count = 1
    heap = [(root_lb, 0)]
    work = 0
    expansions = 0
    while len(heap) > 0:
        lb, node = heap[0]
        if lb >= best:
            # Every open node is bounded at or above a sequence found: that sequence is optimal
            # (children dropped for lack of room are bounded by ``lost``).
            return (best if best < lost else lost), lost >= best, expansions, work
        if work >= max_work:
            break
        heapq.heappop(heap)
        expansions += 1
        # Rebuild the node's state by replaying its path from the start.
        d = depth[node]
        k = node
        for s in range(d - 1, -1, -1):
            path[s] = k
            k = parent[k]
        for j in range(n):
            visited[j] = False
        pos[:, :] = arrays.positions
        t = arrays.start_time
        for s in range(d):
            c = path[s]
            q = prq[c]
            t, _v, _h = apply_visit(pos, tmp, t, tgt[c], pairs[q, 0], pairs[q, 1], arrays)
            pos[:, :] = tmp
            visited[tgt[c]] = True
        left = n - d - 1
        for j in range(n):
            if visited[j]:
                continue
            visited[j] = True
            for q in range(npairs):
                tau, _v, _h = apply_visit(pos, child, t, j, pairs[q, 0], pairs[q, 1], arrays)
                if left == 0:
                    if tau < best:
                        best = tau
                    continue
                clb = node_time_bound(child, tau, visited, arrays, equal_pair, rr, idx, key,
                                      done)
                work += left * left + m
                if clb < lb:
                    clb = lb
                if clb >= best:
                    continue
                if count < capacity:
                    parent[count] = node
                    tgt[count] = j
                    prq[count] = q
                    depth[count] = d + 1
                    heapq.heappush(heap, (clb, count))
                    count += 1
                elif clb < lost:
                    lost = clb
            visited[j] = False
    out = best
    if len(heap) > 0 and heap[0][0] < out:
        out = heap[0][0]
    if lost < out:
        out = lost
    return out, len(heap) == 0 and lost >= best, expansions, work
