"""Scenario files: the shipped ones are valid; every malformed field gets a precise error."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import SCENARIOS, make_doc
from helpers.mutations import BAD, set_field

from crh_opt import ScenarioError, load_scenario, parse


def test_shipped_scenarios_load(shipped: list[Path]) -> None:
    """Every shipped scenario validates, including the paper's figures and Table-I cases."""
    names = {p.stem for p in shipped}
    assert {"paper_fig3", "paper_fig4"} | {f"table1_case{k}" for k in range(1, 6)} <= names
    for path in shipped:
        sc = load_scenario(path)
        assert sc.vehicles and sc.mission_time > 0
    fig4 = load_scenario(SCENARIOS / "paper_fig4.json")
    assert len(fig4.targets) == 8 and sum(t.appears_at > 0 for t in fig4.targets) == 2
    fig3 = load_scenario(SCENARIOS / "paper_fig3.json")
    assert (len(fig3.vehicles), len(fig3.targets), fig3.mission_time) == (2, 4, 60.0)


def test_round_trip_and_toml(tmp_path: Path) -> None:
    """to_dict round-trips through parse, and TOML with the same schema gives the same scenario."""
    sc = load_scenario(SCENARIOS / "paper_fig4.json")
    again = parse(sc.to_dict())
    assert again.to_dict() == sc.to_dict()
    toml = tmp_path / "fig.toml"
    toml.write_text(_to_toml(sc.to_dict()))
    assert load_scenario(toml).to_dict() == sc.to_dict()


def test_scenario_is_immutable() -> None:
    """Scenario fields cannot be reassigned and its arrays are read-only."""
    sc = parse(make_doc())
    with pytest.raises(AttributeError):
        sc.mission_time = 3.0  # type: ignore[misc]
    with pytest.raises(ValueError):
        sc.vehicle_positions[0, 0] = 1.0
    with pytest.raises(ValueError):
        sc.capture_table.p_max[0, 0, 1] = 0.0


@pytest.mark.parametrize(
    ("where", "value", "field", "words"), BAD, ids=[f"{b[0]}={b[1]!r}"[:40] for b in BAD]
)
def test_bad_field_is_named(where: str, value: Any, field: str, words: str) -> None:
    """Each malformed field raises ScenarioError naming the field path and the problem."""
    doc = make_doc()
    doc["capture"]["p_min"] = 0.5  # so that a target's p_max of 0.4 conflicts after merging
    set_field(doc, where, value)
    with pytest.raises(ScenarioError) as err:
        parse(doc)
    assert err.value.field == field
    assert words in err.value.problem


@pytest.mark.parametrize("missing", ["format", "mission_time", "vehicles", "targets"])
def test_missing_required_field(missing: str) -> None:
    """A missing required field is named."""
    doc = make_doc()
    del doc[missing]
    with pytest.raises(ScenarioError, match=f"{missing}: is required"):
        parse(doc)


def test_unreadable_and_invalid_files(tmp_path: Path) -> None:
    """Unreadable, non-JSON and NaN-bearing files get one-line errors naming the file."""
    with pytest.raises(ScenarioError, match="cannot read file"):
        load_scenario(tmp_path / "nope.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(ScenarioError, match=r"bad\.json: invalid JSON at line 1"):
        load_scenario(bad)
    nan = tmp_path / "nan.json"
    nan.write_text(json.dumps(make_doc()).replace('"mission_time": 100.0', '"mission_time": NaN'))
    with pytest.raises(ScenarioError, match="NaN is not a number"):
        load_scenario(nan)
    toml = tmp_path / "bad.toml"
    toml.write_text("format = ")
    with pytest.raises(ScenarioError, match="invalid TOML"):
        load_scenario(toml)


def test_capture_table_shape() -> None:
    """The resolved capture table has one (M, M) block per target."""
    sc = parse(make_doc())
    assert sc.capture_table.p_max.shape == (1, 2, 2)
    assert np.all(sc.capture_table.d_star == 2.0)


def _to_toml(doc: dict[str, Any]) -> str:
    """A minimal TOML writer for scenario documents (the test's own, to check the reader)."""

    def val(v: Any) -> str:
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, (int, float)):
            return repr(float(v))
        if isinstance(v, list):
            return "[" + ", ".join(val(x) for x in v) + "]"
        if isinstance(v, dict):
            return "{" + ", ".join(f"{k} = {val(x)}" for k, x in v.items()) + "}"
        raise TypeError(v)

    lines = [f"{k} = {val(v)}" for k, v in doc.items() if not isinstance(v, (dict, list))]
    for key in ("capture", "controller"):
        lines.append(f"\n[{key}]")
        for k, v in doc[key].items():
            lines.append(f"{k} = {val(v)}")
    for key in ("vehicles", "targets"):
        for item in doc[key]:
            lines.append(f"\n[[{key}]]")
            for k, v in item.items():
                lines.append(f"{k} = {val(v)}")
    return "\n".join(lines) + "\n"


def test_unknown_formulation_is_checked_where_formulations_live(tmp_path: Path, cli: Any) -> None:
    """The model parses any formulation name; running or validating the scenario refuses an
    unknown one with one line naming ``controller.formulation``."""
    from conftest import assert_clean_error

    import crh_opt

    doc = make_doc()
    doc["controller"] = {"formulation": "nope"}
    sc = parse(doc)
    assert sc.controller.formulation == "nope"
    with pytest.raises(ScenarioError) as err:
        crh_opt.simulate(sc)
    assert err.value.field == "controller.formulation"
    assert "unknown formulation 'nope'" in err.value.problem
    path = tmp_path / "s.json"
    path.write_text(json.dumps(doc))
    assert_clean_error(cli("validate", str(path)), str(path), "controller.formulation",
                       "unknown formulation 'nope'")
    assert crh_opt.simulate(sc, formulation="consistent").total_reward >= 0.0


def test_shipped_scenario_loads_with_every_entry_point_hidden() -> None:
    """The mission model needs no plugin registry: with no entry point visible (as in a copy
    without its package metadata), a shipped scenario still loads."""
    import subprocess
    import sys

    code = ("import importlib.metadata as md\n"
            "md.entry_points = lambda **kw: md.EntryPoints(())\n"
            "import crh_opt\n"
            f"sc = crh_opt.load_scenario({str(SCENARIOS / 'paper_fig3.json')!r})\n"
            "from crh_opt.crh import FORMULATIONS\n"
            "print(sc.name, len(FORMULATIONS))\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=False)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["paper_fig3", "0"]  # loaded, and truly no entry point seen


def test_a_mission_that_names_no_formulation_gets_recommended() -> None:
    """The default is the toolkit's best; the shipped paper scenarios name `paper` themselves."""
    doc = make_doc()
    del doc["controller"]
    assert parse(doc).controller.formulation == "recommended"
    root = Path(__file__).resolve().parents[1] / "scenarios"
    for name in ("paper_fig3", "paper_fig4", *(f"table1_case{k}" for k in range(1, 6))):
        assert load_scenario(root / f"{name}.json").controller.formulation == "paper", name
