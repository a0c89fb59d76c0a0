"""Dominance between partial sequences of the step model, compiled: a fixed-size table of states.

A partial sequence whose state (visited targets, vehicle positions up to permutations of
identical vehicles) another one reached no later and with no less reward is dropped: its
continuations are the same visits, shifted in time, and rewards do not grow with time. Why this
never loses the optimum is in docs/bounds.md, *Dominance between partial sequences*. The table
is a cache: entries are overwritten when their bucket is full, which only loses pruning, never
exactness, and its contents depend on the search order alone, so results stay reproducible.
"""

from __future__ import annotations

from typing import NamedTuple

import numba as nb
import numpy as np

from bounds.model import KernelArrays

# Slots per bucket (consecutive, aligned).
WAYS = 4
# Targets a bit mask can hold: larger models run without the table.
MAX_MASK_TARGETS = 52


class Memo(NamedTuple):
    """The dominance table and its scratch (docs/bounds.md, *Dominance between partial sequences*).

    Attributes
    ----------
    rows : numpy.ndarray
        float64 (size, 4 + 2M), one slot per row (one cache line for M = 2): the visited set as
        a bit mask (-1 for an empty slot; exact in float64 for N <= `MAX_MASK_TARGETS`), the
        slot's serial (insertion number), time, reward collected (0 in the completion-time
        search), then the canonical positions.
    classes : numpy.ndarray
        Class of each vehicle (`vehicle_classes`), int64 (M,).
    buf : numpy.ndarray
        The canonical key being looked up, float64 (2M,).
    order : numpy.ndarray
        Integer scratch, (M,).
    meta : numpy.ndarray
        float64 (2,): the reward margin, and 1.0 if the table is on (0.0: off).
    tally : numpy.ndarray
        int64 (2,): last serial, states dropped.
    """

    rows: np.ndarray
    classes: np.ndarray
    buf: np.ndarray
    order: np.ndarray
    meta: np.ndarray
    tally: np.ndarray


# Columns of `Memo.rows`.
MASK = 0
SERIAL = 1
TIME = 2
ACC = 3
KEY = 4


@nb.njit(cache=True)
def _swap_is_symmetry(arrays: KernelArrays, u: int, v: int) -> bool:
    """Whether exchanging vehicles u and v leaves speeds and capture tables unchanged."""
    if arrays.speeds[u] != arrays.speeds[v]:
        return False
    m = arrays.positions.shape[0]
    n = arrays.targets.shape[0]
    for j in range(n):
        for a in range(m):
            pa = v if a == u else (u if a == v else a)
            for b in range(m):
                if a == b:
                    continue
                pb = v if b == u else (u if b == v else b)
                if (arrays.d_star[j, a, b] != arrays.d_star[j, pa, pb]
                        or arrays.p_max[j, a, b] != arrays.p_max[j, pa, pb]
                        or arrays.p_min[j, a, b] != arrays.p_min[j, pa, pb]):
                    return False
    return True


@nb.njit(cache=True)
def vehicle_classes(arrays: KernelArrays) -> np.ndarray:
    """Classes of interchangeable vehicles: ``c[i]`` is the smallest index in i's class.

    Vehicles u, v are in one class when swapping them is a symmetry of the model (module
    docstring); that relation is an equivalence, and every permutation within a class is a
    symmetry too.

    Parameters
    ----------
    arrays : KernelArrays
        The model.

    Returns
    -------
    numpy.ndarray
        int64 (M,).
    """
    m = arrays.positions.shape[0]
    c = np.arange(m)
    for v in range(m):
        for u in range(v):
            if c[u] == u and _swap_is_symmetry(arrays, u, v):
                c[v] = u
                break
    return c


@nb.njit(cache=True)
def make_memo(arrays: KernelArrays, bits: int) -> Memo:
    """A table of ``2**bits`` slots (``bits`` 0: no table, nothing is ever dropped).

    The reward margin is ``1e-12 * (1 + sum_j R_max,j)``: float error of the rewards (a few ulps
    per visit) stays orders of magnitude below it.

    Parameters
    ----------
    arrays : KernelArrays
        The model.
    bits : int
        log2 of the number of slots (>= 2 for a table).

    Returns
    -------
    Memo
        An empty table.
    """
    m = arrays.positions.shape[0]
    n = arrays.targets.shape[0]
    on = bits >= 2 and n <= MAX_MASK_TARGETS
    size = (1 << bits) if on else WAYS
    total = 0.0
    for j in range(n):
        total += abs(arrays.r_max[j])
    meta = np.array([1e-12 * (1.0 + total), 1.0 if on else 0.0])
    rows = np.zeros((size, KEY + 2 * m))
    rows[:, MASK] = -1.0
    return Memo(rows, vehicle_classes(arrays), np.zeros(2 * m), np.zeros(m, np.int64), meta,
                np.zeros(2, np.int64))


@nb.njit(cache=True)
def _mix(h: int, v: int) -> int:
    """One step of a 64-bit hash (xor, multiply, xor-shift; wrapping int64 arithmetic)."""
    h ^= v
    h *= -7046029254386353131
    h ^= (h >> 31) & 0x1FFFFFFFF
    return h


@nb.njit(cache=True)
def canonical(memo: Memo, pos: np.ndarray, mask: int) -> int:
    """Write the canonical key of positions ``pos`` to ``memo.buf``; return the state's hash.

    Vehicles are listed by class, and within a class by position (x, then y): states that differ
    by a permutation within classes get the same key (docs/bounds.md, *Identical vehicles*).

    Parameters
    ----------
    memo : Memo
        The table (its ``buf`` and ``order`` are overwritten).
    pos : numpy.ndarray
        Vehicle positions, (M, 2).
    mask : int
        Visited set as a bit mask.

    Returns
    -------
    int
        The hash of (mask, key).
    """
    m = pos.shape[0]
    cls = memo.classes
    o = memo.order
    for i in range(m):
        o[i] = i
    # Insertion sort by (class, x, y): M is small.
    for i in range(1, m):
        v = o[i]
        k = i - 1
        while k >= 0:
            w = o[k]
            if cls[w] < cls[v]:
                break
            if cls[w] == cls[v] and (pos[w, 0] < pos[v, 0]
                                     or (pos[w, 0] == pos[v, 0] and pos[w, 1] <= pos[v, 1])):
                break
            o[k + 1] = w
            k -= 1
        o[k + 1] = v
    buf = memo.buf
    for i in range(m):
        buf[2 * i] = pos[o[i], 0]
        buf[2 * i + 1] = pos[o[i], 1]
    bits = buf.view(np.int64)
    h = _mix(0x5BD1E995, mask)
    for k in range(2 * m):
        h = _mix(h, bits[k])
    return h


@nb.njit(cache=True)
def _same(row: np.ndarray, fmask: float, buf: np.ndarray) -> bool:
    if row[MASK] != fmask:
        return False
    for k in range(buf.shape[0]):
        if row[KEY + k] != buf[k]:
            return False
    return True


@nb.njit(cache=True)
def _beats(ty: float, ay: float, sy: float, tx: float, ax: float, sx: float, margin: float
           ) -> bool:
    """Whether a stored state (ty, ay, sy) beats (tx, ax, sx) of the same key (docstring)."""
    if ty > tx:
        return False
    if ty < tx:
        return ay >= ax + margin
    if ay < ax:
        return False
    return ay > ax or sy < sx


@nb.njit(cache=True)
def dominated(memo: Memo, h: int, mask: int, t: float, acc: float, serial: int) -> bool:
    """Whether a stored state with the key in ``memo.buf`` beats (t, acc, serial).

    Parameters
    ----------
    memo : Memo
        The table, ``buf`` holding the key (`canonical`).
    h : int
        The key's hash.
    mask : int
        Visited set.
    t, acc : float
        Time and reward collected of the state asked about.
    serial : int
        Its serial (>= 1, as `offer` returned it).

    Returns
    -------
    bool
        True if the state can be dropped.
    """
    if memo.meta[1] == 0.0:
        return False
    rows = memo.rows
    base = h & (rows.shape[0] - 1) & ~(WAYS - 1)
    margin = memo.meta[0]
    fmask = float(mask)
    sx = float(serial)
    for w in range(WAYS):
        row = rows[base + w]
        if row[SERIAL] != sx and _same(row, fmask, memo.buf) and _beats(
                row[TIME], row[ACC], row[SERIAL], t, acc, sx, margin):
            return True
    return False


@nb.njit(cache=True)
def offer(memo: Memo, h: int, mask: int, t: float, acc: float) -> int:
    """Drop the state if a stored one beats it, else store it: returns -1 or its serial.

    The new state takes a slot of its bucket holding the same key that it beats, else an empty
    slot, else the slot the hash picks (a cache: losing an entry only loses pruning).

    Parameters
    ----------
    memo : Memo
        The table, ``buf`` holding the key (`canonical`).
    h : int
        The key's hash.
    mask : int
        Visited set.
    t, acc : float
        Time and reward collected.

    Returns
    -------
    int
        -1 if the state is dominated (drop it), else its serial (>= 1); 0 when the table is
        off.
    """
    if memo.meta[1] == 0.0:
        return 0
    rows = memo.rows
    base = h & (rows.shape[0] - 1) & ~(WAYS - 1)
    margin = memo.meta[0]
    serial = memo.tally[0] + 1
    sx = float(serial)
    fmask = float(mask)
    buf = memo.buf
    target = -1
    empty = -1
    for w in range(WAYS):
        row = rows[base + w]
        if row[MASK] < 0.0:
            if empty < 0:
                empty = base + w
            continue
        if _same(row, fmask, buf):
            if _beats(row[TIME], row[ACC], row[SERIAL], t, acc, sx, margin):
                memo.tally[1] += 1
                return -1
            if target < 0 and _beats(t, acc, sx, row[TIME], row[ACC], row[SERIAL], margin):
                target = base + w
    if target < 0:
        target = empty if empty >= 0 else base + ((h >> 40) & (WAYS - 1))
    memo.tally[0] = serial
    row = rows[target]
    row[MASK] = fmask
    row[SERIAL] = sx
    row[TIME] = t
    row[ACC] = acc
    for k in range(buf.shape[0]):
        row[KEY + k] = buf[k]
    return serial
