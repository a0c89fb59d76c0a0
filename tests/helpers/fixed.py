"""A test policy that holds fixed headings, and remembers every state it was asked about."""

from __future__ import annotations

import math

import numpy as np

from crh_opt.model.state import MissionState
from crh_opt.sim import Decision


class FixedHeadings:
    """Hold the given headings for ever (duration inf: the simulator stops at events).

    Parameters
    ----------
    headings : list of float
        One heading per vehicle.

    Attributes
    ----------
    calls : list of MissionState
        Every state `decide` was called with, in order.
    """

    name = "fixed"

    def __init__(self, headings: list[float]) -> None:
        self.headings = np.array(headings, dtype=float)
        self.calls: list[MissionState] = []

    def decide(self, state: MissionState) -> Decision:
        """Record the state and return the fixed headings."""
        self.calls.append(state)
        return Decision(headings=self.headings.copy(), duration=math.inf)
