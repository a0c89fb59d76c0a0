"""Route bound: a Lagrangian relaxation of the step model's sequences, priced by a labelling DP.

Notation of `bounds.model` and `bounds.relaxation`: start time ``t0``, vehicles at ``x_i`` with
speeds ``V_i``, targets ``y_j``, ``L_jk = |y_j - y_k|``, ``R_j`` non-increasing, ``d*, p_max,
p_min`` per (target, ordered pair), ``rho_j = max`` over pairs of ``d*_j``, ``A_cj = t0 + |x_c -
y_j| / V_c``, ``B_qj = t0 + (|x_d - y_j| - d*_jq) / V_d`` for the helper d of pair q, ``T_n``
the position times (the n-th visit of any sequence is at ``tau_n >= T_n``).

What the DP follows (one *label* per visit of a sequence)
---------------------------------------------------------
Take any sequence of the pair model (M = 2 or 3 here) and its visits ``1..N`` in order, visit n
to target ``k_n`` by pair ``q_n = (a_n, b_n)`` at time ``tau_n``. Map visit n to the label
``(n, k_n, q_n, e_n, s_n)`` where ``s_n`` is the slot with ``G_s <= tau_n`` (``G_s = g0 + s dt``,
``g0 <= min_j E_j``; the last slot takes every later time) and ``e_n`` records a set that
contains the helper's position ``z_n`` at ``tau_n`` (the lead is exactly on ``y_{k_n}``):

- *first visit* (n = 1): every vehicle starts at ``x_i``, so ``tau_1 = A_{a k}`` exactly, the
  helper flew straight towards ``y_k`` for that time and ``z_1`` is a known point; the visit is
  worth ``p_max`` iff ``tau_1 > B`` (``e`` = first/p_max or first/p_min);
- visit worth ``p_min``: nothing is recorded (``e`` = unknown);
- visit worth ``p_max`` whose helper led visit n - 1 (it was exactly on ``y_j``, ``j =
  k_{n-1}``, and flew straight towards ``y_k``, stopping on it): ``z_n`` is on the segment from
  ``y_k`` towards ``y_j`` of length ``min(rho_k, L_jk)`` (``|z_n - y_k| < d* <= rho_k``);
- visit worth ``p_max`` whose helper also helped visit n - 1, and that visit was worth ``p_max``
  (or was a first visit worth ``p_max``): then ``z_{n-1}`` was within ``rho_j`` of ``y_j``, the
  helper flew straight towards ``y_k``, so ``z_n`` lies in the sector at ``y_k`` whose axis points
  at ``y_j``, half-angle ``asin(rho_j / L_jk)`` (all directions if ``L_jk <= rho_j``), radius
  ``rho_k``;
- any other visit worth ``p_max``: ``z_n`` is in the disk of radius ``rho_k`` around ``y_k``.

Each recorded set ``Z`` gives a lower bound ``dist(y_l, Z)`` on the distance from that vehicle
to any ``y_l`` (point to segment / sector / disk, `bounds.kernels.route_dp.region_distances`).

Idle vehicles (M >= 3) in the label
-----------------------------------
The vehicles outside the pair of visit n *hold* their position (step model). The label also
records ``i_n``, one fact true of every one of them:

- *at its start*: none of them has moved yet;
- *within ``rho_j`` of ``y_j``* (``i = j``): each led the last visit it took part in, to
  ``y_j`` (so it is on ``y_j``), or helped it with a helper region above (segment, sector,
  disk, first visit worth ``p_max``: it ended within ``d* <= rho_j``);
- (M >= 4) *at its start or within ``rho_j`` of ``y_j``*: the union of the two;
- otherwise (one helped a visit worth ``p_min``, or two are near different targets): unknown.

The update is forced by the vehicles visit n + 1 leaves out: the lead of visit n (near
``y_{k_n}``), its helper (near ``y_{k_n}`` if its region is one of those above, else unknown),
and the idle vehicles of visit n (``i_n``); their facts are merged into the weakest one that
holds for all (`bounds.kernels.route_dp._merge`). An idle vehicle's flight to ``y_l`` is then
at least ``max(L_jl - rho_j, 0) / V`` (the start distance when it is at its start, which is
exact; the smaller of the two for the union), as lead or, less ``d*``, as helper. Since a
sequence visits each target once, ``y_l`` is never the target ``j`` of ``i`` (one of them took
part in a visit to it). This multiplies the labels by ``N + 2`` (M = 3) or ``2N + 2``
(M >= 4). On the benchmark family it takes route / exact at M = 3, N = 8 from 1.060 to 1.027
(median of 8; 1.022 at 400 slots) and at M = 4, N = 6 from 1.096 to 1.056 (median of 4).

Transitions (visit n -> visit n + 1 to l by pair (c, h)) only use facts every sequence obeys:
vehicles move at most at full speed, the lead's flight is ``|pos_c - y_l| / V_c``, and the
helper must end within ``d*`` of ``y_l`` for ``p_max``. With ``t = tau_n >= G_s``:

- lead time: ``tau_{n+1} >= t + |y_k - y_l| / V_c`` if c led visit n (exact flight), ``>= t +
  dist(y_l, Z) / V_c`` if c was its helper or (M >= 3) is idle, by its idle fact (exact when
  it never moved), else ``>= t``; always ``>= A_cl`` and ``>= T_{n+1}``;
- for ``p_max`` also: ``tau_{n+1} >= t + (D - d*_l) / V_h`` with D the same kind of lower bound
  on the helper's distance to ``y_l``, and ``>= B_{q l}``; when the lead's flight is exact and this
  helper time exceeds it, ``p_max`` is impossible (the lead cannot wait) and the transition is
  dropped;
- a label never returns to the target it came from (``l != k_{n-1}`` when ``e`` names it, nor
  the idle vehicle's target when ``i`` names one): a sequence visits each target once.

Each bound is a lower bound on ``tau_{n+1}`` given a lower bound ``G_s`` on ``tau_n`` (all are
non-decreasing in t), so mapping it to the largest slot start below it (after subtracting a
``1e-9`` relative slack against rounding) keeps ``G_{s_{n+1}} <= tau_{n+1}``. The visit then
collects at most ``p R_l(G_{s_{n+1}})`` (R non-increasing), ``p`` the pair's ``p_max`` or
``p_min`` as the label's type says; a first visit collects ``p R_k(tau_1)`` exactly. So every
sequence is a *walk* of labels whose gains sum to at least its value.

*Earliest time per label.* Beside its best value, each label keeps ``E``, the least of these
time lower bounds over every walk the DP maps to it (``G_s <= E``), and the next flights start
from ``E`` instead of ``G_s``. The pair (best value, ``E``) is at least as good as every walk of
the label, and every bound above is non-decreasing in the start time, so every sequence still
maps to a walk whose gains are at least its value; the grid's rounding no longer accumulates
along a walk. The dominance skip stays valid: a label of slot s' > s has ``E' >= G_{s'} > E``.
Measured on the benchmark family (same grids, medians): route / exact at M = 2, N = 10 went
from 1.038 to 1.035, at M = 3, N = 8 from 1.044 to 1.036.

Lagrangian bound (valid for every multiplier vector)
----------------------------------------------------
For ``lambda >= 0`` and any sequence (a walk w that visits each target exactly once),
``value <= gain(w) = sum_j lambda_j + sum_{visits}(gain - lambda_{k_n})``. Dropping the
constraint "each target once" only adds walks (a walk may revisit a target, except straight
back), so with ``Z(lambda)`` the largest ``sum (gain - lambda)`` over all walks of at most
``S`` labels (``S = N``: a DP over layers n, slots in increasing order, skipping labels that an
earlier slot with at least the same value dominates), ``L(lambda) = sum lambda + max(Z, 0)`` is
at least the optimum, for *every* ``lambda >= 0``. The reported bound is the least
``L(lambda)`` over the rounds, so stopping early (``max_iterations``, ``time_limit``) keeps it
valid. If ``S < N`` (``max_steps`` or memory), a walk's visits after layer S are distinct targets
at times ``>= max(G_s, T_{S+1})``, each worth at most the value ceiling ``F_j`` of
`bounds.relaxation`, so ``sum_j max(0, F_j(max(G_s, T_{S+1})) - lambda_j)`` is added to the
last layer's labels.

The multipliers come from column generation: the master LP ``max sum_r c_r x_r`` s.t.
``sum_r a_jr x_r <= 1`` (a_jr the times walk r visits j), ``sum_r x_r <= 1``, ``x >= 0``, solved
in its dual form by HiGHS (`scipy.optimize.linprog`); its duals are the next ``lambda``; the DP
(pricing) returns the best walk per last target as new columns. At convergence ``L`` equals the
LP optimum over all walks. Only ``L(lambda)``, computed by the DP itself, enters the bound, so
solver tolerances cannot make it invalid; the final value is raised by ``1e-9`` relative for the
DP's floating-point sums.

Interchangeable vehicles (M >= 4, `pooled`)
--------------------------------------------
When the M >= 4 vehicles share one speed ``V`` and ``d*``, ``p_max``, ``p_min`` do not depend
on the pair (they may on the target), a vehicle's identity matters only while it is at its
start. `bounds.kernels.route_pooled.price_pooled` then records, instead of one merged idle
fact, *one fact per vehicle* other than the last visit's lead (which is on ``y_k``): within
``rho_j`` of ``y_j`` (it led or helped, worth ``p_max``, the last visit it took part in, to
``j``), unknown (it helped a visit worth ``p_min``), or "vehicle w at its start". The facts are
kept as a sorted tuple (a multiset: the moved vehicles are interchangeable, since every one
of them has the same speed and pair parameters), ranked by the combinatorial number system:
``C(N + M + M - 1, M - 1)`` states instead of ``M (M - 1) (2N + 4) (2N + 2)``. Nothing is
merged, so a vehicle rejoining a pair flies from its own fact. The transitions are those
above, per role: the last lead (exact flight from ``y_k``), a vehicle at its start (exact), a
vehicle near ``y_j`` (at least ``max(L_jl - rho_j, 0) / V``), unknown (0); the start-time
bounds of a moved vehicle are the least over the vehicles no longer at their start, and in the
first layer the helper's point is the nearer of the two the first visit's vehicles can have
(the tuple does not say which of them led). A sequence visits each target once, so a label
never goes to ``y_k`` nor to a target some vehicle is near. Refinements, each valid:

- *ng-route memory* (``ng_size``): the label also records which of the ``ng_size - 1``
  targets nearest ``y_k`` the walk has visited since they entered its neighbourhoods (the
  standard ng-route relaxation: an elementary sequence never violates it). Without it the
  master's optimal columns visit some targets two to four times;
- the earliest time per label (above);
- labels with equal facts are one vehicle choice (the vehicles are interchangeable).

Labels: ``S * N * C(N + 2M - 2, M - 1) * 2^(ng_size - 1) * slots``. On the benchmark family
(12 M labels, ``ng_size = 2``) route / exact is 1.036 at M = 4, N = 6 (400 slots), 1.048 at
M = 4, N = 8 (206 slots) and 1.034 at M = 5, N = 6 (122 slots), against 1.070, 1.088 and 1.083
with merged idle facts (medians, `benchmarks.bench_bounds`; on 8 fresh M = 4, N = 8 missions:
median 1.045, max 1.087). At M = 4, N = 8 (4 instances, medians) the pooled facts alone give
1.058 (400 slots), with earliest times 1.055 (400 slots), with ng_size = 2 as well 1.048 (206
slots; ng_size = 4 at 150 slots: 1.048). At M = 4, N = 12 it takes about 100 s (42 slots).
Fleets with unequal speeds or per-pair capture parameters keep the merged idle facts above.

Combination, and what the DP does not cover
-------------------------------------------
The result is ``min(route, assignment)`` (both valid). The DP runs for the pair model with
``M <= max_vehicles`` (3 by default: at M = 4 and N = 8 the DP takes about 10 s where the
assignment bound takes a millisecond, and it grows fast with N; ``max_vehicles = 5`` opts in);
with more vehicles, or targets needing teams of b > 2, the bound is the assignment bound
(`bounds.assignment`) and the status says so. Moving targets are refused (``unsupported``).
The DP's size is ``S * N * M(M-1) * (2N + 4) [* (N + 2) for M = 3, * (2N + 2) for M >= 4]
* slots`` labels (M >= 4 interchangeable: above); ``max_labels`` coarsens the grid, then caps
S, so memory stays bounded; above ``max_targets`` (24) the DP is skipped as well: at N = 50 its
coarse grid gave nothing below the assignment bound after 70 s.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from bounds.assignment import assignment_weights, solve_assignment
from bounds.feasible import shared_feasible
from bounds.model import StepModel
from bounds.options import optional_seconds, positive_count
from bounds.relaxation import position_times, value_ceiling
from bounds.result import BoundResult, unsupported_status, with_model_status
from bounds.timebound import completion_time_lower_bound
from crh_opt.errors import OptionError
from crh_opt.reward import reward


@dataclass(frozen=True)
class RouteOptions:
    """Options of the ``route`` method.

    Attributes
    ----------
    max_iterations : int
        Pricing rounds of the column generation (each one a valid bound; the least is kept).
    slots : int
        Most time slots of the DP grid.
    max_labels : int
        Most labels (layers x targets x pairs x helper regions x slots) the DP may allocate;
        the grid is coarsened, then the layers capped, to stay within it (20 bytes a label:
        value, predecessor, earliest time).
    max_steps : int
        Most layers (visits) the DP follows; later visits are bounded by the value ceilings.
    max_targets : int
        Largest N the DP runs for (its work grows as N^3 S slots); above it the method returns
        the assignment bound (status says so).
    max_vehicles : int
        Largest M the DP runs for (it tracks the pair of each visit: M (M - 1) pairs); above
        it, and for teams of b > 2, the method returns the assignment bound.
    ng_size : int
        For M >= 4 interchangeable vehicles (`pooled`): each label remembers which of the
        ``ng_size - 1`` targets nearest its own the walk has visited, and does not revisit
        them (labels times ``2^(ng_size - 1)``).
    horizon : float
        The grid ends at ``t0 + horizon * (feasible completion - t0)``; later visits count at
        the last grid point.
    tolerance : float
        Relative gap between the Lagrangian bound and the master LP at which the column
        generation stops.
    time_limit : float or None
        Opt-in wall-clock limit of the column generation, seconds (None: off). The bound stays
        valid when it stops it (the status says ``not reproducible``).
    feasible_time : float or None
        Opt-in wall-clock limit of the feasible-sequence heuristic, seconds (None: off).
    """

    max_iterations: int = 60
    slots: int = 400
    max_labels: int = 12_000_000
    max_steps: int = 40
    max_targets: int = 24
    max_vehicles: int = 3
    ng_size: int = 2
    horizon: float = 1.3
    tolerance: float = 1e-4
    time_limit: float | None = None
    feasible_time: float | None = None

    def __post_init__(self) -> None:
        owner = "bound route"
        for name in ("time_limit", "feasible_time"):
            object.__setattr__(self, name, optional_seconds(getattr(self, name), name, owner))
        positive_count(self.max_iterations, "max_iterations", owner)
        positive_count(self.slots, "slots", owner, low=2)
        positive_count(self.max_labels, "max_labels", owner)
        positive_count(self.max_steps, "max_steps", owner)
        positive_count(self.max_vehicles, "max_vehicles", owner, low=2)
        positive_count(self.ng_size, "ng_size", owner)
        positive_count(self.max_targets, "max_targets", owner)
        for name in ("horizon", "tolerance"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
                math.isfinite(value) and value > 0
            ):
                raise OptionError(f"{owner}: {name} must be a finite number > 0, got {value!r}")
        if self.horizon < 1.0:
            raise OptionError(f"{owner}: horizon must be >= 1, got {self.horizon!r}")


# Relative and absolute amount added to the reported bound: covers the floating-point rounding
# of the DP's sums (about 1e-13 relative), so the bound never sits below the optimum by an ulp.
ROUND_UP = 1e-9

MIN_SLOTS = 16


@dataclass
class _Problem:
    """Everything the pricing kernel needs, built once per model."""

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


def _label_dims(model: StepModel, opts: RouteOptions) -> tuple[int, int]:
    """The DP's P and D dimensions.

    (ordered pairs, `label_kinds`), or (1, fact multisets x ng memories) for interchangeable
    vehicles (`pooled`).
    """
    n, m = model.num_targets, model.num_vehicles
    if pooled(model):
        r = m - 1
        return 1, math.comb(n + 1 + m + r - 1, r) << (min(opts.ng_size, n) - 1)
    return m * (m - 1), label_kinds(n, m)


def _build(model: StepModel, opts: RouteOptions, completion: float | None) -> _Problem:
    """Grid, gains and times of the DP (module docstring)."""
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
    slack = 1e-9 * (1.0 + np.abs(help_t))
    arrive = lead_t[a, :].T                                                 # (N, P)
    first_ok = ((arrive >= help_t - slack).astype(np.int64)
                | (2 * (arrive <= help_t + slack)).astype(np.int64))
    # Where the helper is after a first visit (exact: it flew straight for the lead's flight).
    flight = arrive - t0
    xb = model.vehicle_positions[b]                                        # (P, 2)
    y = np.asarray(model.target_positions, dtype=float).reshape(n, 2)
    db = d[b, :].T                                                          # (N, P)
    travel = v[b][None, :] * flight
    frac = np.where(db > travel, travel / np.where(db > 0, db, 1.0), 1.0)
    hpos = xb[None, :, :] + (y[:, None, :] - xb[None, :, :]) * frac[:, :, None]  # (N, P, 2)
    diff = hpos[:, :, None, :] - y[None, None, :, :]
    fd = np.sqrt((diff * diff).sum(-1)) * (1.0 - 1e-12)                      # (N, P, N)
    t_pos = position_times(model)
    e_min = float(model.earliest_arrival.min())
    g0 = e_min - 1e-9 * (1.0 + abs(e_min))
    end = completion if completion is not None and math.isfinite(completion) else t_pos[-1]
    horizon = max(t0 + opts.horizon * (end - t0), float(t_pos[-1]),
                  float(model.earliest_arrival.max()))
    pdim, dd = _label_dims(model, opts)
    steps = min(n, opts.max_steps)
    per_slot = n * pdim * dd
    while True:
        slots = min(opts.slots, opts.max_labels // max(steps * per_slot, 1))
        if slots >= MIN_SLOTS or steps == 1:
            break
        steps = max(1, steps // 2)
    slots = max(slots, 2)
    dt = max((horizon - g0) / (slots - 1), 1e-12)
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
    return _Problem(gmax=gmax, gmin=gmin, first_g=first_g, lead_t=lead_t, help_t=help_t,
                    first_ok=first_ok,
                    pos_t=np.ascontiguousarray(t_pos[:steps]), dist=dist, rd=rd,
                    fd=np.ascontiguousarray(fd), start_d=np.ascontiguousarray(d), speeds=v,
                    pairs=pairs, dstar=dstar, g0=float(g0), dt=float(dt), ceiling=ceiling,
                    steps=steps, slots=slots)


def _pooled_tables(model: StepModel, prob: _Problem, ng: int) -> tuple[np.ndarray, ...]:
    """Ranking, start-time and ng-memory tables of `price_pooled` (M >= 4, interchangeable)."""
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
    return (binom, decode, np.ascontiguousarray(moved_lead), np.ascontiguousarray(moved_help),
            ngpos, memnext)


def _master(columns: list[np.ndarray], values: list[float], n: int
            ) -> tuple[np.ndarray, float, float] | None:
    """Dual of the restricted master LP: min sum lam + mu s.t. a_r lam + mu >= c_r, >= 0."""
    from scipy.optimize import linprog

    a = np.array(columns, dtype=float)
    c = np.array(values, dtype=float)
    a_ub = -np.hstack([a, np.ones((a.shape[0], 1))])
    res = linprog(np.ones(n + 1), A_ub=a_ub, b_ub=-c, bounds=[(0, None)] * (n + 1),
                  method="highs")
    if res.status != 0 or res.x is None:
        return None
    x = np.maximum(res.x, 0.0)
    return x[:n], float(x[n]), float(res.fun)


def _column_generation(model: StepModel, prob: _Problem, opts: RouteOptions,
                       started: float) -> tuple[float, dict[str, Any]]:
    """Minimise the Lagrangian bound over the multipliers; return the least value seen."""
    from bounds.kernels.route_dp import backtrack, best_ends, price, price_idle
    from bounds.kernels.route_pooled import price_pooled

    n = model.num_targets
    pdim, dd = _label_dims(model, opts)
    shape = (prob.steps, n, pdim, dd, prob.slots)
    idle = model.num_vehicles >= 3
    val = np.empty(shape)
    pred = np.empty(shape, dtype=np.int32)
    tmin = np.empty(shape)
    pool = pooled(model)
    if pool:
        tables = _pooled_tables(model, prob, min(opts.ng_size, n))
    lam = np.zeros(n)
    columns: list[np.ndarray] = []
    values: list[float] = []
    seen: set[bytes] = set()
    best = math.inf
    history = []
    master_value = math.nan
    stop = "max_iterations"
    deadline = math.inf if opts.time_limit is None else started + opts.time_limit
    for _it in range(opts.max_iterations):
        tail = np.maximum(prob.ceiling - lam[:, None], 0.0).sum(axis=0)
        if pool:
            z, _layer, _idx = price_pooled(
                val, pred, tmin, lam, prob.gmax, prob.gmin, prob.first_g, prob.lead_t,
                prob.first_ok, prob.pos_t, prob.dist, prob.rd, prob.fd, prob.start_d,
                float(prob.speeds[0]), prob.pairs, prob.dstar, prob.g0, prob.dt, tail, *tables)
        else:
            z, _layer, _idx = (price_idle if idle else price)(
                val, pred, tmin, lam, prob.gmax, prob.gmin, prob.first_g, prob.lead_t,
                prob.help_t, prob.first_ok, prob.pos_t, prob.dist, prob.rd, prob.fd,
                prob.start_d, prob.speeds, prob.pairs, prob.dstar, prob.g0, prob.dt, tail)
        bound = math.fsum(lam) + max(z, 0.0)
        history.append(bound)
        best = min(best, bound)
        ends_v, ends_l, ends_i = best_ends(val, tail)
        added = 0
        for k in np.argsort(-ends_v):
            if not math.isfinite(ends_v[k]) or ends_v[k] <= 0.0:
                break
            walk = backtrack(pred, int(ends_l[k]), int(ends_i[k]))
            col = np.bincount(walk, minlength=n).astype(float)
            tail_part = tail[int(ends_i[k]) % prob.slots] if ends_l[k] == prob.steps - 1 else 0.0
            # The walk's own value (the tail, when the layers stop early, is not a walk and
            # stays out of the column; any columns give valid multipliers).
            value = float(ends_v[k]) - tail_part + float(col @ lam)
            key = col.tobytes() + np.float64(round(value, 9)).tobytes()
            if key in seen:
                continue
            seen.add(key)
            columns.append(col)
            values.append(value)
            added += 1
        if not columns:
            stop = "converged"
            break
        sol = _master(columns, values, n)
        if sol is None:
            stop = "master_failed"
            break
        lam, _mu, master_value = sol
        if best <= master_value * (1.0 + opts.tolerance) + 1e-12 or added == 0:
            stop = "converged"
            break
        if time.perf_counter() > deadline:
            stop = "time_limit"
            break
    info = {"iterations": len(history), "stop": stop, "master_value": master_value,
            "history": [float(x) for x in history]}
    return best, info


def route(model: StepModel, options: RouteOptions | None = None,
          shared: dict[str, Any] | None = None) -> BoundResult:
    """The route upper bound (module docstring), with a feasible value beside it.

    Parameters
    ----------
    model : StepModel
        The model.
    options : RouteOptions, optional
        Grid, iteration and size limits.
    shared : dict, optional
        Cache shared between methods on the same model.

    Returns
    -------
    BoundResult
        ``bound`` = min(route bound, assignment bound); ``info`` has both.
    """
    opts = options or RouteOptions()
    shared = shared if shared is not None else {}
    started = time.perf_counter()
    n, m = model.num_targets, model.num_vehicles
    refused = unsupported_status(model)
    if refused is not None:
        return BoundResult("route", model, None, refused, time.perf_counter() - started, 0)
    if n == 0:
        return BoundResult("route", model, 0.0,
                           with_model_status("ok: no targets present at the start", model),
                           time.perf_counter() - started, 0)
    feas = shared_feasible(model, opts.feasible_time, shared)
    started = time.perf_counter()
    _t, c = assignment_weights(model)
    asg, _mate = solve_assignment(c)
    info: dict[str, Any] = {"assignment_bound": float(asg), "feasible_s": feas.elapsed_s}
    status = "ok"
    if model.needs_teams or m > opts.max_vehicles or n > opts.max_targets:
        if model.needs_teams:
            why = "targets need teams of b > 2"
        elif m > opts.max_vehicles:
            kind = ", with interchangeable vehicles" if pooled(model) else ""
            why = (f"M = {m} exceeds max_vehicles = {opts.max_vehicles} (the option "
                   f"max_vehicles={m} runs it{kind})")
        else:
            why = f"N = {n} exceeds max_targets = {opts.max_targets}"
        status = f"ok: {why}, so the route DP does not run; the bound is the assignment bound"
        bound = float(asg)
        info["route_bound"] = None
        evaluations = n * n
    else:
        from bounds.kernels.route_dp import price  # noqa: F401  (compile before timing)

        prob = _build(model, opts, feas.completion_time)
        raw, cg = _column_generation(model, prob, opts, started)
        raw = raw * (1.0 + ROUND_UP) + ROUND_UP
        info.update(cg)
        info.update(route_bound=raw, grid_slots=prob.slots, grid_step=prob.dt,
                    layers=prob.steps)
        bound = min(raw, float(asg))
        evaluations = len(cg["history"])
        if cg["stop"] == "time_limit":
            status = ("ok: the column generation stopped at its wall-clock limit (the bound "
                      "is valid; not reproducible)")
    elapsed = time.perf_counter() - started
    return BoundResult(
        method="route", model=model, bound=float(bound),
        status=with_model_status(status, model), elapsed_s=elapsed, evaluations=evaluations,
        time_lower_bound=completion_time_lower_bound(model), feasible_value=feas.value,
        feasible_completion_time=feas.completion_time, info=info)
