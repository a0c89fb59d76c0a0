"""A snapshot of the mission at one instant, as the simulator hands it to the controller."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class MissionState:
    """The mission at time ``time``; arrays cover all of the scenario's vehicles and targets.

    Attributes
    ----------
    time : float
        Absolute mission time.
    positions : numpy.ndarray
        Vehicle positions, shape (M, 2); a failed vehicle keeps the point where it failed.
    headings : numpy.ndarray
        Current headings (radians), shape (M,).
    alive : numpy.ndarray
        Boolean mask of vehicles still in the mission, shape (M,).
    active : numpy.ndarray
        Boolean mask of targets present and not yet visited, shape (N,).
    target_positions : numpy.ndarray or None
        Where the targets are now, shape (N, 2), when some target moves; None means the
        scenario's fixed positions.
    """

    time: float
    positions: np.ndarray
    headings: np.ndarray
    alive: np.ndarray
    active: np.ndarray
    target_positions: np.ndarray | None = None
