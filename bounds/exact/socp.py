"""One event sequence on one box of (t, d) as an SOCP, and the plans of the relaxed model (R).

Given events e_k = (target j_k, lead a_k, helper h_k), problem (R) restricted to them is

    max  sum_k R_{j_k}(t_k) p_k(d_k)
    s.t. |L_k - y_{j_k}| <= s_{j_k},  |H_k - y_{j_k}| <= d_k,
         |Q' - Q| <= V_i (t' - t) for consecutive points Q, Q' of each vehicle i (its start
         x_i at t = 0 first), box: t_k in [lo, hi], d_k in [lo, hi],

with L_k, H_k the lead's and helper's positions at t_k (docs/bounds.md, *The exact search*, 5).
The constraints are second-order cones; on a box every term is bounded above by concave pieces
(`bounds.exact.envelope`), which makes the problem an SOCP (Clarabel) whose optimum bounds the
box. Its *dual* objective plus a safety margin is used, so a solver stopping slightly early
cannot give a low bound. Every solution is also a plan of (R) (`SequenceSOCP.plan_from`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import partial

import numpy as np

from bounds.exact.envelope import hull_lines, mccormick_upper
from bounds.exact.kernels.scalars import EXCESS_MAX, FREE
from bounds.exact.mission import Mission

Event = tuple[int, int, int]
Row = tuple[list[tuple[int, float]], float]

# Added to every SOCP bound (absolute, plus this times |objective|): covers Clarabel's tolerances.
SOCP_SAFETY = 1e-7
# Further margin when Clarabel reports only "almost solved".
ALMOST_SAFETY = 1e-4
# Clarabel's gap and feasibility tolerances.
SOCP_TOL = 1e-9


@dataclass(frozen=True)
class Plan:
    """A plan of (R) for one event sequence: times and the participants' positions.

    Attributes
    ----------
    events : tuple
        (target, lead, helper) per event.
    times : numpy.ndarray
        Event times, shape (K,).
    lead_pos, helper_pos : numpy.ndarray
        Positions at the event times, shape (K, 2).
    value : float
        sum_k R(t_k) p(|H_k - y|): the plan's value in (R).
    """

    events: tuple[Event, ...]
    times: np.ndarray
    lead_pos: np.ndarray
    helper_pos: np.ndarray
    value: float


def dstar_of(mission: Mission, j: int) -> float:
    """D*_j: the target's largest d* over its (lead, helper) pairs.

    Parameters
    ----------
    mission : Mission
        The mission.
    j : int
        Target.

    Returns
    -------
    float
        D*_j.
    """
    m = mission.num_vehicles
    return float(mission.d_star[j][~np.eye(m, dtype=bool)].max())


def plan_value(mission: Mission, events: Sequence[Event], times: np.ndarray,
               helper_pos: np.ndarray) -> float:
    """True value of a plan of (R): sum of R(t) p(d) with d the helpers' real distances.

    Parameters
    ----------
    mission : Mission
        The mission.
    events : sequence of tuple
        (target, lead, helper) per event.
    times : numpy.ndarray
        Event times.
    helper_pos : numpy.ndarray
        Helper positions, shape (K, 2).

    Returns
    -------
    float
        The value (events after T, and FREE events whose helper is unknown, count 0).
    """
    total = 0.0
    for k, (j, a, h) in enumerate(events):
        if times[k] > mission.mission_time or h == FREE:
            continue
        d = float(np.hypot(*(helper_pos[k] - mission.y[j])))
        total += mission.reward_at(j, float(times[k])) * mission.prob(j, a, h, d)
    return total


def retime(mission: Mission, events: Sequence[Event], lead_pos: np.ndarray,
           helper_pos: np.ndarray) -> np.ndarray:
    """Earliest event times for fixed positions: each vehicle flies straight between its points.

    Parameters
    ----------
    mission : Mission
        The mission.
    events : sequence of tuple
        (target, lead, helper) per event.
    lead_pos, helper_pos : numpy.ndarray
        Positions, shape (K, 2).

    Returns
    -------
    numpy.ndarray
        Times t_k = max over participants of (their previous time + straight flight), shape
        (K,); per vehicle non-decreasing, so feasible for (R) with these positions.
    """
    m = mission.num_vehicles
    last_t = np.zeros(m)
    last_p = mission.x0.copy()
    times = np.zeros(len(events))
    for k, (_, a, h) in enumerate(events):
        t = 0.0
        parts = [(a, lead_pos[k])] + ([] if h == FREE else [(h, helper_pos[k])])
        for i, pos in parts:
            t = max(t, last_t[i] + float(np.hypot(*(pos - last_p[i]))) / mission.speed[i])
        times[k] = t
        for i, pos in parts:
            last_t[i], last_p[i] = t, pos
    return times


def initial_box(mission: Mission, events: Sequence[Event],
                t_floor: np.ndarray | None = None) -> np.ndarray:
    """The root box: t in [floor, T], d in [0, D*_j + EXCESS_MAX] (FREE events: d unused).

    Parameters
    ----------
    mission : Mission
        The mission.
    events : sequence
        The events.
    t_floor : numpy.ndarray, optional
        Valid lower bounds on the event times (default 0).

    Returns
    -------
    numpy.ndarray
        Shape (K, 4): t_lo, t_hi, d_lo, d_hi per event.
    """
    box = np.zeros((len(events), 4))
    box[:, 0] = 0.0 if t_floor is None else np.minimum(t_floor, mission.mission_time)
    box[:, 1] = mission.mission_time
    box[:, 3] = [0.0 if h == FREE else dstar_of(mission, j) + EXCESS_MAX for j, _, h in events]
    return box


class SequenceSOCP:
    """The SOCP of one event sequence, rebuilt cheaply for each box (its cones are fixed).

    Variables: t (K), d (K), w (K, the product's bound), r (K, R's), q (K, p's), then the lead
    and helper points (4 K).

    Parameters
    ----------
    mission : Mission
        The mission.
    events : sequence of tuple
        (target, lead, helper) per event.
    """

    def __init__(self, mission: Mission, events: Sequence[Event]) -> None:
        self.mission = mission
        self.events = tuple((int(j), int(a), int(h)) for j, a, h in events)
        k = len(self.events)
        self.k = k
        self.i_t, self.i_d, self.i_w = 0, k, 2 * k
        self.i_r, self.i_q, self.i_pt = 3 * k, 4 * k, 5 * k
        self.n = 9 * k
        self.pfree = np.array([mission.prob_bound(j, dstar_of(mission, j) + EXCESS_MAX)
                               for j, _, _ in self.events])
        self._soc_rows, self._soc_dims = self._cones()

    def point(self, k: int, role: int) -> int:
        """Column of event k's lead (role 0) or helper (role 1) point's x coordinate.

        Parameters
        ----------
        k : int
            Event.
        role : int
            0 lead, 1 helper.

        Returns
        -------
        int
            Column index (y is the next one).
        """
        return self.i_pt + 4 * k + 2 * role

    def _cones(self) -> tuple[list[Row], list[int]]:
        """The disks and each vehicle's chain of speed cones (fixed for the sequence)."""
        ms = self.mission
        rows: list[Row] = []
        soc: list[int] = []
        last: dict[int, tuple[int, int]] = {}  # vehicle -> (event, role)
        for k, (j, a, h) in enumerate(self.events):
            rows += [([], float(ms.size[j])), ([(self.point(k, 0), 1.0)], float(ms.y[j, 0])),
                     ([(self.point(k, 0) + 1, 1.0)], float(ms.y[j, 1]))]
            soc.append(3)
            if h != FREE:
                rows += [([(self.i_d + k, -1.0)], 0.0),
                         ([(self.point(k, 1), 1.0)], float(ms.y[j, 0])),
                         ([(self.point(k, 1) + 1, 1.0)], float(ms.y[j, 1]))]
                soc.append(3)
            for role, i in ((0, a), (1, h)):
                if i == FREE:
                    continue
                v = float(ms.speed[i])
                p = self.point(k, role)
                if i in last:
                    q = self.point(*last[i])
                    rows += [([(self.i_t + k, -v), (self.i_t + last[i][0], v)], 0.0),
                             ([(p, -1.0), (q, 1.0)], 0.0), ([(p + 1, -1.0), (q + 1, 1.0)], 0.0)]
                else:
                    rows += [([(self.i_t + k, -v)], 0.0), ([(p, -1.0)], -float(ms.x0[i, 0])),
                             ([(p + 1, -1.0)], -float(ms.x0[i, 1]))]
                soc.append(3)
                last[i] = (k, role)
        return rows, soc

    def _box_rows(self, box: np.ndarray) -> list[Row]:
        """The linear rows of one box: its bounds, the hull lines and McCormick's inequalities."""
        ms = self.mission
        lin: list[Row] = []
        for e, (j, a, h) in enumerate(self.events):
            tlo, thi, dlo, dhi = box[e]
            lin += [([(self.i_t + e, -1.0)], -tlo), ([(self.i_t + e, 1.0)], thi),
                    ([(self.i_d + e, -1.0)], -dlo), ([(self.i_d + e, 1.0)], dhi)]
            rl = hull_lines(partial(ms.reward_at, j), tlo, float(ms.deadline[j]), thi)
            if h == FREE:
                pl = [(self.pfree[e], 0.0)]
                p_lo = p_hi = self.pfree[e]
                px = self.point(e, 1)
                for col in (px, px + 1):  # the unused helper point is pinned to 0
                    lin += [([(col, 1.0)], 0.0), ([(col, -1.0)], 0.0)]
            else:
                pl = hull_lines(partial(ms.prob, j, a, h), dlo, float(ms.d_star[j, a, h]), dhi)
                p_lo, p_hi = ms.prob(j, a, h, dhi), ms.prob(j, a, h, dlo)
            # r_e <= a + b t_e for each line of R's hull, q_e likewise for p's.
            lin += [([(self.i_r + e, 1.0), (self.i_t + e, -ib)], ia) for ia, ib in rl]
            lin += [([(self.i_q + e, 1.0), (self.i_d + e, -ib)], ia) for ia, ib in pl]
            r_lo, r_hi = ms.reward_at(j, thi), ms.reward_at(j, tlo)
            lin += [([(self.i_w + e, 1.0), (self.i_r + e, -c_r), (self.i_q + e, -c_p)], c0)
                    for c_r, c_p, c0 in mccormick_upper(r_lo, r_hi, p_lo, p_hi)]
            # Keep w, r, q bounded below (they are pushed up; this only removes free rays).
            lin += [([(base + e, -1.0)], 1.0) for base in (self.i_w, self.i_r, self.i_q)]
        return lin

    def solve(self, box: np.ndarray) -> tuple[float, np.ndarray | None]:
        """Solve the SOCP on ``box``.

        Parameters
        ----------
        box : numpy.ndarray
            Shape (K, 4): t_lo, t_hi, d_lo, d_hi per event.

        Returns
        -------
        tuple
            (upper bound, solution vector or None). The bound is ``-inf`` if infeasible and
            ``inf`` if the solver failed (the caller must then keep a valid bound of its own).
        """
        import clarabel
        import scipy.sparse as sp

        lin = self._box_rows(box)
        all_rows = lin + self._soc_rows
        ri, ci, vals, b = [], [], [], np.empty(len(all_rows))
        for r, (entries, bb) in enumerate(all_rows):
            for c, v in entries:
                ri.append(r)
                ci.append(c)
                vals.append(v)
            b[r] = bb
        A = sp.csc_matrix((vals, (ri, ci)), shape=(len(all_rows), self.n))
        q = np.zeros(self.n)
        q[self.i_w:self.i_w + self.k] = -1.0
        cones = [clarabel.NonnegativeConeT(len(lin))] + [
            clarabel.SecondOrderConeT(dim) for dim in self._soc_dims]
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = SOCP_TOL
        sol = clarabel.DefaultSolver(sp.csc_matrix((self.n, self.n)), q, A, b, cones,
                                     settings).solve()
        status = str(sol.status)
        if "Infeasible" in status and "Almost" not in status:
            return -math.inf, None
        if status not in ("Solved", "AlmostSolved"):
            return math.inf, None
        primal = -float(sol.obj_val)
        dual = -float(sol.obj_val_dual) if hasattr(sol, "obj_val_dual") else primal
        bound = max(primal, dual)
        bound += SOCP_SAFETY * (1.0 + abs(bound))
        if status == "AlmostSolved":
            bound += ALMOST_SAFETY * (1.0 + abs(bound))
        return bound, np.asarray(sol.x)

    def plan_from(self, x: np.ndarray) -> Plan:
        """Turn a solution vector into a plan of (R) (positions kept, times recomputed exactly).

        The lead points are pulled into their disks and the times recomputed by `retime`, so the
        plan satisfies every constraint of (R) exactly (solver tolerances do not leak into it).

        Parameters
        ----------
        x : numpy.ndarray
            Solution vector.

        Returns
        -------
        Plan
            The plan and its true value.
        """
        ms = self.mission
        lead = np.array([x[self.point(e, 0):self.point(e, 0) + 2] for e in range(self.k)])
        helper = np.array([x[self.point(e, 1):self.point(e, 1) + 2] for e in range(self.k)])
        for e, (j, _, _) in enumerate(self.events):
            off = lead[e] - ms.y[j]
            r = float(np.hypot(*off))
            if r > ms.size[j]:
                lead[e] = ms.y[j] + off * (ms.size[j] / r)
        times = retime(ms, self.events, lead, helper)
        return Plan(self.events, times, lead, helper, plan_value(ms, self.events, times, helper))
