"""Bad input on the command line: exit status 2, one line on stderr naming the problem, no
traceback; and inputs that used to crash (many vehicles for multistart) now work."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import make_doc
from helpers.mutations import TOML

from crh_opt.api import plan
from crh_opt.cli import main
from crh_opt.model import parse


def cli(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    """Run ``crh-opt argv`` in-process: (exit status, stderr)."""
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse errors exit from inside the parser
        code = int(exc.code or 0)
    return code, capsys.readouterr().err


def one_error_line(err: str) -> str:
    """The single stderr line, checked to be one line and no traceback."""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


def write(tmp_path: Path, doc: dict[str, Any], name: str = "mission.json") -> str:
    """Write ``doc`` as a JSON scenario file; its path."""
    path = tmp_path / name
    path.write_text(json.dumps(doc))
    return str(path)


@pytest.fixture
def mission_toml(tmp_path: Path) -> str:
    """The README's ``my_mission.toml``, a valid two-vehicle mission."""
    path = tmp_path / "my_mission.toml"
    path.write_text(TOML)
    return str(path)


@pytest.mark.parametrize("command", ["simulate", "plan"])
@pytest.mark.parametrize(("seed", "problem"), [
    ("-1", "must be an integer >= 0, got -1"),
    ("1.5", "expected an integer >= 0, got '1.5'"),
    ("abc", "expected an integer >= 0, got 'abc'"),
])
def test_bad_seed(command: str, seed: str, problem: str, mission_toml: str,
                  capsys: pytest.CaptureFixture[str]) -> None:
    """``--seed -1`` (which numpy refuses) is an argument error, not a ValueError."""
    code, err = cli([command, mission_toml, "--seed", seed], capsys)
    line = one_error_line(err)
    assert code == 2
    assert "argument --seed" in line and problem in line


def test_good_seed_still_runs(mission_toml: str, capsys: pytest.CaptureFixture[str]) -> None:
    """A valid seed is accepted as before."""
    code, _err = cli(["plan", mission_toml, "--seed", "12"], capsys)
    assert code == 0


def test_misspelt_required_field_names_both(tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    """``positon`` for ``position``: the missing field, the unknown one, and a did-you-mean."""
    doc = make_doc()
    doc["vehicles"][1]["positon"] = doc["vehicles"][1].pop("position")
    code, err = cli(["simulate", write(tmp_path, doc)], capsys)
    line = one_error_line(err)
    assert code == 2
    assert "vehicles[1].position: is required but missing" in line
    assert "unknown field 'positon'" in line and "did you mean 'position'?" in line


def test_misspelt_optional_field_gets_did_you_mean(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    """An unknown field close to an allowed one is named with its likely intended spelling."""
    doc = make_doc()
    doc["targets"][0]["apears_at"] = 3.0
    code, err = cli(["validate", write(tmp_path, doc)], capsys)
    line = one_error_line(err)
    assert code == 2
    assert "targets[0]: unknown field 'apears_at'" in line
    assert "did you mean 'apears_at' -> 'appears_at'?" in line


def test_unrelated_unknown_field_is_named_beside_the_missing_one(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A missing field and an unknown field that is no near miss are both named."""
    doc = make_doc()
    doc["targets"][0]["worth"] = doc["targets"][0].pop("reward")
    code, err = cli(["validate", write(tmp_path, doc)], capsys)
    line = one_error_line(err)
    assert code == 2
    assert "targets[0].reward: is required but missing" in line
    assert "unknown field 'worth' is there too" in line


def many_vehicles(m: int, n: int = 3) -> dict[str, Any]:
    """A scenario with ``m`` vehicles on a line and ``n`` targets."""
    vehicles = [{"id": f"v{i}", "position": [float(i), 0.0], "speed": 1.0} for i in range(m)]
    targets = [{"id": f"t{j}", "position": [5.0 * j, 10.0], "reward": 50.0, "deadline": 30.0,
                "alpha": 0.5, "beta": 0.1, "size": 0.1} for j in range(n)]
    return make_doc(vehicles=vehicles, targets=targets)


def test_multistart_plans_for_more_vehicles_than_a_grid_allows(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """50 vehicles: the coarse grid (2^50 cells) is skipped and said so; the plan succeeds."""
    path = write(tmp_path, many_vehicles(50))
    code, _err = cli(["plan", path, "--solver", "multistart", "--solver-opt", "samples=64",
                      "--solver-opt", "starts=2", "--json"], capsys)
    assert code == 0


def test_multistart_many_vehicles_in_process() -> None:
    """The solve is ok, finite and seeded (same seed, same headings); info explains the grid."""
    scenario = parse(many_vehicles(40))
    options = {"samples": "64", "starts": "2"}
    _p, a = plan(scenario, "multistart", options, None, 5)
    _p, b = plan(scenario, "multistart", options, None, 5)
    assert a is not None and b is not None
    assert a.ok and np.all(np.isfinite(a.headings)) and a.headings.shape == (40,)
    assert np.array_equal(a.headings, b.headings)
    assert a.info["coarse"].startswith("skipped")


def test_multistart_screens_with_halton_past_sobol_dimensions(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """Past Sobol's dimension limit the screen is a seeded scrambled Halton sequence."""
    from scipy.stats import qmc

    from solvers.multistart import MultistartSolver

    monkeypatch.setattr(qmc.Sobol, "MAXDIM", 3)
    pts = [MultistartSolver(rng=np.random.default_rng(1))._screen(5, 16) for _ in range(2)]
    assert pts[0].shape == (16, 5) and np.all((pts[0] >= 0) & (pts[0] < 1))
    assert np.array_equal(pts[0], pts[1])


def test_no_traceback_in_a_real_process(mission_toml: str) -> None:
    """The installed entry point, as a user runs it: exit 2, one line, no traceback."""
    proc = subprocess.run([sys.executable, "-m", "crh_opt", "simulate", mission_toml,
                           "--seed", "-1"], capture_output=True, text=True, timeout=120,
                          check=False)
    assert proc.returncode == 2
    line = one_error_line(proc.stderr)
    assert "--seed" in line


def test_another_toolkit_file_given_in_the_wrong_place_says_what_it_is(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A result or a sweep file given as a scenario, and a scenario or a sweep file given as a
    result, are named for what they are (one line, exit 2), not for the fields they lack."""
    from conftest import SCENARIOS

    import crh_opt

    result, sweep = tmp_path / "run.json", tmp_path / "sweep.jsonl"
    assert cli(["simulate", str(SCENARIOS / "paper_fig3.json"), "--json", "--out",
                str(result), "--no-progress"], capsys)[0] == 0
    for seeds in ("0:1", "1:3"):  # one row (a JSON document), then three (JSONL)
        assert cli(["sweep", "--family", "m2n1", "--seeds", seeds, "--out", str(sweep),
                    "--workers", "0", "--no-progress"], capsys)[0] == 0
        code, err = cli(["validate", str(sweep)], capsys)
        assert code == 2 and "this is a sweep file (crh-opt sweep --out), not a scenario" in err
    code, err = cli(["validate", str(result)], capsys)
    assert code == 2 and "this is a mission result" in err and "not a scenario" in err
    for path, what in ((sweep, "a sweep file"), (SCENARIOS / "paper_fig3.json", "a scenario")):
        with pytest.raises(crh_opt.ResultError, match=f"this is {what}.*not a mission result"):
            crh_opt.load_result(path)
    assert crh_opt.load_result(result).scenario == "paper_fig3"
