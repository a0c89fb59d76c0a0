"""The route DP's input: its label arrays, the model's tables, and their sizes.

`build_problem` turns a step model into the grid, gains and flight times the pricing kernels
(`bounds.kernels.route_dp`, `bounds.kernels.route_pooled`) read; `pooled_tables` adds the
fact-ranking and ng-memory tables of interchangeable vehicles. Derivations: docs/bounds.md,
*The route bound*.
"""

from __future__ import annotations

import itertools
import math
from typing import NamedTuple

import numpy as np

from bounds.model import StepModel
from bounds.options import RouteOptions
from bounds.relaxation import position_times, value_ceiling
from crh_opt.model import reward

# Fewest slots the grid is coarsened to before the layers are capped (`build_problem`).
MIN_SLOTS = 16
# Relative slack against rounding on times (the grid's start, a first visit's p_max test).
TIME_SLACK = 1e-9
# The distances from a first visit's exact helper point are lowered by this relative amount,
# so that rounding never makes them exceed the true ones.
SHRINK = 1e-12
# Smallest grid step.
MIN_STEP = 1e-12


class Labels(NamedTuple):
    """The label arrays of the DP, (S, N, P, D, K) each, overwritten by every pricing.

    Attributes
    ----------
    val : numpy.ndarray
        Best Lagrangian value of a walk reaching the label (``-inf``: none), float64.
    pred : numpy.ndarray
        Flat index of that walk's predecessor label in the previous layer (-1: first visit),
        int32.
    tmin : numpy.ndarray
        The least visit-time lower bound over the walks reaching the label, float64.
    """

    val: np.ndarray
    pred: np.ndarray
    tmin: np.ndarray


class RouteProblem(NamedTuple):
    """Everything the pricing kernels read, built once per model (`build_problem`).

    Notation of docs/bounds.md, *The route bound*: S layers, N targets, P ordered pairs, M
    vehicles, K slots.

    Attributes
    ----------
    gmax, gmin : numpy.ndarray
        ``p_max R_k(G_s)`` and ``p_min R_k(G_s)`` per (target, pair, slot), (N, P, K).
    first_g : numpy.ndarray
        ``p_max R_k(t_1)`` and ``p_min R_k(t_1)`` of a first visit at its exact time ``t_1``,
        (2, N, P).
    lead_t : numpy.ndarray
        ``A_ck = t0 + d_ck / V_c``, (M, N).
    help_t : numpy.ndarray
        ``B_qk = t0 + (d_dk - d*_kq) / V_d`` for the helper d of pair q, (N, P).
    first_ok : numpy.ndarray
        What a first visit of k by pair q can be worth: bit 1 p_max (``A >= B``), bit 2
        p_min (``A <= B``), int64 (N, P).
    pos_t : numpy.ndarray
        Position times ``T_1..T_S``, (S,).
    dist : numpy.ndarray
        Target distances, (N, N).
    rd : numpy.ndarray
        Region distances (`bounds.kernels.route_dp.region_distances`), (N, 2N + 2, N).
    fd : numpy.ndarray
        Distance from the helper's exact position after a first visit of k by pair q to
        ``y_l``, (N, P, N).
    start_d : numpy.ndarray
        Start distances ``|x_i - y_j|``, (M, N).
    speeds : numpy.ndarray
        (M,).
    pairs : numpy.ndarray
        (P, 2).
    dstar : numpy.ndarray
        ``d*`` per (target, pair), (N, P).
    g0, dt : float
        The grid ``G_s = g0 + s dt``.
    ceiling : numpy.ndarray
        What the visits after the last layer can add per target and slot, (N, K) (zeros when
        the layers cover every visit).
    steps : int
        S, the layers.
    slots : int
        K, the slots.
    """

    gmax: np.ndarray
    gmin: np.ndarray
    first_g: np.ndarray
    lead_t: np.ndarray
    help_t: np.ndarray
    first_ok: np.ndarray
    pos_t: np.ndarray
    dist: np.ndarray
    rd: np.ndarray
    fd: np.ndarray
    start_d: np.ndarray
    speeds: np.ndarray
    pairs: np.ndarray
    dstar: np.ndarray
    g0: float
    dt: float
    ceiling: np.ndarray
    steps: int
    slots: int


class PooledTables(NamedTuple):
    """The extra tables of `bounds.kernels.route_pooled.price_pooled` (`pooled_tables`).

    Attributes
    ----------
    binom : numpy.ndarray
        Binomial coefficients ``C(a, b)``, int64.
    decode : numpy.ndarray
        The sorted fact tuple of each rank, int64 (D, M - 1).
    moved_lead, moved_help : numpy.ndarray
        Per mask of the vehicles at their start and target l: the least ``A_wl`` and ``t0 +
        (|x_w - y_l| - d*_l) / V`` over the vehicles not in the mask, (2^M, N).
    ngpos : numpy.ndarray
        Position of l in the ng-neighbourhood of k, -1 if not in it, int64 (N, N).
    memnext : numpy.ndarray
        The memory at l after memory ``mem`` at k, int64 (N, NM, N).
    """

    binom: np.ndarray
    decode: np.ndarray
    moved_lead: np.ndarray
    moved_help: np.ndarray
    ngpos: np.ndarray
    memnext: np.ndarray


def label_kinds(n: int, m: int) -> int:
    """Helper regions times idle-vehicle states per label: the DP's D dimension.

    Parameters
    ----------
    n : int
        Targets.
    m : int
        Vehicles.

    Returns
    -------
    int
        ``2N + 4`` for M = 2; times ``N + 2`` idle states for M = 3 and ``2N + 2`` for M >= 4
        (`bounds.kernels.route_dp.price_idle`).
    """
    if m == 2:
        return 2 * n + 4
    return (2 * n + 4) * ((n + 2) if m == 3 else (2 * n + 2))


def pooled(model: StepModel) -> bool:
    """Whether the route DP treats moved vehicles as interchangeable (`price_pooled`).

    Parameters
    ----------
    model : StepModel
        The model.

    Returns
    -------
    bool
        True for M >= 4 vehicles of one speed whose ``d*``, ``p_max`` and ``p_min`` do not
        depend on the pair (they may depend on the target).
    """
    m = model.num_vehicles
    if m < 4 or not np.all(model.speeds == model.speeds[0]):
        return False
    a, b = model.pairs[:, 0], model.pairs[:, 1]
    for x in (model.d_star, model.p_max, model.p_min):
        per_pair = np.asarray(x)[:, a, b]
        if not np.all(per_pair == per_pair[:, :1]):
            return False
    return True


def label_dims(model: StepModel, opts: RouteOptions) -> tuple[int, int]:
    """The DP's P and D dimensions.

    Parameters
    ----------
    model : StepModel
        The model.
    opts : RouteOptions
        Its ``ng_size``.

    Returns
    -------
    tuple of int
        (ordered pairs, `label_kinds`), or (1, fact multisets x ng memories) for
        interchangeable vehicles (`pooled`).
    """
    n, m = model.num_targets, model.num_vehicles
    if pooled(model):
        r = m - 1
        return 1, math.comb(n + 1 + m + r - 1, r) << (min(opts.ng_size, n) - 1)
    return m * (m - 1), label_kinds(n, m)


def build_problem(model: StepModel, opts: RouteOptions, completion: float | None
                  ) -> RouteProblem:
    """Grid, gains and times of the DP (docs/bounds.md, *The route bound*).

    Parameters
    ----------
    model : StepModel
        The model (pairs only, M <= ``max_vehicles``).
    opts : RouteOptions
        Grid and size limits.
    completion : float or None
        A feasible sequence's completion time: the grid ends at ``t0 + horizon (completion -
        t0)`` (None: at the last position time).

    Returns
    -------
    RouteProblem
        The tables of the pricing kernels.
    """
    from bounds.kernels.route_dp import region_distances

    n = model.num_targets
    pairs = np.ascontiguousarray(model.pairs, dtype=np.int64)
    a, b = pairs[:, 0], pairs[:, 1]
    j = np.arange(n)[:, None]
    d = model.vehicle_distances
    v = np.asarray(model.speeds, dtype=float)
    dstar = np.ascontiguousarray(model.d_star[j, a, b], dtype=float)       # (N, P)
    pmax = np.asarray(model.p_max[j, a, b], dtype=float)
    pmin = np.asarray(model.p_min[j, a, b], dtype=float)
    t0 = float(model.start_time)
    lead_t = np.ascontiguousarray(t0 + d / v[:, None])                      # (M, N)
    help_t = np.ascontiguousarray(t0 + (d[b, :].T - dstar) / v[b][None, :])  # (N, P)
    arrive = lead_t[a, :].T                                                 # (N, P)
    first_ok, fd = _first_visits(model, help_t, arrive)
    t_pos = position_times(model)
    g0, dt, steps, slots = _grid(model, opts, completion, t_pos)
    grid = g0 + dt * np.arange(slots)
    r = reward(grid[None, :], model.r_max[:, None], model.deadline[:, None],
               model.alpha[:, None], model.beta[:, None])                   # (N, K)
    gmax = np.ascontiguousarray(pmax[:, :, None] * r[:, None, :])
    gmin = np.ascontiguousarray(pmin[:, :, None] * r[:, None, :])
    # A first visit happens exactly at A_c (its lead flies from its start), which is >= T_1.
    t1 = np.maximum(arrive, float(t_pos[0]))
    r1 = reward(t1, model.r_max[:, None], model.deadline[:, None], model.alpha[:, None],
                model.beta[:, None])
    first_g = np.ascontiguousarray(np.stack([pmax * r1, pmin * r1]))
    rho = np.ascontiguousarray(dstar.max(axis=1))
    dist = np.ascontiguousarray(model.target_distances, dtype=float).reshape(n, n)
    tpos = np.ascontiguousarray(model.target_positions, dtype=float).reshape(n, 2)
    rd = region_distances(tpos, dist, rho)
    if steps < n:
        # Visits after the last layer: distinct targets at times >= max(G_s, T_{steps+1}).
        later = value_ceiling(model, np.array([t_pos[steps]]))[:, 0]
        ceiling = np.minimum(value_ceiling(model, grid), later[:, None])
    else:
        ceiling = np.zeros((n, slots))
    return RouteProblem(gmax=gmax, gmin=gmin, first_g=first_g, lead_t=lead_t, help_t=help_t,
                        first_ok=first_ok, pos_t=np.ascontiguousarray(t_pos[:steps]),
                        dist=dist, rd=rd, fd=np.ascontiguousarray(fd),
                        start_d=np.ascontiguousarray(d), speeds=v, pairs=pairs, dstar=dstar,
                        g0=float(g0), dt=float(dt), ceiling=ceiling, steps=steps, slots=slots)


def _first_visits(model: StepModel, help_t: np.ndarray, arrive: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
    """What a first visit of k by pair q can be worth, and where it leaves the helper.

    Parameters
    ----------
    model : StepModel
        The model.
    help_t : numpy.ndarray
        ``B_qk``, (N, P).
    arrive : numpy.ndarray
        The lead's arrival ``A_ak`` per (target, pair), (N, P).

    Returns
    -------
    tuple of numpy.ndarray
        ``first_ok`` (bit 1 p_max, bit 2 p_min), int64 (N, P), and the helper's distance from
        every target after it, lowered by `SHRINK`, (N, P, N).
    """
    n = model.num_targets
    b = np.ascontiguousarray(model.pairs, dtype=np.int64)[:, 1]
    d = model.vehicle_distances
    v = np.asarray(model.speeds, dtype=float)
    slack = TIME_SLACK * (1.0 + np.abs(help_t))
    first_ok = ((arrive >= help_t - slack).astype(np.int64)
                | (2 * (arrive <= help_t + slack)).astype(np.int64))
    # Where the helper is after a first visit (exact: it flew straight for the lead's flight).
    flight = arrive - float(model.start_time)
    xb = model.vehicle_positions[b]                                        # (P, 2)
    y = np.asarray(model.target_positions, dtype=float).reshape(n, 2)
    db = d[b, :].T                                                          # (N, P)
    travel = v[b][None, :] * flight
    frac = np.where(db > travel, travel / np.where(db > 0, db, 1.0), 1.0)
    hpos = xb[None, :, :] + (y[:, None, :] - xb[None, :, :]) * frac[:, :, None]  # (N, P, 2)
    diff = hpos[:, :, None, :] - y[None, None, :, :]
    return first_ok, np.sqrt((diff * diff).sum(-1)) * (1.0 - SHRINK)        # (N, P, N)


def _grid(model: StepModel, opts: RouteOptions, completion: float | None, t_pos: np.ndarray
          ) -> tuple[float, float, int, int]:
    """The slot grid and the layers: ``(g0, dt, steps, slots)`` within ``max_labels``.

    The grid starts just below the earliest arrival and ends at the horizon; it is coarsened,
    then the layers halved, until the label arrays fit.
    """
    t0 = float(model.start_time)
    e_min = float(model.earliest_arrival.min())
    g0 = e_min - TIME_SLACK * (1.0 + abs(e_min))
    end = completion if completion is not None and math.isfinite(completion) else t_pos[-1]
    horizon = max(t0 + opts.horizon * (end - t0), float(t_pos[-1]),
                  float(model.earliest_arrival.max()))
    pdim, dd = label_dims(model, opts)
    steps = min(model.num_targets, opts.max_steps)
    per_slot = model.num_targets * pdim * dd
    while True:
        slots = min(opts.slots, opts.max_labels // max(steps * per_slot, 1))
        if slots >= MIN_SLOTS or steps == 1:
            break
        steps = max(1, steps // 2)
    slots = max(slots, 2)
    dt = max((horizon - g0) / (slots - 1), MIN_STEP)
    return g0, dt, steps, slots


def pooled_tables(model: StepModel, prob: RouteProblem, ng: int) -> PooledTables:
    """Ranking, start-time and ng-memory tables of `price_pooled` (M >= 4, interchangeable).

    Parameters
    ----------
    model : StepModel
        The model (`pooled`).
    prob : RouteProblem
        Its tables (start distances, speeds, ``d*``, target distances).
    ng : int
        The ng-route memory size, at most N.

    Returns
    -------
    PooledTables
        The tables.
    """
    n, m = model.num_targets, model.num_vehicles
    r = m - 1
    alphabet = n + 1 + m
    binom = np.array([[math.comb(a, b) for b in range(r + 2)] for a in range(alphabet + r + 1)],
                     dtype=np.int64)
    decode = np.zeros((math.comb(alphabet + r - 1, r), r), dtype=np.int64)
    for tup in itertools.combinations_with_replacement(range(alphabet), r):
        decode[sum(math.comb(tup[i] + i, i + 1) for i in range(r))] = tup
    # Per mask of the vehicles still at their start: the least start-time bounds over the others.
    t0 = float(model.start_time)
    lead = t0 + prob.start_d / prob.speeds[:, None]                         # (M, N)
    helps = t0 + (prob.start_d - prob.dstar[:, 0][None, :]) / prob.speeds[:, None]
    masks = np.arange(1 << m)
    moved = ((masks[:, None] >> np.arange(m)[None, :]) & 1) == 0            # (2^M, M)
    moved_lead = np.where(moved[:, :, None], lead[None], np.inf).min(axis=1)
    moved_help = np.where(moved[:, :, None], helps[None], np.inf).min(axis=1)
    moved_lead[~np.isfinite(moved_lead)] = t0
    moved_help[~np.isfinite(moved_help)] = t0
    # ng-route memory: each target's ng - 1 nearest others.
    near = [[int(u) for u in np.argsort(prob.dist[k], kind="stable") if u != k][:ng - 1]
            for k in range(n)]
    ngpos = np.full((n, n), -1, dtype=np.int64)
    for k in range(n):
        ngpos[k, near[k]] = np.arange(len(near[k]))
    nm = 1 << (ng - 1)
    memnext = np.zeros((n, nm, n), dtype=np.int64)
    for k in range(n):
        for mem in range(nm):
            kept = {k} | {u for i, u in enumerate(near[k]) if (mem >> i) & 1}
            for l_ in range(n):
                memnext[k, mem, l_] = sum(1 << i for i, u in enumerate(near[l_]) if u in kept)
    return PooledTables(binom, decode, np.ascontiguousarray(moved_lead),
                        np.ascontiguousarray(moved_help), ngpos, memnext)
