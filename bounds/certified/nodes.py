"""The nodes of the certified bound's relaxed paths and their credits (Steps 1, 3 and 5).

A node is a (target, ring) a vehicle may visit: ring 0 is the disk (the lead's credit), ring
q >= 1 a helper at distance in ``(r_{q-1}, r_q]``. Each node has a credit factor (the share of
``R_j`` a visit there takes) and a capacity row (docs/bounds.md, *The certified bound*).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from bounds.certified.mission import CertifiedMission
from crh_opt.model import reward

# A finite stand-in for an infinite ring radius when D is evaluated there (D is 0 that far).
FAR = 1e300


class Nodes(NamedTuple):
    """The nodes of the relaxed paths.

    Attributes
    ----------
    target : numpy.ndarray
        Target of each node, int64 (Nn,), sorted.
    radius : numpy.ndarray
        Radius of each node's ring, (Nn,).
    factor : numpy.ndarray
        Credit of a visit as a multiple of ``R_j`` at its slot, (Nn,).
    row : numpy.ndarray
        Capacity row of each node: target j's lead row j, its helper row N + j (a pair's path:
        one row per target), int64 (Nn,).
    lone : float
        Step 5's lone parts ``sum_j R_j(E_j) (pm_j + D_j(r_L))``, added to the bound (0 unless
        exactly two vehicles are ever in the mission).
    """

    target: np.ndarray
    radius: np.ndarray
    factor: np.ndarray
    row: np.ndarray
    lone: float


def _kept_rings(ring: np.ndarray, j: int) -> list[int]:
    """The disk and every finite ring of target j wider than the one before it."""
    return [0] + [q for q in range(1, ring.shape[1])
                  if math.isfinite(ring[j, q]) and ring[j, q] > ring[j, q - 1]]


def relaxation_nodes(mis: CertifiedMission, radii: np.ndarray, possible: np.ndarray,
                     earliest: np.ndarray) -> Nodes:
    """Nodes (target, level) with their radius, credit factor and row (Step 1; Step 5 for a pair).

    Parameters
    ----------
    mis : CertifiedMission
        The mission.
    radii : numpy.ndarray
        Helper ring radii ``r_1 .. r_L`` per target, each at least ``s_j``, (N, L).
    possible, earliest : numpy.ndarray
        From `bounds.certified.mission.earliest_entries`.

    Returns
    -------
    Nodes
        The nodes, in target order.
    """
    n, pair, d0, pm, capacity = mis.num_targets, mis.pair, mis.d0, mis.pm, mis.capacity
    node_target, node_radius, factor, node_row = [], [], [], []
    ring = np.concatenate([mis.size[:, None], radii], axis=1)
    d_ring = mis.lift(np.where(np.isfinite(ring), ring, FAR))
    d_last = np.zeros(n)
    for j in range(n):
        if not possible[j]:
            continue
        keep = _kept_rings(ring, j)
        radius = [float(ring[j, q]) for q in keep]
        d_at = np.zeros(len(keep)) if mis.alone[j] else d_ring[j, keep]
        d_tail = float(d_at[-1])
        d_last[j] = d_tail
        if pair:
            # One path for the pair: a visit at ring q is worth D(r_{q-1}) - D(r_L) on top of
            # the lone part pm + D(r_L), which every target gets at its earliest capture.
            for q in range(len(radius)):
                share = float(d0[j] if q == 0 else d_at[q - 1]) - d_tail
                if share > 0:
                    node_target.append(j)
                    node_radius.append(radius[q])
                    factor.append(share)
                    node_row.append(j)
            continue
        lead = pm[j] + (d0[j] + (capacity[j] - 1) * d_tail) / capacity[j]
        node_target.append(j)
        node_radius.append(radius[0])
        factor.append(lead)
        node_row.append(j)
        for q in range(1, len(radius)):
            # A helper inside the disk counts in the first ring: its credit D(0) / b_j.
            share = float(d0[j] if q == 1 else d_at[q - 1]) / capacity[j]
            if share > 0:
                node_target.append(j)
                node_radius.append(radius[q])
                factor.append(share)
                node_row.append(n + j)
    lone = 0.0
    if pair:
        at_e = np.where(possible, earliest, 0.0)
        lone = math.fsum(float(v) for v in np.where(
            possible, (pm + d_last) * reward(at_e, *mis.reward_params), 0.0))
    return Nodes(np.array(node_target, dtype=np.int64), np.array(node_radius, dtype=float),
                 np.array(factor, dtype=float), np.array(node_row, dtype=np.int64), lone)


def credit_table(mis: CertifiedMission, nodes: Nodes, theta: np.ndarray, delta: float
                 ) -> np.ndarray:
    """Credit of a visit per (slot, node): its factor times ``R_j`` at ``max(theta_t, a_j)``.

    Parameters
    ----------
    mis : CertifiedMission
        The mission.
    nodes : Nodes
        The nodes.
    theta : numpy.ndarray
        Slot starts, (K,).
    delta : float
        Slot length.

    Returns
    -------
    numpy.ndarray
        (K, Nn), ``-inf`` where the target is not present in the slot.
    """
    nt = nodes.target
    appear = mis.appear[nt][None, :]
    when = np.maximum(theta[:, None], appear)
    allowed = (theta[:, None] + delta > appear) & (theta[:, None] <= mis.close[nt][None, :])
    credit = np.where(allowed, nodes.factor[None, :] * reward(
        when, *(a[nt][None, :] for a in mis.reward_params)), -np.inf)
    return np.ascontiguousarray(credit)
