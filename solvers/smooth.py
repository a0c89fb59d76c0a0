"""A smoothed J in CasADi, with the state as parameters, for gradient-based P_k solvers.

Three places make J of (7)-(9) nonsmooth; each gets a smooth stand-in that tends to the true
term as its temperature goes to zero (distance temperature ``td``, time temperature ``tt``):

- the min of (3) (which vehicle leads, which helps): every ordered pair (a, b) of vehicles gets
  the Plackett-Luce weight ``w_ab = e_a / S * e_b / (S - e_a)`` with ``e_i = exp(-t_i / tt)``,
  ``S = sum e_i`` and ``t_i`` the travel time to the target (evaluated with shifted exponents,
  see `_softmin`), so ``w_ab`` tends to 1 for the true (lead, helper) and to 0 for the others;
  ``J_j = sum_ab w_ab J_j(a, b)``;
- the deadline kink of (2): the two branches are blended by the algebraic step
  ``sigma(x) = (1 + x / sqrt(x^2 + tt^2)) / 2`` at ``x = tau - D``, and the exponential branch
  uses ``smax(tau - D)`` so it never overflows before the deadline;
- the threshold of (5): ``p = p_min + (p_max - p_min) exp(-decay * smax(hd - d*))``, equal to
  (5) with ``smax`` replaced by ``max(., 0)``;

with ``smax(x) = (x + sqrt(x^2 + t^2)) / 2`` (its error is at most t / 2, at x = 0). The lead's
travel ``max(d - c, 0) / V`` uses the same ``smax``; distances get a 1e-9 floor inside the square
root so the gradient exists everywhere. The turn cost of the ``turn_weight`` formulations is
smooth already and is kept exactly.

`SmoothModel` holds one structure (M vehicles, N targets): the symbolic expression is built once
and every problem of that shape only fills the parameter vector (`SmoothModel.parameters`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from crh_opt.crh.problem import PkProblem


@dataclass(frozen=True)
class SmoothModel:
    """Symbolic smoothed J for one (M, N): decision ``u`` (M,), parameters ``p``.

    Attributes
    ----------
    m, n : int
        Vehicles and targets.
    u, p : casadi.SX
        Decision and parameter symbols.
    value : casadi.SX
        The smoothed J (turn cost included), a function of ``u`` and ``p``.
    scale : casadi.SX
        The parameter that scales the NLP's objective (1 / total reward).
    evaluate : casadi.Function
        ``(u, p) -> smoothed J``.
    """

    m: int
    n: int
    u: ca.SX
    p: ca.SX
    value: ca.SX
    scale: ca.SX
    evaluate: ca.Function

    def parameters(self, problem: PkProblem, td: float, tt: float) -> np.ndarray:
        """The parameter vector that poses ``problem`` at temperatures ``td``, ``tt``.

        Parameters
        ----------
        problem : PkProblem
            A problem with this model's M and N.
        td : float
            Distance temperature.
        tt : float
            Time temperature.

        Returns
        -------
        numpy.ndarray
            The flat parameter vector (layout of `build_model`).
        """
        tg = problem.targets
        parts = [
            problem.positions.ravel(),
            problem.speeds,
            problem.reach,
            [problem.time + problem.horizon],
            tg.positions.ravel(),
            tg.r_max,
            tg.deadline,
            tg.alpha,
            tg.beta,
            tg.capture_offset,
            tg.d_star.ravel(),
            tg.p_max.ravel(),
            tg.p_min.ravel(),
            tg.decay.ravel(),
            tg.single_p_min,
            problem.headings,
            [problem.turn_weight, td, tt, 1.0 / max(float(tg.r_max.sum()), 1e-12)],
        ]
        return np.concatenate([np.asarray(x, dtype=float).ravel() for x in parts])


def length_scale(problem: PkProblem) -> tuple[float, float]:
    """Natural distance and time units of ``problem`` (for relative temperatures).

    Parameters
    ----------
    problem : PkProblem
        The problem.

    Returns
    -------
    tuple of float
        ``(distance unit, time unit)``: the mean capture threshold d* (the width of the
        kink of (5); the mean reach V H if every d* is 0) and that distance at the mean speed.
    """
    d = float(np.mean(problem.targets.d_star))
    if not d > 0.0:
        d = float(np.mean(problem.reach))
    return d, d / float(np.mean(problem.speeds))


def build_model(m: int, n: int) -> SmoothModel:
    """Build the symbolic smoothed J for M = ``m`` vehicles and N = ``n`` targets.

    Parameters
    ----------
    m : int
        Vehicles (>= 1).
    n : int
        Targets (>= 1).

    Returns
    -------
    SmoothModel
        The model.
    """
    u = ca.SX.sym("u", m)
    syms: list[ca.SX] = []

    def par(name: str, *shape: int) -> ca.SX:
        size = int(np.prod(shape)) if shape else 1
        s = ca.SX.sym(name, size)
        syms.append(s)
        return s

    x0 = par("x0", m, 2)
    speed = par("V", m)
    reach = par("reach", m)
    t_end = par("T")
    y = par("y", n, 2)
    r_max, deadline, alpha, beta, offset = (par(k, n) for k in ("R", "D", "alpha", "beta", "c"))
    d_star, p_max, p_min, decay = (par(k, n, m, m) for k in ("dstar", "pmax", "pmin", "decay"))
    single = par("single", n)
    h0 = par("h0", m)
    weight, td, tt, scale = par("w"), par("td"), par("tt"), par("scale")

    def smax(x: ca.SX, t: ca.SX) -> ca.SX:
        return 0.5 * (x + ca.sqrt(x * x + t * t))

    def pair(j: int, a: int, b: int) -> int:
        return (j * m + a) * m + b  # row-major (N, M, M), as `parameters` ravels it

    wx = [x0[2 * i] + reach[i] * ca.cos(u[i]) for i in range(m)]
    wy = [x0[2 * i + 1] + reach[i] * ca.sin(u[i]) for i in range(m)]
    total: Any = 0
    for j in range(n):
        dist = [ca.sqrt((wx[i] - y[2 * j]) ** 2 + (wy[i] - y[2 * j + 1]) ** 2 + 1e-18)
                for i in range(m)]
        lead_time = [smax(dist[i] - offset[j], td) / speed[i] for i in range(m)]

        def rew(tau: ca.SX, j: int = j) -> ca.SX:
            x = tau - deadline[j]
            before = r_max[j] * (1.0 - alpha[j] * tau / deadline[j])
            after = r_max[j] * (1.0 - alpha[j]) * ca.exp(-beta[j] * smax(x, tt))
            step = 0.5 * (1.0 + x / ca.sqrt(x * x + tt * tt))
            return before + step * (after - before)

        if m == 1:
            total += rew(t_end + lead_time[0]) * single[j]
            continue
        travel = [dist[i] / speed[i] for i in range(m)]
        e, s = _softmin(travel, tt)
        for a in range(m):
            r_a = rew(t_end + lead_time[a])
            others = [i for i in range(m) if i != a]
            # The helper's softmin among the others, shifted by their own minimum so that the
            # lead's weight never cancels against S (the 0/0 of a naive e_b / (S - e_a)).
            e2, s2 = _softmin([travel[i] for i in others], tt)
            for b, e_b in zip(others, e2, strict=True):
                k = pair(j, a, b)
                weight_ab = e[a] / s * e_b / s2
                hd = dist[b] - speed[b] * lead_time[a]
                p = p_min[k] + (p_max[k] - p_min[k]) * ca.exp(-decay[k] * smax(hd - d_star[k], td))
                total += weight_ab * r_a * p
    total -= weight * sum(1.0 - ca.cos(u[i] - h0[i]) for i in range(m))
    p = ca.vertcat(*syms)
    evaluate = ca.Function("smooth_j", [u, p], [total])
    return SmoothModel(m=m, n=n, u=u, p=p, value=total, scale=scale, evaluate=evaluate)


def _softmin(values: list[ca.SX], t: ca.SX) -> tuple[list[ca.SX], ca.SX]:
    """Weights ``exp(-(v_i - min v) / t)`` and their sum (>= 1, so dividing by it is safe)."""
    shift = values[0]
    for v in values[1:]:
        shift = ca.fmin(shift, v)
    e = [ca.exp(-(v - shift) / t) for v in values]
    return e, sum(e[1:], e[0])
