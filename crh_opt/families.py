"""Seeded scenario families: random missions for sweeps and formulation studies.

A `Family` is a frozen, validated parameter set; `Family.generate(seed)` draws one scenario from
``numpy.random.default_rng(seed)`` (so the same family and seed always give the same mission).
`FAMILIES` names the families used by the shipped sweeps and reports.

A researcher's own family needs no registration: `resolve_family` reads a TOML file of `Family`
parameters (``my_family.toml``) or derives a family from a registered one
(``m4n16:targets=20,mission_time=300``), and `family_spec` / `family_from_spec` carry a family's
resolved parameters as JSON text, which is what sweep tasks send to Dask workers and what sweep
rows record.

The rest of the mission model (moving and vanishing targets, teams of b per target, vehicles
that join, and what the controller knows of target motion) is drawn by optional parameters that
default to "none of it": every family that does not set them draws exactly the scenario it drew
before they existed, from the same generator stream (their draws come after all earlier ones,
and only when set).
"""

from __future__ import annotations

import dataclasses
import difflib
import hashlib
import json
import math
import tomllib
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from crh_opt.errors import OptionError, ScenarioError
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
    commit_range: float = 0.3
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
                  if k not in _MODEL_DEFAULTS or v != _MODEL_DEFAULTS[k]}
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
_MODEL_DEFAULTS: dict[str, Any] = {
    f.name: f.default for f in dataclasses.fields(Family)
    if f.name in ("moving", "move_speed", "move_path", "path_leg", "vanishing", "vanish_after",
                  "team_size", "team_fraction", "joining", "join_window", "target_motion")
}


MODEL_PARAMETERS: tuple[str, ...] = tuple(_MODEL_DEFAULTS)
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

# The rest of the mission model at m4n16 scale (area 20 sqrt(N/4), T = 400).
_MODEL_FAMILIES: dict[str, tuple[int, dict[str, Any]]] = {
    "m4n16-moving": (4, {"moving": 0.5, "move_speed": (0.2, 0.5)}),
    "m4n16-moving-known": (4, {"moving": 0.5, "move_speed": (0.2, 0.5),
                               "target_motion": "known"}),
    "m6n16-b3": (6, {"team_size": 3}),
    "m4n16-vanishing": (4, {"vanishing": 0.25}),
    "m4n16-joining": (4, {"joining": 2, "join_window": (10.0, 60.0)}),
}
for _name, (_m, _extra) in _MODEL_FAMILIES.items():
    FAMILIES[_name] = dataclasses.replace(_team(_m, 16), name=_name, **_extra)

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


# -- a researcher's own families: TOML files, overrides, specs --------------------------------

_INTS = ("vehicles", "targets", "emerging", "failures", "team_size", "joining")
_RANGES = ("reward", "deadline", "appear_window", "fail_window", "move_speed", "path_leg",
           "vanish_after", "join_window")
_STRINGS = ("target_motion",)
PARAMETERS: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(Family))
"""Every `Family` parameter, in declaration order (what a family file may set)."""


def family_params(family: Family) -> dict[str, Any]:
    """A family's parameters as a JSON-ready dict (ranges as two-element lists).

    Parameters
    ----------
    family : Family
        The family.

    Returns
    -------
    dict
        Parameter name -> value, every field of `Family` including ``name``.
    """
    return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(family).items()}


def family_spec(family: Family) -> str:
    """The family's resolved parameters as canonical JSON text (picklable, hashable).

    Parameters
    ----------
    family : Family
        The family.

    Returns
    -------
    str
        JSON with sorted keys; `family_from_spec` rebuilds an equal `Family` from it. The
        mission-model parameters (``moving`` ... ``target_motion``) are left out at their
        defaults, so a family that does not use them has the spec (and `family_digest`) it had
        before they existed.
    """
    params = {k: v for k, v in family_params(family).items()
              if k not in _MODEL_DEFAULTS or v != _spec_value(_MODEL_DEFAULTS[k])}
    return json.dumps(params, sort_keys=True, allow_nan=False)


def _spec_value(value: Any) -> Any:
    return list(value) if isinstance(value, tuple) else value


def family_from_spec(spec: str | Mapping[str, Any]) -> Family:
    """Rebuild a family from `family_spec` text (or its decoded dict), e.g. on a Dask worker.

    Parameters
    ----------
    spec : str or Mapping
        Output of `family_spec`, or `family_params`.

    Returns
    -------
    Family
        The family, equal to the one the spec was made from.
    """
    params = json.loads(spec) if isinstance(spec, str) else dict(spec)
    kwargs: dict[str, Any] = {k: tuple(v) if k in _RANGES else v for k, v in params.items()}
    return Family(**kwargs)


def family_digest(family: Family) -> str:
    """A short hash of the family's resolved parameters.

    Parameters
    ----------
    family : Family
        The family.

    Returns
    -------
    str
        12 hex digits of the SHA-256 of `family_spec`.
    """
    return hashlib.sha256(family_spec(family).encode()).hexdigest()[:12]


def is_registered(family: Family) -> bool:
    """Whether ``family`` is a registered family (by name and every parameter).

    Parameters
    ----------
    family : Family
        The family.

    Returns
    -------
    bool
        True when `get_family` of its name returns an equal family.
    """
    if family.name not in FAMILIES and family.name not in FAMILY_ALIASES:
        return False
    return get_family(family.name) == family


def resolve_family(text: str) -> Family:
    """The family named on the command line: registered, derived by overrides, or a TOML file.

    Parameters
    ----------
    text : str
        ``NAME`` (a key of `FAMILIES`), ``NAME:key=value,key=value`` (that family with some
        parameters changed, named by the whole string) or ``FILE.toml`` (`load_family_file`).
        A range parameter (``reward``, ``deadline``, ``appear_window``, ``fail_window``,
        ``move_speed``, ``path_leg``, ``vanish_after``, ``join_window``) is overridden as
        ``low..high``, or as one number for both ends; ``target_motion`` as a bare word
        (``target_motion=known``).

    Returns
    -------
    Family
        The validated family.

    Raises
    ------
    OptionError
        One line naming the family and the parameter, with a did-you-mean for a misspelt one.
    """
    text = text.strip()
    if text.lower().endswith(".toml"):
        return load_family_file(text)
    base_name, sep, overrides = text.partition(":")
    base = get_family(base_name.strip())
    if not sep:
        return base
    where = f"family {text!r}"
    values: dict[str, Any] = family_params(base)
    items = []
    for item in overrides.split(","):
        key, eq, raw = (part.strip() for part in item.partition("="))
        if not eq or not key or not raw:
            raise OptionError(f"{where}: bad override {item.strip()!r} (expected key=value)")
        if key not in PARAMETERS or key == "name":
            raise OptionError(f"{where}: {_unknown_parameter(key)}")
        values[key] = _from_text(raw, key, where)
        items.append(f"{key}={raw}")
    values["name"] = f"{base_name.strip()}:{','.join(items)}"
    return _validated(values, where)


def load_family_file(path: str | Path) -> Family:
    """Read and validate a TOML file of `Family` parameters.

    Every top-level key is a `Family` parameter (``name``, ``vehicles``, ``targets``,
    ``area``, ``mission_time``, ``reward = [low, high]``, ...); a parameter left out keeps its
    default and ``name`` defaults to the file's stem.

    Parameters
    ----------
    path : str or Path
        The ``.toml`` file.

    Returns
    -------
    Family
        The validated family.

    Raises
    ------
    OptionError
        One line naming the file and the parameter: unknown (with a did-you-mean), of the wrong
        type, out of range, or drawing an invalid scenario; also a missing or unparsable file,
        or a file that reuses the name of a registered family with other parameters.
    """
    p = Path(path)
    where = str(path)
    try:
        text = p.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise OptionError(f"{where}: no such family file") from None
    except OSError as exc:
        raise OptionError(f"{where}: cannot read family file ({exc.strerror or exc})") from None
    except UnicodeDecodeError:
        raise OptionError(f"{where}: family file is not UTF-8 text") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise OptionError(f"{where}: invalid TOML ({exc})") from None
    for key in data:
        if key not in PARAMETERS:
            raise OptionError(f"{where}: {_unknown_parameter(key)}")
    values = {**family_params(Family()), "name": p.stem, **data}
    family = _validated(values, where)
    if (family.name in FAMILIES or family.name in FAMILY_ALIASES) and not is_registered(family):
        raise OptionError(f"{where}: name: {family.name!r} is a registered family with other "
                          "parameters; give this family a name of its own")
    return family


def _unknown_parameter(key: str) -> str:
    allowed = [k for k in PARAMETERS if k != "name"]
    match = difflib.get_close_matches(key, PARAMETERS, n=1, cutoff=0.75)
    hint = f"did you mean {match[0]!r}? " if match else ""
    return f"{key}: unknown family parameter ({hint}parameters: {', '.join(allowed)})"


def _from_text(raw: str, key: str, where: str) -> Any:
    """Convert an override's text by the parameter's type (validated by `_validated`)."""
    if key in _STRINGS:
        return raw
    try:
        if key in _INTS:
            return int(raw)
        if key in _RANGES:
            low, dots, high = raw.partition("..")
            return [float(low), float(high if dots else low)]
        return float(raw)
    except ValueError:
        kind = ("an integer" if key in _INTS else "low..high (or one number)" if key in _RANGES
                else "a number")
        raise OptionError(f"{where}: {key}: expected {kind}, got {raw!r}") from None


def _validated(values: Mapping[str, Any], where: str) -> Family:
    """Type-check every parameter, build the family and draw one mission to check it."""
    kwargs: dict[str, Any] = {}
    for key, value in values.items():
        kwargs[key] = _typed(value, key, where)
    try:
        family = Family(**kwargs)
    except OptionError as exc:
        problem = str(exc).removeprefix(f"family {kwargs.get('name')}: ")
        raise OptionError(f"{where}: {problem}") from None
    try:
        family.generate(0)
    except ScenarioError as exc:
        # Family checks only its own ranges; the scenario validator checks the rest (alpha,
        # p_max, ...). Name the family parameter behind the scenario field.
        leaf = exc.field.rsplit(".", 1)[-1]
        name = leaf if leaf in PARAMETERS else exc.field or "(family)"
        raise OptionError(f"{where}: {name}: {exc.problem}") from None
    return family


def _typed(value: Any, key: str, where: str) -> Any:
    what = f"{where}: {key}"
    if key == "name":
        if not isinstance(value, str) or not value.strip():
            raise OptionError(f"{what}: must be a non-empty string, got {value!r}")
        return value
    if key in _STRINGS:
        if not isinstance(value, str):
            raise OptionError(f"{what}: must be a string, got {value!r}")
        return value
    if key in _RANGES:
        if (not isinstance(value, (list, tuple)) or len(value) != 2
                or not all(_is_number(v) for v in value)):
            raise OptionError(f"{what}: must be [low, high] (two numbers), got {value!r}")
        return (float(value[0]), float(value[1]))
    if key in _INTS:
        if isinstance(value, bool) or not isinstance(value, int):
            raise OptionError(f"{what}: must be an integer, got {value!r}")
        return value
    if not _is_number(value):
        raise OptionError(f"{what}: must be a finite number, got {value!r}")
    return float(value)


def _is_number(value: Any) -> bool:
    return (not isinstance(value, bool) and isinstance(value, (int, float))
            and math.isfinite(float(value)))
