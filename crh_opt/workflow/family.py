"""A seeded mission family: `Family`, a frozen, validated parameter set, and how it draws.

`Family.generate(seed)` draws one scenario from ``numpy.random.default_rng(seed)``, so the same
family and seed always give the same mission. The rest of the mission model (moving and
vanishing targets, teams of b per target, vehicles that join, and what the controller knows
of target motion) is drawn by optional parameters that default to "none of it": every family
that does not set them draws exactly the scenario it drew before they existed, from the same
generator stream (their draws come after all earlier ones, and only when set).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from crh_opt.errors import OptionError
from crh_opt.model import DEFAULT_COMMIT_RANGE, FORMAT, Scenario, parse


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
    moving : float
        Fraction of the targets that move (``round(moving * targets)``, halves up, chosen
        uniformly); default 0.
    move_speed : tuple of float
        Range of a moving target's speed as a fraction of the vehicle ``speed`` (uniform); its
        direction is uniform on [0, 2 pi).
    move_path : float
        Fraction of the moving targets that follow a waypoint path (2 or 3 legs, each with its
        own direction and speed) instead of a constant velocity; default 0.
    path_leg : tuple of float
        Range of the duration of each leg of a path (uniform); the first leg starts when the
        target appears, and the target stays at the last waypoint.
    vanishing : float
        Fraction of the targets that disappear unvisited at ``disappears_at``; default 0.
    vanish_after : tuple of float
        Range of ``disappears_at - appears_at`` (uniform, > 0). The default is shorter than the
        default deadlines, so that a target vanishes while it is still worth its full reward:
        a target that vanishes well after its deadline has lost most of its reward anyway (on
        four m4n16 missions, lifetimes drawn in [20, 100] cost under 1 % of the reward).
    team_size : int
        b: vehicles needed for a capture (>= 2, at most ``vehicles``); default 2.
    team_fraction : float
        Fraction of the targets that need ``team_size`` vehicles (the rest need 2); 1 (the
        default) writes it as the scenario's ``team_size``, less as each chosen target's.
    joining : int
        How many vehicles join during the mission (chosen among those that do not fail);
        default 0.
    join_window : tuple of float
        Range of the joining vehicles' ``appears_at`` (uniform).
    target_motion : str
        ``controller.target_motion``: ``"observed"`` (the default) or ``"known"``.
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
    commit_range: float = DEFAULT_COMMIT_RANGE
    moving: float = 0.0
    move_speed: tuple[float, float] = (0.2, 0.5)
    move_path: float = 0.0
    path_leg: tuple[float, float] = (20.0, 60.0)
    vanishing: float = 0.0
    vanish_after: tuple[float, float] = (5.0, 30.0)
    team_size: int = 2
    team_fraction: float = 1.0
    joining: int = 0
    join_window: tuple[float, float] = (10.0, 60.0)
    target_motion: str = "observed"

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
            *(_fraction_check(self, key) for key in _FRACTIONS),
            (0 < self.move_speed[0] <= self.move_speed[1],
             "move_speed range must be 0 < low <= high"),
            (0 < self.path_leg[0] <= self.path_leg[1], "path_leg range must be 0 < low <= high"),
            (0 < self.vanish_after[0] <= self.vanish_after[1],
             "vanish_after range must be 0 < low <= high"),
            (2 <= self.team_size <= max(self.vehicles, 2),
             f"team_size must be in [2, vehicles = {self.vehicles}], got {self.team_size}"),
            (0 <= self.joining <= self.vehicles - self.failures,
             f"joining must be in [0, vehicles - failures = {self.vehicles - self.failures}] "
             f"(a vehicle joins or fails, not both), got {self.joining}"),
            (0 <= self.join_window[0] <= self.join_window[1],
             "join_window range must be 0 <= low <= high"),
            (self.target_motion in ("observed", "known"),
             f"target_motion must be 'observed' or 'known', got {self.target_motion!r}"),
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
        controller: dict[str, Any] = {"commit_range": self.commit_range}
        doc: dict[str, Any] = {
            "format": FORMAT,
            "name": f"{self.name}-s{seed}",
            "description": f"family {self.name} ({self._described()}), seed {seed}",
            "mission_time": self.mission_time,
            "vehicles": vehicles,
            "targets": targets,
            "capture": {"d_star": self.d_star, "p_max": self.p_max, "p_min": self.p_min,
                        "decay": self.decay},
            "controller": controller,
        }
        # The rest of the model, drawn after everything above and only when asked for, so that
        # a family without these features draws the same numbers as before they existed.
        self._draw_motion(rng, targets)
        self._draw_vanishing(rng, targets)
        self._draw_teams(rng, targets, doc)
        self._draw_joins(rng, vehicles, set(fails))
        if self.target_motion != "observed":
            controller["target_motion"] = self.target_motion
        return doc

    def _described(self) -> str:
        """The parameters for the description: every original one, and the model's if set."""
        params = {k: v for k, v in asdict(self).items()
                  if k not in MODEL_DEFAULTS or v != MODEL_DEFAULTS[k]}
        return str(params)

    def _draw_motion(self, rng: np.random.Generator, targets: list[dict[str, Any]]) -> None:
        """Set ``motion`` on the moving targets: constant velocities, then waypoint paths."""
        count = _share(self.moving, self.targets)
        if not count:
            return
        idx = rng.choice(self.targets, size=count, replace=False)
        n_path = _share(self.move_path, count)
        for k, j in enumerate(idx):
            t = targets[int(j)]
            if k >= n_path:
                t["motion"] = {"velocity": self._velocity(rng)}
                continue
            legs = int(rng.integers(2, 4))  # 2 or 3 waypoints
            time, point = float(t["appears_at"]), np.array(t["position"], dtype=float)
            path = []
            for _ in range(legs):
                duration = float(rng.uniform(*self.path_leg))
                point = point + np.array(self._velocity(rng)) * duration
                time = round(time + duration, 6)
                path.append({"time": time, "position": _round(point)})
            t["motion"] = {"path": path}

    def _velocity(self, rng: np.random.Generator) -> list[float]:
        """A velocity of uniform direction and speed in ``move_speed`` x the vehicle speed."""
        speed = float(rng.uniform(*self.move_speed)) * self.speed
        angle = float(rng.uniform(0.0, 2.0 * math.pi))
        return _round(np.array([speed * math.cos(angle), speed * math.sin(angle)]))

    def _draw_vanishing(self, rng: np.random.Generator, targets: list[dict[str, Any]]) -> None:
        """Set ``disappears_at`` (appearance + a draw of ``vanish_after``) on the chosen ones."""
        count = _share(self.vanishing, self.targets)
        if not count:
            return
        idx = rng.choice(self.targets, size=count, replace=False)
        lives = rng.uniform(*self.vanish_after, size=count)
        for j, life in zip(idx, lives, strict=True):
            t = targets[int(j)]
            t["disappears_at"] = round(t["appears_at"] + float(life), 6)

    def _draw_teams(self, rng: np.random.Generator, targets: list[dict[str, Any]],
                    doc: dict[str, Any]) -> None:
        """b: the scenario's ``team_size`` for all targets, or each chosen target's."""
        if self.team_size == 2:
            return
        if self.team_fraction >= 1.0:
            doc["team_size"] = self.team_size
            return
        count = _share(self.team_fraction, self.targets)
        if not count:
            return
        for j in rng.choice(self.targets, size=count, replace=False):
            targets[int(j)]["team_size"] = self.team_size

    def _draw_joins(self, rng: np.random.Generator, vehicles: list[dict[str, Any]],
                    failing: set[int]) -> None:
        """Set ``appears_at`` on ``joining`` vehicles chosen among those that do not fail."""
        if not self.joining:
            return
        pool = [i for i in range(self.vehicles) if i not in failing]
        idx = rng.choice(pool, size=self.joining, replace=False)
        times = rng.uniform(*self.join_window, size=self.joining)
        for i, t in zip(idx, times, strict=True):
            vehicles[int(i)]["appears_at"] = round(float(t), 6)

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


_FRACTIONS = ("moving", "move_path", "vanishing", "team_fraction")


# The mission-model parameters and their defaults ("none of it"): left out of the description
# and of `family_spec` when at their default, so earlier families' scenarios and hashes stay.
MODEL_DEFAULTS: dict[str, Any] = {
    f.name: f.default for f in dataclasses.fields(Family)
    if f.name in ("moving", "move_speed", "move_path", "path_leg", "vanishing", "vanish_after",
                  "team_size", "team_fraction", "joining", "join_window", "target_motion")
}


MODEL_PARAMETERS: tuple[str, ...] = tuple(MODEL_DEFAULTS)
"""The mission-model parameters of `Family`: a family that differs from another only in these
draws the same vehicles and targets from the same seed, with the features added."""


def _fraction_check(family: Family, key: str) -> tuple[bool, str]:
    value = getattr(family, key)
    return (0.0 <= value <= 1.0, f"{key} must be a fraction in [0, 1], got {value:g}")


def _share(fraction: float, n: int) -> int:
    """``round(fraction * n)`` with halves rounded up (not to even)."""
    return math.floor(fraction * n + 0.5)


def _round(p: np.ndarray) -> list[float]:
    # Rounded so that saved files are short and reload to exactly the same numbers.
    return [round(float(p[0]), 6), round(float(p[1]), 6)]
