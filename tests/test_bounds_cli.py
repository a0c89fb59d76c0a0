"""``crh-opt bound``, called in-process (the `cli` fixture of conftest)."""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest
from conftest import SCENARIOS, CliRun, assert_clean_error, make_doc, target, vehicle

FIG4 = str(SCENARIOS / "paper_fig4.json")
Cli = Callable[..., CliRun]


def write(tmp_path: Path, doc: dict[str, object], name: str = "s.json") -> str:
    """Write a scenario document and return its path."""
    path = tmp_path / name
    path.write_text(json.dumps(doc))
    return str(path)


def test_bound_exhaustive_json(cli: Cli) -> None:
    """--method exhaustive --json prints one crh-bound/1 document (nothing else on stdout:
    solver banners would break it) with the best sequence and both completion times."""
    proc = cli("bound", FIG4, "--method", "exhaustive", "--json")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert doc["format"] == "crh-bound/1" and doc["method"] == "exhaustive"
    assert doc["status"] == "ok: excludes emerging targets t7, t8"
    assert len(doc["sequence"]) == 6 and doc["excluded_targets"] == ["t7", "t8"]
    assert abs(sum(v["reward"] for v in doc["sequence"]) - doc["bound"]) < 1e-9
    assert doc["completion_time_of_best"] == doc["sequence"][-1]["time"]
    assert doc["time_lower_bound"] <= doc["min_completion_time"] <= doc[
        "completion_time_of_best"]


def test_bound_all_json(cli: Cli) -> None:
    """--method all runs every method on one model and reports the tightest valid bound."""
    proc = cli("bound", FIG4, "--json", "--no-timing")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    methods = [r["method"] for r in doc["results"]]
    assert methods == ["exhaustive", "assignment", "lp", "route"]
    bounds = {r["method"]: r["bound"] for r in doc["results"]}
    assert doc["bound"] == min(bounds.values()) == bounds["exhaustive"]
    assert bounds["lp"] <= bounds["assignment"] + 1e-6
    assert doc["elapsed_s"] is None and all(r["elapsed_s"] is None for r in doc["results"])


def test_bound_text_and_too_large(cli: Cli, tmp_path: Path) -> None:
    """Text output names the method and status; too many targets for exhaustive search is a
    status (exit 0), not a hang."""
    targets = [target(f"t{k}", float(k % 7) * 3, float(k // 7) * 3) for k in range(20)]
    path = write(tmp_path, make_doc(targets=targets))
    proc = cli("bound", path, "--method", "exhaustive", "--max-targets", "10")
    assert proc.returncode == 0, proc.stderr
    assert "too_large: 20 targets exceed max_targets = 10" in proc.stdout
    proc = cli("bound", path, "--method", "assignment")
    assert proc.returncode == 0 and proc.stdout.startswith("assignment: bound ")


def test_bound_text_labels_the_time_figures(cli: Cli) -> None:
    """Text output: an aligned row per method whose time columns say which is which (the ES
    time lower bound is the one `crh-opt table` reports), wall seconds apart from mission
    time; one method's block labels each figure the same way. Numbers match the JSON."""
    doc = json.loads(cli("bound", FIG4, "--json").stdout)
    run = cli("bound", FIG4)
    assert run.returncode == 0, run.stderr
    lines = run.stdout.splitlines()
    assert lines[0] == f"paper_fig4: tightest bound {doc['bound']:.6g} (exhaustive)"
    header = lines[2].split()
    assert header[:4] == ["method", "reward", "bound", "feasible"] and header[-1] == "status"
    assert "ES time LB" in lines[2] and "best seq time" in lines[2] and "wall s" in lines[2]
    for k, r in enumerate(doc["results"]):
        cells = lines[3 + k].split()
        assert cells[0] == r["method"] and cells[1] == f"{r['bound']:.6g}"
        assert " ".join(cells[8:]) == r["status"]
    ex = lines[3].split()
    assert ex[4:7] == [f"{doc['min_completion_time']:.6g}",
                       f"{doc['completion_time_of_best']:.6g}",
                       f"{doc['results'][0]['time_lower_bound']:.6g}"]
    assert "Times are mission time, except wall s (seconds of computation)." in lines
    assert any(ln.startswith("ES time LB: ") and "crh-opt table" in ln for ln in lines)
    assert "best sequence of the exhaustive search (6 visits, mission time):" in run.stdout
    one = cli("bound", FIG4, "--method", "exhaustive").stdout.splitlines()
    es = next(ln for ln in one if ln.startswith("  ES time lower bound "))
    assert f" {doc['min_completion_time']:.6g} " in es and "crh-opt table" in es
    assert any(ln.startswith("  completion of best sequence ") and "not a bound" in ln
               for ln in one)
    assert any(ln.startswith("  work ") and "s wall time" in ln for ln in one)


def test_bound_bad_input_is_one_line(cli: Cli, tmp_path: Path) -> None:
    """Bad method, bad time limit and a one-vehicle scenario: exit 2, one clear line."""
    assert_clean_error(cli("bound", FIG4, "--method", "bogus"), "--method", "bogus")
    assert_clean_error(cli("bound", FIG4, "--time-limit", "-1"), "--time-limit")
    one = write(tmp_path, make_doc(vehicles=[vehicle("v1", 0, 0)]))
    assert_clean_error(cli("bound", one), "vehicles", "at least 2 vehicles")
    assert_clean_error(cli("bound", str(tmp_path / "missing.json")), "missing.json")


def test_bound_command_imports_nothing_heavy() -> None:
    """Building the ``bound`` parser imports none of ortools, cvxpy, networkx or numba, so
    ``crh-opt --help`` stays fast."""
    code = (
        "import argparse, sys\n"
        "import crh_opt.cli.bound as c\n"
        "c.configure(argparse.ArgumentParser())\n"
        "print([m for m in ('ortools', 'cvxpy', 'networkx', 'numba') if m in sys.modules])\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]"


def test_unsupported_missions_are_answered_before_any_kernel_compiles(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """A mission no step-model method supports (moving targets) gets every method's
    ``unsupported`` at once: no method even warms its kernels up (compiling them took ~47 s on
    a cold cache)."""
    import bounds.kernels
    from crh_opt.model import load_scenario
    from crh_opt.workflow.bounding import compute_all

    def no_compiling() -> float:
        raise AssertionError("a kernel was warmed up for an unsupported mission")

    monkeypatch.setattr(bounds.kernels, "warm_up", no_compiling)
    sc = load_scenario(SCENARIOS / "moving_targets.json")
    results = compute_all(sc)
    assert results and all(r.status.startswith("unsupported: moving targets") for r in results)
    assert all(r.bound is None for r in results)
