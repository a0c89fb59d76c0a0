"""Reading and validating scenario files (format ``crh-scenario/1``) into a `Scenario`.

A scenario is read from JSON or TOML (same schema), every field is checked, and the result is a
frozen `Scenario`. Errors raise `ScenarioError` naming the field path (``targets[3].alpha``) and
the problem. Unknown fields are errors, not warnings: a misspelt optional field
(``apears_at``) would otherwise be silently replaced by its default. The model checks what it
can know: names of things defined elsewhere (a formulation) are checked where those live, when
the scenario is run (`crh_opt.api`) or validated (``crh-opt validate``).
"""

from __future__ import annotations

import json
import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from crh_opt.errors import ScenarioError
from crh_opt.fileio import FORMATS, known_format
from crh_opt.model._fields import (
    check_keys,
    mapping,
    number,
    point,
    sequence,
    string,
    type_name,
    unique,
)
from crh_opt.model.scenario import (
    CAPTURE_FIELDS,
    DEFAULT_COMMIT_RANGE,
    DEFAULT_FORMULATION,
    FORMAT,
    CaptureOverride,
    ControllerConfig,
    Motion,
    PairCapture,
    Scenario,
    Target,
    Vehicle,
    resolve_capture,
)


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
        other = known_format(text)
        if other is not None:  # a sweep's JSONL, say
            raise ScenarioError("", f"this is {FORMATS[other]}, not a scenario", source) from None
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
    top = mapping(data, "")
    given = top.get("format")
    if given != FORMAT and isinstance(given, str) and given in FORMATS:
        # Another of the toolkit's files given as a scenario: say which, not what it lacks.
        raise ScenarioError("format", f"{given!r}: this is {FORMATS[given]}, not a scenario")
    check_keys(
        top,
        "",
        required=("format", "mission_time", "vehicles", "targets"),
        optional=("name", "description", "capture", "controller", "team_size"),
    )
    fmt = top["format"]
    if fmt != FORMAT:
        raise ScenarioError("format", f"unknown format {fmt!r} (this version reads {FORMAT!r})")
    name = string(top.get("name", default_name), "name")
    description = string(top.get("description", ""), "description", allow_empty=True)
    mission_time = number(top["mission_time"], "mission_time", low=0.0, low_open=True)

    vehicles_raw = sequence(top["vehicles"], "vehicles")
    if not vehicles_raw:
        raise ScenarioError("vehicles", "must list at least one vehicle")
    vehicles = tuple(_vehicle(v, f"vehicles[{i}]") for i, v in enumerate(vehicles_raw))
    unique([v.id for v in vehicles], "vehicles")

    targets_raw = sequence(top["targets"], "targets")
    targets = tuple(_target(t, f"targets[{i}]") for i, t in enumerate(targets_raw))
    unique([t.id for t in targets], "targets")

    capture_raw = mapping(top.get("capture", {}), "capture")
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
        p_min = resolve_capture("p_min", cap, scenario.capture)
        p_max = resolve_capture("p_max", cap, scenario.capture)
        if p_min > p_max:
            raise ScenarioError(
                f"targets[{j}].capture", f"resolved p_min {p_min:g} exceeds p_max {p_max:g}"
            )


def _vehicle(raw: Any, path: str) -> Vehicle:
    d = mapping(raw, path)
    check_keys(d, path, required=("id", "position", "speed"),
                optional=("fails_at", "heading", "appears_at"))
    fails_at = d.get("fails_at")
    appears_at = number(d.get("appears_at", 0.0), f"{path}.appears_at", low=0.0)
    fails = None if fails_at is None else number(fails_at, f"{path}.fails_at", low=0.0)
    if fails is not None and appears_at > 0.0 and fails <= appears_at:
        raise ScenarioError(f"{path}.fails_at",
                            f"must be after appears_at {appears_at:g}, got {fails:g}")
    return Vehicle(
        id=string(d["id"], f"{path}.id"),
        position=point(d["position"], f"{path}.position"),
        speed=number(d["speed"], f"{path}.speed", low=0.0, low_open=True),
        fails_at=fails,
        heading=number(d.get("heading", 0.0), f"{path}.heading"),
        appears_at=appears_at,
    )


def _target(raw: Any, path: str) -> Target:
    d = mapping(raw, path)
    check_keys(
        d,
        path,
        required=("id", "position", "reward", "deadline", "alpha", "beta", "size"),
        optional=("appears_at", "capture", "disappears_at", "team_size", "motion"),
    )
    appears_at = number(d.get("appears_at", 0.0), f"{path}.appears_at", low=0.0)
    disappears_at = None
    if "disappears_at" in d:
        disappears_at = number(d["disappears_at"], f"{path}.disappears_at", low=0.0)
        if disappears_at <= appears_at:
            raise ScenarioError(f"{path}.disappears_at",
                                f"must be after appears_at {appears_at:g}, got {disappears_at:g}")
    team_size = _count(d["team_size"], f"{path}.team_size", low=2) if "team_size" in d else None
    motion = _motion(d["motion"], f"{path}.motion", appears_at) if "motion" in d else None
    return Target(
        id=string(d["id"], f"{path}.id"),
        position=point(d["position"], f"{path}.position"),
        reward=number(d["reward"], f"{path}.reward", low=0.0, low_open=True),
        deadline=number(d["deadline"], f"{path}.deadline", low=0.0, low_open=True),
        alpha=number(d["alpha"], f"{path}.alpha", low=0.0, low_open=True, high=1.0),
        beta=number(d["beta"], f"{path}.beta", low=0.0, low_open=True),
        size=number(d["size"], f"{path}.size", low=0.0, low_open=True),
        appears_at=appears_at,
        capture=_capture(mapping(d.get("capture", {}), f"{path}.capture"), f"{path}.capture"),
        disappears_at=disappears_at,
        team_size=team_size,
        motion=motion,
    )


def _motion(raw: Any, path: str, appears_at: float) -> Motion:
    d = mapping(raw, path)
    check_keys(d, path, required=(), optional=("velocity", "path"))
    if ("velocity" in d) == ("path" in d):
        raise ScenarioError(path, "must give exactly one of velocity or path")
    if "velocity" in d:
        return Motion(velocity=point(d["velocity"], f"{path}.velocity"))
    items = sequence(d["path"], f"{path}.path")
    if not items:
        raise ScenarioError(f"{path}.path", "must list at least one waypoint")
    waypoints = []
    prev = appears_at
    for i, item in enumerate(items):
        p = f"{path}.path[{i}]"
        w = mapping(item, p)
        check_keys(w, p, required=("time", "position"), optional=())
        t = number(w["time"], f"{p}.time", low=0.0)
        if t <= prev:
            what = "appears_at" if i == 0 else "the previous waypoint's time"
            raise ScenarioError(f"{p}.time", f"must be after {what} {prev:g}, got {t:g}")
        waypoints.append((t, point(w["position"], f"{p}.position")))
        prev = t
    return Motion(path=tuple(waypoints))


def _count(value: Any, path: str, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or value != int(value):
        raise ScenarioError(path, f"must be a whole number, got {type_name(value)}"
                            if not isinstance(value, (int, float)) or isinstance(value, bool)
                            else f"must be a whole number, got {value:g}")
    if value < low:
        raise ScenarioError(path, f"must be >= {low}, got {int(value)}")
    return int(value)


def _capture(d: Mapping[str, Any], path: str, allow_pairs: bool = False) -> CaptureOverride:
    optional = (*CAPTURE_FIELDS, "pairs") if allow_pairs else CAPTURE_FIELDS
    check_keys(d, path, required=(), optional=optional)
    return _override_values(d, path)


def _override_values(d: Mapping[str, Any], path: str) -> CaptureOverride:
    values: dict[str, float] = {}
    if "d_star" in d:
        values["d_star"] = number(d["d_star"], f"{path}.d_star", low=0.0)
    if "p_max" in d:
        values["p_max"] = number(d["p_max"], f"{path}.p_max", low=0.0, high=1.0)
    if "p_min" in d:
        values["p_min"] = number(d["p_min"], f"{path}.p_min", low=0.0, high=1.0)
    if "decay" in d:
        values["decay"] = number(d["decay"], f"{path}.decay", low=0.0, low_open=True)
    if "p_min" in values and "p_max" in values and values["p_min"] > values["p_max"]:
        raise ScenarioError(
            f"{path}.p_min", f"{values['p_min']:g} exceeds p_max {values['p_max']:g}"
        )
    return CaptureOverride(**values)


def _pairs(raw: Any, path: str, vehicle_ids: Sequence[str]) -> tuple[PairCapture, ...]:
    seen: dict[frozenset[str], int] = {}
    out = []
    for i, item in enumerate(sequence(raw, path)):
        p = f"{path}[{i}]"
        d = mapping(item, p)
        check_keys(d, p, required=("vehicles",), optional=CAPTURE_FIELDS)
        ids = sequence(d["vehicles"], f"{p}.vehicles")
        if len(ids) != 2:
            raise ScenarioError(f"{p}.vehicles", f"must name exactly 2 vehicles, got {len(ids)}")
        a = string(ids[0], f"{p}.vehicles[0]")
        b = string(ids[1], f"{p}.vehicles[1]")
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
    d = mapping(raw, path)
    check_keys(d, path, required=(), optional=("commit_range", "formulation", "target_motion"))
    formulation = string(d.get("formulation", DEFAULT_FORMULATION), f"{path}.formulation")
    motion = string(d.get("target_motion", "observed"), f"{path}.target_motion")
    if motion not in ("observed", "known"):
        raise ScenarioError(f"{path}.target_motion",
                            f"must be 'observed' or 'known', got {motion!r}")
    return ControllerConfig(
        commit_range=number(d.get("commit_range", DEFAULT_COMMIT_RANGE), f"{path}.commit_range",
                            low=0.0),
        formulation=formulation,
        target_motion=motion,
    )


