"""Certified ball-to-ball travel lower bounds (docs/bounds.md, *The exact search*, 4.1).

A vehicle's position at an event is only known to lie in a *ball*: the target's disk (radius
s_j) when it leads, the helper disk (radius D*_j, the target's largest d*) when it helps, or its
start point (radius 0). Two tables bound the flight distance between balls:

- ``L1[b, c] = (|c_b - c_c| - r_b - r_c)^+``: from any point of ball b to any point of ball c;
- ``L2[b, m, c] <= min_{P in ball m} dist(ball b, P) + dist(P, ball c)``: a vehicle enters and
  leaves an intermediate ball at one point.

`L2` is certified: it is the 1-hop distance when a global minimiser (the part of the segment
c_b c_c outside both end balls) lies in ball m; otherwise the convex function's minimum over the
disk lies on its circle, where it is ``2 r_m``-Lipschitz in the angle, and an interval search
bounds it from below to ``L2_TOL``; it is never below ``max(L1[b, m], L1[m, c], L1[b, c])``.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

L2_TOL = 1e-7
# Intervals of the Lipschitz search on the circle: its first grid and its stack.
CIRCLE_GRID = 256
STACK = 4096


@nb.njit(cache=True)
def one_hop(c: np.ndarray, r: np.ndarray) -> np.ndarray:
    """``L1[b, c] = max(|c_b - c_c| - r_b - r_c, 0)`` for all ball pairs.

    Parameters
    ----------
    c : numpy.ndarray
        Centres (B, 2).
    r : numpy.ndarray
        Radii (B,).

    Returns
    -------
    numpy.ndarray
        Shape (B, B).
    """
    nb_ = c.shape[0]
    out = np.zeros((nb_, nb_))
    for a in range(nb_):
        for b in range(nb_):
            d = math.hypot(c[a, 0] - c[b, 0], c[a, 1] - c[b, 1]) - r[a] - r[b]
            out[a, b] = d if d > 0.0 else 0.0
    return out


@nb.njit(cache=True, inline="always")
def _f(px: float, py: float, c1x: float, c1y: float, r1: float, c3x: float, c3y: float,
       r3: float) -> float:
    """dist(ball 1, P) + dist(P, ball 3) for P = (px, py)."""
    a = math.hypot(px - c1x, py - c1y) - r1
    b = math.hypot(px - c3x, py - c3y) - r3
    return (a if a > 0.0 else 0.0) + (b if b > 0.0 else 0.0)


@nb.njit(cache=True)
def _seg_dist(px: float, py: float, ax: float, ay: float, bx: float, by: float) -> float:
    """Distance from P to the segment a-b."""
    dx, dy = bx - ax, by - ay
    ll = dx * dx + dy * dy
    if ll <= 0.0:
        return math.hypot(px - ax, py - ay)
    s = ((px - ax) * dx + (py - ay) * dy) / ll
    s = min(1.0, max(0.0, s))
    return math.hypot(px - ax - s * dx, py - ay - s * dy)


@nb.njit(cache=True)
def two_hop_one(c1x: float, c1y: float, r1: float, c2x: float, c2y: float, r2: float,
                c3x: float, c3y: float, r3: float) -> float:
    """Certified lower bound on min over P in disk(c2, r2) of dist(ball1, P) + dist(P, ball3).

    Parameters
    ----------
    c1x, c1y, r1, c2x, c2y, r2, c3x, c3y, r3 : float
        The three balls.

    Returns
    -------
    float
        A value <= the true minimum (to within ``L2_TOL`` of it).
    """
    d13 = math.hypot(c3x - c1x, c3y - c1y)
    direct = max(d13 - r1 - r3, 0.0)
    d12 = max(math.hypot(c2x - c1x, c2y - c1y) - r1 - r2, 0.0)
    d23 = max(math.hypot(c3x - c2x, c3y - c2y) - r2 - r3, 0.0)
    trivial = max(direct, max(d12, d23))
    if direct <= 0.0:
        # Balls 1 and 3 overlap: the minimiser set is their lens; keep the trivial bound.
        return trivial
    # Global minimisers: the part of segment c1-c3 outside both balls.
    ux, uy = (c3x - c1x) / d13, (c3y - c1y) / d13
    ax, ay = c1x + r1 * ux, c1y + r1 * uy
    bx, by = c3x - r3 * ux, c3y - r3 * uy
    if _seg_dist(c2x, c2y, ax, ay, bx, by) <= r2:
        return trivial  # = direct: a global minimiser lies in the middle disk
    if r2 <= 0.0:
        return max(trivial, _f(c2x, c2y, c1x, c1y, r1, c3x, c3y, r3))
    # Minimum over the circle (f convex, no interior minimiser): Lipschitz interval search.
    # On the circle |dP/dtheta| = r2 and f is 2-Lipschitz in P, so f is 2 r2-Lipschitz in theta.
    lip = 2.0 * r2
    n0 = CIRCLE_GRID
    stack_lo = np.empty(STACK)
    stack_w = np.empty(STACK)
    stack_flo = np.empty(STACK)
    stack_fhi = np.empty(STACK)
    top = 0
    best = 1e300
    w0 = 2.0 * math.pi / n0
    vals = np.empty(n0 + 1)
    for k in range(n0 + 1):
        th = k * w0
        vals[k] = _f(c2x + r2 * math.cos(th), c2y + r2 * math.sin(th), c1x, c1y, r1, c3x, c3y, r3)
        if vals[k] < best:
            best = vals[k]
    for k in range(n0):
        stack_lo[top] = k * w0
        stack_w[top] = w0
        stack_flo[top] = vals[k]
        stack_fhi[top] = vals[k + 1]
        top += 1
    lower = 1e300
    while top > 0:
        top -= 1
        lo, w, fa, fb = stack_lo[top], stack_w[top], stack_flo[top], stack_fhi[top]
        # Lower bound of a Lipschitz function on an interval from its end values.
        lb = 0.5 * (fa + fb) - 0.5 * lip * w
        if lb >= best - L2_TOL:
            lower = min(lower, max(lb, best - L2_TOL))
            continue
        if top + 2 > STACK or w < 1e-9:
            lower = min(lower, lb)
            continue
        mid = lo + 0.5 * w
        fm = _f(c2x + r2 * math.cos(mid), c2y + r2 * math.sin(mid), c1x, c1y, r1, c3x, c3y, r3)
        if fm < best:
            best = fm
        stack_lo[top], stack_w[top], stack_flo[top], stack_fhi[top] = lo, 0.5 * w, fa, fm
        top += 1
        stack_lo[top], stack_w[top], stack_flo[top], stack_fhi[top] = mid, 0.5 * w, fm, fb
        top += 1
    return max(trivial, min(lower, best))


@nb.njit(cache=True)
def two_hop(c: np.ndarray, r: np.ndarray, n_target_balls: int) -> np.ndarray:
    """``L2[b, m, c]`` for every first ball b, middle and last target balls m, c.

    Parameters
    ----------
    c : numpy.ndarray
        Centres (B, 2).
    r : numpy.ndarray
        Radii (B,).
    n_target_balls : int
        2 N: balls below this index are target balls.

    Returns
    -------
    numpy.ndarray
        Shape (B, 2N, 2N).
    """
    nb_ = c.shape[0]
    nt = n_target_balls
    out = np.zeros((nb_, nt, nt))
    for a in range(nb_):
        for m in range(nt):
            for b in range(nt):
                out[a, m, b] = two_hop_one(c[a, 0], c[a, 1], r[a], c[m, 0], c[m, 1], r[m],
                                           c[b, 0], c[b, 1], r[b])
    return out
