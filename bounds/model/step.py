"""`StepModel`: the step model's data, the scoring of one visit, and a sequence's replay.

A visit's arithmetic here is the compiled kernels' (`bounds.kernels.visit.apply_visit`) to the
last bit, so a replayed sequence scores what the search scored.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from bounds.model.arrays import KernelArrays
from crh_opt.model import reward, step_probability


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
    """Data of the step model (docs/bounds.md, *The step model*): N targets, M >= 2 vehicles.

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
        result statuses carry (docs/bounds.md, *Mission features*).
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
        """A visit of a target needing b_j > 2 vehicles (docs/bounds.md, *Teams of b*)."""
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
