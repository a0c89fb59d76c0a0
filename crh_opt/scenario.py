"""Scenario files (format ``crh-scenario/1``): parsing, validation and the immutable `Scenario`.

A scenario is read from JSON or TOML (same schema), every field is checked, and the result is a
frozen `Scenario` whose arrays are read-only. Errors raise `ScenarioError` naming the field path
(``targets[3].alpha``) and the problem. Unknown fields are errors, not warnings: a misspelt
optional field (``apears_at``) would otherwise be silently replaced by its default.

Capture-parameter precedence (field by field, most specific first):

1. ``capture.pairs`` entry for the unordered vehicle pair,
2. the target's own ``capture`` object,
3. the global ``capture`` object,
4. the paper's values (``d_star=2, p_max=1, p_min=0, decay=2``).

So a pair's capability (Section II-A's heterogeneity) beats a target's override, which beats the
mission default; a field absent at one level falls through to the next.
"""

from __future__ import annotations

import difflib
import json
import math
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from crh_opt.errors import ScenarioError

FORMAT = "crh-scenario/1"
CAPTURE_FIELDS = ("d_star", "p_max", "p_min", "decay")
PAPER_CAPTURE = {"d_star": 2.0, "p_max": 1.0, "p_min": 0.0, "decay": 2.0}


@dataclass(frozen=True)
class Vehicle:
    """A vehicle: constant speed ``speed`` along its heading, dynamics (1).

    ``heading`` (radians, default 0) is the initial heading: what the vehicle flies while no
    target is present, and the reference of a direction-change cost. The vehicle is in the
    mission on [``appears_at``, ``fails_at``): it joins at ``position`` at ``appears_at``.
    """

    id: str
    position: tuple[float, float]
    speed: float
    fails_at: float | None = None
    heading: float = 0.0
    appears_at: float = 0.0


@dataclass(frozen=True)
class CaptureOverride:
    """Capture parameters set at one level of the precedence; ``None`` falls through."""

    d_star: float | None = None
    p_max: float | None = None
    p_min: float | None = None
    decay: float | None = None

    def get(self, name: str) -> float | None:
        """Return one field's value, or None when this level does not set it.

        Parameters
        ----------
        name : str
            One of `CAPTURE_FIELDS`.

        Returns
        -------
        float or None
            The value set at this level.
        """
        value: float | None = getattr(self, name)
        return value


@dataclass(frozen=True)
class PairCapture:
    """A capture override for the unordered pair of vehicles ``vehicles``."""

    vehicles: tuple[str, str]
    params: CaptureOverride


@dataclass(frozen=True)
class Motion:
    """A target's motion: piecewise-linear segments from its appearance on.

    ``velocity`` is a constant velocity from ``position`` at ``appears_at``; ``path`` lists
    (time, point) waypoints after ``appears_at``, times increasing: the target moves in straight
    lines from ``position`` at ``appears_at`` through each waypoint at its time, and stays at the
    last one. Exactly one of the two is set.
    """

    velocity: tuple[float, float] | None = None
    path: tuple[tuple[float, tuple[float, float]], ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """The ``motion`` object of the file schema.

        Returns
        -------
        dict
            ``{"velocity": [vx, vy]}`` or ``{"path": [{"time": t, "position": [x, y]}, ...]}``.
        """
        if self.velocity is not None:
            return {"velocity": list(self.velocity)}
        return {"path": [{"time": t, "position": list(q)} for t, q in self.path]}


@dataclass(frozen=True)
class Target:
    """A target: reward (2) with ``reward``=R_max, ``deadline``=D, ``alpha``, ``beta``.

    It is present on [``appears_at``, ``disappears_at``) unless visited first; ``team_size``
    (b, default the scenario's) vehicles are needed for a capture; ``motion`` (default none)
    moves it.
    """

    id: str
    position: tuple[float, float]
    reward: float
    deadline: float
    alpha: float
    beta: float
    size: float
    appears_at: float = 0.0
    capture: CaptureOverride = field(default_factory=CaptureOverride)
    disappears_at: float | None = None
    team_size: int | None = None
    motion: Motion | None = None


@dataclass(frozen=True)
class ControllerConfig:
    """Controller settings carried by the scenario (``controller`` object).

    ``target_motion`` is what the controller knows of moving targets: ``"observed"`` (it plans
    on each target's current position, and replans when a target changes course) or
    ``"known"`` (it plans on the position predicted at the estimated interception).
    """

    commit_range: float = 0.3
    formulation: str = "paper"
    target_motion: str = "observed"


@dataclass(frozen=True)
class CaptureTable:
    """Capture parameters resolved for every (target, vehicle, vehicle) triple.

    Each array has shape (N, M, M) over all of the scenario's targets and vehicles; entry
    ``[j, a, b]`` applies when vehicles ``a`` and ``b`` capture target ``j`` (symmetric in a, b).
    ``single_p_min[j]`` is the probability used when fewer than two vehicles are alive.
    """

    d_star: np.ndarray
    p_max: np.ndarray
    p_min: np.ndarray
    decay: np.ndarray
    single_p_min: np.ndarray


@dataclass(frozen=True)
class Scenario:
    """A validated, immutable mission description. Build it with `load_scenario` or `parse`."""

    name: str
    mission_time: float
    vehicles: tuple[Vehicle, ...]
    targets: tuple[Target, ...]
    capture: CaptureOverride
    pairs: tuple[PairCapture, ...] = ()
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    description: str = ""
    source: str = ""
    team_size: int = 2

    # -- arrays for batch evaluation (read-only, computed once) --------------------------------
    @cached_property
    def vehicle_ids(self) -> tuple[str, ...]:
        """Vehicle ids in file order."""
        return tuple(v.id for v in self.vehicles)

    @cached_property
    def target_ids(self) -> tuple[str, ...]:
        """Target ids in file order."""
        return tuple(t.id for t in self.targets)

    @cached_property
    def vehicle_positions(self) -> np.ndarray:
        """Initial vehicle positions, shape (M, 2)."""
        return _frozen(np.array([v.position for v in self.vehicles], dtype=float).reshape(-1, 2))

    @cached_property
    def speeds(self) -> np.ndarray:
        """Vehicle speeds, shape (M,)."""
        return _frozen(np.array([v.speed for v in self.vehicles], dtype=float))

    @cached_property
    def fail_times(self) -> np.ndarray:
        """Failure time of each vehicle (``inf`` if it never fails), shape (M,)."""
        return _frozen(
            np.array(
                [math.inf if v.fails_at is None else v.fails_at for v in self.vehicles], dtype=float
            )
        )

    @cached_property
    def join_times(self) -> np.ndarray:
        """When each vehicle joins the mission (0 for those present from the start), (M,)."""
        return _frozen(np.array([v.appears_at for v in self.vehicles], dtype=float))

    @cached_property
    def target_positions(self) -> np.ndarray:
        """Target positions as given (where each appears), shape (N, 2)."""
        return _frozen(np.array([t.position for t in self.targets], dtype=float).reshape(-1, 2))

    @cached_property
    def vanish_times(self) -> np.ndarray:
        """When each target disappears unvisited (``inf`` if never), shape (N,)."""
        return _frozen(np.array([math.inf if t.disappears_at is None else t.disappears_at
                                 for t in self.targets], dtype=float))

    @cached_property
    def team_sizes(self) -> np.ndarray:
        """Vehicles each capture needs, b_j >= 2 (the target's, else the scenario's), (N,)."""
        return _frozen(np.array([self.team_size if t.team_size is None else t.team_size
                                 for t in self.targets], dtype=np.int64))

    @cached_property
    def moving(self) -> bool:
        """Whether any target moves."""
        return any(t.motion is not None for t in self.targets)

    @cached_property
    def _segments(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        # Per target, the start times, start points and velocities of its linear segments
        # (a static target has one segment of velocity 0); ragged, padded with +inf starts.
        starts: list[list[float]] = []
        points: list[list[tuple[float, float]]] = []
        vels: list[list[tuple[float, float]]] = []
        for t in self.targets:
            t0, q0 = t.appears_at, t.position
            if t.motion is None:
                starts.append([-math.inf])
                points.append([q0])
                vels.append([(0.0, 0.0)])
            elif t.motion.velocity is not None:
                starts.append([-math.inf])
                v = t.motion.velocity
                # Anchored at the appearance: position(t) = q0 + v (t - t0), also before it.
                points.append([(q0[0] - v[0] * t0, q0[1] - v[1] * t0)])
                vels.append([v])
            else:
                st, pt, ve = [-math.inf], [q0], [(0.0, 0.0)]
                prev_t, prev_q = t0, q0
                for tw, qw in t.motion.path:
                    dt = tw - prev_t
                    v = ((qw[0] - prev_q[0]) / dt, (qw[1] - prev_q[1]) / dt)
                    st.append(prev_t)
                    pt.append(prev_q)
                    ve.append(v)
                    prev_t, prev_q = tw, qw
                st.append(prev_t)
                pt.append(prev_q)
                ve.append((0.0, 0.0))
                starts.append(st)
                points.append(pt)
                vels.append(ve)
        width = max((len(x) for x in starts), default=1)
        n = len(self.targets)
        s_arr = np.full((n, width), math.inf)
        p_arr = np.zeros((n, width, 2))
        v_arr = np.zeros((n, width, 2))
        for j in range(n):
            k = len(starts[j])
            s_arr[j, :k] = starts[j]
            p_arr[j, :k] = points[j]
            v_arr[j, :k] = vels[j]
        anchor = s_arr.copy()
        anchor[:, 0] = np.where(np.isfinite(anchor[:, 0]), anchor[:, 0], 0.0)
        # A static target's or a constant-velocity target's one segment is anchored at time 0.
        return (_frozen(s_arr), _frozen(p_arr), _frozen(v_arr), _frozen(anchor))

    def _segment_index(self, t: float | np.ndarray) -> np.ndarray:
        starts = self._segments[0]
        return np.maximum((starts <= np.reshape(t, (-1, 1))).sum(axis=1) - 1, 0)

    def target_positions_at(self, t: float | np.ndarray) -> np.ndarray:
        """Every target's position at time ``t``, shape (N, 2) (moving targets: `Motion`).

        Parameters
        ----------
        t : float or numpy.ndarray
            Mission time, or one time per target, shape (N,).

        Returns
        -------
        numpy.ndarray
            Positions (target j at ``t`` or ``t[j]``); `target_positions` for static targets.
        """
        if not self.moving:
            return self.target_positions
        _starts, points, vels, anchor = self._segments
        k = self._segment_index(t)
        j = np.arange(len(self.targets))
        return points[j, k] + vels[j, k] * (np.asarray(t, dtype=float) - anchor[j, k])[:, None]

    def target_velocities_at(self, t: float) -> np.ndarray:
        """Every target's velocity on its segment at ``t`` (the segment starting at t), (N, 2).

        Parameters
        ----------
        t : float
            Mission time.

        Returns
        -------
        numpy.ndarray
            Velocities (zeros for static targets).
        """
        if not self.moving:
            return np.zeros((len(self.targets), 2))
        k = self._segment_index(t)
        return self._segments[2][np.arange(len(self.targets)), k].copy()

    def next_motion_change(self, t: float) -> np.ndarray:
        """Each target's next change of motion segment strictly after ``t`` (``inf``: none), (N,).

        Parameters
        ----------
        t : float
            Mission time.

        Returns
        -------
        numpy.ndarray
            Times.
        """
        if not self.moving:
            return np.full(len(self.targets), math.inf)
        starts = self._segments[0]
        later = np.where(starts > t, starts, math.inf)
        return later.min(axis=1)

    def target_array(self, name: str) -> np.ndarray:
        """One numeric target field as a read-only (N,) array.

        Parameters
        ----------
        name : str
            A numeric `Target` field: ``reward``, ``deadline``, ``alpha``, ``beta``, ``size``
            or ``appears_at``.

        Returns
        -------
        numpy.ndarray
            The field for every target, in file order.
        """
        return _frozen(np.array([getattr(t, name) for t in self.targets], dtype=float))

    @cached_property
    def capture_table(self) -> CaptureTable:
        """Capture parameters for every (target, vehicle pair), by the documented precedence."""
        n, m = len(self.targets), len(self.vehicles)
        index = {vid: i for i, vid in enumerate(self.vehicle_ids)}
        arrays = {}
        for name in CAPTURE_FIELDS:
            base = np.empty((n, m, m))
            for j, target in enumerate(self.targets):
                base[j] = _resolve(name, target.capture, self.capture)
            for pair in self.pairs:
                value = pair.params.get(name)
                if value is not None:
                    a, b = index[pair.vehicles[0]], index[pair.vehicles[1]]
                    base[:, a, b] = base[:, b, a] = value
            arrays[name] = _frozen(base)
        single = np.array([_resolve("p_min", t.capture, self.capture) for t in self.targets])
        return CaptureTable(single_p_min=_frozen(single), **arrays)

    def to_dict(self) -> dict[str, Any]:
        """Return the scenario as a plain dict in the file schema (round-trips through `parse`)."""
        out: dict[str, Any] = {"format": FORMAT, "name": self.name}
        if self.description:
            out["description"] = self.description
        out["mission_time"] = self.mission_time
        out["vehicles"] = []
        for v in self.vehicles:
            vd: dict[str, Any] = {
                "id": v.id,
                "position": list(v.position),
                "speed": v.speed,
                "heading": v.heading,
            }
            if v.fails_at is not None:
                vd["fails_at"] = v.fails_at
            if v.appears_at:
                vd["appears_at"] = v.appears_at
            out["vehicles"].append(vd)
        out["targets"] = []
        for t in self.targets:
            td: dict[str, Any] = {
                "id": t.id,
                "position": list(t.position),
                "reward": t.reward,
                "deadline": t.deadline,
                "alpha": t.alpha,
                "beta": t.beta,
                "size": t.size,
                "appears_at": t.appears_at,
            }
            if t.disappears_at is not None:
                td["disappears_at"] = t.disappears_at
            if t.team_size is not None:
                td["team_size"] = t.team_size
            if t.motion is not None:
                td["motion"] = t.motion.to_dict()
            cap = _override_dict(t.capture)
            if cap:
                td["capture"] = cap
            out["targets"].append(td)
        capture = _override_dict(self.capture)
        if self.pairs:
            capture["pairs"] = [
                {"vehicles": list(p.vehicles), **_override_dict(p.params)} for p in self.pairs
            ]
        out["capture"] = capture
        out["controller"] = {
            "commit_range": self.controller.commit_range,
            "formulation": self.controller.formulation,
        }
        if self.controller.target_motion != "observed":
            out["controller"]["target_motion"] = self.controller.target_motion
        if self.team_size != 2:
            out["team_size"] = self.team_size
        return out


def _frozen(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


def _resolve(name: str, *levels: CaptureOverride) -> float:
    for level in levels:
        value = level.get(name)
        if value is not None:
            return value
    return PAPER_CAPTURE[name]


def _override_dict(override: CaptureOverride) -> dict[str, Any]:
    return {k: override.get(k) for k in CAPTURE_FIELDS if override.get(k) is not None}


# ---------------------------------------------------------------------------------------------
# Parsing and validation
# ---------------------------------------------------------------------------------------------


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file (``.json`` or ``.toml``).

    Parameters
    ----------
    path : str or Path
        The file to read. The schema is documented in ``docs/scenario-format.md``.

    Returns
    -------
    Scenario
        The validated scenario.

    Raises
    ------
    ScenarioError
        If the file cannot be read or parsed, or any field is missing or invalid.
    """
    path = Path(path)
    source = str(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise ScenarioError("", f"cannot read file ({exc.strerror or exc})", source) from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ScenarioError("", "file is not UTF-8 text", source) from None
    try:
        if path.suffix.lower() == ".toml":
            data: Any = tomllib.loads(text)
        else:
            data = json.loads(text, parse_constant=_reject_constant)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError("", f"invalid TOML ({exc})", source) from None
    except json.JSONDecodeError as exc:
        raise ScenarioError(
            "", f"invalid JSON at line {exc.lineno} column {exc.colno} ({exc.msg})", source
        ) from None
    except ValueError as exc:
        raise ScenarioError("", str(exc), source) from None
    try:
        return parse(data, source=source, default_name=path.stem)
    except ScenarioError as exc:
        raise exc.with_source(source) from None
    except RecursionError:
        raise ScenarioError("", "document is nested too deeply", source) from None


def _reject_constant(name: str) -> float:
    raise ValueError(f"invalid JSON: {name} is not a number a scenario may contain")


def parse(data: Any, source: str = "", default_name: str = "scenario") -> Scenario:
    """Validate a scenario given as a plain dict (the decoded JSON/TOML document).

    Parameters
    ----------
    data : Any
        The decoded document.
    source : str
        File name recorded in the scenario and in error messages.
    default_name : str
        Name used when the document has no ``name`` field.

    Returns
    -------
    Scenario
        The validated scenario.
    """
    top = _mapping(data, "")
    _check_keys(
        top,
        "",
        required=("format", "mission_time", "vehicles", "targets"),
        optional=("name", "description", "capture", "controller", "team_size"),
    )
    fmt = top["format"]
    if fmt != FORMAT:
        raise ScenarioError("format", f"unknown format {fmt!r} (this version reads {FORMAT!r})")
    name = _string(top.get("name", default_name), "name")
    description = _string(top.get("description", ""), "description", allow_empty=True)
    mission_time = _number(top["mission_time"], "mission_time", low=0.0, low_open=True)

    vehicles_raw = _sequence(top["vehicles"], "vehicles")
    if not vehicles_raw:
        raise ScenarioError("vehicles", "must list at least one vehicle")
    vehicles = tuple(_vehicle(v, f"vehicles[{i}]") for i, v in enumerate(vehicles_raw))
    _unique([v.id for v in vehicles], "vehicles")

    targets_raw = _sequence(top["targets"], "targets")
    targets = tuple(_target(t, f"targets[{i}]") for i, t in enumerate(targets_raw))
    _unique([t.id for t in targets], "targets")

    capture_raw = _mapping(top.get("capture", {}), "capture")
    capture = _capture(capture_raw, "capture", allow_pairs=True)
    vehicle_ids = [v.id for v in vehicles]
    pairs = _pairs(capture_raw.get("pairs", []), "capture.pairs", vehicle_ids)
    controller = _controller(top.get("controller", {}), "controller")
    team_size = _count(top.get("team_size", 2), "team_size", low=2)

    scenario = Scenario(
        name=name,
        mission_time=mission_time,
        vehicles=vehicles,
        targets=targets,
        capture=capture,
        pairs=pairs,
        controller=controller,
        description=description,
        source=source,
        team_size=team_size,
    )
    _check_probabilities(scenario)
    return scenario


def _check_probabilities(scenario: Scenario) -> None:
    """p_min <= p_max must hold after merging every level, not only within each level."""
    table = scenario.capture_table
    bad = np.argwhere(table.p_min > table.p_max + 1e-15)
    for j, a, b in bad:
        if a == b:
            continue
        pair = f"{scenario.vehicle_ids[a]}, {scenario.vehicle_ids[b]}"
        raise ScenarioError(
            f"targets[{j}].capture",
            f"resolved p_min {table.p_min[j, a, b]:g} exceeds p_max {table.p_max[j, a, b]:g} "
            f"for vehicles ({pair})",
        )
    for j in range(len(scenario.targets)):
        cap = scenario.targets[j].capture
        p_min = _resolve("p_min", cap, scenario.capture)
        p_max = _resolve("p_max", cap, scenario.capture)
        if p_min > p_max:
            raise ScenarioError(
                f"targets[{j}].capture", f"resolved p_min {p_min:g} exceeds p_max {p_max:g}"
            )


def _vehicle(raw: Any, path: str) -> Vehicle:
    d = _mapping(raw, path)
    _check_keys(d, path, required=("id", "position", "speed"),
                optional=("fails_at", "heading", "appears_at"))
    fails_at = d.get("fails_at")
    appears_at = _number(d.get("appears_at", 0.0), f"{path}.appears_at", low=0.0)
    fails = None if fails_at is None else _number(fails_at, f"{path}.fails_at", low=0.0)
    if fails is not None and appears_at > 0.0 and fails <= appears_at:
        raise ScenarioError(f"{path}.fails_at",
                            f"must be after appears_at {appears_at:g}, got {fails:g}")
    return Vehicle(
        id=_string(d["id"], f"{path}.id"),
        position=_point(d["position"], f"{path}.position"),
        speed=_number(d["speed"], f"{path}.speed", low=0.0, low_open=True),
        fails_at=fails,
        heading=_number(d.get("heading", 0.0), f"{path}.heading"),
        appears_at=appears_at,
    )


def _target(raw: Any, path: str) -> Target:
    d = _mapping(raw, path)
    _check_keys(
        d,
        path,
        required=("id", "position", "reward", "deadline", "alpha", "beta", "size"),
        optional=("appears_at", "capture", "disappears_at", "team_size", "motion"),
    )
    appears_at = _number(d.get("appears_at", 0.0), f"{path}.appears_at", low=0.0)
    disappears_at = None
    if "disappears_at" in d:
        disappears_at = _number(d["disappears_at"], f"{path}.disappears_at", low=0.0)
        if disappears_at <= appears_at:
            raise ScenarioError(f"{path}.disappears_at",
                                f"must be after appears_at {appears_at:g}, got {disappears_at:g}")
    team_size = _count(d["team_size"], f"{path}.team_size", low=2) if "team_size" in d else None
    motion = _motion(d["motion"], f"{path}.motion", appears_at) if "motion" in d else None
    return Target(
        id=_string(d["id"], f"{path}.id"),
        position=_point(d["position"], f"{path}.position"),
        reward=_number(d["reward"], f"{path}.reward", low=0.0, low_open=True),
        deadline=_number(d["deadline"], f"{path}.deadline", low=0.0, low_open=True),
        alpha=_number(d["alpha"], f"{path}.alpha", low=0.0, low_open=True, high=1.0),
        beta=_number(d["beta"], f"{path}.beta", low=0.0, low_open=True),
        size=_number(d["size"], f"{path}.size", low=0.0, low_open=True),
        appears_at=appears_at,
        capture=_capture(_mapping(d.get("capture", {}), f"{path}.capture"), f"{path}.capture"),
        disappears_at=disappears_at,
        team_size=team_size,
        motion=motion,
    )


def _motion(raw: Any, path: str, appears_at: float) -> Motion:
    d = _mapping(raw, path)
    _check_keys(d, path, required=(), optional=("velocity", "path"))
    if ("velocity" in d) == ("path" in d):
        raise ScenarioError(path, "must give exactly one of velocity or path")
    if "velocity" in d:
        return Motion(velocity=_point(d["velocity"], f"{path}.velocity"))
    items = _sequence(d["path"], f"{path}.path")
    if not items:
        raise ScenarioError(f"{path}.path", "must list at least one waypoint")
    waypoints = []
    prev = appears_at
    for i, item in enumerate(items):
        p = f"{path}.path[{i}]"
        w = _mapping(item, p)
        _check_keys(w, p, required=("time", "position"), optional=())
        t = _number(w["time"], f"{p}.time", low=0.0)
        if t <= prev:
            what = "appears_at" if i == 0 else "the previous waypoint's time"
            raise ScenarioError(f"{p}.time", f"must be after {what} {prev:g}, got {t:g}")
        waypoints.append((t, _point(w["position"], f"{p}.position")))
        prev = t
    return Motion(path=tuple(waypoints))


def _count(value: Any, path: str, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or value != int(value):
        raise ScenarioError(path, f"must be a whole number, got {_type_name(value)}"
                            if not isinstance(value, (int, float)) or isinstance(value, bool)
                            else f"must be a whole number, got {value:g}")
    if value < low:
        raise ScenarioError(path, f"must be >= {low}, got {int(value)}")
    return int(value)


def _capture(d: Mapping[str, Any], path: str, allow_pairs: bool = False) -> CaptureOverride:
    optional = (*CAPTURE_FIELDS, "pairs") if allow_pairs else CAPTURE_FIELDS
    _check_keys(d, path, required=(), optional=optional)
    return _override_values(d, path)


def _override_values(d: Mapping[str, Any], path: str) -> CaptureOverride:
    values: dict[str, float] = {}
    if "d_star" in d:
        values["d_star"] = _number(d["d_star"], f"{path}.d_star", low=0.0)
    if "p_max" in d:
        values["p_max"] = _number(d["p_max"], f"{path}.p_max", low=0.0, high=1.0)
    if "p_min" in d:
        values["p_min"] = _number(d["p_min"], f"{path}.p_min", low=0.0, high=1.0)
    if "decay" in d:
        values["decay"] = _number(d["decay"], f"{path}.decay", low=0.0, low_open=True)
    if "p_min" in values and "p_max" in values and values["p_min"] > values["p_max"]:
        raise ScenarioError(
            f"{path}.p_min", f"{values['p_min']:g} exceeds p_max {values['p_max']:g}"
        )
    return CaptureOverride(**values)


def _pairs(raw: Any, path: str, vehicle_ids: Sequence[str]) -> tuple[PairCapture, ...]:
    seen: dict[frozenset[str], int] = {}
    out = []
    for i, item in enumerate(_sequence(raw, path)):
        p = f"{path}[{i}]"
        d = _mapping(item, p)
        _check_keys(d, p, required=("vehicles",), optional=CAPTURE_FIELDS)
        ids = _sequence(d["vehicles"], f"{p}.vehicles")
        if len(ids) != 2:
            raise ScenarioError(f"{p}.vehicles", f"must name exactly 2 vehicles, got {len(ids)}")
        a = _string(ids[0], f"{p}.vehicles[0]")
        b = _string(ids[1], f"{p}.vehicles[1]")
        for k, vid in enumerate((a, b)):
            if vid not in vehicle_ids:
                raise ScenarioError(f"{p}.vehicles[{k}]", f"unknown vehicle id {vid!r}")
        if a == b:
            raise ScenarioError(f"{p}.vehicles", f"names vehicle {a!r} twice")
        key = frozenset((a, b))
        if key in seen:
            raise ScenarioError(
                f"{p}.vehicles", f"pair ({a}, {b}) is already given at {path}[{seen[key]}]"
            )
        seen[key] = i
        out.append(PairCapture(vehicles=(a, b), params=_override_values(d, p)))
    return tuple(out)


def _controller(raw: Any, path: str) -> ControllerConfig:
    # Imported here: the formulation registry is part of the core but is not needed to parse
    # anything else, and importing lazily keeps scenario.py free of import cycles.
    from crh_opt.errors import OptionError
    from crh_opt.formulations import get_formulation

    d = _mapping(raw, path)
    _check_keys(d, path, required=(), optional=("commit_range", "formulation", "target_motion"))
    formulation = _string(d.get("formulation", "paper"), f"{path}.formulation")
    motion = _string(d.get("target_motion", "observed"), f"{path}.target_motion")
    if motion not in ("observed", "known"):
        raise ScenarioError(f"{path}.target_motion",
                            f"must be 'observed' or 'known', got {motion!r}")
    try:
        get_formulation(formulation)
    except OptionError as exc:
        raise ScenarioError(f"{path}.formulation", str(exc)) from None
    return ControllerConfig(
        commit_range=_number(d.get("commit_range", 0.3), f"{path}.commit_range", low=0.0),
        formulation=formulation,
        target_motion=motion,
    )


# -- primitive checks ---------------------------------------------------------------------------


def _type_name(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, (int, float)):
        return "a number"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, Mapping):
        return "an object"
    if isinstance(value, (list, tuple)):
        return "a list"
    return type(value).__name__


def _mapping(value: Any, path: str) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise ScenarioError(path, f"must be an object, got {_type_name(value)}")
    return value


def _sequence(value: Any, path: str) -> Sequence[Any]:
    if not isinstance(value, (list, tuple)):
        raise ScenarioError(path, f"must be a list, got {_type_name(value)}")
    return value


def _check_keys(
    d: Mapping[str, Any], path: str, required: Sequence[str], optional: Sequence[str]
) -> None:
    prefix = f"{path}." if path else ""
    allowed = (*required, *optional)
    unknown = [str(k) for k in d if k not in allowed]
    for key in required:
        if key not in d:
            # A misspelt required field is both missing and unknown; naming only the missing one
            # would send the user looking for a field they think they wrote.
            typo = [k for k in unknown if _close(k, (key,))]
            if typo:
                hint = f"; unknown field {typo[0]!r} is there instead (did you mean {key!r}?)"
            elif unknown:
                hint = f"; unknown field {', '.join(repr(k) for k in unknown)} is there too"
            else:
                hint = ""
            raise ScenarioError(f"{prefix}{key}", f"is required but missing{hint}")
    if unknown:
        names = ", ".join(repr(k) for k in unknown)
        guesses = [f"{k!r} -> {g!r}" for k in unknown if (g := _close(k, allowed))]
        hint = f"did you mean {', '.join(guesses)}? " if guesses else ""
        raise ScenarioError(path or "(top level)",
                            f"unknown field {names} ({hint}allowed: {', '.join(allowed)})")


def _close(name: str, candidates: Sequence[str]) -> str | None:
    """The candidate ``name`` is most likely a misspelling of, if any (for did-you-mean)."""
    match = difflib.get_close_matches(name, candidates, n=1, cutoff=0.75)
    return match[0] if match else None


def _string(value: Any, path: str, allow_empty: bool = False) -> str:
    if not isinstance(value, str):
        raise ScenarioError(path, f"must be a string, got {_type_name(value)}")
    if not allow_empty and not value.strip():
        raise ScenarioError(path, "must not be empty")
    return value


def _number(
    value: Any,
    path: str,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(path, f"must be a number, got {_type_name(value)}")
    try:
        x = float(value)
    except OverflowError:
        raise ScenarioError(path, "is too large to be a finite number") from None
    if not math.isfinite(x):
        raise ScenarioError(path, f"must be finite, got {x}")
    if low is not None and (x <= low if low_open else x < low):
        op = ">" if low_open else ">="
        raise ScenarioError(path, f"must be {op} {low:g}, got {x:g}")
    if high is not None and x > high:
        raise ScenarioError(path, f"must be <= {high:g}, got {x:g}")
    return x


def _point(value: Any, path: str) -> tuple[float, float]:
    seq = _sequence(value, path)
    if len(seq) != 2:
        raise ScenarioError(path, f"must be [x, y], got {len(seq)} numbers")
    return (_number(seq[0], f"{path}[0]"), _number(seq[1], f"{path}[1]"))


def _unique(ids: Sequence[str], path: str) -> None:
    seen: dict[str, int] = {}
    for i, vid in enumerate(ids):
        if vid in seen:
            raise ScenarioError(
                f"{path}[{i}].id", f"duplicate id {vid!r} (also {path}[{seen[vid]}])"
            )
        seen[vid] = i
