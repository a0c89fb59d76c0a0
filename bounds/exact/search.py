"""Branch and bound over event sequences: the maximum expected reward of the simulator's model.

(docs/bounds.md, *The exact search*, 4, 7 and 8.) Each node is a sequence of events (target,
lead, helper or FREE); its children append one more event (every unvisited target, every ordered
pair of distinct vehicles and every lead with a FREE helper; for M > 2 only sequences in
lexicographic normal form, one per set of per-vehicle orders). A node is pruned when its cheap
bound is at most the pruning level. A node whose future can add almost nothing, or that has no
child, is a *leaf*: the sequence is solved in (R) by `bounds.exact.leaf.solve_sequence`, which
gives an upper bound and a plan.

``upper`` is the largest bound of anything pruned, solved or left open, plus the far slack, so
it bounds every controller's expected reward whatever the status. Work is limited by nodes (and
SOCPs per leaf); the wall-clock limit is opt-in.
"""

from __future__ import annotations

import heapq
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from bounds.exact.cheap import Event, advance, root_balls
from bounds.exact.kernels import nodes as kn
from bounds.exact.kernels.future import w_lookup
from bounds.exact.kernels.nodes import Balls
from bounds.exact.kernels.scalars import EXCESS_MAX, FREE, NEG
from bounds.exact.leaf import LeafContext, LeafLimits, LeafResult, solve_sequence
from bounds.exact.mission import Mission
from bounds.exact.socp import Plan
from bounds.exact.tables import Tables, build_tables
from bounds.options import ExactOptions


@dataclass
class SearchStats:
    """Work counters of one search.

    Attributes
    ----------
    nodes : int
        Nodes expanded.
    children : int
        Children bounded.
    leaves : int
        Leaves solved by SOCP.
    socps : int
        SOCPs solved.
    pruned : int
        Children or nodes pruned by their cheap bound.
    tables_s : float
        Wall time to build the tables.
    """

    nodes: int = 0
    children: int = 0
    leaves: int = 0
    socps: int = 0
    pruned: int = 0
    tables_s: float = 0.0


@dataclass(frozen=True)
class SearchResult:
    """What `solve` returns.

    Attributes
    ----------
    upper : float
        Proven upper bound on the expected reward of every controller.
    lower : float
        Value in (R) of the best plan found (its simulated value is checked separately).
    gap : float
        upper / lower - 1.
    plan : Plan or None
        The best plan.
    outcome : str
        ``"optimal"`` (gap <= the target), ``"node_limit"``, ``"time_limit"`` or
        ``"gap_not_closed"`` (the search finished just above the target gap).
    stats : SearchStats
        Counters.
    wall_s : float
        Wall time, seconds.
    info : dict
        The far slack and the pruning margin.
    """

    upper: float
    lower: float
    gap: float
    plan: Plan | None
    outcome: str
    stats: SearchStats
    wall_s: float
    info: dict[str, Any] = field(default_factory=dict)


@dataclass
class _Node:
    events: tuple[Event, ...]
    st: Balls
    V: np.ndarray
    mask: int
    floors: tuple[float, ...]
    tfar: float
    bound: float
    paired: tuple[int, float, float] | None = None  # (target, t0, tfar) of the last paired event


class _Open:
    """The open nodes: a stack (depth first) or a max-heap on the bound (best first)."""

    def __init__(self, strategy: str) -> None:
        self.best = strategy == "best"
        self.items: list[Any] = []
        self.count = 0

    def to_best(self) -> None:
        """Switch from depth first to best first (the open nodes are re-heaped)."""
        if self.best:
            return
        nodes = self.items
        self.best, self.items = True, []
        for node in nodes:
            self.push(node)

    def push(self, node: _Node) -> None:
        """Add a node."""
        if self.best:
            self.count += 1
            heapq.heappush(self.items, (-node.bound, self.count, node))
        else:
            self.items.append(node)

    def pop(self) -> _Node:
        """The next node."""
        node: _Node = heapq.heappop(self.items)[2] if self.best else self.items.pop()
        return node

    def max_bound(self) -> float:
        """The largest bound of an open node (-inf if none)."""
        if not self.items:
            return -math.inf
        if self.best:
            return float(-self.items[0][0])
        return max(nd.bound for nd in self.items)

    def __len__(self) -> int:
        return len(self.items)


def is_normal(events: tuple[Event, ...], new: Event) -> bool:
    """Lexicographic normal-form test for appending ``new`` (events sharing no vehicle commute).

    Parameters
    ----------
    events : tuple
        The node's sequence (in normal form).
    new : tuple of int
        The event to append.

    Returns
    -------
    bool
        Whether the extended sequence is in normal form.
    """
    va = {new[1], new[2]} - {FREE}
    for e in reversed(events):
        if e[1] in va or e[2] in va:
            return True
        if e > new:
            return False
    return True


class _Bounder:
    """Node bounds: two vehicles (Delta DP + W), three (chain, and direct) or more (direct)."""

    def __init__(self, mission: Mission, tables: Tables) -> None:
        self.t = tables
        self.m = mission.num_vehicles
        self.full = (1 << mission.num_targets) - 1
        self.none = np.full(len(tables.dgrid), NEG)

    def _bound(self, node: _Node, V: np.ndarray) -> float:
        t = self.t
        rest = self.full & ~node.mask
        if self.m == 2:
            if node.paired is not None:
                j, t0, tf = node.paired
                return float(kn.node_bound_m2(V, t0, tf, j, rest, t))
            return float(kn.node_bound_split(V, node.st, rest, t))
        b = float(kn.node_bound_multi(V, node.st, rest, t))
        if self.m == 3 and t.W.shape[0] > 1:
            b = min(b, float(kn.node_bound_chain(V, node.st, rest, t)))
        return b

    def bound(self, node: _Node) -> float:
        """The node's bound (every plan whose classified sequence extends it)."""
        return self._bound(node, node.V)

    def future_max(self, node: _Node) -> float:
        """A bound on what the future can add, whatever the prefix's credits."""
        rest = self.full & ~node.mask
        if self.m == 2:
            if rest == 0:
                return 0.0
            if node.paired is not None:
                j, _, tf = node.paired
                return float(w_lookup(self.t, rest, j, tf - EXCESS_MAX))
        V = np.full_like(node.V, NEG)
        V[-1] = 0.0  # the largest credit: the earliest start
        return self._bound(node, V)

    def child(self, node: _Node, event: Event) -> _Node:
        """The node extended by ``event``, bounded."""
        j, a, h = event
        t0, tf = kn.event_times(node.st, j, a, h, self.t)
        V, spare = np.empty_like(node.V), np.empty_like(node.V)
        kn.delta_step(node.V, self.none, t0, tf, j, h == FREE, self.t, len(self.t.credit) + 1,
                      V, spare)
        kid = _Node(events=(*node.events, event), st=advance(node.st, event, t0, tf), V=V,
                    mask=node.mask | (1 << j), floors=(*node.floors, tf), tfar=tf, bound=0.0,
                    paired=node.paired if h == FREE else (j, t0, tf))
        kid.bound = self.bound(kid)
        return kid


def root_node(mission: Mission, tables: Tables) -> _Node:
    """The empty sequence.

    Parameters
    ----------
    mission : Mission
        The mission.
    tables : Tables
        Its tables.

    Returns
    -------
    _Node
        The root (bound +inf: it is never pruned).
    """
    V = np.full(len(tables.dgrid), NEG)
    V[0] = 0.0
    return _Node(events=(), st=root_balls(mission), V=V, mask=0, floors=(), tfar=0.0,
                 bound=math.inf)


class _Search:
    """One branch and bound (`solve`): its state and its steps."""

    def __init__(self, mission: Mission, tables: Tables, opts: ExactOptions,
                 incumbent: Plan | None) -> None:
        self.mission, self.tables, self.opts = mission, tables, opts
        self.stats = SearchStats()
        self.bounder = _Bounder(mission, tables)
        self.slack = mission.far_slack()  # helpers beyond d_far (leaves box FREE helpers below)
        self.ctx = LeafContext(mission, tables)
        self.best = incumbent
        self.lower = incumbent.value if incumbent is not None else 0.0
        # The prune margin leaves room for the slack and the leaves' tolerance in the final gap.
        self.prune_rel = max(opts.gap - opts.leaf_tol, 0.0) * 0.98
        self.upper_seen = -math.inf  # largest bound of anything pruned or solved
        m = mission.num_vehicles
        self.pairs = [(a, h) for a in range(m) for h in [*range(m), FREE] if a != h]
        self.full = (1 << mission.num_targets) - 1

    def threshold(self) -> float:
        """Nodes bounded at or below this cannot improve the incumbent by more than the gap."""
        return self.lower * (1.0 + self.prune_rel) - self.slack

    def solve_leaf(self, node: _Node, extra: float) -> None:
        """Solve a node's sequence in (R); ``extra`` bounds what its future may add."""
        limits = LeafLimits(self.threshold() - extra, self.opts.leaf_tol, self.opts.leaf_boxes)
        res: LeafResult = solve_sequence(self.mission, node.events, limits,
                                         np.array(node.floors), self.ctx)
        self.stats.leaves += 1
        self.stats.socps += res.socps
        self.upper_seen = max(self.upper_seen, res.upper + extra)
        if res.plan is not None and res.plan.value > self.lower:
            self.best, self.lower = res.plan, res.plan.value

    def prune(self, bound: float) -> bool:
        """Whether a bound is pruned (it then counts towards ``upper``)."""
        if bound > self.threshold():
            return False
        self.stats.pruned += 1
        self.upper_seen = max(self.upper_seen, bound)
        return True

    def expand(self, node: _Node) -> list[_Node] | None:
        """The node's children worth keeping, or None when it was solved as a leaf."""
        if node.events:
            fut = self.bounder.future_max(node)
            if fut <= self.opts.close_tail * max(self.lower, 1.0) or node.mask == self.full:
                self.solve_leaf(node, fut)
                return None
        kids = []
        feasible_child = False
        multi = self.mission.num_vehicles > 2
        for j in range(self.mission.num_targets):
            if node.mask >> j & 1:
                continue
            for a, h in self.pairs:
                if multi and not is_normal(node.events, (j, a, h)):
                    continue
                kid = self.bounder.child(node, (j, a, h))
                self.stats.children += 1
                if kid.tfar > self.mission.mission_time:
                    continue
                feasible_child = True
                if not self.prune(kid.bound):
                    kids.append(kid)
        if not feasible_child and node.events:
            # No event can be appended before T: the node's own plan is covered by no child.
            self.solve_leaf(node, 0.0)
            return None
        # Pushed in this order: the most promising child is popped first (depth first), FREE
        # events (worth <= pfree R) last.
        kids.sort(key=lambda k: (k.events[-1][2] != FREE, k.bound))
        return kids

    def run(self, started: float) -> str:
        """The search loop; its outcome (``optimal`` unless a limit stopped it)."""
        opts = self.opts
        open_nodes = _Open(opts.strategy)
        open_nodes.push(root_node(self.mission, self.tables))
        while open_nodes:
            if opts.strategy == "hybrid" and self.stats.nodes >= opts.node_limit // 2:
                open_nodes.to_best()
            node = open_nodes.pop()
            if self.prune(node.bound):
                continue
            stop = None
            if self.stats.nodes >= opts.node_limit:
                stop = "node_limit"
            elif (opts.time_limit is not None and self.stats.nodes > 0
                  and time.perf_counter() - started > opts.time_limit):
                # The root is always expanded: its children's bounds make U finite.
                stop = "time_limit"
            if stop is not None:
                self.upper_seen = max(self.upper_seen, node.bound, open_nodes.max_bound())
                return stop
            self.stats.nodes += 1
            for kid in self.expand(node) or ():
                open_nodes.push(kid)
        return "optimal"


def solve(mission: Mission, options: ExactOptions | None = None, incumbent: Plan | None = None,
          tables: Tables | None = None) -> SearchResult:
    """Branch and bound to a proven relative gap (module docstring).

    Parameters
    ----------
    mission : Mission
        The mission.
    options : ExactOptions, optional
        Gap, node limit, leaf budget, search order, opt-in time limit.
    incumbent : Plan, optional
        A known plan of (R) (e.g. the team formulation's, `bounds.exact.warm`).
    tables : Tables, optional
        Precomputed tables.

    Returns
    -------
    SearchResult
        Bounds, plan, stats.
    """
    opts = options or ExactOptions()
    started = time.perf_counter()
    stats_tables = 0.0
    if tables is None:
        tables = build_tables(mission)
        stats_tables = time.perf_counter() - started
    search = _Search(mission, tables, opts, incumbent)
    search.stats.tables_s = stats_tables
    outcome = search.run(started)
    upper = max(search.upper_seen, search.lower) + search.slack
    gap = upper / search.lower - 1.0 if search.lower > 0 else math.inf
    if outcome == "optimal" and gap > opts.gap:
        outcome = "gap_not_closed"
    return SearchResult(upper=upper, lower=search.lower, gap=gap, plan=search.best,
                        outcome=outcome, stats=search.stats,
                        wall_s=time.perf_counter() - started,
                        info={"far_slack": search.slack, "prune_rel": search.prune_rel})
