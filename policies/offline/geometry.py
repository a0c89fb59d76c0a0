"""Paths that keep clear of target disks: straight segments detoured around circles.

`clear_path` returns the waypoints of a path from A to B that stays outside every given
circle (target disks inflated by a small clearance) that contains neither end: the first
circle the segment crosses is rounded by the shortest way (tangent from A, a polygon of
tangent lines around the circle, tangent to B), recursively for the pieces. The polygon's
vertices lie on tangent lines, so the path never enters the circle; it is at most a few
percent of the circle's radius longer than the exact tangent-arc path.
"""

from __future__ import annotations

import math

import numpy as np

#: Largest angle of the circle rounded by one polygon edge (radians).
ARC_STEP = math.pi / 8.0


def _seg_dist(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[float, float]:
    """Distance from c to segment ab, and the segment parameter of the nearest point."""
    ab = b - a
    ll = float(ab @ ab)
    if ll <= 0.0:
        return float(np.hypot(*(c - a))), 0.0
    s = float(np.clip((c - a) @ ab / ll, 0.0, 1.0))
    return float(np.hypot(*(a + s * ab - c))), s


def crossing(a: np.ndarray, b: np.ndarray, centers: np.ndarray, radii: np.ndarray) -> int:
    """Index of the first circle (along a->b) the segment enters, -1 if none.

    Circles that hold a or b are ignored.

    Parameters
    ----------
    a : numpy.ndarray
        Start point, (2,).
    b : numpy.ndarray
        End point, (2,).
    centers : numpy.ndarray
        (K, 2) circle centres.
    radii : numpy.ndarray
        (K,) circle radii.

    Returns
    -------
    int
        The circle's index, -1 if the segment enters none.
    """
    best, at = -1, math.inf
    for k in range(centers.shape[0]):
        c, r = centers[k], radii[k]
        if np.hypot(*(a - c)) <= r or np.hypot(*(b - c)) <= r:
            continue
        d, s = _seg_dist(a, b, c)
        if d < r and s < at:
            best, at = k, s
    return best


def _around(a: np.ndarray, b: np.ndarray, c: np.ndarray, r: float) -> list[np.ndarray]:
    """Polygon vertices rounding circle (c, r) from a to b the shorter way."""
    da, db = float(np.hypot(*(a - c))), float(np.hypot(*(b - c)))
    pa = math.atan2(a[1] - c[1], a[0] - c[0])
    pb = math.atan2(b[1] - c[1], b[0] - c[0])
    ta, tb = math.acos(min(r / da, 1.0)), math.acos(min(r / db, 1.0))
    best: list[np.ndarray] = []
    best_len = math.inf
    for side in (1.0, -1.0):
        start = pa + side * ta          # tangent point seen from a
        end = pb - side * tb            # tangent point seen from b
        sweep = (end - start) * side
        sweep = sweep % (2.0 * math.pi)
        n = max(1, math.ceil(sweep / ARC_STEP))
        half = sweep / (2.0 * n)
        rr = r / math.cos(half)
        pts = [c + rr * np.array([math.cos(start + side * (2 * k + 1) * half),
                                  math.sin(start + side * (2 * k + 1) * half)])
               for k in range(n)]
        length = float(np.hypot(*(pts[0] - a)) + np.hypot(*(b - pts[-1]))
                       + sum(np.hypot(*(pts[k + 1] - pts[k])) for k in range(n - 1)))
        if length < best_len:
            best, best_len = pts, length
    return best


def clear_path(a: np.ndarray, b: np.ndarray, centers: np.ndarray, radii: np.ndarray,
               depth: int = 6) -> list[np.ndarray]:
    """Waypoints after ``a`` of a path to ``b`` outside the circles (module docstring).

    Parameters
    ----------
    a : numpy.ndarray
        Start point, (2,).
    b : numpy.ndarray
        End point, (2,).
    centers : numpy.ndarray
        (K, 2) circle centres.
    radii : numpy.ndarray
        (K,) circle radii.
    depth : int
        Recursion limit (beyond it the remaining piece is left straight).

    Returns
    -------
    list of numpy.ndarray
        Waypoints, the last one ``b``.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    k = crossing(a, b, centers, radii) if depth > 0 and centers.shape[0] else -1
    if k < 0:
        return [b]
    c, r = centers[k], float(radii[k])
    poly = _around(a, b, c, r * (1.0 + 1e-6) + 1e-9)
    out = clear_path(a, poly[0], centers, radii, depth - 1)
    out += poly[1:]
    out += clear_path(poly[-1], b, centers, radii, depth - 1)
    return out


def path_length(a: np.ndarray, points: list[np.ndarray]) -> float:
    """Length of the polyline a, points[0], points[1], ...

    Parameters
    ----------
    a : numpy.ndarray
        Start point, (2,).
    points : list of numpy.ndarray
        The following points.

    Returns
    -------
    float
        The length.
    """
    total, prev = 0.0, np.asarray(a, dtype=float)
    for p in points:
        total += float(np.hypot(*(p - prev)))
        prev = p
    return total
