"""Concave overestimators of R_j(t) p(d) on a box, for the leaf SOCP.

(docs/bounds.md, *The exact search*, 5.1.)

R_j is linear on [0, D_j] and convex on [D_j, inf); p is constant (p_max) on [0, d*] and convex
on [d*, inf) (p_min >= 0). On an interval [lo, hi] either function therefore lies below the
upper hull of its values at lo, the kink (if inside) and hi: on the linear/constant piece the
function *is* the hull's first segment, on the convex piece it lies below its chord. That hull
is the minimum of at most two lines, which is what `hull_lines` returns. The product of the two
(both non-negative) is bounded with McCormick's two upper inequalities, whose coefficients are
non-negative, so the lines may be substituted for R and p.
"""

from __future__ import annotations

from collections.abc import Callable


def hull_lines(f: Callable[[float], float], lo: float, kink: float, hi: float
               ) -> list[tuple[float, float]]:
    """Lines (a, b) with min_l (a + b x) >= f(x) on [lo, hi], tight at lo, kink and hi.

    ``f`` must be concave (linear or constant) on [lo, kink] and convex on [kink, hi].

    Parameters
    ----------
    f : callable
        Scalar function.
    lo, kink, hi : float
        Interval and the point where f turns from concave to convex.

    Returns
    -------
    list of tuple
        One or two (intercept, slope) pairs.
    """
    if hi - lo <= 1e-12:
        return [(float(f(lo)), 0.0)]
    pts = [lo]
    if lo < kink < hi:
        pts.append(kink)
    pts.append(hi)
    vals = [float(f(x)) for x in pts]
    if len(pts) == 3:
        # Keep the kink only if it lies on or above the chord (upper hull of three points).
        chord = vals[0] + (vals[2] - vals[0]) * (pts[1] - pts[0]) / (pts[2] - pts[0])
        if vals[1] < chord:
            pts, vals = [pts[0], pts[2]], [vals[0], vals[2]]
    lines = []
    for k in range(len(pts) - 1):
        b = (vals[k + 1] - vals[k]) / (pts[k + 1] - pts[k])
        lines.append((vals[k] - b * pts[k], b))
    return lines


def mccormick_upper(r_lo: float, r_hi: float, p_lo: float,
                    p_hi: float) -> list[tuple[float, float, float]]:
    """McCormick's upper inequalities ``w <= cR R + cP p + c0`` on [r_lo, r_hi] x [p_lo, p_hi].

    Parameters
    ----------
    r_lo, r_hi, p_lo, p_hi : float
        Bounds (all >= 0).

    Returns
    -------
    list of tuple
        (cR, cP, c0) triples, cR and cP >= 0.
    """
    return [(p_hi, r_lo, -r_lo * p_hi), (p_lo, r_hi, -r_hi * p_lo)]
