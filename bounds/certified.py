"""The certified bound: an upper bound on the expected reward of *every* controller, exact model.

Unlike the step-model bounds (`bounds.model`), this one bounds what the simulator can score:
the continuous capture probability g of (5), a visit at the first entry of a vehicle into the
disk of radius ``s_j``, any trajectories at the vehicles' speeds (not straight flights to
target points), per-target and per-pair capture overrides, targets that appear later (known in
hindsight, so the bound holds for every causal controller), targets that vanish, vehicles that
fail or join, the mission time, and teams of ``b_j`` vehicles.

Notation: vehicle i is in the mission on ``[s_i, e_i)`` (``s_i`` its join time, 0 if present
from the start; ``e_i`` its failure time), starts at ``x_i``, flies at speed ``V_i``. Target j is
at ``y_j``, present on ``[a_j, v_j)``, radius ``s_j``, reward ``R_j`` non-increasing ((2)), needs
``b_j`` vehicles. A capture of j at ``tau <= T`` has a lead ``l`` inside the disk (distance
``<= s_j``) and helpers ``H`` (the ``b_j - 1`` alive vehicles nearest by travel time); with
``f`` the helper farthest away, at distance ``h``, it scores ``R_j(tau) g_lf(h)``, or
``R_j(tau) p1_j`` (``single_p_min``) when fewer than ``b_j`` vehicles are alive. Each target is
captured at most once, and the simulator's expected reward is the sum over captures.

Step 1: the value of one capture, split into vehicle credits
    Let ``G_j(r) = max over pairs (a, b) of g_jab(r)`` (non-increasing in r), ``pm_j`` the
    largest of ``single_p_min_j`` and the pairs' ``p_min``, and ``D_j(r) = max(G_j(r) - pm_j,
    0)``. A capture is worth at most ``R_j(tau) (pm_j + D_j(h))``. Cut the helper distances at
    radii ``s_j = r_0 < r_1 < ... < r_L`` (chosen where ``D_j`` falls to the fractions
    ``helper_levels`` of ``D_j(0)``). Give each vehicle of the capture a *credit*:

    - the lead (inside, level 0): ``R_j(tau) (pm_j + D_j(0) / b_j + (b_j - 1) D_j(r_L) / b_j)``;
    - a helper at distance ``h_i`` in ``(r_{l-1}, r_l]`` (level l >= 1, with ``D_j(r_0)``
      read as ``D_j(0)`` for the first ring, which also takes helpers inside the disk):
      ``R_j(tau) D_j(r_{l-1}) / b_j``; a helper beyond ``r_L`` takes none (its share is the
      lead's ``D_j(r_L) / b_j`` term).

    Every helper is at most ``h`` away and ``D_j`` is non-increasing, so each of the ``b_j``
    shares is at least ``R_j(tau) D_j(h) / b_j``: the credits sum to at least the capture's
    value. With too few vehicles alive the lead's ``pm_j`` term alone covers ``p1_j``. A target
    with ``b_j`` larger than the whole fleet can only be captured alone: its credit is
    ``R_j(tau) pm_j`` and only one vehicle may claim it (the fleet: the vehicles ever in the
    mission).

Step 2: relaxed paths, one per vehicle
    A vehicle that takes a level-l credit of j at ``tau`` is within ``r_l`` of ``y_j`` then
    (``r_0 = s_j``). Between two such visits ``(j, tau, r)`` and ``(k, tau', r')`` it flies at
    most ``V_i (tau' - tau)``, so ``tau' - tau >= max(0, |y_j - y_k| - r - r') / V_i``; its first
    visit is no earlier than ``s_i + max(0, |x_i - y_j| - r) / V_i``; every visit is in
    ``[s_i, e_i)``, in ``[a_j, v_j]`` and at most T. A vehicle takes at most one credit per
    target. So every controller's mission maps to one relaxed path per vehicle, each target's
    lead credit claimed at most once and its helper credits at most ``b_j - 1`` times, and the
    credits sum to at least its expected reward.

Step 3: time slots (each rounding loosens)
    Cut ``[0, t_c)`` into K slots ``[theta_t, theta_t + delta)``. A visit at ``tau`` counts in
    the slot containing it and earns ``R_j`` at ``max(theta_t, a_j)`` (``>= R_j(tau)``). A
    transition from slot t needs a slot ``t' >= t + floor(d / delta)`` (``d`` the least flight
    time above: ``tau' >= tau + d >= theta_t + d``). Several visits in one slot may be taken
    in any order: any two of them are at most ``V delta`` apart, so their own offset is 0, and
    a visit before the slot or after it reaches every one of them (the triangle inequality);
    the DP takes them by increasing target index, which keeps its graph acyclic
    (`bounds.kernels.certified_dp`). Visits at ``tau >= t_c`` are not in the paths: each target
    collects at most ``R_j(max(t_c, a_j)) (pm_j + D_j(0))`` from them, and that *tail* is
    added to the bound (``t_c`` is where the tail falls below ``tail_tolerance`` of the total
    reward, or T). Paths may revisit a target later (a non-elementary relaxation): that only
    adds paths.

Step 4: Lagrangian bound
    The best value is at most that of the LP ``max sum_i sum_p c_p z_ip`` over relaxed paths p
    (one per vehicle: ``sum_p z_ip <= 1``; rows: each target's lead credits at most once, its
    helper credits at most ``b_j - 1`` times). For any multipliers ``lam >= 0`` (one per row r
    with right-hand side ``u_r``) weak duality gives
    ``L(lam) = sum_r u_r lam_r + sum_i max(0, max_p (c_p - sum_r n_rp lam_r))``, with ``n_rp``
    the visits of p counted in row r: the inner maximum is the pricing DP, exact over the
    relaxed paths.
    Column generation (HiGHS through scipy) improves the multipliers; *every* iterate's
    ``L(lam)`` is a valid bound, and the result is the least of them plus the tail, so
    stopping early (``max_iterations``) only loosens it. It is capped by the *simple* bound
    ``sum_j R_j(E_j) (pm_j + D_j(0))``, ``E_j`` the earliest entry of any vehicle into the disk
    of j after ``a_j``. The result is raised by ``1e-9`` relative against floating-point
    rounding: the simple bound is reached exactly by a pair that flies straight in, and the
    simulator computes that capture time by another route. Each pricing adds, per vehicle, its
    best path from each of its ``columns_per_vehicle`` best first visits.

Step 5: two vehicles (a pair's single path)
    When exactly two vehicles are ever in the mission, every capture with the helper within
    ``r_L`` is made by *both* of them at the same instant, so their captures lie on one
    timeline. Split a capture's value as ``R_j(tau) (pm_j + D_j(r_L))`` (the *lone* part) plus
    ``R_j(tau) (D_j(r_{q-1}) - D_j(r_L))`` for a helper in ring q (``D_j(0) - D_j(r_L)`` inside
    the disk, nothing beyond ``r_L``). The lone parts sum to at most
    ``sum_j R_j(E_j) (pm_j + D_j(r_L))``, added to the bound. The other parts are credits of
    one relaxed path of the pair through nodes (target, ring), each target at most once:
    at a visit one vehicle is within ``s_j`` and the other within the ring, so between two
    visits each vehicle flies from within its radius to within its next one, and the time is
    at least the longer of the two flights for the best of the four choices of which vehicle
    is inside at each visit; the first visit is no earlier than both vehicles' flights from
    their starts (joins) allow, and every visit is before either fails. Steps 3-4 apply to this
    one path unchanged (capacity 1 per target). A finer last ring (``D`` at 1 % of ``D(0)``)
    keeps the lone part small.

Not covered (status ``unsupported``, no number): moving targets. Randomised capture
(``--sample``) is bounded in expectation only.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from bounds.model import StepModel
from bounds.options import CertifiedOptions
from bounds.result import BoundResult
from crh_opt.capture import capture_probability
from crh_opt.reward import reward
from crh_opt.scenario import Scenario

# Slot offsets are floors of flight time / delta; this keeps an exact multiple from rounding up.
_ROUND = 1e-9
# The last helper ring of a pair (two vehicles in the mission): D falls to 1 % of D(0) there.
PAIR_LAST_LEVEL = 0.01


@dataclass(frozen=True)
class Relaxation:
    """The data of Steps 1-3 (module docstring) for one scenario.

    Attributes
    ----------
    delta : float
        Slot length.
    cut : float
        ``t_c``: visits at or after it are bounded by the tail.
    tail : float
        The tail (Step 3).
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
    classes : list of tuple
        ``(offsets, order, end_slot, vehicles, starts)`` per class of vehicles with one speed and
        one last slot; ``starts`` (vehicles, Nn) the earliest slot of each at each node.
    memory : tuple of numpy.ndarray
        ``(ng, trans, far_mask, first_node)``, the ng-route data of
        `bounds.kernels.certified_dp.price`.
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
    classes: list[tuple[np.ndarray, np.ndarray, int, np.ndarray, np.ndarray]]
    memory: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def probability_profile(scenario: Scenario) -> tuple[np.ndarray, Any]:
    """``pm_j`` and the function ``D(r)`` of Step 1 for every target.

    Parameters
    ----------
    scenario : Scenario
        The mission.

    Returns
    -------
    tuple
        ``pm`` (N,) and a function mapping radii (N, L) to ``D_j(r)`` (N, L).
    """
    cap = scenario.capture_table
    m = len(scenario.vehicles)
    off = ~np.eye(m, dtype=bool)
    # Only distinct pairs capture together; (N, P) per parameter.
    d_star, p_max = cap.d_star[:, off], cap.p_max[:, off]
    p_min, decay = cap.p_min[:, off], cap.decay[:, off]
    pm = np.maximum(cap.single_p_min, p_min.max(axis=1) if m > 1 else 0.0)

    def lift(radii: np.ndarray) -> np.ndarray:
        r = np.asarray(radii, dtype=float)[:, :, None]
        if m < 2:
            return np.zeros(r.shape[:2])
        g = capture_probability(r, d_star[:, None, :], p_max[:, None, :], p_min[:, None, :],
                                decay[:, None, :]).max(axis=2)
        return np.maximum(g - pm[:, None], 0.0)

    return pm, lift


def helper_radii(scenario: Scenario, levels: tuple[float, ...]) -> np.ndarray:
    """Radii ``r_1 < ... < r_L`` where ``D_j`` falls to each fraction of ``D_j(0)``.

    The largest radius of any pair whose g is still at that value: ``d* + ln((p_max - p_min) /
    (v - p_min)) / decay`` (inf for a pair that never falls below it, e.g. decay 0).

    Parameters
    ----------
    scenario : Scenario
        The mission.
    levels : tuple of float
        Decreasing fractions in (0, 1).

    Returns
    -------
    numpy.ndarray
        (N, L) radii, each row non-decreasing, entries inf where no finite radius exists.
    """
    cap = scenario.capture_table
    m = len(scenario.vehicles)
    n = len(scenario.targets)
    pm, lift = probability_profile(scenario)
    if m < 2 or not levels:
        return np.full((n, len(levels)), np.inf)
    off = ~np.eye(m, dtype=bool)
    d_star, p_max = cap.d_star[:, off], cap.p_max[:, off]
    p_min, decay = cap.p_min[:, off], cap.decay[:, off]
    d0 = lift(np.zeros((n, 1)))[:, 0]
    out = np.empty((n, len(levels)))
    with np.errstate(divide="ignore", invalid="ignore"):
        for q, frac in enumerate(levels):
            v = (pm + frac * d0)[:, None]
            span = p_max - p_min
            r = d_star + np.log(span / (v - p_min)) / decay
            r = np.where(v <= p_min, np.inf, r)            # never falls that low
            r = np.where(v > p_max, -np.inf, r)            # never that high
            r = np.where((decay == 0) & (v <= p_max), np.inf, r)
            out[:, q] = r.max(axis=1)
    out = np.where(d0[:, None] > 0, out, np.inf)
    return np.maximum.accumulate(out, axis=1)


def relaxation(scenario: Scenario, opts: CertifiedOptions) -> Relaxation:
    """Steps 1-3 of the module docstring: nodes, credits, tail, slots and vehicle classes.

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
    sc = scenario
    n = len(sc.targets)
    big_t = float(sc.mission_time)
    appear = sc.target_array("appears_at")
    close = np.minimum(sc.vanish_times, big_t)            # last instant a visit may happen
    size = sc.target_array("size")
    y = sc.target_positions
    rj = [sc.target_array(k) for k in ("reward", "deadline", "alpha", "beta")]
    # Vehicles that are ever in the mission.
    starts_at = np.maximum(sc.join_times, 0.0)
    ends_at = np.array(sc.fail_times, dtype=float)
    veh = np.flatnonzero((starts_at <= big_t) & (ends_at > starts_at))
    pair = veh.size == 2
    pm, lift = probability_profile(sc)
    # A team larger than the vehicles ever in the mission never forms: lone captures only.
    alone = sc.team_sizes > veh.size
    capacity = np.where(alone, 1, sc.team_sizes).astype(np.int64)
    d0 = np.where(alone, 0.0, lift(np.zeros((n, 1)))[:, 0])
    top = pm + d0                                          # most one capture of j is worth
    levels = tuple(opts.helper_levels)
    if pair and levels and levels[-1] > PAIR_LAST_LEVEL:
        # A pair's path is one cheap DP, and the lone part D(r_L) is paid on every target:
        # add a finer last ring.
        levels = (*levels, PAIR_LAST_LEVEL)
    radii = np.maximum(helper_radii(sc, levels), size[:, None])
    x, speed = sc.vehicle_positions, sc.speeds

    def rew(t: np.ndarray) -> np.ndarray:
        return reward(t, *(a[:, None] if np.ndim(t) == 2 else a for a in rj))

    # Earliest possible entry into each disk, for the simple bound.
    if veh.size:
        reach = np.maximum(np.hypot(*(x[veh][:, None, :] - y[None, :, :]).transpose(2, 0, 1))
                           - size[None, :], 0.0) / speed[veh][:, None] + starts_at[veh][:, None]
        earliest = np.maximum(reach.min(axis=0), appear)
    else:
        earliest = np.full(n, np.inf)
    possible = earliest <= close
    if veh.size:
        # Entry needs the vehicle alive at that instant.
        ok = (reach <= close[None, :]) & (np.maximum(reach, appear[None, :])
                                          < ends_at[veh][:, None])
        possible &= ok.any(axis=0)
    simple = math.fsum(float(v) for v in np.where(possible, top * rew(np.where(
        possible, earliest, 0.0)), 0.0))

    # Tail cut: the least grid time after which the most left to collect is below tolerance.
    total = math.fsum(float(v) for v in np.where(possible, top * rew(np.maximum(appear, 0.0)),
                                                 0.0))
    grid = np.linspace(0.0, big_t, 2001)
    at = np.maximum(grid[None, :], appear[:, None])
    left = np.where(possible[:, None] & (at <= close[:, None]), top[:, None] * rew(at), 0.0)
    left_sum = left.sum(axis=0)
    below = np.flatnonzero(left_sum <= opts.tail_tolerance * max(total, 1e-300))
    cut = float(grid[below[0]]) if below.size else big_t
    cut = max(cut, big_t / 2000.0)
    tail = float(left_sum[below[0]]) if below.size else 0.0
    if not below.size:
        # Visits at exactly T: the last slot ends at T, so count them in the tail too.
        at_t = np.maximum(big_t, appear)
        tail = math.fsum(float(v) for v in np.where(possible & (at_t <= close),
                                                    top * rew(at_t), 0.0))
    k = int(opts.slots)
    delta = cut / k
    theta = delta * np.arange(k)

    # Nodes: (target, level) with a level's radius and credit factor (Step 1; Step 5 for a
    # pair).
    node_target, node_radius, factor, node_row = [], [], [], []
    ring = np.concatenate([size[:, None], radii], axis=1)
    d_ring = lift(np.where(np.isfinite(ring), ring, 1e300))
    lone = 0.0
    for j in range(n):
        if not possible[j]:
            continue
        keep = [0] + [q for q in range(1, ring.shape[1])
                      if math.isfinite(ring[j, q]) and ring[j, q] > ring[j, q - 1]]
        radius = [float(ring[j, q]) for q in keep]
        d_at = np.zeros(len(keep)) if alone[j] else d_ring[j, keep]
        d_tail = float(d_at[-1])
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
    if pair:
        d_last = np.array([0.0 if alone[j] or not possible[j] else float(d_ring[j, [0] + [
            q for q in range(1, ring.shape[1]) if math.isfinite(ring[j, q])
            and ring[j, q] > ring[j, q - 1]]][-1]) for j in range(n)])
        at_e = np.where(possible, earliest, 0.0)
        lone = math.fsum(float(v) for v in np.where(
            possible, (pm + d_last) * reward(at_e, *rj), 0.0))
    nt = np.array(node_target, dtype=np.int64)
    nr = np.array(node_radius, dtype=float)
    fac = np.array(factor, dtype=float)
    when = np.maximum(theta[:, None], appear[nt][None, :])
    allowed = ((theta[:, None] + delta > appear[nt][None, :])
               & (theta[:, None] <= close[nt][None, :]))
    credit = np.where(allowed, fac[None, :] * reward(
        when, *(a[nt][None, :] for a in rj)), -np.inf)
    credit = np.ascontiguousarray(credit)

    # Vehicle classes: one speed and one last slot share the DP.
    dtt = np.hypot(*(y[nt][:, None, :] - y[nt][None, :, :]).transpose(2, 0, 1))
    classes = []
    end_slot = np.array([k if not math.isfinite(e) or e >= cut else
                         math.ceil(e / delta) for e in ends_at], dtype=np.int64)
    big = np.iinfo(np.int64).max // 4
    if pair:
        offsets, starts = _pair_offsets(dtt, nt, nr, size, x[veh], speed[veh],
                                        starts_at[veh], y, delta, cut, k)
        np.fill_diagonal(offsets, big)
        order = np.argsort(offsets, axis=1, kind="stable").astype(np.int64)
        last = int(end_slot[veh].min())
        classes.append((offsets, order, last, veh[:1], starts[None, :]))
        row_cap = np.ones(n)
    else:
        gap = np.maximum(dtt - nr[:, None] - nr[None, :], 0.0)
        keys = sorted({(float(speed[i]), int(end_slot[i])) for i in veh})
        for v_i, last in keys:
            members = np.array([i for i in veh if speed[i] == v_i and end_slot[i] == last],
                               dtype=np.int64)
            offsets = np.floor(gap / (v_i * delta) - _ROUND).clip(0).astype(np.int64)
            np.fill_diagonal(offsets, big)
            order = np.argsort(offsets, axis=1, kind="stable").astype(np.int64)
            dist = np.hypot(*(x[members][:, None, :] - y[nt][None, :, :]).transpose(2, 0, 1))
            first = starts_at[members][:, None] + np.maximum(dist - nr[None, :], 0.0) / v_i
            starts = np.floor(first / delta - _ROUND).clip(0)
            starts = np.where(first < cut, starts, k).astype(np.int64)
            classes.append((offsets, order, last, members, np.ascontiguousarray(starts)))
        row_cap = np.concatenate([np.ones(n), capacity - 1.0])
    return Relaxation(delta, cut, tail + lone, simple, credit, nt, nr,
                      np.array(node_row, dtype=np.int64), row_cap, classes,
                      ng_memory(y, nt, n, opts.ng_size))


def _pair_offsets(dtt: np.ndarray, nt: np.ndarray, nr: np.ndarray, size: np.ndarray,
                  x: np.ndarray, speed: np.ndarray, join: np.ndarray, y: np.ndarray,
                  delta: float, cut: float, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Slot offsets between pair visits and the pair's earliest slot at each node (Step 5).

    At a pair visit of node n (target j, ring r_n) one vehicle is within s_j and the other
    within r_n. Between two visits each vehicle flies from within its radius at the first to
    within its radius at the second; the time is at least the longer of the two flights, for
    the best of the four choices of which vehicle is inside at each visit.
    """
    s_in = size[nt]
    best = np.full(dtt.shape, np.inf)
    for u in range(2):                       # inside at the first visit
        for w in range(2):                   # inside at the second
            worst = np.zeros(dtt.shape)
            for v in range(2):
                r1 = s_in[:, None] if v == u else nr[:, None]
                r2 = s_in[None, :] if v == w else nr[None, :]
                worst = np.maximum(worst, np.maximum(dtt - r1 - r2, 0.0) / speed[v])
            best = np.minimum(best, worst)
    offsets = np.floor(best / delta - _ROUND).clip(0).astype(np.int64)
    dist = np.hypot(*(x[:, None, :] - y[nt][None, :, :]).transpose(2, 0, 1))    # (2, Nn)
    first = np.full(nt.size, np.inf)
    for u in range(2):
        v = 1 - u
        lead = join[u] + np.maximum(dist[u] - s_in, 0.0) / speed[u]
        helper = join[v] + np.maximum(dist[v] - nr, 0.0) / speed[v]
        first = np.minimum(first, np.maximum(lead, helper))
    starts = np.where(first < cut, np.floor(first / delta - _ROUND).clip(0), k)
    return offsets, np.ascontiguousarray(starts.astype(np.int64))


def ng_memory(y: np.ndarray, node_target: np.ndarray, n: int, size: int
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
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
    tuple of numpy.ndarray
        ``ng`` (N, g), ``trans`` (N, g, g), ``far_mask`` (N, N), ``first_node`` (N + 1,).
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
    return ng, trans, far_mask, first


def certified(scenario: Scenario, options: CertifiedOptions | None = None,
              shared: dict[str, Any] | None = None) -> BoundResult:
    """The certified bound of a scenario (module docstring).

    Parameters
    ----------
    scenario : Scenario
        The mission, from t = 0.
    options : CertifiedOptions, optional
        Slots, helper levels, tail tolerance, column generation budget.
    shared : dict, optional
        Unused (kept for the registry's signature).

    Returns
    -------
    BoundResult
        ``bound`` (None for moving targets), ``info`` with the Lagrangian and LP values, the
        simple bound, the tail, the slot length and the iterations.
    """
    from scipy.optimize import linprog

    from bounds.kernels.certified_dp import best_paths, price

    opts = options or CertifiedOptions()
    started = time.perf_counter()
    model = _result_model(scenario)
    if scenario.moving:
        moving = [t.id for t in scenario.targets if t.motion is not None]
        return BoundResult("certified", model, None,
                           f"unsupported: moving targets {', '.join(moving)} (the certified "
                           f"bound's flight times are between fixed points)",
                           time.perf_counter() - started, 0)
    rel = relaxation(scenario, opts)
    nt, cap = rel.node_target, rel.row_cap
    info: dict[str, Any] = {"slot": rel.delta, "cut": rel.cut, "tail": rel.tail,
                            "simple": rel.simple, "nodes": int(nt.size),
                            "classes": len(rel.classes)}
    if nt.size == 0 or not rel.classes:
        bound = min(rel.simple, rel.tail)
        info.update(iterations=0, lagrangian=0.0, master=0.0)
        return BoundResult("certified", model, bound, "ok", time.perf_counter() - started, 0,
                           info=info)
    m = sum(c[3].size for c in rel.classes)
    vehicle_row = {int(i): r for r, i in enumerate(np.concatenate([c[3] for c in rel.classes]))}
    cols_value: list[float] = []
    cols_rows: list[np.ndarray] = []        # per column: its visits counted per row
    cols_vehicle: list[int] = []
    seen: set[tuple[int, bytes]] = set()
    duals = np.zeros(cap.size)
    center = duals.copy()
    best_l, master = math.inf, 0.0
    evaluations = 0
    iterations = 0
    history = []
    rhs = cap
    for it in range(1, opts.max_iterations + 1):
        iterations = it
        trial = (opts.smoothing * center + (1.0 - opts.smoothing) * duals
                 if math.isfinite(best_l) else duals)
        lam = trial
        value, new = _price_all(rel, lam, price, best_paths, opts.columns_per_vehicle)
        evaluations += len(rel.classes)
        lag = math.fsum([float(cap @ lam), *value.values()])
        if lag < best_l:
            best_l, center = lag, trial.copy()
        added = 0
        for i, val, row, credit_sum in new:
            key = (i, row.tobytes())
            if key in seen or val <= 0:
                continue
            seen.add(key)
            cols_value.append(credit_sum)
            cols_rows.append(row)
            cols_vehicle.append(i)
            added += 1
        history.append(lag)
        if cols_value:
            lp = _master(cols_value, cols_rows, cols_vehicle, vehicle_row, m, rhs, linprog)
            if lp is None:
                break
            master, duals = lp
        if best_l - master <= opts.gap_tolerance * best_l or (added == 0 and
                                                              opts.smoothing == 0.0):
            break
        if added == 0:
            # A mispriced smoothed point: price at the master's multipliers next.
            center = duals.copy()
    # Exact in real arithmetic; floating point (the DP's sums, and the simulator computing the
    # same capture time by another route) can land either side: the simple bound is reached
    # exactly by a pair flying straight in, and was seen 3e-15 below the simulated reward.
    bound = min(best_l + rel.tail, rel.simple) * (1.0 + 1e-9)
    info.update(iterations=iterations, lagrangian=best_l, master=master, columns=len(cols_value),
                lagrangian_history=[round(h, 6) for h in history])
    status = "ok" if best_l - master <= opts.gap_tolerance * best_l else (
        f"ok: column generation stopped at max_iterations = {opts.max_iterations} "
        f"(LP gap {best_l / max(master, 1e-300) - 1:.3g}; the bound is valid, looser)")
    return BoundResult("certified", model, float(bound), status, time.perf_counter() - started,
                       evaluations, info=info)


def _price_all(rel: Relaxation, lam: np.ndarray, price: Any, best_paths: Any, count: int
               ) -> tuple[dict[int, float], list[tuple[int, float, np.ndarray, float]]]:
    """Every vehicle's best relaxed path value at ``lam`` (per row), and the columns found.

    A column is ``(vehicle, reduced value, visits per row, credit)``: each vehicle's best
    paths from its ``count`` best first visits (more columns per pricing: fewer master rounds).
    """
    values: dict[int, float] = {}
    new: list[tuple[int, float, np.ndarray, float]] = []
    for offsets, order, last, members, starts in rel.classes:
        sv, ss, hn, hm, hs = price(rel.credit, rel.node_target, lam[rel.node_row], offsets,
                                   order, last, *rel.memory)
        for r, i in enumerate(members):
            val, visits, cut = best_paths(sv, ss, hn, hm, hs, starts[r], count)
            values[int(i)] = float(val)
            for a, b in itertools.pairwise(cut):
                path = visits[a:b]
                row = np.bincount(rel.node_row[path[:, 1]],
                                  minlength=rel.row_cap.size).astype(float)
                credit_sum = math.fsum(float(rel.credit[s, q]) for s, q in path)
                new.append((int(i), credit_sum - float(lam[rel.node_row[path[:, 1]]].sum()),
                            row, credit_sum))
    return values, new


def _master(values: list[float], rows: list[np.ndarray], vehicles: list[int],
            vehicle_row: dict[int, int], m: int, rhs: np.ndarray, linprog: Any
            ) -> tuple[float, np.ndarray] | None:
    """The restricted master LP; its value and the row multipliers (None on failure)."""
    from scipy import sparse

    ncol = len(values)
    a_t = sparse.csc_matrix(np.stack(rows, axis=1))              # (rows, ncol)
    a_v = sparse.csc_matrix((np.ones(ncol), ([vehicle_row[i] for i in vehicles],
                                              np.arange(ncol))), shape=(m, ncol))
    res = linprog(-np.asarray(values), A_ub=sparse.vstack([a_t, a_v]).tocsc(),
                  b_ub=np.concatenate([rhs, np.ones(m)]), bounds=(0, None), method="highs")
    if res.status != 0:
        return None
    duals = -np.asarray(res.ineqlin.marginals)
    return float(-res.fun), np.maximum(duals[: rhs.size], 0.0)


def _result_model(scenario: Scenario) -> StepModel:
    """A model naming every target and vehicle of the scenario, for the result's ids."""
    sc = scenario
    cap = sc.capture_table
    return StepModel(
        start_time=0.0, vehicle_positions=np.array(sc.vehicle_positions),
        speeds=np.array(sc.speeds), target_positions=np.array(sc.target_positions),
        r_max=np.array(sc.target_array("reward")), deadline=np.array(sc.target_array("deadline")),
        alpha=np.array(sc.target_array("alpha")), beta=np.array(sc.target_array("beta")),
        d_star=np.array(cap.d_star), p_max=np.array(cap.p_max), p_min=np.array(cap.p_min),
        vehicle_ids=sc.vehicle_ids, target_ids=sc.target_ids,
        notes=("certified bound: the simulator's exact model (continuous g, disk entries, any "
               "paths, every target and event known in hindsight)",))
