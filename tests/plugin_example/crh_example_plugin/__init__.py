"""An example crh-opt plugin package: one solver, one formulation, one bound, one policy.

A researcher's package registers its parts in its own ``pyproject.toml``, exactly as
``tests/plugin_example/pyproject.toml`` does here; the tests install it by putting its metadata
on ``sys.path``. It depends on the core (``crh_opt``) only.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from crh_opt.crh.formulations import CONSISTENT
from crh_opt.crh.problem import PkProblem
from crh_opt.crh.solving import SolveResult, SolverSpec, make_result
from crh_opt.model import Scenario
from crh_opt.model.state import MissionState
from crh_opt.sim import Decision, PolicySpec
from crh_opt.workflow.bounding import BoundSpec


@dataclass(frozen=True)
class TowardOptions:
    """Options of the ``toward`` solver (none)."""


class TowardSolver:
    """Point every vehicle at its nearest target by travel time (one evaluation)."""

    name = "toward"

    def solve(self, problem: PkProblem) -> SolveResult:
        """Solve P_k by pointing at targets (`crh_opt.crh.solving.Solver`)."""
        started = time.perf_counter()
        return make_result(problem, problem.toward_targets(), solver=self.name,
                           started=started, evaluations=1)


TOWARD = SolverSpec(TowardOptions, lambda options, rng: TowardSolver(),
                    "example plugin: head for the nearest target")

# A formulation is a parameter set: derive one from a built-in.
HALF_STEP = CONSISTENT.derive("half-step", action_fraction=0.25,
                              description="example plugin: consistent J, h_k = H_k / 4")


@dataclass(frozen=True)
class TotalOptions:
    """Options of the ``total-reward`` bound (none)."""


@dataclass(frozen=True)
class TotalResult:
    """The ``total-reward`` bound's result, with the fields the core's tables read."""

    bound: float
    status: str = "ok"
    elapsed_s: float = 0.0
    min_completion_time: float | None = None
    completion_time_of_best: float | None = None

    @property
    def ok(self) -> bool:
        """Whether the bound holds (always, here)."""
        return True

    def summary(self) -> str:
        """One line."""
        return f"total-reward: {self.bound:.4f}"

    def to_dict(self, timing: bool = True) -> dict[str, Any]:
        """The result as JSON."""
        return {"method": "total-reward", "bound": self.bound, "status": self.status}


def total_reward(scenario: Scenario, options: TotalOptions, shared: dict[str, Any]
                 ) -> TotalResult:
    """Sum of R_max: no mission collects more (R_j(t) <= R_max and p <= 1)."""
    return TotalResult(float(np.sum(scenario.target_array("reward"))))


TOTAL = BoundSpec(TotalOptions, "crh_example_plugin:total_reward",
                  "example plugin: sum of R_max", "R_j(t) <= R_max, p <= 1")


@dataclass(frozen=True)
class NearestOptions:
    """Options of the ``nearest`` policy."""

    step: float = 1.0


class NearestPolicy:
    """Every vehicle flies to its nearest present target, re-deciding every ``step``."""

    name = "nearest"

    def __init__(self, scenario: Scenario, step: float) -> None:
        self.scenario = scenario
        self.step = step

    def decide(self, state: MissionState) -> Decision:
        """Head for the nearest target (`crh_opt.crh.controller.Policy`)."""
        headings = np.array(state.headings, dtype=float)
        y = self.scenario.target_positions[state.active]
        if not len(y) or not state.alive.any():
            return Decision(headings=headings, duration=math.inf, status="idle")
        for i in np.flatnonzero(state.alive):
            d = y - state.positions[i]
            k = int(np.argmin(np.hypot(d[:, 0], d[:, 1])))
            headings[i] = math.atan2(d[k, 1], d[k, 0])
        return Decision(headings=headings, duration=self.step)


NEAREST = PolicySpec(NearestOptions, lambda sc, o, rng: NearestPolicy(sc, o.step),
                     "example plugin: nearest target")
