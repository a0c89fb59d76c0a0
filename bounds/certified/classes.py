"""The vehicles' side of the certified bound: slot offsets, first slots and ng memories.

Vehicles with one speed and one last slot share a `VehicleClass` and one pricing DP. Between two
node visits a vehicle needs a least number of slots (Step 3), and a pair's single path (Step 5)
its own offsets (`pair_offsets`). The ng-route memory (`ng_memory`) keeps a relaxed path from
revisiting a target soon (docs/bounds.md, *The certified bound*).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from bounds.certified.mission import CertifiedMission
from bounds.certified.nodes import Nodes

# Slot offsets are floors of flight time / delta; this keeps an exact multiple from rounding up.
SLOT_ROUND = 1e-9
# The offset of a node to itself: never taken.
NEVER = np.iinfo(np.int64).max // 4


class SlotGrid(NamedTuple):
    """The time slots ``[theta_t, theta_t + delta)`` of ``[0, cut)``.

    Attributes
    ----------
    delta : float
        Slot length.
    cut : float
        ``t_c``: visits at or after it are in the tail.
    slots : int
        K, the number of slots.
    """

    delta: float
    cut: float
    slots: int

    @property
    def theta(self) -> np.ndarray:
        """Slot starts, (K,)."""
        return self.delta * np.arange(self.slots)


class VehicleClass(NamedTuple):
    """Vehicles of one speed and one last slot: they share one pricing DP.

    Attributes
    ----------
    offsets : numpy.ndarray
        Least slots from a visit of node u to a visit of node v, int64 (Nn, Nn).
    order : numpy.ndarray
        Each row of ``offsets`` sorted (stable), int64 (Nn, Nn).
    end_slot : int
        Slots from this one on are not available (failure or the cut).
    vehicles : numpy.ndarray
        The scenario indices of the class's vehicles, int64.
    starts : numpy.ndarray
        Earliest slot of each vehicle at each node (K: never), int64 (vehicles, Nn).
    """

    offsets: np.ndarray
    order: np.ndarray
    end_slot: int
    vehicles: np.ndarray
    starts: np.ndarray


class NgMemory(NamedTuple):
    """The ng-route data of `bounds.kernels.certified_dp.price`.

    Attributes
    ----------
    ng : numpy.ndarray
        Each target's ``g`` nearest other targets that have nodes (-1: none), int64 (N, g).
    trans : numpy.ndarray
        Memory slot transitions, int64 (N, g, g).
    far_mask : numpy.ndarray
        Memory bit kept by a move, int64 (N, N).
    first_node : numpy.ndarray
        First node of each target (nodes are sorted by target), int64 (N + 1,).
    """

    ng: np.ndarray
    trans: np.ndarray
    far_mask: np.ndarray
    first_node: np.ndarray


def _floor_slots(values: np.ndarray, per_slot: float) -> np.ndarray:
    """``floor(values / per_slot)``, an exact multiple rounded down, at least 0 (float)."""
    return np.floor(values / per_slot - SLOT_ROUND).clip(0)


def vehicle_classes(mis: CertifiedMission, nodes: Nodes, grid: SlotGrid
                    ) -> tuple[list[VehicleClass], np.ndarray]:
    """The vehicle classes and the rows' right-hand sides (Steps 2, 3 and 5).

    Parameters
    ----------
    mis : CertifiedMission
        The mission.
    nodes : Nodes
        The nodes.
    grid : SlotGrid
        The slots.

    Returns
    -------
    tuple
        The classes (one for a pair's single path), and each row's capacity: 1 per lead row,
        ``b_j - 1`` per helper row (a pair's path: 1 per target).
    """
    y, nt, nr, veh = mis.targets, nodes.target, nodes.radius, mis.fleet
    n, k, delta, cut = mis.num_targets, grid.slots, grid.delta, grid.cut
    dtt = np.hypot(*(y[nt][:, None, :] - y[nt][None, :, :]).transpose(2, 0, 1))
    classes = []
    end_slot = np.array([k if not math.isfinite(e) or e >= cut else
                         math.ceil(e / delta) for e in mis.ends_at], dtype=np.int64)
    if mis.pair:
        offsets, starts = pair_offsets(mis, dtt, nodes, grid)
        np.fill_diagonal(offsets, NEVER)
        order = np.argsort(offsets, axis=1, kind="stable").astype(np.int64)
        last = int(end_slot[veh].min())
        classes.append(VehicleClass(offsets, order, last, veh[:1], starts[None, :]))
        return classes, np.ones(n)
    gap = np.maximum(dtt - nr[:, None] - nr[None, :], 0.0)
    keys = sorted({(float(mis.speeds[i]), int(end_slot[i])) for i in veh})
    for v_i, last in keys:
        members = np.array([i for i in veh if mis.speeds[i] == v_i and end_slot[i] == last],
                           dtype=np.int64)
        offsets = _floor_slots(gap, v_i * delta).astype(np.int64)
        np.fill_diagonal(offsets, NEVER)
        order = np.argsort(offsets, axis=1, kind="stable").astype(np.int64)
        x = mis.positions[members]
        dist = np.hypot(*(x[:, None, :] - y[nt][None, :, :]).transpose(2, 0, 1))
        first = mis.starts_at[members][:, None] + np.maximum(dist - nr[None, :], 0.0) / v_i
        starts = _floor_slots(first, delta)
        starts = np.where(first < cut, starts, k).astype(np.int64)
        classes.append(VehicleClass(offsets, order, last, members, np.ascontiguousarray(starts)))
    return classes, np.concatenate([np.ones(n), mis.capacity - 1.0])


def pair_offsets(mis: CertifiedMission, dtt: np.ndarray, nodes: Nodes, grid: SlotGrid
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Slot offsets between pair visits and the pair's earliest slot at each node (Step 5).

    At a pair visit of node n (target j, ring r_n) one vehicle is within s_j and the other
    within r_n. Between two visits each vehicle flies from within its radius at the first to
    within its radius at the second; the time is at least the longer of the two flights, for
    the best of the four choices of which vehicle is inside at each visit.

    Parameters
    ----------
    mis : CertifiedMission
        The mission (exactly two vehicles ever in it).
    dtt : numpy.ndarray
        Distances between the nodes' targets, (Nn, Nn).
    nodes : Nodes
        The nodes.
    grid : SlotGrid
        The slots.

    Returns
    -------
    tuple of numpy.ndarray
        Offsets, int64 (Nn, Nn), and the pair's first slot at each node, int64 (Nn,).
    """
    nt, nr, veh = nodes.target, nodes.radius, mis.fleet
    x, speed, join = mis.positions[veh], mis.speeds[veh], mis.starts_at[veh]
    s_in = mis.size[nt]
    best = np.full(dtt.shape, np.inf)
    for u in range(2):                       # inside at the first visit
        for w in range(2):                   # inside at the second
            worst = np.zeros(dtt.shape)
            for v in range(2):
                r1 = s_in[:, None] if v == u else nr[:, None]
                r2 = s_in[None, :] if v == w else nr[None, :]
                worst = np.maximum(worst, np.maximum(dtt - r1 - r2, 0.0) / speed[v])
            best = np.minimum(best, worst)
    offsets = _floor_slots(best, grid.delta).astype(np.int64)
    dist = np.hypot(*(x[:, None, :] - mis.targets[nt][None, :, :]).transpose(2, 0, 1))  # (2, Nn)
    first = np.full(nt.size, np.inf)
    for u in range(2):
        v = 1 - u
        lead = join[u] + np.maximum(dist[u] - s_in, 0.0) / speed[u]
        helper = join[v] + np.maximum(dist[v] - nr, 0.0) / speed[v]
        first = np.minimum(first, np.maximum(lead, helper))
    starts = np.where(first < grid.cut, _floor_slots(first, grid.delta), grid.slots)
    return offsets, np.ascontiguousarray(starts.astype(np.int64))


def ng_memory(y: np.ndarray, node_target: np.ndarray, n: int, size: int) -> NgMemory:
    """ng-route neighbourhoods: each target's ``size`` nearest other targets that have nodes.

    Parameters
    ----------
    y : numpy.ndarray
        Target positions, (N, 2).
    node_target : numpy.ndarray
        Target of each node (sorted).
    n : int
        N.
    size : int
        g, neighbours per target.

    Returns
    -------
    NgMemory
        The neighbourhoods and their transition tables.
    """
    g = size
    used = np.zeros(n, dtype=bool)
    used[node_target] = True
    d = np.hypot(*(y[:, None, :] - y[None, :, :]).transpose(2, 0, 1))
    d[:, ~used] = np.inf
    np.fill_diagonal(d, np.inf)
    ng = np.full((n, g), -1, dtype=np.int64)
    if g:
        near = np.argsort(d, axis=1, kind="stable")[:, :g]
        ng[:, : near.shape[1]] = np.where(np.isfinite(np.take_along_axis(d, near, 1)), near, -1)
    slot = {(j, int(u)): q for j in range(n) for q, u in enumerate(ng[j]) if u >= 0}
    trans = np.full((n, g, g), -1, dtype=np.int64)
    for j in range(n):
        for q, u in enumerate(ng[j]):
            if u < 0:
                continue
            for r, w in enumerate(ng[u]):
                if w == j:
                    trans[j, q, r] = -2
                elif w >= 0 and (j, int(w)) in slot:
                    trans[j, q, r] = slot[(j, int(w))]
    far_mask = np.zeros((n, n), dtype=np.int64)
    for (k, w), r in slot.items():
        far_mask[w, k] = 1 << r          # a move w -> k keeps w in k's memory
    first = np.searchsorted(node_target, np.arange(n + 1)).astype(np.int64)
    return NgMemory(ng, trans, far_mask, first)
