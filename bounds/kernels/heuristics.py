"""Feasible sequences of the step model, compiled: greedy constructions and relocation search.

The local search stops on work (relocation moves tried), so its result depends on the model
alone; a wall-clock deadline is an opt-in extra (``inf``: none) that makes it load-dependent.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from bounds.kernels.clock import now
from bounds.kernels.visit import apply_visit, sequence_value
from bounds.model import KernelArrays

INF = np.inf

# `improve` stop reasons.
LOCAL_OPTIMUM = 0
DEADLINE = 1
MOVE_LIMIT = 2


@nb.njit(cache=True)
def greedy(arrays: KernelArrays, rule: int) -> np.ndarray:
    """A greedy sequence: at each step the (target, pair) best by ``rule``.

    Parameters
    ----------
    arrays : KernelArrays
        The model.
    rule : int
        0: largest reward now (ties: earliest); 1: earliest capture (ties: largest reward);
        2: largest reward per unit of time spent.

    Returns
    -------
    numpy.ndarray
        The sequence, (N, 2) rows (target, pair index).
    """
    n = arrays.targets.shape[0]
    m = arrays.positions.shape[0]
    pairs = arrays.pairs
    pos = arrays.positions.copy()
    tmp = np.empty((m, 2))
    visited = np.zeros(n, np.bool_)
    seq = np.zeros((n, 2), np.int64)
    t = arrays.start_time
    for step in range(n):
        bj = -1
        bq = -1
        bk1 = -INF
        bk2 = -INF
        for j in range(n):
            if visited[j]:
                continue
            for q in range(pairs.shape[0]):
                tau, val, _h = apply_visit(pos, tmp, t, j, pairs[q, 0], pairs[q, 1], arrays)
                if rule == 0:
                    k1 = val
                    k2 = -tau
                elif rule == 1:
                    k1 = -tau
                    k2 = val
                else:
                    k1 = val / (tau - t + 1e-9)
                    k2 = -tau
                if k1 > bk1 or (k1 == bk1 and k2 > bk2):
                    bk1 = k1
                    bk2 = k2
                    bj = j
                    bq = q
        t, _val, _h = apply_visit(pos, tmp, t, bj, pairs[bq, 0], pairs[bq, 1], arrays)
        pos[:, :] = tmp
        visited[bj] = True
        seq[step, 0] = bj
        seq[step, 1] = bq
    return seq


@nb.njit(cache=True)
def _order_from(st_pos: np.ndarray, st_t: np.ndarray, st_v: np.ndarray, start: int,
                order: np.ndarray, seq: np.ndarray, arrays: KernelArrays, tmp: np.ndarray,
                tmp2: np.ndarray) -> float:
    """Score ``order`` from position ``start`` on (state ``start`` given).

    Each visit's pair is chosen greedily (largest reward now, ties earliest); fills the states
    start+1.. and ``seq``, and returns the order's value.
    """
    n = order.shape[0]
    pairs = arrays.pairs
    for k in range(start, n):
        j = order[k]
        bv = -INF
        bt = INF
        bq = 0
        for q in range(pairs.shape[0]):
            tau, val, _h = apply_visit(st_pos[k], tmp, st_t[k], j, pairs[q, 0], pairs[q, 1],
                                       arrays)
            if val > bv or (val == bv and tau < bt):
                bv = val
                bt = tau
                bq = q
                tmp2[:, :] = tmp
        seq[k, 0] = j
        seq[k, 1] = bq
        st_pos[k + 1] = tmp2
        st_t[k + 1] = bt
        st_v[k + 1] = st_v[k] + bv
    return float(st_v[n])


@nb.njit(cache=True)
def improve(arrays: KernelArrays, seq: np.ndarray, deadline: float, max_moves: int = 0
            ) -> tuple[np.ndarray, float, int, int]:
    """Local search from ``seq``: move one target to another position while that helps.

    The pairs are re-chosen greedily (largest reward now, ties earliest) from the first changed
    position on; if the greedy pairs make the starting order worse, the start is returned.

    Parameters
    ----------
    arrays : KernelArrays
        The model.
    seq : numpy.ndarray
        Starting sequence, (N, 2).
    deadline : float
        ``time.perf_counter()`` value at which to stop (``inf``: never, the reproducible
        default).
    max_moves : int
        Stop after this many relocation moves (0: no limit).

    Returns
    -------
    tuple
        (improved sequence (N, 2), its value, relocation moves tried, stop reason:
        `LOCAL_OPTIMUM`, `DEADLINE` or `MOVE_LIMIT`).
    """
    n = arrays.targets.shape[0]
    m = arrays.positions.shape[0]
    start_val, _t = sequence_value(arrays, seq)
    order = seq[:, 0].copy()
    trial = order.copy()
    base_seq = np.zeros((n, 2), np.int64)
    work_seq = np.zeros((n, 2), np.int64)
    # States (positions, time, reward so far) before each position: for the accepted order
    # (base) and for the move being tried (work, which copies the unchanged prefix state).
    b_pos = np.empty((n + 1, m, 2))
    b_t = np.empty(n + 1)
    b_v = np.zeros(n + 1)
    w_pos = np.empty((n + 1, m, 2))
    w_t = np.empty(n + 1)
    w_v = np.zeros(n + 1)
    b_pos[0] = arrays.positions
    b_t[0] = arrays.start_time
    tmp = np.empty((m, 2))
    tmp2 = np.empty((m, 2))
    best = _order_from(b_pos, b_t, b_v, 0, order, base_seq, arrays, tmp, tmp2)
    tried = 0
    stop = LOCAL_OPTIMUM
    timed = deadline < INF
    improved = True
    while improved and stop == LOCAL_OPTIMUM:
        improved = False
        for i in range(n):
            for k in range(n):
                if k == i:
                    continue
                lo = i if i < k else k
                for x in range(n):
                    trial[x] = order[x]
                if i < k:
                    for x in range(i, k):
                        trial[x] = order[x + 1]
                else:
                    for x in range(k + 1, i + 1):
                        trial[x] = order[x - 1]
                trial[k] = order[i]
                w_pos[lo] = b_pos[lo]
                w_t[lo] = b_t[lo]
                w_v[lo] = b_v[lo]
                for x in range(lo):
                    work_seq[x, 0] = base_seq[x, 0]
                    work_seq[x, 1] = base_seq[x, 1]
                v = _order_from(w_pos, w_t, w_v, lo, trial, work_seq, arrays, tmp, tmp2)
                tried += 1
                if v > best + 1e-12 * (1.0 + abs(best)):
                    best = v
                    for x in range(n):
                        order[x] = trial[x]
                        base_seq[x, 0] = work_seq[x, 0]
                        base_seq[x, 1] = work_seq[x, 1]
                    for x in range(lo, n + 1):
                        b_pos[x] = w_pos[x]
                        b_t[x] = w_t[x]
                        b_v[x] = w_v[x]
                    improved = True
                if max_moves > 0 and tried >= max_moves:
                    stop = MOVE_LIMIT
                    break
                if timed and tried % 64 == 0 and now() > deadline:
                    stop = DEADLINE
                    break
            if stop != LOCAL_OPTIMUM:
                break
    if best < start_val:
        return seq.copy(), start_val, tried, stop
    return base_seq, best, tried, stop
