"""JSON Schemas of the file formats (`crh_opt.schemas`, ``crh-opt schema NAME``).

The scenario schema must agree with the reader (`crh_opt.model.scenario.parse`): every shipped
scenario validates, and the invalid inputs the other tests use (the ``BAD`` table of
test_scenario.py, the misspellings of test_input_errors.py, and the mutation kinds of
test_fuzz.py, enumerated here without hypothesis) are refused by both, except the kinds a JSON
Schema cannot express, which are skipped by name with the reason (`NOT_EXPRESSIBLE`,
`FUZZ_KINDS_NOT_EXPRESSIBLE`). The fields of the mission model (moving and vanishing targets,
teams of b, vehicles that join, ``controller.target_motion``) get the same treatment: documents
using every one of them pass both checks (`MODEL_VALID`), and each malformed value the reader
refuses (`MODEL_BAD`) is refused by the schema too, except the cross-field checks skipped by
name in `MODEL_NOT_EXPRESSIBLE`. The result and bound schemas must accept what ``crh-opt
simulate`` and ``crh-opt bound`` write (a mission with every model feature included), and
refuse broken documents.
"""

from __future__ import annotations

import copy
import json
import tomllib
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import (
    DATA,
    ROOT,
    SCENARIOS,
    CliRun,
    assert_clean_error,
    make_doc,
    target,
    vehicle,
)
from helpers.mutations import (
    BAD,
    BASES,
    OUT_OF_RANGE,
    REQUIRED,
    TOML,
    WRONG_TYPES,
    numeric_slots,
    objects_of,
    set_field,
)
from jsonschema import Draft202012Validator

from crh_opt import ScenarioError, parse, simulate
from crh_opt.model.state import MissionState
from crh_opt.schemas import NAMES, load_schema, schema_text
from crh_opt.sim import Decision
from crh_opt.sim.simulator import run_mission

Cli = Callable[..., CliRun]
FIG3 = str(SCENARIOS / "paper_fig3.json")
FIG4 = str(SCENARIOS / "paper_fig4.json")

# BAD entries (test_scenario.py) that the reader refuses for a reason a JSON Schema cannot state:
# it checks one value at a time against fixed rules, so it cannot compare two fields, compare
# one item's field with another item's, or consult the (plugin-extensible) formulation registry.
NOT_EXPRESSIBLE: dict[tuple[str, str], str] = {
    ("vehicles.1.id", "'v1'"): "cross-item: ids unique within a list (uniqueItems compares "
                               "whole items)",
    ("targets.0.capture", "{'p_min': 0.5, 'p_max': 0.4}"): "cross-field: p_min <= p_max",
    ("targets.0.capture", "{'p_max': 0.4, 'd_star': 1.0}"): "cross-level: p_min <= p_max after "
                                                            "merging the capture precedence",
    ("capture.pairs", "[{'vehicles': ['v1', 'v9']}]"): "cross-field: a pair names vehicles "
                                                       "of the scenario",
    ("capture.pairs", "[{'vehicles': ['v1', 'v2']}, {'vehicles': ['v2', 'v1']}]"):
        "cross-item: each unordered pair at most once",
}
# Mutation kinds of test_fuzz.malformed that no schema can catch, and why.
FUZZ_KINDS_NOT_EXPRESSIBLE = {
    "nonfinite": "NaN and Infinity are not JSON numbers: the reader refuses the tokens while "
                 "decoding, and a decoded NaN compares false with every bound",
    "dup": "cross-item: ids unique within a list",
    "truncate": "not JSON at all: a parse error before any schema applies",
    "bytes": "not UTF-8 text: a decode error before any schema applies",
}
FUZZ_KINDS = ["delete", "type", "range", "unknown", "format", "container", "position"]


@pytest.fixture(scope="module")
def validators() -> dict[str, Draft202012Validator]:
    """One validator per shipped schema."""
    return {name: Draft202012Validator(load_schema(name)) for name in NAMES}


def accepted(doc: Any) -> bool:
    """Whether the reader accepts a decoded scenario document."""
    try:
        parse(doc)
    except ScenarioError:
        return False
    return True


def errors(validator: Draft202012Validator, doc: Any) -> list[str]:
    """The schema's complaints about ``doc``, as ``path: message`` lines."""
    return [f"{'/'.join(map(str, e.absolute_path))}: {e.message}"[:300]
            for e in validator.iter_errors(doc)]


# -- the schemas and the command -------------------------------------------------------------


def test_schemas_are_draft_2020_12(validators: dict[str, Draft202012Validator]) -> None:
    """Each shipped schema is a valid draft 2020-12 schema titled with its format."""
    assert set(NAMES) == {"scenario", "result", "bound"}
    for name, (fmt, _) in NAMES.items():
        schema = load_schema(name)
        Draft202012Validator.check_schema(schema)
        assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
        assert schema["title"] == fmt


def test_package_data_ships_every_schema() -> None:
    """pyproject's package data covers every schema file, so a wheel (not only an editable
    install) has them; and every file in the folder is a listed schema."""
    folder = ROOT / "crh_opt" / "schemas"
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text())
    patterns = pyproject["tool"]["setuptools"]["package-data"]["crh_opt.schemas"]
    shipped = {p.name for pattern in patterns for p in folder.glob(pattern)}
    assert {file for _, file in NAMES.values()} == {p.name for p in folder.glob("*.json")}
    assert shipped == {p.name for p in folder.glob("*.json")}
    assert (folder / "__init__.py").exists()  # a package, so packages.find includes it


@pytest.mark.parametrize("name", list(NAMES))
def test_schema_command_prints_the_shipped_schema(name: str, cli: Cli, tmp_path: Path) -> None:
    """``crh-opt schema NAME`` prints the shipped file; ``--out`` writes the same text."""
    run = cli("schema", name)
    assert run.returncode == 0, run.stderr
    assert run.stdout == schema_text(name) and json.loads(run.stdout) == load_schema(name)
    out = tmp_path / f"{name}.json"
    run = cli("schema", name, "--out", str(out))
    assert run.returncode == 0 and run.stdout == "", run.stderr
    assert out.read_text() == schema_text(name)


def test_schema_command_bad_input(cli: Cli, tmp_path: Path) -> None:
    """An unknown name is one line listing the choices (exit 2); so is an unwritable --out."""
    assert_clean_error(cli("schema", "scenarios"), "unknown schema 'scenarios'",
                       "scenario, result, bound")
    assert_clean_error(cli("schema", "result", "--out", str(tmp_path / "no" / "r.json")),
                       "--out", "does not exist")


# -- scenario schema against the reader --------------------------------------------------------


def scenario_files() -> list[Path]:
    """Every shipped scenario: scenarios/ and tests/data (when there is such a folder)."""
    return sorted(SCENARIOS.glob("*.json")) + sorted(DATA.glob("*.json"))


@pytest.mark.parametrize("path", scenario_files(), ids=lambda p: p.name)
def test_shipped_scenarios_validate(path: Path, validators: dict[str, Draft202012Validator]
                                    ) -> None:
    """A shipped scenario, and what `Scenario.to_dict` writes for it, satisfy the schema."""
    doc = json.loads(path.read_text())
    assert errors(validators["scenario"], doc) == []
    assert errors(validators["scenario"], parse(doc).to_dict()) == []


def test_toml_scenario_validates(validators: dict[str, Draft202012Validator]) -> None:
    """The TOML mission of test_input_errors.py, decoded, satisfies the same schema."""
    assert errors(validators["scenario"], tomllib.loads(TOML)) == []


@pytest.mark.parametrize(
    ("where", "value"),
    [pytest.param(w, v, id=f"{w}={v!r}"[:40],
                  marks=[pytest.mark.skip(reason=NOT_EXPRESSIBLE[(w, repr(v))])]
                  if (w, repr(v)) in NOT_EXPRESSIBLE else [])
     for w, v, _, _ in BAD])
def test_bad_fields_of_test_scenario_are_refused(where: str, value: Any,
                                                 validators: dict[str, Draft202012Validator]
                                                 ) -> None:
    """Every BAD entry the reader refuses field by field is refused by the schema too."""
    doc = make_doc()
    doc["capture"]["p_min"] = 0.5  # as test_bad_field_is_named sets it
    set_field(doc, where, value)
    assert not accepted(doc)
    assert errors(validators["scenario"], doc), f"schema accepts {where} = {value!r}"


def test_skip_list_names_real_cases() -> None:
    """Each NOT_EXPRESSIBLE key is an entry of BAD (a stale key would hide nothing, silently)."""
    keys = {(w, repr(v)) for w, v, _, _ in BAD}
    assert set(NOT_EXPRESSIBLE) <= keys


def test_misspellings_of_test_input_errors_are_refused(
        validators: dict[str, Draft202012Validator]) -> None:
    """The misspelt required and optional fields of test_input_errors.py fail both checks."""
    positon, apears, worth = make_doc(), make_doc(), make_doc()
    positon["vehicles"][1]["positon"] = positon["vehicles"][1].pop("position")
    apears["targets"][0]["apears_at"] = 3.0
    worth["targets"][0]["worth"] = worth["targets"][0].pop("reward")
    for doc in (positon, apears, worth):
        assert not accepted(doc) and errors(validators["scenario"], doc)


# Hand-picked boundary cases: both checks must give the same answer (accept or refuse).
EDGES: list[tuple[str, Any]] = [
    ("name", "   "), ("name", ""), ("name", 3), ("description", ""), ("description", None),
    ("targets", []), ("vehicles.0.fails_at", None), ("vehicles.0.fails_at", 0),
    ("vehicles.0.heading", -7.5), ("vehicles.0.heading", "north"), ("vehicles.0.id", " "),
    ("vehicles.0.position", [1, 2]), ("vehicles.0.position", (1.0, True)),
    ("targets.0.alpha", 1), ("targets.0.appears_at", 0), ("targets.0.capture", {}),
    ("targets.0.capture", {"pairs": []}), ("targets.0.capture", []),
    ("capture.d_star", 0), ("capture.p_max", 0.5), ("capture.p_min", 0.5), ("capture.pairs", []),
    ("capture.pairs", {}), ("capture.pairs", [{"vehicles": ["v1", "v2"], "p_max": 0.9}]),
    ("capture.pairs", [{"vehicles": ["v1", "v2", "v1"]}]), ("capture.pairs", [{"p_max": 0.9}]),
    ("capture.pairs", [{"vehicles": ["v1", 2]}]), ("capture.pairs", [{"vehicles": ["v1", ""]}]),
    ("capture.pairs", [{"vehicles": ["v1", "v2"], "pairs": []}]), ("capture.pairs", ["v1"]),
    ("capture", []), ("controller", []), ("controller.commit_range", 0),
    ("controller.formulation", ""), ("controller.formulation", "turn-cost:turn_weight=3"),
]


@pytest.mark.parametrize(("where", "value"), EDGES, ids=[f"{w}={v!r}"[:40] for w, v in EDGES])
def test_edge_cases_agree_with_the_reader(where: str, value: Any,
                                          validators: dict[str, Draft202012Validator]) -> None:
    """At the boundaries of each rule the schema and the reader agree."""
    doc = make_doc()
    set_field(doc, where, value)
    doc = json.loads(json.dumps(doc))  # as decoded from a file (tuples become lists)
    assert accepted(doc) == (not errors(validators["scenario"], doc)), errors(
        validators["scenario"], doc)


def test_top_level_must_be_an_object(validators: dict[str, Draft202012Validator]) -> None:
    """A document that is not an object fails both checks."""
    for doc in ([], "crh-scenario/1", None, 3):
        assert not accepted(doc) and errors(validators["scenario"], doc)


def _few(slots: list[Any], doc: dict[str, Any]) -> list[int]:
    """Indices of the slots in the top level, capture, controller and the first and last
    vehicle and target (with their positions): every kind of slot, not all 50 targets."""
    keep = [doc, doc.get("capture"), doc.get("controller")]
    for group in ("vehicles", "targets"):
        for item in doc[group][:1] + doc[group][-1:]:
            keep += [item, item["position"]]
    ids = {id(box) for box in keep}
    return [i for i, (box, _, _) in enumerate(slots) if id(box) in ids]


def fuzz_mutations(kind: str) -> Iterator[tuple[str, dict[str, Any]]]:
    """Every mutation of one test_fuzz kind, deterministically, on every fuzz base document."""
    for b, base in enumerate(BASES):
        def fresh(base: dict[str, Any] = base) -> dict[str, Any]:
            return copy.deepcopy(base)

        if kind in ("delete", "unknown"):
            for k, (obj, role) in enumerate(objects_of(base)):
                if role and obj not in base[f"{role}s"][:1] + base[f"{role}s"][-1:]:
                    continue
                keys = REQUIRED[role] if kind == "delete" else ["zz_x"]
                for key in keys:
                    doc = fresh()
                    item = objects_of(doc)[k][0]
                    if kind == "delete":
                        del item[key]
                    else:
                        item[key] = 1
                    yield f"base {b} {role or 'top'} {kind} {key}", doc
            if kind == "unknown":
                for where in ("capture", "controller"):
                    doc = fresh()
                    doc.setdefault(where, {})["zz_x"] = 1
                    yield f"base {b} {where} unknown", doc
        elif kind in ("type", "range"):
            for i in _few(numeric_slots(base), base):
                name = numeric_slots(base)[i][2]
                values = WRONG_TYPES if kind == "type" else OUT_OF_RANGE.get(name, [])
                for value in values:
                    doc = fresh()
                    box, key, _ = numeric_slots(doc)[i]
                    box[key] = copy.deepcopy(value)
                    yield f"base {b} {name} = {value!r}", doc
        elif kind == "format":
            for value in ["", "crh-scenario/2", "CRH-SCENARIO/1", " crh-scenario/1", 1, None]:
                doc = fresh()
                doc["format"] = value
                yield f"base {b} format {value!r}", doc
        elif kind == "container":
            for which in ("vehicles", "targets"):
                for value in ["x", 3, None, {"a": 1}]:
                    doc = fresh()
                    doc[which] = value
                    yield f"base {b} {which} = {value!r}", doc
            for value in ["v", 3, None, []]:
                doc = fresh()
                doc["vehicles"][0] = value
                yield f"base {b} vehicles[0] = {value!r}", doc
        elif kind == "position":
            for group in ("vehicles", "targets"):
                if not base[group]:
                    continue
                for value in [[], [1.0], [1.0, 2.0, 3.0], "1,2", None]:
                    doc = fresh()
                    doc[group][-1]["position"] = value
                    yield f"base {b} {group}[-1].position = {value!r}", doc


@pytest.mark.parametrize("kind", [
    *FUZZ_KINDS,
    *(pytest.param(k, marks=pytest.mark.skip(reason=why))
      for k, why in FUZZ_KINDS_NOT_EXPRESSIBLE.items()),
])
def test_fuzz_mutation_kinds_agree_with_the_reader(
        kind: str, validators: dict[str, Draft202012Validator]) -> None:
    """Each mutation of test_fuzz's vocabulary is accepted by the schema exactly when the
    reader accepts it (nearly all are refused by both)."""
    count = refused = 0
    for label, doc in fuzz_mutations(kind):
        by_reader = accepted(doc)
        by_schema = validators["scenario"].is_valid(doc)
        assert by_reader == by_schema, (label, errors(validators["scenario"], doc))
        count += 1
        refused += not by_reader
    assert count > 0 and refused > 0.9 * count


# -- the mission model's fields against the reader -----------------------------------------------


def model_doc() -> dict[str, Any]:
    """A scenario using every field of the mission model: a vehicle that joins (and fails
    later), a target moving at a constant velocity that needs a team of 3, one that vanishes,
    an emerging one that follows a waypoint path and vanishes later, the scenario's team size
    and known target motion."""
    doc = make_doc(
        vehicles=[vehicle("v1", 0, 0), vehicle("v2", 0, 1.5, appears_at=2.0, fails_at=60.0),
                  vehicle("v3", 0, -4)],
        targets=[target("t1", 10, 0, team_size=3, motion={"velocity": [-0.3, 0.1]}),
                 target("t2", 30, 30, disappears_at=6.0),
                 target("t3", 4, 8, appears_at=1.0, disappears_at=80.0,
                        motion={"path": [{"time": 3.0, "position": [6.0, 8.0]},
                                         {"time": 8.0, "position": [6.0, 4.0]}]})],
        team_size=2)
    doc["controller"] = {"commit_range": 0.3, "formulation": "paper", "target_motion": "known"}
    return doc


def waypoint(time: Any, x: float = 1.0, y: float = 1.0) -> dict[str, Any]:
    """One ``motion.path`` entry."""
    return {"time": time, "position": [x, y]}


# Edits of `model_doc` that both checks accept (boundaries of each new rule included).
MODEL_VALID: list[tuple[str, Any]] = [
    ("team_size", 3), ("team_size", 2.0), ("team_size", 7), ("targets.0.team_size", 4.0),
    ("targets.0.team_size", 2), ("targets.1.team_size", 10),
    ("controller.target_motion", "observed"),
    ("vehicles.1.appears_at", 0), ("vehicles.1.fails_at", None), ("vehicles.1.fails_at", 2.5),
    ("vehicles.0.appears_at", 5.0), ("vehicles.2.appears_at", 99.0),
    ("targets.0.motion", {"velocity": [0, 0]}), ("targets.0.motion", {"velocity": [-3, 1e3]}),
    ("targets.0.motion", {"path": [waypoint(1e-9)]}),
    ("targets.0.motion", {"path": [waypoint(1), waypoint(2.5, -3, 4), waypoint(200)]}),
    ("targets.2.motion", {"path": [waypoint(1.5)]}), ("targets.1.disappears_at", 1e-9),
    ("targets.2.disappears_at", 1.5), ("targets.2.appears_at", 2.9),
]


@pytest.mark.parametrize(("where", "value"), MODEL_VALID,
                         ids=[f"{w}={v!r}"[:40] for w, v in MODEL_VALID])
def test_model_fields_valid_documents(where: str, value: Any,
                                      validators: dict[str, Draft202012Validator]) -> None:
    """Documents using the mission model's fields validate against the schema and load with
    the reader; what `Scenario.to_dict` writes back for them validates too."""
    doc = model_doc()
    set_field(doc, where, value)
    doc = json.loads(json.dumps(doc))
    assert errors(validators["scenario"], doc) == []
    assert errors(validators["scenario"], parse(doc).to_dict()) == []


def test_model_doc_uses_every_new_field(validators: dict[str, Draft202012Validator]) -> None:
    """The base document sets every new field (so the valid cases cover them all), passes both
    checks, and survives `Scenario.to_dict` with every field kept."""
    doc = model_doc()
    assert {"team_size"} <= set(doc) and doc["controller"]["target_motion"] == "known"
    assert {"appears_at", "fails_at"} <= set(doc["vehicles"][1])
    fields = {k for t in doc["targets"] for k in t} | {k for t in doc["targets"]
                                                        for k in t.get("motion", {})}
    assert {"motion", "velocity", "path", "disappears_at", "team_size"} <= fields
    assert errors(validators["scenario"], doc) == []
    written = parse(doc).to_dict()
    assert errors(validators["scenario"], written) == []
    assert written["targets"][0]["motion"] == {"velocity": [-0.3, 0.1]}
    assert written["targets"][2]["motion"]["path"][1] == {"time": 8.0, "position": [6.0, 4.0]}
    assert written["vehicles"][1]["appears_at"] == 2.0
    assert written["controller"]["target_motion"] == "known"


# (path into `model_doc`, new value, field the reader names, words of its error)
MODEL_BAD: list[tuple[str, Any, str, str]] = [
    ("targets.0.motion", {"velocity": [1, 2], "path": [waypoint(5)]}, "targets[0].motion",
     "exactly one of velocity or path"),
    ("targets.0.motion", {}, "targets[0].motion", "exactly one of velocity or path"),
    ("targets.0.motion", None, "targets[0].motion", "must be an object"),
    ("targets.0.motion", [], "targets[0].motion", "must be an object"),
    ("targets.0.motion", {"speed": 1}, "targets[0].motion", "unknown field 'speed'"),
    ("targets.0.motion", {"velocity": [1, 2], "spin": 1}, "targets[0].motion",
     "unknown field 'spin'"),
    ("targets.0.motion", {"velocity": [1]}, "targets[0].motion.velocity", "[x, y]"),
    ("targets.0.motion", {"velocity": [1, "2"]}, "targets[0].motion.velocity[1]",
     "must be a number"),
    ("targets.0.motion", {"path": []}, "targets[0].motion.path", "at least one waypoint"),
    ("targets.0.motion", {"path": {}}, "targets[0].motion.path", "must be a list"),
    ("targets.0.motion", {"path": [5]}, "targets[0].motion.path[0]", "must be an object"),
    ("targets.0.motion", {"path": [{"position": [1, 1]}]}, "targets[0].motion.path[0].time",
     "is required but missing"),
    ("targets.0.motion", {"path": [{"time": 5, "position": [1, 1], "speed": 2}]},
     "targets[0].motion.path[0]", "unknown field 'speed'"),
    ("targets.0.motion", {"path": [waypoint(-1)]}, "targets[0].motion.path[0].time", ">= 0"),
    ("targets.0.motion", {"path": [waypoint(0)]}, "targets[0].motion.path[0].time",
     "must be after appears_at 0"),
    ("targets.0.motion", {"path": [{"time": 5, "position": [1]}]},
     "targets[0].motion.path[0].position", "[x, y]"),
    ("targets.2.motion", {"path": [waypoint(0.5)]}, "targets[2].motion.path[0].time",
     "must be after appears_at 1"),
    ("targets.0.motion", {"path": [waypoint(5), waypoint(4)]}, "targets[0].motion.path[1].time",
     "after the previous waypoint's time"),
    ("targets.0.motion", {"path": [waypoint(5), waypoint(5)]}, "targets[0].motion.path[1].time",
     "after the previous waypoint's time"),
    ("targets.0.disappears_at", 0.0, "targets[0].disappears_at", "must be after appears_at 0"),
    ("targets.0.disappears_at", -1.0, "targets[0].disappears_at", ">= 0"),
    ("targets.0.disappears_at", None, "targets[0].disappears_at", "must be a number"),
    ("targets.2.disappears_at", 0.5, "targets[2].disappears_at", "must be after appears_at 1"),
    ("targets.2.disappears_at", 1.0, "targets[2].disappears_at", "must be after appears_at 1"),
    ("targets.0.team_size", 1, "targets[0].team_size", ">= 2"),
    ("targets.0.team_size", 2.5, "targets[0].team_size", "whole number"),
    ("targets.0.team_size", "3", "targets[0].team_size", "whole number"),
    ("targets.0.team_size", True, "targets[0].team_size", "whole number"),
    ("targets.0.team_size", None, "targets[0].team_size", "whole number"),
    ("team_size", 1, "team_size", ">= 2"),
    ("team_size", 0, "team_size", ">= 2"),
    ("team_size", 3.5, "team_size", "whole number"),
    ("team_size", "2", "team_size", "whole number"),
    ("vehicles.0.appears_at", -1.0, "vehicles[0].appears_at", ">= 0"),
    ("vehicles.0.appears_at", "soon", "vehicles[0].appears_at", "must be a number"),
    ("vehicles.0.appears_at", None, "vehicles[0].appears_at", "must be a number"),
    ("vehicles.1.fails_at", 1.0, "vehicles[1].fails_at", "must be after appears_at 2"),
    ("vehicles.1.fails_at", 2.0, "vehicles[1].fails_at", "must be after appears_at 2"),
    ("controller.target_motion", "psychic", "controller.target_motion",
     "must be 'observed' or 'known'"),
    ("controller.target_motion", "Known", "controller.target_motion",
     "must be 'observed' or 'known'"),
    ("controller.target_motion", "", "controller.target_motion", "must not be empty"),
    ("controller.target_motion", 1, "controller.target_motion", "must be a string"),
]
# MODEL_BAD entries the reader refuses by comparing two fields, which a JSON Schema cannot do
# (it checks one value at a time against fixed bounds). The single-value cases of the same rules
# are expressible and not listed: a waypoint time or disappears_at of 0 is never after
# appears_at >= 0, so the schema's exclusiveMinimum 0 refuses them.
MODEL_NOT_EXPRESSIBLE: dict[tuple[str, str], str] = {
    ("targets.2.motion", repr({"path": [waypoint(0.5)]})):
        "cross-field: a waypoint's time after the target's appears_at",
    ("targets.0.motion", repr({"path": [waypoint(5), waypoint(4)]})):
        "cross-item: waypoint times increasing",
    ("targets.0.motion", repr({"path": [waypoint(5), waypoint(5)]})):
        "cross-item: waypoint times strictly increasing",
    ("targets.2.disappears_at", "0.5"): "cross-field: disappears_at after appears_at",
    ("targets.2.disappears_at", "1.0"): "cross-field: disappears_at strictly after appears_at",
    ("vehicles.1.fails_at", "1.0"): "cross-field: a joining vehicle's fails_at after its "
                                    "appears_at",
    ("vehicles.1.fails_at", "2.0"): "cross-field: a joining vehicle's fails_at strictly after "
                                    "its appears_at",
}


@pytest.mark.parametrize(
    ("where", "value", "field", "words"),
    [pytest.param(w, v, f, m, id=f"{w}={v!r}"[:48],
                  marks=[pytest.mark.skip(reason=MODEL_NOT_EXPRESSIBLE[(w, repr(v))])]
                  if (w, repr(v)) in MODEL_NOT_EXPRESSIBLE else [])
     for w, v, f, m in MODEL_BAD])
def test_model_fields_invalid_documents(where: str, value: Any, field: str, words: str,
                                        validators: dict[str, Draft202012Validator]) -> None:
    """Each malformed mission-model field is refused by the reader with its error (the field
    path and the words) and by the schema."""
    doc = model_doc()
    set_field(doc, where, value)
    doc = json.loads(json.dumps(doc))
    with pytest.raises(ScenarioError) as err:
        parse(doc)
    assert field in str(err.value) and words in str(err.value), str(err.value)
    assert errors(validators["scenario"], doc), f"schema accepts {where} = {value!r}"


def test_model_skip_list_names_real_cases() -> None:
    """Each MODEL_NOT_EXPRESSIBLE key is an entry of MODEL_BAD, and the reader refuses it for
    the cross-field reason named (ordering words: "after")."""
    cases = {(w, repr(v)): m for w, v, _, m in MODEL_BAD}
    assert set(MODEL_NOT_EXPRESSIBLE) <= set(cases)
    assert all("after" in cases[key] for key in MODEL_NOT_EXPRESSIBLE)


def test_model_cross_field_cases_pass_the_schema(
        validators: dict[str, Draft202012Validator]) -> None:
    """The skipped cases really are beyond the schema: it accepts each (so the skip hides no
    structural gap); only the reader refuses them."""
    for w, v, _, _ in MODEL_BAD:
        if (w, repr(v)) not in MODEL_NOT_EXPRESSIBLE:
            continue
        doc = model_doc()
        set_field(doc, w, copy.deepcopy(v))
        assert not accepted(doc)
        assert errors(validators["scenario"], doc) == [], (w, v)


# -- result and bound schemas against what the commands write ----------------------------------


def test_simulate_results_validate(cli: Cli, tmp_path: Path,
                                   validators: dict[str, Draft202012Validator]) -> None:
    """``crh-opt simulate --json`` output validates, with and without timing and sampling."""
    for extra in ((), ("--no-timing", "--sample", "--seed", "3")):
        out = tmp_path / "run.json"
        run = cli("simulate", FIG3, "--json", "--out", str(out), *extra)
        assert run.returncode == 0, run.stderr
        doc = json.loads(out.read_text())
        assert errors(validators["result"], doc) == []
        assert ("success" in doc["captures"][0]) == bool(extra)


def test_result_with_failure_and_emerging_target_validates(
        validators: dict[str, Draft202012Validator]) -> None:
    """A failed vehicle (null positions, a failures entry) and an emerging target validate."""
    doc = make_doc(targets=[target("t1", 10.0, 0.0), target("t2", 3.0, 3.0, appears_at=4.0)])
    doc["vehicles"][1]["fails_at"] = 3.0
    res = json.loads(simulate(parse(doc)).to_json())
    assert res["failures"] == {"v2": 3.0}
    assert any(p is None for row in res["trajectory"]["positions"] for p in row)
    assert errors(validators["result"], res) == []


def test_result_schema_refuses_broken_results(cli: Cli, tmp_path: Path,
                                              validators: dict[str, Draft202012Validator]
                                              ) -> None:
    """Missing, unknown and out-of-range fields of a result are refused."""
    out = tmp_path / "run.json"
    assert cli("simulate", FIG3, "--json", "--out", str(out)).returncode == 0
    good = json.loads(out.read_text())
    breaks: list[Callable[[dict[str, Any]], Any]] = [
        lambda d: d.pop("captures"),
        lambda d: d.update(format="crh-result/2"),
        lambda d: d.update(end_reason="bored"),
        lambda d: d.update(extra=1),
        lambda d: d["captures"][0].update(probability=1.5),
        lambda d: d["steps"][0].pop("status"),
        lambda d: d["stats"].update(steps=-1),
        lambda d: d["trajectory"]["positions"][0].append([1.0]),
    ]
    for k, brk in enumerate(breaks):
        doc = copy.deepcopy(good)
        brk(doc)
        assert errors(validators["result"], doc), f"break {k} accepted"


class _StopAfter:
    """A policy that holds heading 0 and raises KeyboardInterrupt at its ``calls``-th decision
    (what Ctrl-C during a run does)."""

    name = "stop"

    def __init__(self, calls: int, vehicles: int) -> None:
        self.left = calls
        self.vehicles = vehicles

    def decide(self, state: MissionState) -> Decision:
        """Heading 0 for everyone, or the interrupt."""
        self.left -= 1
        if self.left < 0:
            raise KeyboardInterrupt
        return Decision(headings=np.zeros(self.vehicles), duration=1.0)


def model_mission() -> dict[str, Any]:
    """A mission with a vehicle that joins, two moving targets (velocity; path), one that
    vanishes unvisited, and a target that needs a team of three."""
    return make_doc(
        vehicles=[vehicle("v1", 0, 0), vehicle("v2", 0, 3), vehicle("v3", 0, -3, appears_at=2.0)],
        targets=[target("t1", 10, 0, motion={"velocity": [-0.3, 0.2]}, team_size=3),
                 target("t2", 30, 30, disappears_at=6.0),
                 target("t3", 4, 8, appears_at=1.0,
                        motion={"path": [{"time": 3.0, "position": [6.0, 8.0]},
                                         {"time": 8.0, "position": [6.0, 4.0]}]})])


def test_result_with_every_model_feature_validates(
        validators: dict[str, Draft202012Validator]) -> None:
    """A simulated mission with moving targets, a vanished target, a joining vehicle and a
    b = 3 capture writes joins, vanished, trajectory.targets and a capture's team, and its
    document validates, with and without timing and sampled."""
    res = simulate(parse(model_mission()))
    doc = res.to_dict()
    assert doc["joins"] == {"v3": 2.0} and doc["vanished"] == {"t2": 6.0}
    assert len(doc["trajectory"]["targets"]) == len(doc["trajectory"]["times"])
    assert any(c.get("team") == ["v1", "v2", "v3"] for c in doc["captures"])
    assert {c["target"] for c in doc["captures"]} == {"t1", "t3"}
    assert any(p is None for row in doc["trajectory"]["positions"] for p in row)
    assert errors(validators["result"], doc) == []
    assert errors(validators["result"], json.loads(res.to_json(timing=False))) == []
    sampled = simulate(parse(model_mission()), sample=True, seed=4).to_dict()
    assert errors(validators["result"], sampled) == []


def test_interrupted_result_validates(validators: dict[str, Draft202012Validator]) -> None:
    """A run stopped by Ctrl-C is written with end_reason ``interrupted``, which the schema
    knows."""
    sc = parse(model_mission())
    res = run_mission(sc, _StopAfter(3, len(sc.vehicles)))
    assert res.end_reason == "interrupted" and len(res.steps) == 3
    assert errors(validators["result"], res.to_dict()) == []


def test_result_schema_refuses_broken_model_fields(
        validators: dict[str, Draft202012Validator]) -> None:
    """Malformed joins, vanished, target tracks and teams are refused."""
    good = simulate(parse(model_mission())).to_dict(timing=False)
    assert errors(validators["result"], good) == []
    k = next(i for i, c in enumerate(good["captures"]) if "team" in c)
    breaks: list[Callable[[dict[str, Any]], Any]] = [
        lambda d: d["joins"].update(v3=-1.0),
        lambda d: d["joins"].update(v3="soon"),
        lambda d: d.update(joins=[]),
        lambda d: d["vanished"].update(t2=None),
        lambda d: d["trajectory"]["targets"][0].append([1.0]),
        lambda d: d["trajectory"]["targets"][0].__setitem__(0, None),
        lambda d: d["trajectory"].update(targets={}),
        lambda d: d["captures"][k].update(team=["v1", "v2"]),  # a pair writes no team
        lambda d: d["captures"][k].update(team=["v1", "v1", "v2"]),
        lambda d: d["captures"][k].update(team="v1,v2,v3"),
        lambda d: d["captures"][k].update(helpers=["v2"]),
    ]
    for n, brk in enumerate(breaks):
        doc = copy.deepcopy(good)
        brk(doc)
        assert errors(validators["result"], doc), f"break {n} accepted"


def bound_doc(cli: Cli, *args: str) -> dict[str, Any]:
    """The JSON ``crh-opt bound`` prints for ``args``."""
    run = cli("bound", *args, "--json")
    assert run.returncode == 0, run.stderr
    doc: dict[str, Any] = json.loads(run.stdout)
    return doc


def test_bound_documents_validate(cli: Cli, tmp_path: Path,
                                  validators: dict[str, Draft202012Validator]) -> None:
    """Both shapes of ``crh-opt bound --json`` validate: every method (with and without
    timing), one method, and a refused instance (status too_large, bound null)."""
    docs = [bound_doc(cli, FIG4), bound_doc(cli, FIG4, "--no-timing"),
            bound_doc(cli, FIG4, "--method", "exhaustive")]
    many = tmp_path / "many.json"
    many.write_text(json.dumps(make_doc(targets=[target(f"t{k}", k, 3.0) for k in range(12)])))
    docs.append(bound_doc(cli, str(many), "--method", "exhaustive", "--max-targets", "5"))
    assert docs[-1]["status"].startswith("too_large") and docs[-1]["bound"] is None
    # A feature no method models (moving targets): status unsupported, bound null.
    moving = tmp_path / "moving.json"
    moving.write_text(json.dumps(make_doc(targets=[
        target("t1", 10, 0, motion={"velocity": [0.1, 0.0]}), target("t2", 4, 4)])))
    docs.append(bound_doc(cli, str(moving), "--method", "assignment"))
    assert docs[-1]["status"].startswith("unsupported") and docs[-1]["bound"] is None
    for doc in docs:
        assert errors(validators["bound"], doc) == []


def test_bound_schema_refuses_broken_documents(cli: Cli,
                                               validators: dict[str, Draft202012Validator]
                                               ) -> None:
    """A bad status, a results item naming a scenario, a missing field, a bad visit: refused."""
    good = bound_doc(cli, FIG4, "--no-timing")
    assert errors(validators["bound"], good) == []
    breaks: list[Callable[[dict[str, Any]], Any]] = [
        lambda d: d.update(status="great"),
        lambda d: d["results"][0].update(scenario="x"),
        lambda d: d.pop("results"),
        lambda d: d["results"][1].pop("gap"),
        lambda d: d["sequence"][0].update(probability=2.0),
        lambda d: d.update(method="exhaustive"),  # one method's shape lacks its fields
    ]
    for k, brk in enumerate(breaks):
        doc = copy.deepcopy(good)
        brk(doc)
        assert errors(validators["bound"], doc), f"break {k} accepted"
