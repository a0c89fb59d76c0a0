"""Seeded random P_k instances posed at states of real simulated missions (for bench_solvers).

A random mission (vehicles and targets in a 20 x 20 area, heterogeneous speeds, rewards,
deadlines and capture parameters; some targets emerge during the mission) is simulated under the
default CRH controller (grid, resolution 72). Every state the controller saw is recorded; an
instance with N active targets is P_k posed by `crh_opt.crh.problem.build_problem` at a state drawn
from those with exactly N active targets and M alive vehicles, so instances come from the whole
mission (t = 0 and later steps, after captures and appearances), not only from its start.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from crh_opt.crh import CRHController
from crh_opt.crh.formulations import get_formulation
from crh_opt.crh.problem import PkProblem, build_problem
from crh_opt.crh.solving import make_solver
from crh_opt.model import Scenario, parse
from crh_opt.model.state import MissionState
from crh_opt.sim import Decision, RunControl
from crh_opt.sim.simulator import run_mission

AREA = 20.0


@dataclass(frozen=True)
class Instance:
    """One benchmark P_k and where it came from."""

    m: int
    n: int
    seed: int
    step: int
    time: float
    formulation: str
    problem: PkProblem


class _Enough(Exception):
    """Raised by `_Recorder` to end a mission once no later state can have N active targets."""


class _Recorder:
    """A policy that records every state it is asked about, then lets the CRH controller decide."""

    name = "crh"

    def __init__(self, inner: CRHController, scenario: Scenario, n: int | None) -> None:
        self.inner = inner
        self.n = n
        self.appears = scenario.target_array("appears_at")
        self.states: list[MissionState] = []

    def decide(self, state: MissionState) -> Decision:
        pending = int((self.appears > state.time).sum())
        if self.n is not None and int(state.active.sum()) + pending < self.n:
            raise _Enough  # active targets only decrease from here: nothing more to record
        self.states.append(state)
        return self.inner.decide(state)


def random_scenario(rng: np.random.Generator, m: int, n_total: int, formulation: str
                    ) -> Scenario:
    """A random mission with ``m`` vehicles and ``n_total`` targets.

    Parameters
    ----------
    rng : numpy.random.Generator
        The randomness.
    m : int
        Vehicles.
    n_total : int
        Targets.
    formulation : str
        The scenario's controller formulation.

    Returns
    -------
    Scenario
        The validated scenario.
    """
    vehicles = [
        {"id": f"v{i + 1}", "position": [float(x) for x in rng.uniform(0, AREA, 2)],
         "speed": float(rng.uniform(0.8, 1.2)), "heading": float(rng.uniform(-np.pi, np.pi))}
        for i in range(m)
    ]
    targets = []
    for j in range(n_total):
        t = {
            "id": f"t{j + 1}",
            "position": [float(x) for x in rng.uniform(0, AREA, 2)],
            "reward": float(rng.uniform(20, 50)),
            "deadline": float(rng.uniform(20, 80)),
            "alpha": float(rng.uniform(0.3, 0.7)),
            "beta": float(rng.uniform(0.05, 0.2)),
            "size": 0.1,
            "appears_at": float(rng.uniform(0, 30)) if rng.random() < 0.2 else 0.0,
        }
        if rng.random() < 0.3:
            t["capture"] = {"d_star": float(rng.uniform(1.0, 3.0)),
                            "p_min": float(rng.uniform(0.0, 0.2))}
        targets.append(t)
    doc = {
        "format": "crh-scenario/1",
        "name": "bench",
        "mission_time": 150.0,
        "vehicles": vehicles,
        "targets": targets,
        "capture": {"d_star": 2.0, "p_max": 1.0, "p_min": 0.0, "decay": 2.0},
        "controller": {"commit_range": 0.3, "formulation": formulation},
    }
    if m >= 2 and rng.random() < 0.5:
        doc["capture"]["pairs"] = [{"vehicles": ["v1", "v2"], "d_star": 3.0, "decay": 1.0}]
    return parse(doc)


def mission_states(scenario: Scenario, max_steps: int = 120, n: int | None = None
                   ) -> list[MissionState]:
    """Every state the default CRH controller saw in a simulated run of ``scenario``.

    Parameters
    ----------
    scenario : Scenario
        The mission.
    max_steps : int
        Steps to simulate at most.
    n : int, optional
        Stop once fewer than ``n`` targets are active or still to appear.

    Returns
    -------
    list of MissionState
        In time order.
    """
    controller = CRHController(scenario, make_solver("grid"))
    recorder = _Recorder(controller, scenario, n)
    try:
        run_mission(scenario, recorder, control=RunControl(max_steps=max_steps))
    except _Enough:
        pass
    return recorder.states


def make_instances(seed: int, m: int, n: int, count: int) -> list[Instance]:
    """``count`` seeded instances with M = ``m`` alive vehicles and N = ``n`` active targets.

    Parameters
    ----------
    seed : int
        Base seed (one child generator per instance).
    m : int
        Vehicles.
    n : int
        Active targets.
    count : int
        Instances.

    Returns
    -------
    list of Instance
        The instances; formulations alternate between ``paper`` and ``consistent``.
    """
    out: list[Instance] = []
    children = np.random.default_rng([seed, m, n]).spawn(count * 4)
    for rng in children:
        if len(out) == count:
            break
        form = ("paper", "consistent")[len(out) % 2]
        sc = random_scenario(rng, m, n + int(rng.integers(0, 3)), form)
        states = [s for s in mission_states(sc, n=n)
                  if int(s.active.sum()) == n and int(s.alive.sum()) == m]
        if not states:
            continue
        k = int(rng.integers(len(states)))
        state = states[k]
        problem = build_problem(sc, state, get_formulation(form), sc.controller.commit_range)
        if problem is None:
            continue
        out.append(Instance(m=m, n=n, seed=seed, step=k, time=float(state.time),
                            formulation=form, problem=problem))
    return out
