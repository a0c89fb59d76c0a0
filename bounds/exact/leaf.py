"""Exact value of one event sequence in the relaxed model (R): a spatial branch and bound of SOCPs.

(docs/bounds.md, *The exact search*, 5.) Boxes of (t_k, d_k) are solved as SOCPs
(`bounds.exact.socp`), best first, and split where the envelope error at the solution is
largest, until the bounds meet or fall below the caller's threshold. `LeafContext` shrinks the
root box first; every region it excludes is bounded by the cheap bound (`bounds.exact.cheap`) and
that bound enters the leaf's ``upper``. A FREE event is solved with each possible helper in turn,
its distance boxed to [D*_j + EXCESS_MAX, d_far].
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from bounds.exact import cheap
from bounds.exact.envelope import hull_lines
from bounds.exact.kernels.scalars import EXCESS_MAX, FREE
from bounds.exact.mission import Mission
from bounds.exact.socp import Event, Plan, SequenceSOCP, dstar_of, initial_box
from bounds.exact.tables import Tables, radius_tables

# Helper assignments of FREE events tried one by one in a leaf; beyond, they stay helper-less.
MAX_FREE_COMBOS = 4
# Candidate helper excesses of the root-box shrinking (class edges), smallest first.
ETAS = (0.05, 0.1, 0.2, 0.35, 0.5, 0.75)


@dataclass(frozen=True)
class LeafResult:
    """What `solve_sequence` found.

    Attributes
    ----------
    upper : float
        Upper bound on the sequence's value in (R) (valid whatever ``status`` is).
    plan : Plan or None
        Best plan found (None when every box was cut by the threshold before any solve).
    socps : int
        SOCPs solved.
    status : str
        ``"optimal"`` (bounds within ``rel_tol``), ``"below_threshold"``, ``"box_limit"`` or
        ``"solver_failed"`` (the cheap bound was used).
    """

    upper: float
    plan: Plan | None
    socps: int
    status: str


class LeafContext:
    """Per-mission data that shrinks the leaf's root box (docs/bounds.md, 5.3).

    Parameters
    ----------
    mission : Mission
        The mission.
    tables : Tables
        The cheap-bound tables.
    """

    def __init__(self, mission: Mission, tables: Tables) -> None:
        self.mission = mission
        self.tables = tables
        self.etas = [e for e in ETAS if e < EXCESS_MAX]
        self.radius = {e: radius_tables(mission, e) for e in self.etas}

    def excess_bound(self, events: Sequence[Event], eta: float) -> float:
        """Cheap bound of the plans with some helper beyond D* + eta.

        Parameters
        ----------
        events : sequence of tuple
            The sequence (FREE events as such).
        eta : float
            Excess.

        Returns
        -------
        float
            The bound.
        """
        return cheap.sequence_bound(self.mission, self.tables, events,
                                    big=cheap.class_index(self.tables, eta))

    def floors(self, events: Sequence[Event], eta: float) -> np.ndarray:
        """Event-time floors of the plans whose helpers stay within D* + eta.

        Parameters
        ----------
        events : sequence of tuple
            The sequence.
        eta : float
            Excess.

        Returns
        -------
        numpy.ndarray
            One floor per event.
        """
        L1, L2 = self.radius[eta]
        return cheap.run_sequence(self.mission, self.tables._replace(L1=L1, L2=L2), events)[0]

    def latest(self, events: Sequence[Event], k: int, lo: float, level: float
               ) -> tuple[float, float]:
        """Smallest tau >= lo such that plans with t_k >= tau are worth <= level (cheap bound).

        Parameters
        ----------
        events : sequence of tuple
            The sequence.
        k : int
            Event.
        lo : float
            Its current floor.
        level : float
            Value the excluded plans must not exceed.

        Returns
        -------
        tuple
            (tau, bound at tau); tau = T (and its bound) when no earlier tau qualifies.
        """
        T = self.mission.mission_time

        def b(tau: float) -> float:
            return cheap.sequence_bound(self.mission, self.tables, events, force=(k, tau))

        bt = b(T)
        if bt > level:
            return T, bt
        a, z, bz = lo, T, bt
        if b(a) <= level:
            return a, b(a)
        for _ in range(40):
            if z - a <= 1e-3 * max(1.0, z - lo) or z - a <= 1e-4:
                break
            mid = 0.5 * (a + z)
            bm = b(mid)
            if bm <= level:
                z, bz = mid, bm
            else:
                a = mid
        return z, bz


@dataclass(frozen=True)
class LeafLimits:
    """How hard one leaf works (the search's options).

    Attributes
    ----------
    threshold : float
        Boxes whose bound is <= threshold are dropped (the caller's pruning level).
    rel_tol : float
        Stop when upper <= lower * (1 + rel_tol).
    max_boxes : int
        SOCPs per helper assignment.
    """

    threshold: float = -math.inf
    rel_tol: float = 1e-5
    max_boxes: int = 400


def solve_sequence(mission: Mission, events: Sequence[Event], limits: LeafLimits | None = None,
                   t_floor: np.ndarray | None = None, ctx: LeafContext | None = None
                   ) -> LeafResult:
    """Best value of ``events`` in (R), to ``rel_tol``, or a proof that it is <= ``threshold``.

    With more than ``MAX_FREE_COMBOS`` helper assignments the FREE events stay helper-less
    (worth <= pfree R(t), counted 0 in the plan): the bound stays valid, it may not meet the
    plan.

    Parameters
    ----------
    mission : Mission
        The mission.
    events : sequence of tuple
        (target, lead, helper or FREE) per event.
    limits : LeafLimits, optional
        Threshold, tolerance and SOCP budget.
    t_floor : numpy.ndarray, optional
        Valid lower bounds on the event times, to start from a smaller box.
    ctx : LeafContext, optional
        When given, the root box is shrunk (helpers within D* + eta, event times below the
        latest worthwhile time), each excluded region bounded by the cheap bound.

    Returns
    -------
    LeafResult
        Upper bound (max over the open boxes and the excluded regions), best plan, stats.
    """
    lim = limits or LeafLimits()
    events = tuple((int(j), int(a), int(h)) for j, a, h in events)
    m = mission.num_vehicles
    free = [k for k, e in enumerate(events) if e[2] == FREE]
    choices = [[h for h in range(m) if h != events[k][1]] for k in free]
    if math.prod(len(c) for c in choices) > MAX_FREE_COMBOS:
        return _solve_concrete(mission, events, events, set(), lim, t_floor, ctx)
    upper, best, socps, status = -math.inf, None, 0, "optimal"
    for combo in itertools.product(*choices):
        concrete = list(events)
        for k, h in zip(free, combo, strict=True):
            concrete[k] = (events[k][0], events[k][1], h)
        lower = best.value if best is not None else -math.inf
        sub = LeafLimits(max(lim.threshold, lower), lim.rel_tol, lim.max_boxes)
        res = _solve_concrete(mission, events, tuple(concrete), set(free), sub, t_floor, ctx)
        upper = max(upper, res.upper)
        socps += res.socps
        if res.plan is not None and (best is None or res.plan.value > best.value):
            best = res.plan
        if res.status == "box_limit" or (res.status == "below_threshold" and status == "optimal"):
            status = res.status
    return LeafResult(upper=upper, plan=best, socps=socps, status=status)


@dataclass
class _Leaf:
    """One helper assignment's search state: the best plan and the largest excluded bound."""

    socp: SequenceSOCP
    best: Plan | None = None
    lower: float = -math.inf
    cut_max: float = -math.inf
    solved: int = 0

    def offer(self, x: np.ndarray) -> None:
        """Keep the plan of an SOCP solution if it is the best so far."""
        plan = self.socp.plan_from(x)
        if plan.value > self.lower:
            self.best, self.lower = plan, plan.value


def _solve_concrete(mission: Mission, relaxed: tuple[Event, ...], events: tuple[Event, ...],
                    far: set[int], lim: LeafLimits, t_floor: np.ndarray | None,
                    ctx: LeafContext | None) -> LeafResult:
    """`solve_sequence` for one helper assignment; ``far`` events have d in [D* + 1, d_far]."""
    leaf = _Leaf(SequenceSOCP(mission, events))
    box = initial_box(mission, events, t_floor)
    for k in far:
        box[k, 2] = dstar_of(mission, events[k][0]) + EXCESS_MAX
        box[k, 3] = mission.d_far
    if ctx is not None:
        _shrink(mission, relaxed, events, far, box, leaf, lim, ctx)
    ub, x = leaf.socp.solve(box)
    leaf.solved += 1
    if ub == math.inf and ctx is not None:
        # Solver trouble: fall back on the cheap bound of the sequence (valid for all its
        # plans), never on nothing. (A certified infeasible root box, ub = -inf, means every
        # plan was excluded by the cuts above, whose bounds are in cut_max.)
        fallback = cheap.sequence_bound(mission, ctx.tables, relaxed)
        return LeafResult(upper=max(fallback, leaf.cut_max, leaf.lower), plan=leaf.best,
                          socps=leaf.solved, status="solver_failed")
    if ub == math.inf:
        raise RuntimeError("SOCP failed at the root box (no cheap bound to fall back on)")
    heap: list[tuple[float, int, np.ndarray, np.ndarray]] = []
    if x is not None:
        leaf.offer(x)
        heapq.heappush(heap, (-ub, 0, box, x))
    status = _box_search(mission, heap, leaf, lim)
    upper = max([leaf.lower, leaf.cut_max] + [-h[0] for h in heap])
    return LeafResult(upper=upper, plan=leaf.best, socps=leaf.solved, status=status)


def _shrink(mission: Mission, relaxed: tuple[Event, ...], events: tuple[Event, ...],
            far: set[int], box: np.ndarray, leaf: _Leaf, lim: LeafLimits,
            ctx: LeafContext) -> None:
    """Shrink the root box in place (helper excess, then latest times); bounds go to cut_max."""
    near = np.array([k not in far for k in range(len(events))])
    eta_ok, eta_cut = _proven_eta(ctx, relaxed, lim.threshold)
    if eta_ok is None and ctx.etas:
        # No eta proven yet: solve the middle candidate's box for a plan, then retry.
        eta = ctx.etas[min(2, len(ctx.etas) - 1)]
        trial = box.copy()
        trial[:, 0] = np.maximum(trial[:, 0], ctx.floors(relaxed, eta))
        trial[near, 3] = np.minimum(trial[near, 3], _dmax(mission, events, eta)[near])
        _, x = leaf.socp.solve(trial)
        leaf.solved += 1
        if x is not None:
            leaf.best = leaf.socp.plan_from(x)
            leaf.lower = leaf.best.value
        eta_ok, eta_cut = _proven_eta(ctx, relaxed, max(lim.threshold,
                                                        leaf.lower * (1.0 + lim.rel_tol)))
    if eta_ok is None:
        return
    leaf.cut_max = max(leaf.cut_max, eta_cut)
    box[:, 0] = np.maximum(box[:, 0], ctx.floors(relaxed, eta_ok))
    box[near, 3] = np.minimum(box[near, 3], _dmax(mission, events, eta_ok)[near])
    level = max(lim.threshold, leaf.lower * (1.0 + lim.rel_tol))
    if level > -math.inf:
        for k in range(len(events)):
            tau, btau = ctx.latest(relaxed, k, float(box[k, 0]), level)
            if tau < box[k, 1]:
                box[k, 1] = max(tau, box[k, 0])
                leaf.cut_max = max(leaf.cut_max, btau)


def _proven_eta(ctx: LeafContext, relaxed: tuple[Event, ...], level: float
                ) -> tuple[float | None, float]:
    """The smallest eta whose "some excess > eta" cheap bound is <= level, and that bound."""
    for eta in ctx.etas:
        eb = ctx.excess_bound(relaxed, eta)
        if eb <= level:
            return eta, eb
    return None, -math.inf


def _box_search(mission: Mission, heap: list[tuple[float, int, np.ndarray, np.ndarray]],
                leaf: _Leaf, lim: LeafLimits) -> str:
    """Best-first splitting of the open boxes; what is left open stays in ``heap``."""
    count = 0
    while heap:
        top = -heap[0][0]
        if top <= max(leaf.lower * (1.0 + lim.rel_tol), leaf.lower + 1e-9):
            break
        if top <= lim.threshold:
            leaf.cut_max = max(leaf.cut_max, top)
            heap.clear()
            return "below_threshold"
        if leaf.solved >= lim.max_boxes:
            return "box_limit"
        _, _, b, xb = heapq.heappop(heap)
        parts = _split(mission, leaf.socp, b, xb)
        if parts is None:  # the envelopes are exact at the solution: the box is closed
            leaf.cut_max = max(leaf.cut_max, top)
            continue
        for part in parts:
            ubp, xp = leaf.socp.solve(part)
            leaf.solved += 1
            if ubp == math.inf:  # solver trouble: keep the parent's bound for this part
                ubp, xp = top, xb
            if xp is None:
                continue
            leaf.offer(xp)
            count += 1
            heapq.heappush(heap, (-min(ubp, top), count, part, xp))
    return "optimal"


def _split(mission: Mission, socp: SequenceSOCP, box: np.ndarray, x: np.ndarray
           ) -> tuple[np.ndarray, np.ndarray] | None:
    """Split the box where the SOCP solution's relaxation error is largest (in t or d)."""
    best, choice = 0.0, None
    for e, (j, a, h) in enumerate(socp.events):
        tlo, thi, dlo, dhi = box[e]
        t = float(np.clip(x[socp.i_t + e], tlo, thi))
        hp = x[socp.point(e, 1):socp.point(e, 1) + 2]
        d = float(np.clip(np.hypot(*(hp - mission.y[j])), dlo, dhi))
        w = float(x[socp.i_w + e])
        t_cut = _kink_or_cut(float(mission.deadline[j]), t, tlo, thi)
        if h == FREE:
            gap = w - mission.reward_at(j, t) * socp.pfree[e]
            if gap > best and thi - tlo > 1e-9:
                best, choice = gap, (e, 0, t_cut)
            continue
        gap = w - mission.reward_at(j, t) * mission.prob(j, a, h, d)
        if gap <= best:
            continue
        gt, gd = _factor_gaps(mission, (j, a, h), box[e], t, d)
        if gt >= gd and thi - tlo > 1e-9:
            best, choice = gap, (e, 0, t_cut)
        elif dhi - dlo > 1e-9:
            best, choice = gap, (e, 2, _kink_or_cut(float(mission.d_star[j, a, h]), d, dlo, dhi))
    if choice is None:
        return None
    e, col, cut = choice
    left, right = box.copy(), box.copy()
    left[e, col + 1] = cut
    right[e, col] = cut
    return left, right


def _factor_gaps(mission: Mission, event: Event, box_row: np.ndarray, t: float, d: float
                 ) -> tuple[float, float]:
    """Which factor is loose: the envelope gaps, weighted by the other factor's range."""
    j, a, h = event
    tlo, thi, dlo, dhi = box_row
    rl = _hull_r(mission, j, tlo, thi)
    pl = _hull_p(mission, event, dlo, dhi)
    r_env = min(aa + bb * t for aa, bb in rl)
    p_env = min(aa + bb * d for aa, bb in pl)
    gt = (r_env - mission.reward_at(j, t)) * mission.prob(j, a, h, dlo) + (
        mission.reward_at(j, tlo) - mission.reward_at(j, thi)) * 1e-3
    gd = (p_env - mission.prob(j, a, h, d)) * mission.reward_at(j, tlo) + (
        mission.prob(j, a, h, dlo) - mission.prob(j, a, h, dhi)) * 1e-3
    return gt, gd


def _hull_r(mission: Mission, j: int, lo: float, hi: float) -> list[tuple[float, float]]:
    """The hull lines of R_j on [lo, hi] (kink at the deadline)."""
    return hull_lines(lambda s: mission.reward_at(j, s), lo, float(mission.deadline[j]), hi)


def _hull_p(mission: Mission, event: Event, lo: float, hi: float) -> list[tuple[float, float]]:
    """The hull lines of p on [lo, hi] (kink at the pair's d*)."""
    j, a, h = event
    return hull_lines(lambda s: mission.prob(j, a, h, s), lo, float(mission.d_star[j, a, h]), hi)


def _kink_or_cut(kink: float, x: float, lo: float, hi: float) -> float:
    """Split at the kink when it is inside, else at the solution within the middle 80 %."""
    if lo + 1e-6 < kink < hi - 1e-6:
        return kink
    return float(np.clip(x, lo + 0.1 * (hi - lo), hi - 0.1 * (hi - lo)))


def _dmax(mission: Mission, events: Sequence[Event], eta: float) -> np.ndarray:
    """Helper-distance cap D*_j + eta per event."""
    return np.array([0.0 if h == FREE else dstar_of(mission, j) + eta for j, _, h in events])
