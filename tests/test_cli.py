"""The ``crh-opt`` command line: in-process calls of `crh_opt.cli.main` (the `cli` fixture),
and a few runs of the installed ``crh-opt`` command as a user would."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from conftest import SCENARIOS, CliRun, assert_clean_error, make_doc

from crh_opt import expected_reward, load_scenario

FIG3 = str(SCENARIOS / "paper_fig3.json")
Cli = Callable[..., CliRun]
CRH_OPT = str(Path(sys.executable).with_name("crh-opt"))  # the installed console script


def test_simulate_json_contract(cli: Cli, tmp_path: Path) -> None:
    """simulate --json --out writes crh-result/1 with the documented fields."""
    out = tmp_path / "run.json"
    proc = cli("simulate", FIG3, "--json", "--out", str(out), "--sample", "--seed", "4")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(out.read_text())
    assert doc["format"] == "crh-result/1"
    for key in (
        "scenario",
        "solver",
        "seed",
        "total_reward",
        "realized_reward",
        "completion_time",
        "captures",
        "trajectory",
        "stats",
    ):
        assert key in doc
    assert doc["seed"] == 4 and doc["solver"]["name"] == "grid"
    assert doc["total_reward"] == pytest.approx(sum(c["reward"] for c in doc["captures"]))
    for c in doc["captures"]:
        assert {"target", "time", "lead", "helper", "probability", "reward"} <= set(c)
    assert doc["stats"]["problems_solved"] > 0 and doc["stats"]["solve_time_s"] > 0
    traj = doc["trajectory"]
    assert len(traj["times"]) == len(traj["positions"]) and traj["vehicles"] == ["v1", "v2"]


def test_same_seed_byte_identical_json(cli: Cli, tmp_path: Path) -> None:
    """Two runs with the same seed give byte-identical JSON once wall-clock fields are left out:
    one in a fresh process (another hash seed, cold caches), one in this process."""
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    args = ("simulate", FIG3, "--json", "--no-timing", "--sample", "--seed", "9", "--out")
    proc = _installed(*args, str(a))
    assert proc.returncode == 0, proc.stderr
    run = cli(*args, str(b))
    assert run.returncode == 0, run.stderr
    assert a.read_bytes() == b.read_bytes()
    assert "elapsed_s" not in a.read_text()


def test_plot_png_and_svg(cli: Cli, tmp_path: Path) -> None:
    """--plot writes a PNG or an SVG, headless."""
    for name in ("fig.png", "fig.svg"):
        proc = cli("simulate", FIG3, "--plot", str(tmp_path / name))
        assert proc.returncode == 0, proc.stderr
        assert (tmp_path / name).stat().st_size > 1000
    assert (tmp_path / "fig.png").read_bytes()[:4] == b"\x89PNG"
    assert b"<svg" in (tmp_path / "fig.svg").read_bytes()[:2000]


def test_plan_and_evaluate_agree(cli: Cli) -> None:
    """plan's objective equals evaluate's J at the projected positions."""
    proc = cli("plan", FIG3, "--json")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    for key in (
        "horizon",
        "action_horizon",
        "headings",
        "objective",
        "evaluations",
        "elapsed_s",
        "status",
    ):
        assert key in doc
    sc = load_scenario(FIG3)
    u = np.array(doc["headings"])
    x = sc.vehicle_positions + doc["horizon"] * sc.speeds[:, None] * np.c_[np.cos(u), np.sin(u)]
    pos = " ".join(f"{float(a)!r},{float(b)!r}" for a, b in x)
    ev = cli("evaluate", FIG3, "--time", repr(doc["horizon"]), "--positions", pos, "--json")
    assert ev.returncode == 0, ev.stderr
    j = json.loads(ev.stdout)["J"]
    assert j == pytest.approx(doc["objective"], rel=1e-12)
    assert j == pytest.approx(expected_reward(sc, doc["horizon"], x), rel=1e-12)


def test_plan_text_is_an_aligned_block(cli: Cli) -> None:
    """plan without --json: a heading, labelled horizons and objective, one row per vehicle
    with its heading in degrees (and radians), and the solver's stats with units; the numbers
    are those of the (unchanged) --json document."""
    doc = json.loads(cli("plan", FIG3, "--json").stdout)
    assert set(doc) == {"format", "scenario", "solver", "formulation", "time", "horizon",
                        "action_horizon", "vehicles", "headings", "objective", "evaluations",
                        "elapsed_s", "status", "info"}
    run = cli("plan", FIG3)
    assert run.returncode == 0, run.stderr
    lines = run.stdout.splitlines()
    assert lines[0] == "P_0 of paper_fig3 at t = 0"
    assert "[" not in run.stdout and "{" not in run.stdout  # no raw Python lists or dicts
    fields = {ln.split("  ")[1].strip(): ln.split("  ", 2)[2].strip()
              for ln in lines[1:6]}
    assert fields["solver"] == "grid (status ok)" and fields["formulation"] == "paper"
    assert fields["horizon H"] == f"{doc['horizon']:.4f} mission time units"
    assert fields["objective J"] == f"{doc['objective']:.4f}"
    head = lines.index("  vehicle  heading (deg)  heading (rad)")
    for k, (vid, u) in enumerate(zip(doc["vehicles"], doc["headings"], strict=True)):
        name, deg, rad = lines[head + 1 + k].split()
        assert name == vid and float(deg) == pytest.approx(np.degrees(u), abs=0.005)
        assert float(rad) == pytest.approx(u, abs=5e-5)
    stats = run.stdout.split("  solver stats\n", 1)[1]
    assert f"evaluations of J   {doc['evaluations']}" in stats
    assert re.search(r"solve time \(wall\)  [0-9.]+ (ms|s)\n", stats)
    assert "strategy           product" in stats


def test_validate(cli: Cli, tmp_path: Path) -> None:
    """validate says ok for a good file and names the field for a bad one."""
    ok = cli("validate", FIG3)
    assert ok.returncode == 0 and "ok" in ok.stdout
    doc = make_doc()
    doc["targets"][0]["alpha"] = 3
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc))
    assert_clean_error(cli("validate", str(bad)), "bad.json", "targets[0].alpha", "<= 1")


def test_misuse_gets_one_line_errors(cli: Cli, tmp_path: Path) -> None:
    """Unknown solver, bad --solver-opt, unreadable file, unwritable output: exit 2, one line."""
    assert_clean_error(cli("simulate", FIG3, "--solver", "nope"), "unknown solver 'nope'")
    assert_clean_error(cli("simulate", FIG3, "--solver-opt", "resolution=abc"), "resolution")
    assert_clean_error(cli("simulate", FIG3, "--solver-opt", "bogus=1"), "unknown option")
    assert_clean_error(cli("simulate", FIG3, "--solver-opt", "resolution=2"), ">= 4")
    assert_clean_error(cli("simulate", FIG3, "--solver-opt", "noequals"), "KEY=VALUE")
    assert_clean_error(cli("simulate", str(tmp_path / "missing.json")), "cannot read file")
    assert_clean_error(
        cli("simulate", FIG3, "--out", str(tmp_path / "no" / "x.json")), "does not exist"
    )
    assert_clean_error(cli("simulate", FIG3, "--plot", str(tmp_path / "x.gif")), ".png or .svg")
    assert_clean_error(cli("evaluate", FIG3, "--time", "1", "--positions", "1,2"), "expected 2")
    assert_clean_error(cli("frobnicate"), "invalid choice")


def test_failed_run_keeps_existing_output(cli: Cli, tmp_path: Path) -> None:
    """A run that fails on bad input leaves an existing output file as it was."""
    out = tmp_path / "run.json"
    out.write_text("previous result\n")
    proc = cli("simulate", FIG3, "--out", str(out), "--solver-opt", "resolution=1")
    assert proc.returncode == 2
    assert out.read_text() == "previous result\n"


def _installed(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([CRH_OPT, *args], capture_output=True, text=True, timeout=300,
                          check=False)


def test_installed_command_runs_and_exits_0(tmp_path: Path) -> None:
    """The installed ``crh-opt`` script runs a mission and exits 0 (what a subprocess adds:
    the console-script entry point and a fresh interpreter)."""
    out = tmp_path / "run.json"
    proc = _installed("simulate", FIG3, "--json", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert json.loads(out.read_text())["format"] == "crh-result/1"


def test_installed_command_error_exits_2_without_traceback() -> None:
    """Bad input to the installed command: exit status 2, one stderr line, no traceback (the
    messages of every kind of misuse are checked in-process above)."""
    proc = _installed("simulate", FIG3, "--solver-opt", "bogus=1")
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert "unknown option" in lines[0]


def test_help_exits_0(cli: Cli) -> None:
    """``crh-opt --help`` and ``crh-opt COMMAND --help`` print usage and exit 0."""
    for args in (("--help",), ("simulate", "--help"), ("bound", "--help")):
        run = cli(*args)
        assert run.returncode == 0 and run.stdout.startswith("usage: crh-opt"), run.stderr


def test_name_key_value_specs_for_solvers_and_policies(cli: Cli, tmp_path: Path) -> None:
    """``NAME:key=value`` works for solvers and policies in simulate and sweep: the options
    reach what runs (recorded in the result and the rows), a bad option is one line."""
    out = tmp_path / "run.json"
    run = cli("simulate", FIG3, "--solver", "grid:resolution=24", "--json", "--out", str(out))
    assert run.returncode == 0, run.stderr
    doc = json.loads(out.read_text())
    assert doc["solver"]["name"] == "grid" and doc["solver"]["options"]["resolution"] == 24
    run = cli("simulate", FIG3, "--policy", "routing:grouping=search,team_size=2", "--json",
              "--out", str(out))
    assert run.returncode == 0, run.stderr
    assert json.loads(out.read_text())["policy"] == "routing"
    assert_clean_error(cli("simulate", FIG3, "--policy", "routing:nope=1"), "policy routing",
                       "unknown option 'nope'")
    assert_clean_error(cli("simulate", FIG3, "--solver", "grid:resolution=x"), "resolution")
    rows = tmp_path / "rows.jsonl"
    run = cli("sweep", "--family", "m2n1", "--seeds", "0:1", "--workers", "0", "--out",
              str(rows), "--solver", "grid:resolution=12,grid:resolution=24,refine=2",
              "--policy", "crh,routing:grouping=search")
    assert run.returncode == 0, run.stderr
    got = [json.loads(line) for line in rows.read_text().splitlines()]
    assert sorted((r["solver_options"].get("resolution"), r["solver_options"].get("refine"))
                  for r in got if r["policy"] == "crh") == [("12", None), ("24", "2")]
    assert {r["policy"] for r in got} == {"crh", "routing:grouping=search"}
    assert_clean_error(cli("sweep", "--family", "m2n1", "--out", str(tmp_path / "x.jsonl"),
                           "--solver", "ipopt:resolution=12"), "solver ipopt",
                       "unknown option 'resolution'")


def test_validate_names_the_mission_model_and_warns_of_impossible_teams(
        cli: Cli, tmp_path: Path) -> None:
    """validate's summary names moving, vanishing and joining parts and teams of b; a target
    needing more vehicles than the mission ever has is a warning (still exit 0)."""
    from conftest import target, vehicle

    doc = make_doc(vehicles=[vehicle("v1", 0, 0), vehicle("v2", 5, 0),
                             vehicle("v3", 9, 9, appears_at=4.0)],
                   targets=[target("t1", 10, 0, team_size=5),
                            target("t2", 3, 8, team_size=3, disappears_at=50.0),
                            target("t3", 6, 6, motion={"velocity": [0.1, 0.0]})])
    path = tmp_path / "m.json"
    path.write_text(json.dumps(doc))
    run = cli("validate", str(path))
    assert run.returncode == 0, run.stderr
    first, *rest = run.stdout.strip().splitlines()
    assert "3 vehicles (0 failing, 1 joining)" in first
    assert "3 targets (0 emerging, 1 moving, 1 vanishing, teams: 1 need 3, 1 need 5)" in first
    assert rest == [f"{path}: warning: target t1 needs 5 vehicles and the mission has only 3: "
                    "it can only be visited, at p_min"]


def test_rows_count_visits_and_captures_apart() -> None:
    """A target whose team can never form is visited at p = 0: a visit, not a capture."""
    from conftest import target, vehicle

    import crh_opt
    from crh_opt.workflow.metrics import mission_metrics

    doc = make_doc(vehicles=[vehicle("v1", 0, 0), vehicle("v2", 0, 4)],
                   # t1 lies on v2's way to t2: flown through, so visited, at p = 0.
                   targets=[target("t1", 4, 4, team_size=5, size=0.5), target("t2", 8, 4)],
                   capture={"d_star": 2.0, "p_max": 0.8, "p_min": 0.0, "decay": 2.0})
    res = crh_opt.simulate(crh_opt.parse(doc))
    m = mission_metrics(res)
    assert m["visited"] == len(res.captures) == 2
    assert m["visits_possible"] == 1
    assert m["expected_captures"] == pytest.approx(
        sum(c.probability for c in res.captures)) and m["expected_captures"] <= 0.8 + 1e-12
