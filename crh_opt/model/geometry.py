"""Straight-line motion against disks: exact first entry times, and which segments enter.

The one home of the segment-disk tests: the simulator times captures with `first_entry_times`,
and the in-horizon formulations ask `segments_enter_disks` which targets a planned segment
visits.
"""

from __future__ import annotations

import numpy as np


def first_entry_times(
    start: np.ndarray,
    velocity: np.ndarray,
    centers: np.ndarray,
    radii: np.ndarray,
    center_velocity: np.ndarray | None = None,
) -> np.ndarray:
    """Earliest s >= 0 at which ``start + velocity * s`` is within ``radius`` of each center.

    Solves ``|p0 + v s - c|^2 = r^2`` in closed form, taking the smaller root, in the
    cancellation-free form ``s = 2 c0 / (-b + sqrt(b^2 - 4 a c0))``. A point already inside or on
    a disk gets 0; a line that only touches a disk (discriminant 0) enters it at the touching
    instant; a line that misses it, or moves away from it, gets ``inf``. A moving disk (centre
    ``c + w s``) is the same quadratic in the frame of relative motion, ``v - w``: exact for
    linear motion of both, so callers split time where either changes course.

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
    center_velocity : numpy.ndarray, optional
        Velocities of the disk centres, shape (N, 2) (default: still).

    Returns
    -------
    numpy.ndarray
        Entry times, shape (M, N); ``inf`` where the ray never enters.
    """
    rel = np.asarray(start, dtype=float)[:, None, :] - np.asarray(centers, dtype=float)[None]
    v = np.asarray(velocity, dtype=float)[:, None, :]
    if center_velocity is not None:
        v = v - np.asarray(center_velocity, dtype=float)[None, :, :]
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


def segments_enter_disks(
    starts: np.ndarray, ends: np.ndarray, centers: np.ndarray, radii: np.ndarray
) -> np.ndarray:
    """Which disks some vehicle's segment enters: closest approach within the radius, exact.

    Parameters
    ----------
    starts : numpy.ndarray
        Segment starts, shape (M, 2) (shared by every batch row) or (B, M, 2).
    ends : numpy.ndarray
        Segment ends, shape (B, M, 2).
    centers : numpy.ndarray
        Disk centers, shape (N, 2).
    radii : numpy.ndarray
        Disk radii, shape (N,).

    Returns
    -------
    numpy.ndarray
        Boolean, shape (B, N): True where the segment of any of the M vehicles comes within the
        radius of the center (a zero-length segment is its start point).
    """
    x = np.asarray(starts, dtype=float)
    d = (np.asarray(ends, dtype=float) - x)[..., None, :]
    rel = np.asarray(centers, dtype=float)[None, None, :, :] - x[..., :, None, :]
    # The floor keeps a zero-length segment finite (s = 0: its start point).
    length2 = np.maximum((d * d).sum(-1), 1e-300)
    s = np.clip((rel * d).sum(-1) / length2, 0.0, 1.0)
    gap = rel - s[..., None] * d
    near = np.sqrt((gap * gap).sum(-1)) <= np.asarray(radii, dtype=float)
    return np.asarray(near.any(axis=-2))
