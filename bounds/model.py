"""The exhaustive-search step model of Section III-B: its data, one visit, and a sequence's replay.

The model (the paper's, for 2 vehicles; generalised to M >= 2 as documented here)
----------------------------------------------------------------------------------
Start at ``t0`` (0 for a scenario) with every vehicle at its initial position. A *sequence* lists
every target of the model once, each with an ordered pair (lead ``a``, helper ``b``), ``a != b``.
For each visit in turn, from the positions and time the previous visit left:

- the lead flies straight to ``y_j`` at full speed and arrives at ``tau = t + d_a / V_a``;
- the helper flies straight towards ``y_j`` at full speed over the same time, stopping on
  ``y_j`` if it gets there first; its distance at ``tau`` is ``h = max(d_b - V_b (tau - t), 0)``;
- the visit collects ``R_j(tau) * p_step(h)`` with ``p_step(h) = p_max`` if ``h < d*`` else
  ``p_min`` (`crh_opt.capture.step_probability`), where ``d*, p_max, p_min`` are the resolved
  parameters of target ``j`` and the pair ``(a, b)`` (`crh_opt.scenario.Scenario.capture_table`);
- the next visit starts at ``tau`` from the lead at ``y_j`` and the helper where it stopped.

With M = 2 the helper is the other vehicle, so a sequence is an order plus a lead per target:
exactly the paper's search. With M > 2 the lead and the helper are both chosen per visit (M (M - 1)
ordered pairs) and the vehicles outside the pair *hold their position* during that visit: visits
stay one at a time, in the order of the sequence. This keeps the paper's structure (one timeline,
one rendezvous at a time) and makes every bound of this package a statement about the same model;
it is a restricted strategy class, so (like the paper's) its optimum is an *approximate* upper
bound on what a controller can collect, not a bound over all strategies.

What the model leaves out
-------------------------
- Targets that appear after ``t0`` (``appears_at > t0``) are not in the model: the paper's search
  is over the targets present at the start. They are listed in `StepModel.excluded_targets`, and
  every result says so.
- Vehicle failures after ``t0`` are ignored (the model assumes the vehicles alive at ``t0`` keep
  flying); a vehicle already failed at ``t0`` is left out. Results note both.
- The capture is timed at the lead's arrival at ``y_j`` (the paper's (8)-(9)), not on entering the
  disk of radius ``s_j``.
- ``mission_time`` does not cut the sequence: as in the paper, every target is visited.

Teams of b (targets needing ``b_j > 2`` vehicles)
------------------------------------------------
A target with team size ``b_j`` (`crh_opt.scenario.Scenario.team_sizes`) is visited by a lead
``a`` and a set ``H`` of ``b_j - 1`` helpers, chosen freely by the sequence (the simulator takes
the ``b_j - 1`` alive vehicles nearest by travel time: one of the model's choices, so the model
is a superset of it). The lead flies to ``y_j`` as above; *every* helper flies towards ``y_j``
over the same time, stopping on it; the others hold. With ``f`` the helper farthest from ``y_j``
at ``tau`` (the first of equals in the order given), the visit collects
``R_j(tau) * p_step(h_f)`` with the parameters of the pair ``(a, f)``: ``p_max`` only if every
helper is within ``d*`` of the pair that sets p (as the simulator takes p from the farthest
helper). A target with ``b_j > M`` is visited by its lead alone and collects
``R_j(tau) * single_p_min_j``, the simulator's p with fewer than ``b_j`` vehicles. With every
``b_j = 2`` this is the pair model above, bit for bit. During a visit at most ``c`` vehicles move,
``c = max(2, max{b_j : b_j <= M})``; `StepModel.pair_speed` is then the sum of the ``c`` largest
speeds, which is what keeps the relaxations' travel arguments valid (`bounds.relaxation`). The
exhaustive search enumerates pairs only, so it refuses such models (status ``unsupported``);
the relaxations (``assignment``, ``lp``) bound them.

Mission features and what each method reports
---------------------------------------------
- *Moving targets* (``motion``) are not modelled: the model visits fixed points, and no argument
  above covers a point that moves. A model of the scenario with a moving target is marked
  `StepModel.unsupported` and every method returns ``bound = None`` with status
  ``unsupported: moving targets ...``. (A caller that poses the targets at fixed points, as the
  assignment policy does with ``target_positions``, gets an ordinary model.)
- *Vanishing targets* (``disappears_at``) are relaxed: the model counts a visit after the
  disappearance as if the target were still there. That only adds value to a sequence, so every
  bound of the relaxed model bounds the model with disappearances; the status says
  ``ignores disappearances ...`` (`StepModel.relaxed`).
- *Joining vehicles* (``appears_at > t0``) are in the model from ``t0`` at their joining point.
  A sequence that uses a vehicle only after it joins is one of the model's sequences (the others
  hold), so the optimum can only grow: the bound stays valid, and the status says
  ``counts joining vehicles from t = t0 ...``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any, NamedTuple

import numpy as np

from crh_opt.capture import step_probability
from crh_opt.errors import ScenarioError
from crh_opt.reward import reward
from crh_opt.scenario import Scenario


class KernelArrays(NamedTuple):
    """The step model as the compiled kernels (`bounds.kernels`) take it: one typed tuple.

    numba types a NamedTuple as a heterogeneous tuple, so every kernel takes this one argument
    instead of a dozen arrays in a fixed order.

    Attributes
    ----------
    positions : numpy.ndarray
        Vehicle positions at ``start_time``, float64 (M, 2).
    speeds : numpy.ndarray
        Vehicle speeds, float64 (M,).
    start_time : float
        t0.
    targets : numpy.ndarray
        Target points, float64 (N, 2).
    r_max, deadline, alpha, beta : numpy.ndarray
        Reward parameters of (2), float64 (N,) each.
    d_star, p_max, p_min : numpy.ndarray
        Capture parameters per (target, lead, helper), float64 (N, M, M).
    pairs : numpy.ndarray
        Ordered (lead, helper) pairs, int64 (P, 2).
    target_distances : numpy.ndarray
        ``|y_j - y_j'|``, float64 (N, N) (`StepModel.target_distances`).
    pair_speed : float
        W, the sum of the two largest speeds.
    """

    positions: np.ndarray
    speeds: np.ndarray
    start_time: float
    targets: np.ndarray
    r_max: np.ndarray
    deadline: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    d_star: np.ndarray
    p_max: np.ndarray
    p_min: np.ndarray
    pairs: np.ndarray
    target_distances: np.ndarray
    pair_speed: float

    def restricted(self, positions: np.ndarray, time: float, targets: np.ndarray
                   ) -> KernelArrays:
        """The same model started from another state, over a subset of its targets.

        Parameters
        ----------
        positions : numpy.ndarray
            Vehicle positions at ``time``, (M, 2).
        time : float
            The new start time.
        targets : numpy.ndarray
            Indices of the targets kept, in the order wanted.

        Returns
        -------
        KernelArrays
            Arrays of the restricted model (pairs and speeds unchanged).
        """
        k = np.asarray(targets, dtype=np.int64)
        f = np.ascontiguousarray
        return self._replace(
            positions=f(positions, dtype=np.float64), start_time=float(time),
            targets=f(self.targets[k]), r_max=f(self.r_max[k]), deadline=f(self.deadline[k]),
            alpha=f(self.alpha[k]), beta=f(self.beta[k]), d_star=f(self.d_star[k]),
            p_max=f(self.p_max[k]), p_min=f(self.p_min[k]),
            target_distances=f(self.target_distances[np.ix_(k, k)]))


@dataclass(frozen=True)
class Visit:
    """One visit of a sequence, as the step model scores it.

    Attributes
    ----------
    target : int
        Index of the target in the model.
    lead : int
        Index of the lead vehicle in the model.
    helper : int
        Index of the helper vehicle in the model.
    time : float
        Capture instant tau (the lead's arrival at the target point).
    helper_distance : float
        The helper's distance from the target at tau.
    probability : float
        p_step(helper_distance) with the target's and pair's parameters.
    reward_at_time : float
        R_j(tau), equation (2).
    reward : float
        What the visit collects: ``reward_at_time * probability``.
    helpers : tuple of int
        Every helper of a team visit (``b_j > 2``; ``helper`` is the farthest of them, whose
        distance sets p); empty for a pair visit and for a lone lead (``b_j > M``, ``helper``
        -1 and ``helper_distance`` inf).
    """

    target: int
    lead: int
    helper: int
    time: float
    helper_distance: float
    probability: float
    reward_at_time: float
    reward: float
    helpers: tuple[int, ...] = ()

    def to_dict(self, model: StepModel) -> dict[str, Any]:
        """JSON-ready dict naming targets and vehicles by their scenario ids.

        Parameters
        ----------
        model : StepModel
            The model the indices refer to.

        Returns
        -------
        dict
            ``target``, ``lead``, ``helper``, ``time``, ``helper_distance``, ``probability``,
            ``reward_at_time``, ``reward``.
        """
        return {
            "target": model.target_ids[self.target],
            "lead": model.vehicle_ids[self.lead],
            "helper": model.vehicle_ids[self.helper] if self.helper >= 0 else None,
            "time": self.time,
            "helper_distance": self.helper_distance,
            "probability": self.probability,
            "reward_at_time": self.reward_at_time,
            "reward": self.reward,
        }


@dataclass(frozen=True, eq=False)
class StepModel:
    """Data of the step model (module docstring): N targets, M >= 2 vehicles, start time.

    Attributes
    ----------
    start_time : float
        t0, the instant the sequence starts.
    vehicle_positions : numpy.ndarray
        Vehicle positions at t0, shape (M, 2).
    speeds : numpy.ndarray
        Vehicle speeds, shape (M,).
    target_positions : numpy.ndarray
        Target points y_j, shape (N, 2).
    r_max, deadline, alpha, beta : numpy.ndarray
        Reward parameters of (2), shape (N,) each.
    d_star, p_max, p_min : numpy.ndarray
        Resolved capture parameters, shape (N, M, M): entry ``[j, a, b]`` for the pair (a, b).
    vehicle_ids : tuple of str
        Scenario ids of the model's vehicles.
    target_ids : tuple of str
        Scenario ids of the model's targets.
    excluded_targets : tuple of str
        Scenario targets left out because they appear after t0.
    notes : tuple of str
        What else the model ignores for this scenario (vehicle failures), one sentence each.
    team_sizes : numpy.ndarray or None
        b_j per target, int (N,); None means 2 for every target (the pair model).
    single_p_min : numpy.ndarray or None
        p of a visit by a lone lead (``b_j > M``), (N,); needed only with ``team_sizes``.
    relaxed : tuple of str
        Mission features the model relaxes (bounds stay valid, looser), each a short phrase the
        result statuses carry (module docstring).
    unsupported : tuple of str
        Mission features the model cannot represent: every bound method refuses such a model
        (status ``unsupported``).
    """

    start_time: float
    vehicle_positions: np.ndarray
    speeds: np.ndarray
    target_positions: np.ndarray
    r_max: np.ndarray
    deadline: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    d_star: np.ndarray
    p_max: np.ndarray
    p_min: np.ndarray
    vehicle_ids: tuple[str, ...]
    target_ids: tuple[str, ...]
    excluded_targets: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()
    team_sizes: np.ndarray | None = None
    single_p_min: np.ndarray | None = None
    relaxed: tuple[str, ...] = ()
    unsupported: tuple[str, ...] = ()

    def team_size(self, target: int) -> int:
        """b_j of one target (2 in the pair model).

        Parameters
        ----------
        target : int
            Target index j.

        Returns
        -------
        int
            Vehicles its capture needs.
        """
        return 2 if self.team_sizes is None else int(self.team_sizes[target])

    @property
    def needs_teams(self) -> bool:
        """Whether some target needs more than two vehicles (the model is not the pair model)."""
        return self.team_sizes is not None and bool(np.any(self.team_sizes > 2))

    @cached_property
    def movers(self) -> int:
        """c: the most vehicles that move during one visit (2 in the pair model)."""
        if self.team_sizes is None:
            return 2
        served = [int(b) for b in self.team_sizes if b <= self.num_vehicles]
        return max([2, *served])

    @property
    def num_targets(self) -> int:
        """N, the number of targets in the model."""
        return int(self.target_positions.shape[0])

    @property
    def num_vehicles(self) -> int:
        """M, the number of vehicles in the model."""
        return int(self.vehicle_positions.shape[0])

    @cached_property
    def pairs(self) -> np.ndarray:
        """Every ordered (lead, helper) pair with lead != helper, lexicographic, shape (P, 2)."""
        m = self.num_vehicles
        return np.array([(a, b) for a in range(m) for b in range(m) if a != b],
                        dtype=np.int64).reshape(-1, 2)

    @cached_property
    def pair_speed(self) -> float:
        """W = sum of the two largest speeds (of the `movers` largest with teams of b > 2).

        The most total distance one visit's vehicles cover per unit time (only the lead and the
        helper, or the lead and its helpers, move during a visit).
        """
        top = np.sort(self.speeds)[::-1][:self.movers]
        return float(top.sum())

    @cached_property
    def vehicle_distances(self) -> np.ndarray:
        """``d_ij = |x_i - y_j|``, shape (M, N): the one copy every bound uses."""
        return _distances(self.vehicle_positions, self.target_positions)

    @cached_property
    def target_distances(self) -> np.ndarray:
        """``|y_j - y_j'|``, shape (N, N): the one copy every bound and kernel uses."""
        return _distances(self.target_positions, self.target_positions)

    @cached_property
    def tree_length(self) -> float:
        """Length of the minimum spanning tree of {contracted vehicle starts} + all targets.

        The root (the vehicles' starts contracted into one node) is joined to target j at
        ``r_j = min_i d_ij``; targets are joined at their distances. 0 without targets. Used by
        `bounds.timebound` and `bounds.relaxation`; computed once, with networkx.
        """
        import networkx as nx

        n = self.num_targets
        if n == 0:
            return 0.0
        root = self.vehicle_distances.min(axis=0)
        dtt = self.target_distances
        g = nx.Graph()
        iu, ju = np.triu_indices(n, 1)
        g.add_weighted_edges_from(zip(iu.tolist(), ju.tolist(), dtt[iu, ju].tolist(),
                                      strict=True))
        g.add_weighted_edges_from((-1, j, float(root[j])) for j in range(n))
        tree = nx.minimum_spanning_tree(g, algorithm="prim")
        return float(tree.size(weight="weight"))

    @cached_property
    def earliest_arrival(self) -> np.ndarray:
        """E_j = t0 + min_i |x_i - y_j| / V_i: no visit to j can happen earlier, shape (N,)."""
        d = self.vehicle_distances
        return t_plus(self.start_time, (d / self.speeds[:, None]).min(axis=0))

    @cached_property
    def probability_ceiling(self) -> np.ndarray:
        """Max over pairs of p_max[j, a, b] (a != b), shape (N,) (single p_min for b_j > M)."""
        if self.num_targets == 0:
            return np.zeros(0)
        a, b = self.pairs[:, 0], self.pairs[:, 1]
        out = np.asarray(self.p_max[:, a, b].max(axis=1), dtype=float)
        if self.team_sizes is not None and self.single_p_min is not None:
            lone = self.team_sizes > self.num_vehicles
            out = np.where(lone, self.single_p_min, out)
        return out

    def visit(
        self, positions: np.ndarray, time: float, target: int, lead: int,
        helper: int | Sequence[int],
    ) -> tuple[Visit, np.ndarray]:
        """Score one visit from ``positions`` at ``time`` and return the positions it leaves.

        Parameters
        ----------
        positions : numpy.ndarray
            Vehicle positions at ``time``, shape (M, 2).
        time : float
            The instant the visit starts.
        target : int
            Target index j.
        lead : int
            Lead vehicle a.
        helper : int or sequence of int
            Helper vehicle b (``!= lead``); for a target needing ``b_j > 2`` vehicles, its
            ``b_j - 1`` distinct helpers (none when ``b_j > M``: the lead goes alone).

        Returns
        -------
        tuple
            The `Visit` and the positions at its capture instant, shape (M, 2).
        """
        if self.team_size(target) > 2:
            return self._team_visit(positions, time, target, lead,
                                    tuple(int(h) for h in np.atleast_1d(helper)))
        if not isinstance(helper, (int, np.integer)):
            (helper,) = helper
        if lead == helper:
            raise ValueError("lead and helper must be different vehicles")
        y = self.target_positions[target]
        pos = np.array(positions, dtype=float)
        d_a = _dist(pos[lead], y)
        d_b = _dist(pos[helper], y)
        flight = d_a / self.speeds[lead]
        tau = time + flight
        travel = self.speeds[helper] * flight
        # The helper stops on the target if it gets there first.
        if d_b > travel:
            h = d_b - travel
            pos[helper] = pos[helper] + (y - pos[helper]) * (travel / d_b)
        else:
            h = 0.0
            pos[helper] = y
        pos[lead] = y
        p = float(step_probability(h, self.d_star[target, lead, helper],
                                   self.p_max[target, lead, helper],
                                   self.p_min[target, lead, helper]))
        r = float(reward(tau, self.r_max[target], self.deadline[target], self.alpha[target],
                         self.beta[target]))
        return Visit(target, lead, helper, tau, h, p, r, r * p), pos

    def _team_visit(self, positions: np.ndarray, time: float, target: int, lead: int,
                    helpers: tuple[int, ...]) -> tuple[Visit, np.ndarray]:
        """A visit of a target needing b_j > 2 vehicles (module docstring, *Teams of b*)."""
        b = self.team_size(target)
        want = b - 1 if b <= self.num_vehicles else 0
        if len(helpers) != want or len(set(helpers)) != want or lead in helpers:
            raise ValueError(f"target {target} needs {want} distinct helpers other than the "
                             f"lead, got {helpers}")
        y = self.target_positions[target]
        pos = np.array(positions, dtype=float)
        flight = _dist(pos[lead], y) / self.speeds[lead]
        tau = time + flight
        far, h_far = -1, -math.inf
        for i in helpers:
            d_i = _dist(pos[i], y)
            travel = self.speeds[i] * flight
            if d_i > travel:
                h = d_i - travel
                pos[i] = pos[i] + (y - pos[i]) * (travel / d_i)
            else:
                h = 0.0
                pos[i] = y
            if h > h_far:  # the first of equals sets p, as in the simulator
                far, h_far = i, h
        pos[lead] = y
        r = float(reward(tau, self.r_max[target], self.deadline[target], self.alpha[target],
                         self.beta[target]))
        if far < 0:
            single = self.single_p_min
            p = 0.0 if single is None else float(single[target])
            return Visit(target, lead, -1, tau, math.inf, p, r, r * p), pos
        p = float(step_probability(h_far, self.d_star[target, lead, far],
                                   self.p_max[target, lead, far],
                                   self.p_min[target, lead, far]))
        return Visit(target, lead, far, tau, h_far, p, r, r * p, helpers), pos

    def replay(self, sequence: Sequence[tuple[int, int, int | Sequence[int]]]) -> list[Visit]:
        """Score a sequence of (target, lead, helper) visits from the start state.

        Parameters
        ----------
        sequence : sequence of (int, int, int or sequence of int)
            The visits, in order. Need not cover every target (a partial sequence). For a
            target needing b_j > 2 vehicles the third entry is the tuple of its helpers.

        Returns
        -------
        list of Visit
            One per visit; their ``reward`` fields sum to the sequence's value.
        """
        pos = np.array(self.vehicle_positions, dtype=float)
        t = self.start_time
        out = []
        for j, a, b in sequence:
            helper = int(b) if isinstance(b, (int, np.integer)) else tuple(int(h) for h in b)
            v, pos = self.visit(pos, t, int(j), int(a), helper)
            t = v.time
            out.append(v)
        return out

    def kernel_arrays(self) -> KernelArrays:
        """The model as contiguous float64/int64 arrays, the one argument of the kernels.

        Returns
        -------
        KernelArrays
            Positions, speeds, start time, targets, reward and capture parameters, pairs,
            target distances and W.

        Raises
        ------
        ValueError
            For a model with teams of b > 2: the kernels score pairs only.
        """
        if self.needs_teams:
            raise ValueError("the compiled kernels score (lead, helper) pairs only; this model "
                             "has targets needing more than 2 vehicles")
        f = np.ascontiguousarray
        return KernelArrays(
            positions=f(self.vehicle_positions, dtype=np.float64),
            speeds=f(self.speeds, dtype=np.float64),
            start_time=float(self.start_time),
            targets=f(self.target_positions, dtype=np.float64).reshape(-1, 2),
            r_max=f(self.r_max, dtype=np.float64), deadline=f(self.deadline, dtype=np.float64),
            alpha=f(self.alpha, dtype=np.float64), beta=f(self.beta, dtype=np.float64),
            d_star=f(self.d_star, dtype=np.float64), p_max=f(self.p_max, dtype=np.float64),
            p_min=f(self.p_min, dtype=np.float64), pairs=f(self.pairs, dtype=np.int64),
            target_distances=f(self.target_distances, dtype=np.float64).reshape(
                self.num_targets, self.num_targets),
            pair_speed=float(self.pair_speed),
        )


def t_plus(t0: float, offsets: np.ndarray) -> np.ndarray:
    """``t0 + offsets`` as float64 (kept as one function so every bound adds times alike).

    Parameters
    ----------
    t0 : float
        Start time.
    offsets : numpy.ndarray
        Durations.

    Returns
    -------
    numpy.ndarray
        Absolute times.
    """
    return float(t0) + np.asarray(offsets, dtype=float)


def _dist(p: np.ndarray, q: np.ndarray) -> float:
    # The same expression as the compiled kernels, so a replay matches them to the last bit
    # (np.hypot rounds differently).
    dx = float(p[0]) - float(q[0])
    dy = float(p[1]) - float(q[1])
    return math.sqrt(dx * dx + dy * dy)


def _distances(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    diff = np.asarray(a, dtype=float)[:, None, :] - np.asarray(b, dtype=float)[None, :, :]
    return np.sqrt(diff[..., 0] * diff[..., 0] + diff[..., 1] * diff[..., 1])


def step_model(scenario: Scenario, time: float = 0.0, positions: Any = None,
               targets: Sequence[int] | np.ndarray | None = None,
               vehicles: Sequence[int] | np.ndarray | None = None,
               target_positions: Any = None) -> StepModel:
    """Build the step model of a scenario (default: the paper's, from t = 0).

    Parameters
    ----------
    scenario : Scenario
        The mission.
    time : float
        Start instant t0 (default 0). Vehicles alive at t0 (``fails_at`` unset or > t0) are the
        model's vehicles; later failures are ignored (noted), and vehicles joining after t0 are
        counted from t0 at their joining point (a relaxation, in the status).
    positions : array_like, optional
        Positions of *all* the scenario's vehicles at t0, shape (M, 2); default their initial
        positions.
    targets : sequence of int or numpy.ndarray, optional
        Scenario indices of the targets to include; default every target with
        ``appears_at <= t0``. Targets appearing later are excluded (noted).
    vehicles : sequence of int or numpy.ndarray, optional
        Scenario indices of the vehicles to include (e.g. those in the mission at t0); default
        every vehicle not failed by t0.
    target_positions : array_like, optional
        Where to pose the model's targets, shape (len(targets), 2): a snapshot of moving
        targets (observed or predicted) that the caller wants bounded as fixed points. Default
        the scenario's positions; a scenario target that moves then makes the model
        `StepModel.unsupported`.

    Returns
    -------
    StepModel
        The model.

    Raises
    ------
    ScenarioError
        If fewer than two vehicles are alive at t0 (the rendezvous needs a lead and a helper).
    """
    t0 = float(time)
    if not math.isfinite(t0) or t0 < 0:
        raise ScenarioError("time", f"start time must be finite and >= 0, got {time!r}")
    appears = scenario.target_array("appears_at")
    if targets is None:
        tj = np.flatnonzero(appears <= t0)
    else:
        tj = np.asarray(list(targets), dtype=np.int64)
        if tj.size and (tj.min() < 0 or tj.max() >= len(scenario.targets)):
            raise ScenarioError("targets", "target index out of range")
    excluded = tuple(scenario.target_ids[k] for k in np.flatnonzero(appears > t0))
    fail = scenario.fail_times
    if vehicles is None:
        vi = np.flatnonzero(fail > t0)
    else:
        vi = np.asarray(list(vehicles), dtype=np.int64)
        if vi.size and (vi.min() < 0 or vi.max() >= len(scenario.vehicles)):
            raise ScenarioError("vehicles", "vehicle index out of range")
    if vi.size < 2:
        raise ScenarioError(
            "vehicles",
            f"the step-model bounds need at least 2 vehicles alive at t = {t0:g} (a lead and a "
            f"helper per visit); got {vi.size}",
        )
    notes = []
    failed_now = [scenario.vehicle_ids[i] for i in np.flatnonzero(fail <= t0)]
    if failed_now:
        notes.append(f"vehicles failed by t = {t0:g} are left out: {', '.join(failed_now)}")
    later = [scenario.vehicle_ids[i] for i in vi if math.isfinite(fail[i])]
    if later:
        notes.append(f"later failures are ignored: {', '.join(later)}")
    pos = scenario.vehicle_positions if positions is None else np.asarray(positions, dtype=float)
    if pos.shape != (len(scenario.vehicles), 2) or not np.all(np.isfinite(pos)):
        raise ScenarioError("positions", f"must be finite, shape ({len(scenario.vehicles)}, 2)")
    if target_positions is None:
        ypos = np.array(scenario.target_positions[tj], dtype=float).reshape(-1, 2)
    else:
        ypos = np.array(target_positions, dtype=float).reshape(-1, 2)
        if ypos.shape != (tj.size, 2) or not np.all(np.isfinite(ypos)):
            raise ScenarioError("target_positions", f"must be finite, shape ({tj.size}, 2)")
    cap = scenario.capture_table
    sub = np.ix_(tj, vi, vi)

    def ids(names: Any) -> str:
        return ", ".join(names)

    unsupported: list[str] = []
    relaxed: list[str] = []
    moving = [scenario.target_ids[k] for k in tj if scenario.targets[k].motion is not None]
    if moving and target_positions is None:
        unsupported.append(f"moving targets {ids(moving)} (the step model visits fixed points)")
    vanish = [scenario.target_ids[k] for k in tj if math.isfinite(scenario.vanish_times[k])]
    if vanish:
        relaxed.append(f"ignores disappearances of {ids(vanish)} (a looser bound)")
    joining = [scenario.vehicle_ids[i] for i in vi if scenario.join_times[i] > t0]
    if joining:
        relaxed.append(f"counts joining vehicles {ids(joining)} from t = {t0:g} (a looser bound)")
    b = np.array(scenario.team_sizes[tj], dtype=np.int64)

    def tarr(name: str) -> np.ndarray:
        return np.array(scenario.target_array(name)[tj], dtype=float)

    return StepModel(
        start_time=t0,
        vehicle_positions=np.array(pos[vi], dtype=float),
        speeds=np.array(scenario.speeds[vi], dtype=float),
        target_positions=ypos,
        r_max=tarr("reward"),
        deadline=tarr("deadline"),
        alpha=tarr("alpha"),
        beta=tarr("beta"),
        d_star=np.array(cap.d_star[sub], dtype=float),
        p_max=np.array(cap.p_max[sub], dtype=float),
        p_min=np.array(cap.p_min[sub], dtype=float),
        vehicle_ids=tuple(scenario.vehicle_ids[i] for i in vi),
        target_ids=tuple(scenario.target_ids[k] for k in tj),
        excluded_targets=excluded if targets is None else (),
        notes=tuple(notes),
        team_sizes=b if bool(np.any(b != 2)) else None,
        single_p_min=np.array(cap.single_p_min[tj], dtype=float),
        relaxed=tuple(relaxed),
        unsupported=tuple(unsupported),
    )
