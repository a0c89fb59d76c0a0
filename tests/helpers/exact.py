"""Helpers for the exact-bound tests: small random missions and a random heading policy."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

import crh_opt
from crh_opt.model import Scenario
from crh_opt.model.state import MissionState
from crh_opt.sim import Decision


def random_scenario(rng: np.random.Generator, m: int, n: int, area: float = 8.0,
                    mission_time: float = 60.0, **extra: Any) -> Scenario:
    """A static mission with the families' capture parameters, drawn from ``rng``."""
    data = {
        "format": "crh-scenario/1", "name": f"random-m{m}n{n}", "mission_time": mission_time,
        "vehicles": [{"id": f"v{i + 1}", "position": [float(x) for x in rng.uniform(0, area, 2)],
                      "speed": 1.0} for i in range(m)],
        "targets": [{"id": f"t{j + 1}", "position": [float(x) for x in rng.uniform(0, area, 2)],
                     "reward": float(rng.uniform(40, 80)), "deadline": float(rng.uniform(8, 30)),
                     "alpha": 0.5, "beta": 0.1, "size": 0.1, **extra} for j in range(n)],
        "capture": {"d_star": 2.0, "p_max": 1.0, "p_min": 0.0, "decay": 2.0},
    }
    return crh_opt.parse(data)


class RandomHeadings:
    """Random piecewise-constant headings, biased towards active targets (explicit Generator)."""

    name = "random-headings"

    def __init__(self, scenario: Scenario, rng: np.random.Generator) -> None:
        self.y = np.asarray(scenario.target_positions)
        self.rng = rng

    def decide(self, state: MissionState) -> Decision:
        """Each vehicle towards a random active target (80 %) or anywhere, for 0.2-3 s."""
        m = len(state.positions)
        head = np.empty(m)
        active = np.flatnonzero(state.active)
        for i in range(m):
            if active.size and self.rng.random() < 0.8:
                d = self.y[int(self.rng.choice(active))] - state.positions[i]
                head[i] = math.atan2(d[1], d[0]) + self.rng.normal(0, 0.3)
            else:
                head[i] = self.rng.uniform(-math.pi, math.pi)
        return Decision(headings=head, duration=float(self.rng.uniform(0.2, 3.0)))
