"""Stationarity, checked: Lemma 1 and Theorem 1 of Section IV under Assumptions 1-3.

Setting: M = 2, N = 1, equal speeds (Assumption 1), p_max = 1 and one d* (Assumption 2),
h_k = H_k (Assumption 3), the paper's J. Lemma 1 concerns the *optimal* headings of P_k, so the
controller is driven here by an exact P_k oracle for this case (derived below), and the property
is checked on 100 hypothesis-generated missions (1000 in the slow run, ``-m slow``).

The oracle. With equal speeds V and H = d_1 / V (vehicle 1 the closer), J depends on the
projected distances only: with r_a <= r_b the lead's and helper's distances at t_k + H,
J = R(t_k + H + r_a / V) p(r_b - r_a). J decreases in r_b, so the helper flies straight at the
target (r_b = d_2 - V H = gap, the current distance gap); the lead's r ranges over [0, 2 V H] and
r > gap is dominated by r = gap. So P_k is the 1-D problem max_{0 <= r <= min(gap, 2VH)}
R(t + H + r/V) p(gap - r), solved by dense sampling plus the kink r = gap - d*, then bounded
refinement; the lead's heading follows from |x + V H u - y| = r.

Lemma 1 is checked as stated: at every step either a vehicle reaches the target (enters its
disk, which is how the simulator and Definition 1 count a visit) or |d_1 - d_2| drops by more than
s_1. (The optimum can leave the lead at r = gap - d* < s_1 from the target; its segment then
enters the disk, so that step is a visit.) Theorem 1 follows: the gap is non-negative, so a
mission reaches the target within floor(gap_0 / s_1) + 1 steps, which is also checked.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize_scalar

from crh_opt.crh.controller import CRHController
from crh_opt.crh.formulations import Formulation, Horizons
from crh_opt.crh.problem import PkProblem
from crh_opt.crh.solving import SolveResult, make_result
from crh_opt.model import parse
from crh_opt.model.capture import capture_probability
from crh_opt.model.reward import reward
from crh_opt.sim import RunControl
from crh_opt.sim.simulator import run_mission

ASSUMPTION_3 = Formulation("assumption-3", "paper J with h_k = H_k",
                           horizons=Horizons(action_fraction=1.0))


class ExactTwoVehicleOneTarget:
    """Exact P_k oracle for M = 2, N = 1, equal speeds (see the module docstring)."""

    name = "oracle"

    def solve(self, problem: PkProblem) -> SolveResult:
        """Solve P_k through the 1-D reduction.

        Parameters
        ----------
        problem : PkProblem
            A two-vehicle, one-target problem with equal speeds.

        Returns
        -------
        SolveResult
            Optimal headings.
        """
        started = time.perf_counter()
        y = problem.targets.positions[0]
        x, v, h = problem.positions, float(problem.speeds[0]), problem.horizon
        d = np.hypot(*(x - y).T)
        near = int(np.argmin(d))
        far = 1 - near
        gap = d[far] - v * h
        t = problem.time + h
        tg = problem.targets
        dstar, pmax, pmin, decay = (a[0, near, far] for a in (tg.d_star, tg.p_max, tg.p_min,
                                                               tg.decay))

        def f(r: np.ndarray | float) -> np.ndarray:
            return reward(t + np.asarray(r) / v, tg.r_max[0], tg.deadline[0], tg.alpha[0],
                          tg.beta[0]) * capture_probability(gap - np.asarray(r), dstar, pmax,
                                                            pmin, decay)

        hi = max(min(gap, 2 * v * h), 0.0)
        cands = np.append(np.linspace(0.0, hi, 2001), min(max(gap - dstar, 0.0), hi))
        best = float(cands[int(np.argmax(f(cands)))])
        step = hi / 2000 if hi > 0 else 0.0
        lo_r, hi_r = max(best - step, 0.0), min(best + step, hi)
        if hi_r > lo_r:
            res = minimize_scalar(lambda r: -float(f(r)), bounds=(lo_r, hi_r),
                                  method="bounded", options={"xatol": 1e-12})
            if f(res.x) > f(best):
                best = float(res.x)
        to_y = np.arctan2(*(y - x).T[::-1])
        cos_theta = np.clip(1.0 - best**2 / (2.0 * (v * h) ** 2), -1.0, 1.0)
        u = np.array(to_y, dtype=float)
        u[near] = to_y[near] + math.acos(cos_theta)
        return make_result(problem, u, solver=self.name, started=started, evaluations=2002,
                           info={"r": best, "gap": gap})


@st.composite
def missions(draw: st.DrawFn) -> dict:
    """Two vehicles and one target under Assumptions 1-2, in a 40 x 40 area."""
    pt = st.floats(-20, 20, allow_nan=False)
    speed = draw(st.floats(0.3, 3.0))
    d_star = draw(st.floats(0.2, 4.0))
    size = draw(st.floats(0.01, 0.5))
    return {
        "format": "crh-scenario/1", "name": "lemma1", "mission_time": 1e4,
        "vehicles": [{"id": "v1", "position": [draw(pt), draw(pt)], "speed": speed},
                     {"id": "v2", "position": [draw(pt), draw(pt)], "speed": speed}],
        "targets": [{"id": "t", "position": [draw(pt), draw(pt)],
                     "reward": draw(st.floats(1, 100)), "deadline": draw(st.floats(1, 100)),
                     "alpha": draw(st.floats(0.05, 1.0)), "beta": draw(st.floats(0.01, 1.0)),
                     "size": size}],
        "capture": {"d_star": d_star, "p_max": 1.0, "p_min": draw(st.floats(0.0, 0.5)),
                    "decay": draw(st.floats(0.2, 5.0))},
        "controller": {"commit_range": 0.0},
    }


def check_lemma1_and_theorem1(doc: dict) -> None:
    """Each non-visiting step drops the gap by more than s_1; the target is reached in time."""
    sc = parse(doc)
    y = np.array(sc.targets[0].position)
    s = sc.targets[0].size
    start = np.hypot(*(sc.vehicle_positions - y).T)
    if start.min() <= s:
        return  # visited at t = 0: Definition 1 holds trivially
    controller = CRHController(sc, ExactTwoVehicleOneTarget(), ASSUMPTION_3, commit_range=0.0)
    res = run_mission(sc, controller, control=RunControl(max_steps=10_000))
    assert res.captures, "Theorem 1: the trajectory must converge to the target"
    visit = res.captures[0].time
    gaps = [abs(np.hypot(*(np.array(row) - y).T)[0] - np.hypot(*(np.array(row) - y).T)[1])
            for row in res.positions]
    for k in range(len(res.steps)):
        if res.times[k + 1] >= visit:
            break  # this step reached the target
        before, after = gaps[k], gaps[k + 1]
        tol = 1e-9 * max(1.0, before)
        assert after < before - s + tol, (k, before, after, s)
    allowed = math.floor(gaps[0] / s) + 1
    assert len(res.steps) <= allowed, (len(res.steps), allowed)


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(missions())
def test_lemma1_and_theorem1(doc: dict) -> None:
    """Lemma 1 and Theorem 1 on 100 missions (1000 with ``-m slow``, below)."""
    check_lemma1_and_theorem1(doc)


@pytest.mark.slow
@settings(max_examples=1000, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(missions())
def test_lemma1_and_theorem1_on_1000_missions(doc: dict) -> None:
    """Lemma 1 and Theorem 1 on the module docstring's 1000 missions."""
    check_lemma1_and_theorem1(doc)
