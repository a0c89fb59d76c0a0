"""The relaxed problem of the certified bound: everything its pricing DP and master LP read.

`relaxation` builds it from a scenario: the capture profile and rings (Step 1), the horizon
(the simple bound, the tail cut), the nodes and their credits per slot (Steps 1, 3, 5), and the
vehicle classes with their slot offsets and ng memories (Steps 2, 3, 5); docs/bounds.md, *The
certified bound*.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bounds.certified.classes import NgMemory, SlotGrid, VehicleClass, ng_memory, vehicle_classes
from bounds.certified.credits import helper_radii
from bounds.certified.mission import certified_mission, earliest_entries, simple_bound, tail_cut
from bounds.certified.nodes import credit_table, relaxation_nodes
from bounds.options import CertifiedOptions
from crh_opt.model import Scenario

# The last helper ring of a pair (two vehicles in the mission): D falls to 1 % of D(0) there.
PAIR_LAST_LEVEL = 0.01


@dataclass(frozen=True)
class Relaxation:
    """The data of Steps 1-3 (docs/bounds.md, *The certified bound*) for one scenario.

    Attributes
    ----------
    delta : float
        Slot length.
    cut : float
        ``t_c``: visits at or after it are bounded by the tail.
    tail : float
        The tail (Step 3), plus a pair's lone parts (Step 5).
    simple : float
        The simple bound (Step 4).
    credit : numpy.ndarray
        Credit of a visit per (slot, node), ``-inf`` where not allowed, (K, Nn).
    node_target : numpy.ndarray
        Target of each node, (Nn,).
    node_radius : numpy.ndarray
        Radius of each node's level, (Nn,).
    node_row : numpy.ndarray
        The capacity row of each node, (Nn,): target j's lead row j, its helper row N + j (a
        pair's path: one row per target).
    row_cap : numpy.ndarray
        Right-hand side of each row: 1 for a lead row, ``b_j - 1`` for a helper row.
    classes : list of VehicleClass
        One per class of vehicles with one speed and one last slot.
    memory : NgMemory
        The ng-route data of `bounds.kernels.certified_dp.price`.
    """

    delta: float
    cut: float
    tail: float
    simple: float
    credit: np.ndarray
    node_target: np.ndarray
    node_radius: np.ndarray
    node_row: np.ndarray
    row_cap: np.ndarray
    classes: list[VehicleClass]
    memory: NgMemory


def relaxation(scenario: Scenario, opts: CertifiedOptions) -> Relaxation:
    """Steps 1-3: nodes, credits, tail, slots and vehicle classes.

    Parameters
    ----------
    scenario : Scenario
        The mission (no moving targets).
    opts : CertifiedOptions
        Slots, levels, tail tolerance.

    Returns
    -------
    Relaxation
        The data the pricing DP and the master LP need.
    """
    mis = certified_mission(scenario)
    levels = tuple(opts.helper_levels)
    if mis.pair and levels and levels[-1] > PAIR_LAST_LEVEL:
        # A pair's path is one cheap DP, and the lone part D(r_L) is paid on every target:
        # add a finer last ring.
        levels = (*levels, PAIR_LAST_LEVEL)
    radii = np.maximum(helper_radii(scenario, levels), mis.size[:, None])
    earliest, possible = earliest_entries(mis)
    simple = simple_bound(mis, earliest, possible)
    cut, tail = tail_cut(mis, possible, opts.tail_tolerance)
    k = int(opts.slots)
    grid = SlotGrid(cut / k, cut, k)
    nodes = relaxation_nodes(mis, radii, possible, earliest)
    credit = credit_table(mis, nodes, grid.theta, grid.delta)
    classes, row_cap = vehicle_classes(mis, nodes, grid)
    return Relaxation(grid.delta, cut, tail + nodes.lone, simple, credit, nodes.target,
                      nodes.radius, nodes.row, row_cap, classes,
                      ng_memory(mis.targets, nodes.target, mis.num_targets, opts.ng_size))
