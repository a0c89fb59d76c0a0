"""Exact first entry of a straight segment into a disk: crossing, grazing, inside, missing."""

from __future__ import annotations

import math

import numpy as np
import pytest

from crh_opt.model.geometry import first_entry_times


def entry(
    start: tuple[float, float], vel: tuple[float, float], center: tuple[float, float], r: float
) -> float:
    """Entry time for one ray and one disk."""
    return float(
        first_entry_times(np.array([start]), np.array([vel]), np.array([center]), np.array([r]))[
            0, 0
        ]
    )


def test_crossing() -> None:
    """A ray through the center enters at distance d - r."""
    assert entry((0, 0), (1, 0), (5, 0), 1.0) == pytest.approx(4.0, abs=1e-15)
    assert entry((0, 0), (2, 0), (5, 0), 1.0) == pytest.approx(2.0, abs=1e-15)


def test_oblique_crossing_exact() -> None:
    """An oblique chord: entry where |p0 + v s - c| = r, checked by substituting back."""
    s = entry((0, 0), (math.cos(0.1), math.sin(0.1)), (8, 0), 1.0)
    p = np.array([math.cos(0.1), math.sin(0.1)]) * s
    assert math.hypot(p[0] - 8, p[1]) == pytest.approx(1.0, abs=1e-12)
    assert 7.0 < s < 8.0  # later than the head-on entry at 7, before the center


def test_grazing_touch_counts() -> None:
    """A tangent ray touches the disk once: that touch is a visit (||x - y|| <= s)."""
    assert entry((0, 1), (1, 0), (5, 0), 1.0) == pytest.approx(5.0, abs=1e-12)


def test_miss_and_moving_away() -> None:
    """A ray that passes outside, or points away, never enters."""
    assert entry((0, 1.0001), (1, 0), (5, 0), 1.0) == math.inf
    assert entry((0, 0), (-1, 0), (5, 0), 1.0) == math.inf


def test_start_inside_or_on_boundary() -> None:
    """A point already inside (or exactly on the circle) enters at 0, whatever the velocity."""
    assert entry((5.5, 0), (1, 0), (5, 0), 1.0) == 0.0
    assert entry((4.0, 0), (-1, 0), (5, 0), 1.0) == 0.0


def test_many_at_once() -> None:
    """Vectorised over vehicles x targets."""
    out = first_entry_times(
        np.array([[0.0, 0.0], [0.0, 10.0]]),
        np.array([[1.0, 0.0], [0, -1.0]]),
        np.array([[5.0, 0.0], [0.0, 5.0]]),
        np.array([1.0, 0.5]),
    )
    assert out[0, 0] == pytest.approx(4.0)
    assert out[0, 1] == math.inf
    assert out[1, 1] == pytest.approx(4.5)
    assert out[1, 0] == math.inf
