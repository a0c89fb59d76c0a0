"""Depth-first search over every sequence of the step model, optionally branch and bound, compiled.

A node is pruned when its bound (`bounds.kernels.node_bounds`) is below the incumbent by more
than a relative 1e-9 (floating point slack), so pruning never discards a sequence that beats the
incumbent: the pruned search returns the same optimum as plain enumeration.

With a dominance table (``memo_bits > 0``), a child whose state (visited set, vehicle positions
up to permutations of identical vehicles) is *beaten* by a stored one, reached no later and with
no less reward, is dropped: when generated, and again when the search reaches it (a sibling
stored after it may beat it). Every state the search generates is stored and then searched,
pruned by the bound or dropped by a state that beats it; the derivation that this never loses the
optimum is in `bounds.kernels.memo`.

The search stops on work, a count of generated nodes, so the same model always gives the same
result whatever the machine's load; a wall-clock deadline is an opt-in extra (``inf``: none),
and a search it stops is not reproducible.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np

from bounds.kernels.clock import now
from bounds.kernels.memo import MAX_MASK_TARGETS, Memo, canonical, dominated, make_memo, offer
from bounds.kernels.node_bounds import Scratch, make_scratch, remaining_bound, remaining_time
from bounds.kernels.visit import apply_visit
from bounds.model import KernelArrays

SLACK = 1e-9

# `search` statuses.
FINISHED = 0
DEADLINE = 1
NODE_LIMIT = 2

# `SearchOptions.mode`.
REWARD = 0
COMPLETION = 1

# Expansions between two reads of the clock, when a deadline is set.
CHECK_EVERY = 256


class SearchOptions(NamedTuple):
    """What `search` optimises and when it stops; one typed tuple, so one compiled search.

    Build it with Python ``int``, ``bool`` and ``float`` values (as the defaults are): numba
    compiles one specialisation per field type.

    Attributes
    ----------
    mode : int
        `REWARD`: maximise the total reward; `COMPLETION`: minimise the last visit's time.
    prune : bool
        Prune with the node bounds (module docstring); False is plain enumeration.
    use_assignment : int
        Use the assignment position bound at nodes with at least this many targets left (0:
        never; only the per-target ceilings).
    deadline : float
        ``time.perf_counter()`` value at which to stop (``inf``: never, the reproducible
        default).
    check_every : int
        Expansions between clock checks.
    max_nodes : int
        Stop once this many nodes have been generated (0: no limit).
    memo_bits : int
        With pruning, drop dominated partial sequences using a table of ``2**memo_bits``
        states (`bounds.kernels.memo`; 0: off).
    memo_min : int
        Use the table for nodes with at least this many targets left.
    """

    mode: int = REWARD
    prune: bool = True
    use_assignment: int = 0
    deadline: float = math.inf
    check_every: int = CHECK_EVERY
    max_nodes: int = 0
    memo_bits: int = 0
    memo_min: int = 2


class SearchResult(NamedTuple):
    """What `search` returns.

    Attributes
    ----------
    best : float
        Best key found (reward, or minus the completion time in `COMPLETION` mode); the
        incumbent's if nothing beat it.
    sequence : numpy.ndarray
        Its sequence, (N, 2) rows (target, pair index).
    leaves : int
        Complete sequences scored.
    nodes : int
        Nodes generated.
    status : int
        `FINISHED`, `DEADLINE` or `NODE_LIMIT`.
    dominated : int
        Partial sequences dropped as dominated (`bounds.kernels.memo`).
    """

    best: float
    sequence: np.ndarray
    leaves: int
    nodes: int
    status: int
    dominated: int


class SearchState(NamedTuple):
    """The depth-first search's stack: one row per depth.

    N rows each; ``pos``, ``tim``, ``acc`` and ``masks`` have one more, the state after the
    last visit.

    Attributes
    ----------
    pos : numpy.ndarray
        Vehicle positions after each depth's visit, (N + 1, M, 2).
    tim, acc : numpy.ndarray
        Time and collected reward after it, (N + 1,).
    masks : numpy.ndarray
        Visited targets as bits (dominance table), int64 (N + 1,).
    visited : numpy.ndarray
        Targets on the current path, bool (N,).
    path : numpy.ndarray
        The current path, (N, 2) rows (target, pair index).
    ck, cj, cp, cs : numpy.ndarray
        Children of each depth: key, target, pair index, serial in the dominance table,
        (N, N P).
    order : numpy.ndarray
        The order in which the children are searched, int64 (N, N P).
    cn, ci : numpy.ndarray
        Children generated and the next to search per depth, int64 (N,).
    tmp : numpy.ndarray
        Positions after a child's visit, (M, 2).
    """

    pos: np.ndarray
    tim: np.ndarray
    acc: np.ndarray
    masks: np.ndarray
    visited: np.ndarray
    path: np.ndarray
    ck: np.ndarray
    cj: np.ndarray
    cp: np.ndarray
    cs: np.ndarray
    order: np.ndarray
    cn: np.ndarray
    ci: np.ndarray
    tmp: np.ndarray


@nb.njit(cache=True)
def _make_state(arrays: KernelArrays) -> SearchState:
    """The search stack for the model, at the root (the start state)."""
    n = arrays.targets.shape[0]
    m = arrays.positions.shape[0]
    width = n * arrays.pairs.shape[0]
    pos = np.empty((n + 1, m, 2))
    pos[0] = arrays.positions
    tim = np.empty(n + 1)
    tim[0] = arrays.start_time
    return SearchState(pos, tim, np.zeros(n + 1), np.zeros(n + 1, np.int64),
                       np.zeros(n, np.bool_), np.zeros((n, 2), np.int64), np.empty((n, width)),
                       np.empty((n, width), np.int64), np.empty((n, width), np.int64),
                       np.zeros((n, width), np.int64), np.empty((n, width), np.int64),
                       np.zeros(n, np.int64), np.zeros(n, np.int64), np.empty((m, 2)))


@nb.njit(cache=True)
def _expand(depth: int, st: SearchState, arrays: KernelArrays, opts: SearchOptions,
            sc: Scratch, memo: Memo, mask: int, best: float) -> int:
    """Generate, score and order the children of the node at ``depth``; returns leaves scored.

    A child's bound is computed only as far as needed to tell that it falls below the incumbent
    ``best`` (the search prunes it then; `bounds.kernels.node_bounds`, ``cut``).

    With the dominance table on (``memo``, children with at least ``memo_min`` targets left), a
    child some stored state beats is not generated (`bounds.kernels.memo`), and the others are
    stored, their serials in ``st.cs``. ``mask`` holds the node's visited targets as bits.
    """
    pos, tim, acc, visited, tmp = st.pos, st.tim, st.acc, st.visited, st.tmp
    ck, cj, cp, cs, order, cn, ci = st.ck, st.cj, st.cp, st.cs, st.order, st.cn, st.ci
    mode, prune, use_assignment, memo_min = (opts.mode, opts.prune, opts.use_assignment,
                                             opts.memo_min)
    n = arrays.targets.shape[0]
    pairs = arrays.pairs
    cnt = 0
    leaves = 0
    last = depth == n - 1
    use_memo = prune and memo.meta[1] != 0.0 and n - depth - 1 >= max(memo_min, 1)
    # Keys below this are pruned (the test of `search`).
    thr = best - SLACK * (1.0 + abs(best)) if math.isfinite(best) else -math.inf
    for j in range(n):
        if visited[j]:
            continue
        cmask = mask | (1 << j) if use_memo else 0
        for q in range(pairs.shape[0]):
            tau, val, _h = apply_visit(pos[depth], tmp, tim[depth], j, pairs[q, 0], pairs[q, 1],
                                       arrays)
            if mode == REWARD:
                key = acc[depth] + val
            else:
                key = -tau
            serial = -1
            if use_memo:
                hh = canonical(memo, tmp, cmask)
                serial = offer(memo, hh, cmask, tau, acc[depth] + val if mode == REWARD else 0.0)
                if serial < 0:
                    continue
            cs[depth, cnt] = serial
            if last:
                leaves += 1
            elif prune:
                visited[j] = True
                if mode == REWARD:
                    key += remaining_bound(tmp, tau, visited, arrays, use_assignment, sc,
                                           thr - key)
                else:
                    key = -remaining_time(tmp, tau, visited, arrays, sc, -thr)
                visited[j] = False
            ck[depth, cnt] = key
            cj[depth, cnt] = j
            cp[depth, cnt] = q
            cnt += 1
    cn[depth] = cnt
    ci[depth] = 0
    if prune:
        # Most promising first: finds good incumbents early and lets a failed child end the
        # loop (the rest are no better).
        o = np.argsort(-ck[depth, :cnt], kind="mergesort")
        for k in range(cnt):
            order[depth, k] = o[k]
    else:
        for k in range(cnt):
            order[depth, k] = k
    return leaves


@nb.njit(cache=True)
def search(arrays: KernelArrays, opts: SearchOptions, best0: float, seq0: np.ndarray
           ) -> SearchResult:
    """Depth-first search over every sequence of the step model, optionally branch and bound.

    Parameters
    ----------
    arrays : KernelArrays
        The model (N >= 1 targets).
    opts : SearchOptions
        Mode, pruning, dominance table and stopping rules.
    best0 : float
        Incumbent key (reward, or minus the time in `COMPLETION` mode); ``-inf`` for none.
    seq0 : numpy.ndarray
        Incumbent sequence, (N, 2) rows (target, pair index).

    Returns
    -------
    SearchResult
        The best key and sequence, the work done and why the search stopped.
    """
    n = arrays.targets.shape[0]
    pairs = arrays.pairs
    mode, prune, max_nodes = opts.mode, opts.prune, opts.max_nodes
    st = _make_state(arrays)
    pos, tim, acc, visited, path, masks = st.pos, st.tim, st.acc, st.visited, st.path, st.masks
    ck, cj, cp, cs, order, cn, ci = st.ck, st.cj, st.cp, st.cs, st.order, st.cn, st.ci
    sc = make_scratch(arrays)
    memo = make_memo(arrays, opts.memo_bits if prune else 0)
    best = best0
    best_seq = seq0.copy()
    leaves = _expand(0, st, arrays, opts, sc, memo, 0, best)
    nodes = cn[0]
    status = FINISHED
    deadline = opts.deadline
    timed = deadline < math.inf
    since = 0
    depth = 0
    while depth >= 0:
        if ci[depth] >= cn[depth]:
            depth -= 1
            if depth >= 0:
                visited[path[depth, 0]] = False
            continue
        c = order[depth, ci[depth]]
        ci[depth] += 1
        key = ck[depth, c]
        if prune and math.isfinite(best) and key < best - SLACK * (1.0 + abs(best)):
            ci[depth] = cn[depth]
            continue
        j = cj[depth, c]
        q = cp[depth, c]
        path[depth, 0] = j
        path[depth, 1] = q
        if depth == n - 1:
            if key > best:
                best = key
                for k in range(n):
                    best_seq[k, 0] = path[k, 0]
                    best_seq[k, 1] = path[k, 1]
            continue
        tau, val, _h = apply_visit(pos[depth], pos[depth + 1], tim[depth], j, pairs[q, 0],
                                   pairs[q, 1], arrays)
        cmask = masks[depth] | (1 << j) if n <= MAX_MASK_TARGETS else 0
        serial = cs[depth, c]
        if serial > 0:
            # A state stored after this child may beat it now (`bounds.kernels.memo`).
            hh = canonical(memo, pos[depth + 1], cmask)
            if dominated(memo, hh, cmask, tau, acc[depth] + val if mode == REWARD else 0.0,
                         serial):
                memo.tally[1] += 1
                continue
        tim[depth + 1] = tau
        acc[depth + 1] = acc[depth] + val
        masks[depth + 1] = cmask
        visited[j] = True
        depth += 1
        leaves += _expand(depth, st, arrays, opts, sc, memo, cmask, best)
        nodes += cn[depth]
        if max_nodes > 0 and nodes >= max_nodes:
            status = NODE_LIMIT
            break
        if timed:
            since += 1
            if since >= opts.check_every:
                since = 0
                if now() > deadline:
                    status = DEADLINE
                    break
    return SearchResult(best, best_seq, leaves, nodes, status, memo.tally[1])
