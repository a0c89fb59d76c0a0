"""Malformed-scenario material shared by the fuzz, scenario, input-error and schema tests.

`BASES` are valid documents to mutate; `REQUIRED`, `OUT_OF_RANGE` and `WRONG_TYPES` say what
breaks a field; `BAD` lists hand-written malformed fields with the error each must get;
`TOML` is a valid scenario in TOML.
"""

from __future__ import annotations

import json
from typing import Any

from conftest import SCENARIOS, make_doc

BASES = [json.loads(p.read_text()) for p in sorted(SCENARIOS.glob("*.json"))] + [make_doc()]


REQUIRED = {
    "": ["format", "mission_time", "vehicles", "targets"],
    "vehicle": ["id", "position", "speed"],
    "target": ["id", "position", "reward", "deadline", "alpha", "beta", "size"],
}


# field -> values that are always out of range for it
OUT_OF_RANGE: dict[str, list[Any]] = {
    "mission_time": [0.0, -1.0],
    "speed": [0.0, -0.5],
    "fails_at": [-1e-9, -3.0],
    "reward": [0.0, -10.0],
    "deadline": [0.0, -1.0],
    "alpha": [0.0, 1.0000001, 2.0, -0.5],
    "beta": [0.0, -1.0],
    "size": [0.0, -0.1],
    "appears_at": [-0.1],
    "d_star": [-1.0],
    "p_max": [1.5, -0.1],
    "p_min": [1.01, -0.2],
    "decay": [0.0, -2.0],
    "commit_range": [-0.3],
}


WRONG_TYPES: list[Any] = ["7", [], {}, None, True, [1.0]]


def numeric_slots(doc: dict[str, Any]) -> list[tuple[Any, str | int, str]]:
    """(container, key, field name) of every numeric field of the document."""
    slots: list[tuple[Any, str | int, str]] = [(doc, "mission_time", "mission_time")]
    for item in doc["vehicles"]:
        slots += [(item, k, k) for k in ("speed", "fails_at") if k in item]
        slots += [(item["position"], 0, "x"), (item["position"], 1, "y")]
    for item in doc["targets"]:
        slots += [(item, k, k) for k in ("reward", "deadline", "alpha", "beta", "size",
                                            "appears_at") if k in item]
        slots += [(item["position"], 0, "x"), (item["position"], 1, "y")]
    for k in ("d_star", "p_max", "p_min", "decay"):
        if k in doc.get("capture", {}):
            slots.append((doc["capture"], k, k))
    if "commit_range" in doc.get("controller", {}):
        slots.append((doc["controller"], "commit_range", "commit_range"))
    return slots


def objects_of(doc: dict[str, Any]) -> list[tuple[dict[str, Any], str]]:
    objs: list[tuple[dict[str, Any], str]] = [(doc, "")]
    objs += [(v, "vehicle") for v in doc["vehicles"]] + [(t, "target") for t in doc["targets"]]
    return objs


BAD: list[tuple[str, Any, str, str]] = [
    # (path into the doc, new value, field named in the error, words in the error)
    ("format", "crh-scenario/9", "format", "unknown format"),
    ("mission_time", -1.0, "mission_time", "> 0"),
    ("mission_time", "60", "mission_time", "must be a number"),
    ("mission_time", True, "mission_time", "must be a number"),
    ("vehicles", [], "vehicles", "at least one"),
    ("vehicles", {}, "vehicles", "must be a list"),
    ("vehicles.0.speed", -1.0, "vehicles[0].speed", "> 0"),
    ("vehicles.0.speed", 0.0, "vehicles[0].speed", "> 0"),
    ("vehicles.1.id", "v1", "vehicles[1].id", "duplicate id"),
    ("vehicles.0.position", [1.0], "vehicles[0].position", "[x, y]"),
    ("vehicles.0.position", [1.0, None], "vehicles[0].position[1]", "must be a number"),
    ("vehicles.0.fails_at", -2.0, "vehicles[0].fails_at", ">= 0"),
    ("vehicles.0.colour", "red", "vehicles[0]", "unknown field 'colour'"),
    ("targets.0.alpha", 0.0, "targets[0].alpha", "> 0"),
    ("targets.0.alpha", 1.5, "targets[0].alpha", "<= 1"),
    ("targets.0.beta", 0.0, "targets[0].beta", "> 0"),
    ("targets.0.size", -0.1, "targets[0].size", "> 0"),
    ("targets.0.deadline", 0.0, "targets[0].deadline", "> 0"),
    ("targets.0.reward", 0.0, "targets[0].reward", "> 0"),
    ("targets.0.appears_at", -1.0, "targets[0].appears_at", ">= 0"),
    ("targets.0.apears_at", 3.0, "targets[0]", "unknown field 'apears_at'"),
    ("targets.0.capture", {"p_max": 2.0}, "targets[0].capture.p_max", "<= 1"),
    (
        "targets.0.capture",
        {"p_min": 0.5, "p_max": 0.4},
        "targets[0].capture.p_min",
        "exceeds p_max",
    ),
    ("targets.0.capture", {"p_max": 0.4, "d_star": 1.0}, "targets[0].capture", "resolved p_min"),
    ("capture.p_min", 1.5, "capture.p_min", "<= 1"),
    ("capture.d_star", -1.0, "capture.d_star", ">= 0"),
    ("capture.decay", 0.0, "capture.decay", "> 0"),
    (
        "capture.pairs",
        [{"vehicles": ["v1", "v9"]}],
        "capture.pairs[0].vehicles[1]",
        "unknown vehicle",
    ),
    ("capture.pairs", [{"vehicles": ["v1", "v1"]}], "capture.pairs[0].vehicles", "twice"),
    (
        "capture.pairs",
        [{"vehicles": ["v1", "v2"]}, {"vehicles": ["v2", "v1"]}],
        "capture.pairs[1].vehicles",
        "already given",
    ),
    ("controller.commit_range", -0.3, "controller.commit_range", ">= 0"),
    ("extra", 1, "(top level)", "unknown field 'extra'"),
]


def set_field(doc: Any, where: str, value: Any) -> None:
    keys = where.split(".")
    node = doc
    for key in keys[:-1]:
        node = node[int(key)] if key.isdigit() else node.setdefault(key, {})
    last = keys[-1]
    if last.isdigit():
        node[int(last)] = value
    else:
        node[last] = value


TOML = """\
format = "crh-scenario/1"
name = "my_mission"
mission_time = 100.0

[[vehicles]]
id = "v1"
position = [0.0, 0.0]
speed = 1.0

[[vehicles]]
id = "v2"
position = [0.0, 4.0]
speed = 1.0

[[targets]]
id = "t1"
position = [10.0, 0.0]
reward = 50.0
deadline = 30.0
alpha = 0.5
beta = 0.1
size = 0.1
"""
