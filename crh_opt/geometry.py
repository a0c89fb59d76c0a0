"""Exact first entry of straight-line motion into disks (segment-disk intersection)."""

from __future__ import annotations

import numpy as np


def first_entry_times(
    start: np.ndarray, velocity: np.ndarray, centers: np.ndarray, radii: np.ndarray
) -> np.ndarray:
    """Earliest s >= 0 at which ``start + velocity * s`` is within ``radius`` of each center.

    Solves ``|p0 + v s - c|^2 = r^2`` in closed form, taking the smaller root, in the
    cancellation-free form ``s = 2 c0 / (-b + sqrt(b^2 - 4 a c0))``. A point already inside or on
    a disk gets 0; a line that only touches a disk (discriminant 0) enters it at the touching
    instant; a line that misses it, or moves away from it, gets ``inf``.

    Parameters
    ----------
    start : numpy.ndarray
        Start points, shape (M, 2).
    velocity : numpy.ndarray
        Velocities, shape (M, 2).
    centers : numpy.ndarray
        Disk centers, shape (N, 2).
    radii : numpy.ndarray
        Disk radii, shape (N,).

    Returns
    -------
    numpy.ndarray
        Entry times, shape (M, N); ``inf`` where the ray never enters.
    """
    rel = np.asarray(start, dtype=float)[:, None, :] - np.asarray(centers, dtype=float)[None]
    v = np.asarray(velocity, dtype=float)[:, None, :]
    a = np.einsum("mnk,mnk->mn", v, v) * np.ones(rel.shape[:2])
    b = 2.0 * np.einsum("mnk,mnk->mn", rel, v)
    c0 = np.einsum("mnk,mnk->mn", rel, rel) - np.asarray(radii, dtype=float)[None, :] ** 2
    disc = b * b - 4.0 * a * c0
    out = np.full(rel.shape[:2], np.inf)
    approaching = (b < 0.0) & (disc >= 0.0) & (a > 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = 2.0 * c0 / (-b + np.sqrt(np.maximum(disc, 0.0)))
    out[approaching] = s[approaching]
    out[c0 <= 0.0] = 0.0
    return out
