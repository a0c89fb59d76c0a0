"""Large-neighbourhood search over whole-mission plans (ruin and recreate, annealed).

Each iteration ruins the current plan (removes some captures: random ones, a spatial cluster,
strings of consecutive appointments of nearby vehicles, or a cluster in space and time),
recreates it by best insertion of every unplanned target
(`policies.offline.kernels.insertion.recreate`: each insertion chooses lead, helper(s) and
their positions among all vehicles, or within a fixed team), and accepts the result by
simulated annealing on the plan value. New best plans are polished by first-improvement passes
(`policies.offline.kernels.passes`: role exchange, adjacent swaps, relocation within a sequence,
giving an appointment to another vehicle). The search is bounded by its iteration count (work),
draws all randomness from one explicit ``numpy.random.Generator``, and reads no clock that
affects its result: the same inputs give the same plan.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field

import numpy as np

from policies.offline.kernels import InsertionConfig, Work
from policies.offline.kernels import insertion as KI
from policies.offline.kernels import passes as KP
from policies.offline.kernels.edits import remove_capture
from policies.offline.kernels.timing import evaluate as k_evaluate
from policies.offline.plan import Plan, Schedule, evaluate, new_schedule
from policies.offline.problem import OfflineProblem

#: Rounds of polishing passes at most (each must gain to go on).
POLISH_ROUNDS = 20
#: Screening widths, exact evaluations per insertion and skip probability.
DEFAULT_INSERTION = InsertionConfig(k_lead=16, k_help=16, n_exact=8, blink=0.02)


@dataclass(frozen=True)
class SearchConfig:
    """Work bounds and settings of `search`.

    Attributes
    ----------
    iterations : int
        Ruin-and-recreate iterations per chain (the work bound).
    chains : int
        Annealing chains, each from the best start; the best plan over all is returned.
    ruin_min : int
        Fewest captures removed per iteration.
    ruin_max : int
        Most captures removed per iteration (uniform in between, capped at the planned count).
    insertion : InsertionConfig
        Screening widths, exact evaluations per insertion and the skip probability.
    t_start : float
        Starting annealing temperature, as a fraction of the mean R_max of a target.
    t_end : float
        Final temperature, the same way (geometric in between).
    polish_window : int
        Relocation window of the polishing passes.
    polish_full : bool
        Polish new best plans with every pass; False: only role exchange and adjacent swaps
        (cheaper on large missions). The start and the final plan always get every pass.
    near : int
        Nearest targets used by the exchange pass and the spatial ruins.
    """

    iterations: int = 1500
    chains: int = 2
    ruin_min: int = 1
    ruin_max: int = 25
    insertion: InsertionConfig = DEFAULT_INSERTION
    t_start: float = 0.02
    t_end: float = 0.0005
    polish_window: int = 3
    polish_full: bool = True
    near: int = 6


@dataclass
class SearchResult:
    """What `search` returns.

    Attributes
    ----------
    plan : Plan
        The best plan.
    schedule : Schedule
        Its evaluation.
    start_value : float
        Value of the best start (after clean-up and greedy completion).
    evaluations : int
        Plan evaluations made (the work).
    seconds : float
        Wall time (reported only; it never limits the search).
    history : list of (int, float)
        (iteration, best value) at every improvement of the best.
    """

    plan: Plan
    schedule: Schedule
    start_value: float
    evaluations: int
    seconds: float
    history: list[tuple[int, float]] = field(default_factory=list)

    @property
    def value(self) -> float:
        """The best plan's value."""
        return self.schedule.value


def _nearest(y: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Pairwise target distances (inf on the diagonal) and each target's k nearest."""
    d = np.hypot(*(y[:, None, :] - y[None, :, :]).transpose(2, 0, 1))
    np.fill_diagonal(d, np.inf)
    if y.shape[0] <= 1:
        return d, np.zeros((y.shape[0], 0), dtype=np.int64)
    k = min(k, y.shape[0] - 1)
    return d, np.ascontiguousarray(np.argsort(d, axis=1, kind="stable")[:, :k], dtype=np.int64)


class _Engine:
    """The problem, the settings, the randomness and the kernels' calling conventions."""

    def __init__(self, problem: OfflineProblem, cfg: SearchConfig,
                 rng: np.random.Generator) -> None:
        self.P = problem
        self.cfg = cfg
        self.rng = rng
        self.work = Work.seeded(int(rng.integers(1, 2**63 - 1)))
        self.dist, self.near = _nearest(problem.y, cfg.near)
        finite = self.dist[np.isfinite(self.dist)]
        self.dmax = max(float(finite.max()), 1e-9) if finite.size else 1.0

    @property
    def evaluations(self) -> int:
        """Plan evaluations so far."""
        return int(self.work.evaluations[0])

    def eval(self, plan: Plan, s: Schedule) -> float:
        """Evaluate ``plan`` into ``s``; its value."""
        self.work.evaluations[0] += 1
        return float(k_evaluate(self.P, plan, s))

    def recreate(self, plan: Plan, s: Schedule, order: np.ndarray) -> float:
        """Insert the targets of ``order`` where that gains; the value (in ``s``)."""
        order = np.ascontiguousarray(order, dtype=np.int64)
        s.total[0] = KI.recreate(self.P, plan, s, order, self.cfg.insertion, self.work)
        return s.value

    def cleanup(self, plan: Plan, s: Schedule) -> float:
        """Drop captures worth nothing unless that loses; the value (in ``s``)."""
        s.total[0] = KI.cleanup(self.P, plan, s, self.work)
        return s.value

    def polish(self, plan: Plan, s: Schedule, full: bool = True) -> float:
        """Local passes, clean-up and greedy completion until a round gains nothing.

        ``full`` False: only the cheap passes (role exchange, adjacent swaps).
        """
        P, w = self.P, self.work
        v = self.eval(plan, s)
        for _ in range(POLISH_ROUNDS):
            before = v
            v = float(KP.role_pass(P, plan, s, v, w))
            v = float(KP.swap_pass(P, plan, s, v, w))
            if full:
                v = float(KP.relocate_pass(P, plan, s, v, self.cfg.polish_window, w))
                v = float(KP.exchange_pass(P, plan, s, v, self.near, w))
            v = float(KI.cleanup(P, plan, s, w))
            v = self.recreate(plan, s, self.insertion_order(plan, None))
            if not v > before + 1e-9 * (1.0 + abs(before)):
                break
        s.total[0] = v
        return v

    def ruin(self, plan: Plan, s: Schedule) -> int:
        """Remove some captures (module docstring); the seed target (-1: nothing planned)."""
        planned = plan.planned()
        if planned.size == 0:
            return -1
        c, rng = self.cfg, self.rng
        k = int(rng.integers(c.ruin_min, c.ruin_max + 1))
        k = max(1, min(k, planned.size))
        seed = int(planned[rng.integers(planned.size)])
        mode = int(rng.integers(4))
        if mode == 0:  # random
            chosen = rng.choice(planned, size=k, replace=False)
        elif mode == 1:  # spatial cluster around the seed
            chosen = planned[np.argsort(self.dist[seed, planned], kind="stable")[: k - 1]]
            chosen = np.append(chosen, seed)
        elif mode == 2:  # strings of consecutive appointments of the seed's nearby vehicles
            chosen = self._strings(plan, seed, k)
        else:  # space-time cluster: near the seed and captured near its time
            tt = s.tau[planned]
            span = max(float(np.ptp(tt)), 1e-9)
            score = self.dist[seed, planned] / self.dmax + np.abs(tt - s.tau[seed]) / span
            score[planned == seed] = -1.0
            chosen = planned[np.argsort(score, kind="stable")[:k]]
        for j in np.unique(chosen):
            remove_capture(plan, int(j))
        return seed

    def _strings(self, plan: Plan, seed: int, k: int) -> np.ndarray:
        """Strings of consecutive appointments of the seed's members and its neighbours'."""
        rng = self.rng
        out: list[int] = []
        vehicles = [int(i) for i in plan.mem[seed, : plan.nmem[seed]]]
        for j in self.near[seed]:
            vehicles += [int(i) for i in plan.mem[j, : plan.nmem[j]]]
        seen: set[int] = set()
        for i in vehicles:
            if i in seen or len(out) >= k:
                continue
            seen.add(i)
            row = plan.seq[i, : plan.slen[i]]
            if row.size == 0:
                continue
            pos = np.flatnonzero(row == seed)
            centre = int(pos[0]) if pos.size else int(rng.integers(row.size))
            length = int(rng.integers(1, max(2, min(k - len(out), row.size) + 1)))
            lo = max(0, min(centre - int(rng.integers(length)), row.size - length))
            out += [int(j) for j in row[lo: lo + length]]
        return np.array(out[: max(k, 1)] if out else [seed], dtype=np.int64)

    def insertion_order(self, plan: Plan, seed: int | None) -> np.ndarray:
        """Unplanned targets in one of several orders (random, reward, deadline, distance).

        ``seed`` None: by reward (the deterministic order of starts and polishing).
        """
        free = np.flatnonzero(plan.nmem == 0)
        if free.size == 0:
            return free
        P, rng = self.P, self.rng
        mode = int(rng.integers(4)) if seed is not None else 1
        if mode == 0:
            return rng.permutation(free)
        if mode == 1:
            return free[np.argsort(-P.rmax[free], kind="stable")]
        if mode == 2:
            return free[np.argsort(P.deadline[free] + P.appear[free], kind="stable")]
        if seed is None or seed < 0:
            return rng.permutation(free)
        return free[np.argsort(self.dist[seed, free], kind="stable")]


def _best_start(eng: _Engine, starts: Sequence[Plan]) -> tuple[Plan, Schedule]:
    """The best of ``starts`` and the empty plan, each cleaned up and completed greedily."""
    P = eng.P
    candidates: list[tuple[float, int, Plan, Schedule]] = []
    for p in [*starts, Plan.empty(P.vehicles, P.targets, P.width)]:
        q = p.copy().widened(P.width)
        s = new_schedule(q)
        if not math.isfinite(eng.eval(q, s)):
            continue  # a deadlocked start
        eng.cleanup(q, s)
        eng.recreate(q, s, eng.insertion_order(q, None))
        candidates.append((s.value, len(candidates), q, s))
    candidates.sort(key=lambda c: (-c[0], c[1]))
    return candidates[0][2], candidates[0][3]


def search(problem: OfflineProblem, starts: Sequence[Plan], cfg: SearchConfig,
           rng: np.random.Generator) -> SearchResult:
    """Search the whole mission's plan from the best of ``starts`` (module docstring).

    Parameters
    ----------
    problem : OfflineProblem
        The mission.
    starts : sequence of Plan
        Warm starts (the empty plan is always added: a greedy construction).
    cfg : SearchConfig
        Work bounds and settings.
    rng : numpy.random.Generator
        All of the search's randomness.

    Returns
    -------
    SearchResult
        The best plan found and its schedule.
    """
    t0 = time.perf_counter()
    eng = _Engine(problem, cfg, rng)
    start, start_s = _best_start(eng, starts)
    start_value = start_s.value
    eng.polish(start, start_s)
    best, best_s = start.copy(), start_s.copy()
    history = [(0, best_s.value)]
    for chain in range(max(cfg.chains, 1)):
        offset = chain * cfg.iterations
        for it, plan, sched in _chain(eng, start.copy(), start_s.copy(), best_s.value):
            best.assign(plan)
            best_s = sched.copy()
            history.append((offset + it, best_s.value))
    eng.polish(best, best_s)
    eng.cleanup(best, best_s)
    final = evaluate(problem, best)
    return SearchResult(plan=best, schedule=final, start_value=start_value,
                        evaluations=eng.evaluations, seconds=time.perf_counter() - t0,
                        history=history)


def _chain(eng: _Engine, cur: Plan, cur_s: Schedule, record: float
           ) -> Iterator[tuple[int, Plan, Schedule]]:
    """One annealed ruin-and-recreate chain; yields (iteration, plan, schedule) at records."""
    cfg, rng, problem = eng.cfg, eng.rng, eng.P
    scale = float(np.mean(problem.rmax)) if problem.targets else 1.0
    cand = cur.copy()
    cand_s = new_schedule(cand)
    for it in range(cfg.iterations):
        frac = it / max(cfg.iterations - 1, 1)
        temp = scale * cfg.t_start * (cfg.t_end / cfg.t_start) ** frac
        cand.assign(cur)
        seed = eng.ruin(cand, cur_s)
        v = eng.recreate(cand, cand_s, eng.insertion_order(cand, seed))
        if v > record + 1e-9 * (1.0 + abs(record)):
            v = eng.polish(cand, cand_s, full=cfg.polish_full)
        delta = v - cur_s.value
        if delta >= 0.0 or rng.random() < math.exp(delta / max(temp, 1e-12)):
            cur.assign(cand)
            cur_s = cand_s.copy()
        if v > record + 1e-9 * (1.0 + abs(record)):
            record = v
            yield it + 1, cand, cand_s
