"""Seeded scenario families: random missions for sweeps and formulation studies.

A `Family` is a frozen, validated parameter set; `Family.generate(seed)` draws one scenario from
``numpy.random.default_rng(seed)`` (so the same family and seed always give the same mission).
`FAMILIES` names the families used by the shipped sweeps and reports.
"""

from __future__ import annotations

import dataclasses
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from crh_opt.errors import OptionError
from crh_opt.scenario import FORMAT, Scenario, parse


@dataclass(frozen=True)
class Family:
    """Parameters of a random mission family.

    Attributes
    ----------
    name : str
        Family name (scenario names are ``{name}-s{seed}``).
    vehicles : int
        Number of vehicles M.
    targets : int
        Number of targets N (including emerging ones).
    area : float
        Side of the square [0, area]^2 where vehicles and targets are placed.
    mission_time : float
        T.
    reward : tuple of float
        Range of R_max (uniform).
    deadline : tuple of float
        Range of deadlines D (uniform).
    alpha : float
        Linear discount of (2) for every target.
    beta : float
        Exponential decay of (2) for every target.
    size : float
        Target size s_j.
    speed : float
        Vehicle speed.
    emerging : int
        How many of the targets appear during the mission.
    appear_window : tuple of float
        Range of appearance times of emerging targets (uniform).
    failures : int
        How many vehicles fail during the mission.
    fail_window : tuple of float
        Range of failure times (uniform).
    d_star, p_max, p_min, decay : float
        Capture parameters (5)/(12).
    commit_range : float
        r of (13).
    """

    name: str = "random"
    vehicles: int = 2
    targets: int = 4
    area: float = 20.0
    mission_time: float = 120.0
    reward: tuple[float, float] = (40.0, 80.0)
    deadline: tuple[float, float] = (20.0, 60.0)
    alpha: float = 0.5
    beta: float = 0.1
    size: float = 0.1
    speed: float = 1.0
    emerging: int = 0
    appear_window: tuple[float, float] = (5.0, 40.0)
    failures: int = 0
    fail_window: tuple[float, float] = (10.0, 60.0)
    d_star: float = 2.0
    p_max: float = 1.0
    p_min: float = 0.0
    decay: float = 2.0
    commit_range: float = 0.3

    def __post_init__(self) -> None:
        checks = [
            (self.vehicles >= 1, "vehicles must be >= 1"),
            (self.targets >= 0, "targets must be >= 0"),
            (0 <= self.emerging <= self.targets, "emerging must be in [0, targets]"),
            (0 <= self.failures <= self.vehicles, "failures must be in [0, vehicles]"),
            (self.area > 0 and self.mission_time > 0 and self.speed > 0, "area, mission_time "
             "and speed must be > 0"),
            (0 < self.reward[0] <= self.reward[1], "reward range must be 0 < low <= high"),
            (0 < self.deadline[0] <= self.deadline[1], "deadline range must be 0 < low <= high"),
            (0 <= self.appear_window[0] <= self.appear_window[1], "bad appear_window"),
            (0 <= self.fail_window[0] <= self.fail_window[1], "bad fail_window"),
        ]
        for ok, message in checks:
            if not ok:
                raise OptionError(f"family {self.name}: {message}")

    def document(self, seed: int) -> dict[str, Any]:
        """Draw the scenario document for ``seed`` (the file schema, ready to save or parse).

        Parameters
        ----------
        seed : int
            Seed of this mission's generator.

        Returns
        -------
        dict
            A ``crh-scenario/1`` document.
        """
        rng = np.random.default_rng(seed)
        vpos = rng.uniform(0.0, self.area, size=(self.vehicles, 2))
        tpos = rng.uniform(0.0, self.area, size=(self.targets, 2))
        rewards = rng.uniform(*self.reward, size=self.targets)
        deadlines = rng.uniform(*self.deadline, size=self.targets)
        appears = np.zeros(self.targets)
        if self.emerging:
            idx = rng.choice(self.targets, size=self.emerging, replace=False)
            appears[idx] = rng.uniform(*self.appear_window, size=self.emerging)
        fails: dict[int, float] = {}
        if self.failures:
            idx = rng.choice(self.vehicles, size=self.failures, replace=False)
            times = rng.uniform(*self.fail_window, size=self.failures)
            fails = {int(i): float(t) for i, t in zip(idx, times, strict=True)}
        vehicles = []
        for i in range(self.vehicles):
            v: dict[str, Any] = {"id": f"v{i + 1}", "position": _round(vpos[i]),
                                 "speed": self.speed}
            if i in fails:
                v["fails_at"] = round(fails[i], 6)
            vehicles.append(v)
        targets = [
            {"id": f"t{j + 1}", "position": _round(tpos[j]), "reward": round(float(rewards[j]), 6),
             "deadline": round(float(deadlines[j]), 6), "alpha": self.alpha, "beta": self.beta,
             "size": self.size, "appears_at": round(float(appears[j]), 6)}
            for j in range(self.targets)
        ]
        return {
            "format": FORMAT,
            "name": f"{self.name}-s{seed}",
            "description": f"family {self.name} ({asdict(self)}), seed {seed}",
            "mission_time": self.mission_time,
            "vehicles": vehicles,
            "targets": targets,
            "capture": {"d_star": self.d_star, "p_max": self.p_max, "p_min": self.p_min,
                        "decay": self.decay},
            "controller": {"commit_range": self.commit_range},
        }

    def generate(self, seed: int) -> Scenario:
        """Draw the scenario for ``seed``.

        Parameters
        ----------
        seed : int
            Seed of this mission's generator.

        Returns
        -------
        Scenario
            The validated scenario.
        """
        return parse(self.document(seed))


def _round(p: np.ndarray) -> list[float]:
    # Rounded so that saved files are short and reload to exactly the same numbers.
    return [round(float(p[0]), 6), round(float(p[1]), 6)]


def _team(m: int, n: int, suffix: str = "") -> Family:
    """A team-scale family: M vehicles, N targets, area 20 sqrt(N/4), T = 400 (issue 14)."""
    extra: dict[str, Any] = {}
    if "emerging" in suffix:
        extra.update(emerging=n // 4, appear_window=(5.0, 100.0))
    if "failures" in suffix:
        extra.update(failures=max(1, m // 4), fail_window=(10.0, 100.0))
    return Family(f"m{m}n{n}{suffix}", vehicles=m, targets=n, area=20.0 * float(np.sqrt(n / 4)),
                  mission_time=400.0, **extra)


FAMILIES: dict[str, Family] = {
    "m2n4": Family("m2n4"),
    "m2n1": Family("m2n1", targets=1),
    "m2n8": Family("m2n8", targets=8, mission_time=200.0),
    "m2n12": Family("m2n12", targets=12, mission_time=250.0),
    "m2n6-emerging": Family("m2n6-emerging", targets=6, emerging=2, mission_time=150.0),
    "m3n6-failures": Family("m3n6-failures", vehicles=3, targets=6, failures=1,
                            mission_time=150.0),
    "m3n6-emerging-failures": Family("m3n6-emerging-failures", vehicles=3, targets=6,
                                     emerging=2, failures=1, mission_time=150.0),
}
for _m, _n in ((4, 16), (10, 50), (50, 200)):
    for _suffix in ("", "-emerging", "-failures", "-emerging-failures"):
        _fam = _team(_m, _n, _suffix)
        FAMILIES[_fam.name] = _fam

# Families renamed since sweep files were written under the old name: the old name still loads
# (with the old name, so that scenario names and resumed sweeps stay the same).
FAMILY_ALIASES: dict[str, str] = {"m2n6-emerging-failures": "m3n6-emerging-failures"}


def get_family(name: str) -> Family:
    """Look up a registered family.

    Parameters
    ----------
    name : str
        A key of `FAMILIES`.

    Returns
    -------
    Family
        The family.
    """
    if name in FAMILY_ALIASES:
        return dataclasses.replace(FAMILIES[FAMILY_ALIASES[name]], name=name)
    try:
        return FAMILIES[name]
    except KeyError:
        raise OptionError(f"unknown family {name!r} (choose from {', '.join(FAMILIES)})") from None
