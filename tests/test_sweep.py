"""Sweeps: resume after a real SIGKILL, Dask worker loss, and reports that equal their rows."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest
from conftest import CliRun

from crh_opt.sweep import code_version, expand, read_rows, run_sweep
from crh_opt.sweep_report import summarize, write_report

FAST = {"resolution": "12"}
# Tests that start a Dask cluster: slow, and run one at a time on one xdist worker (two
# clusters at once oversubscribe the machine and time out).
Cli = Callable[..., CliRun]


def dask_test(test: Callable[..., None]) -> Callable[..., None]:
    """Mark a test that starts a Dask cluster (see above)."""
    return pytest.mark.slow(pytest.mark.xdist_group("dask")(test))


def _sweep_cmd(out: Path, seeds: str) -> list[str]:
    return [sys.executable, "-m", "crh_opt", "sweep", "--family", "m2n4", "--seeds", seeds,
            "--workers", "0", "--solver-opt", "resolution=12", "--no-progress",
            "--out", str(out)]


@pytest.mark.slow
def test_sigkill_midway_then_resume_loses_and_duplicates_nothing(tmp_path: Path) -> None:
    """Kill a sweep with SIGKILL part-way; the rerun completes it, every key exactly once."""
    out = tmp_path / "sweep.jsonl"
    proc = subprocess.Popen(_sweep_cmd(out, "0:40"), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if out.exists() and out.read_bytes().count(b"\n") >= 5:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    before = out.read_bytes()
    rows_before = read_rows(out)
    assert 5 <= len(rows_before) < 40, "the kill must land part-way through"
    done = subprocess.run(_sweep_cmd(out, "0:40"), capture_output=True, text=True, timeout=300,
                          check=False)
    assert done.returncode == 0, done.stderr
    assert f"{len(rows_before)} already in" in done.stdout
    after = read_rows(out)
    keys = [r["key"] for r in after]
    assert len(keys) == len(set(keys)) == 40
    assert sorted(r["seed"] for r in after) == list(range(40))
    # Rows written before the kill are kept byte for byte (only a torn tail may be cut).
    whole = before[: before.rfind(b"\n") + 1]
    assert out.read_bytes().startswith(whole)
    # The file has no duplicate lines at all, not only after read_rows' de-duplication.
    lines = out.read_bytes().splitlines()
    assert len(lines) == len(set(lines)) == 40


def test_torn_last_line_is_rerun(tmp_path: Path) -> None:
    """A partial trailing line (a kill inside a write) is dropped and its task rerun."""
    out = tmp_path / "s.jsonl"
    tasks = expand(["m2n1"], range(3), solver_options=FAST)
    run_sweep(tasks[:2], out, workers=0, progress=False)
    with out.open("ab") as fh:
        fh.write(b'{"key": "torn')
    stats = run_sweep(tasks, out, workers=0, progress=False)
    assert (stats.skipped, stats.ran) == (2, 1)
    assert len(read_rows(out)) == 3
    assert all(json.loads(line) for line in out.read_text().splitlines())


@pytest.mark.parametrize("package", ["crh_opt", "solvers", "bounds", "policies"])
def test_code_version_changes_with_the_source_of_every_package(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, package: str
) -> None:
    """Editing any source file of the installed packages changes `code_version`; undoing the
    edit restores it. Checked on a copy of the source tree (``crh_opt.__file__`` points there)."""
    import crh_opt

    root = Path(crh_opt.__file__).resolve().parent.parent
    for pkg in ("crh_opt", "solvers", "bounds", "policies"):
        shutil.copytree(root / pkg, tmp_path / pkg, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(crh_opt, "__file__", str(tmp_path / "crh_opt" / "__init__.py"))
    before = code_version()
    source = tmp_path / package / "__init__.py"
    text = source.read_text()
    source.write_text(text + "\n# an edit\n")
    assert code_version() != before
    source.write_text(text)
    assert code_version() == before


def test_rows_of_other_code_are_rerun_not_reused(tmp_path: Path,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    """A rerun under the same code skips every task; under changed code it runs every task
    again (the old rows stay in the file, keyed by their own version)."""
    import crh_opt.sweep as sweep

    out = tmp_path / "s.jsonl"
    tasks = expand(["m2n1"], range(2), solver_options=FAST)
    first = run_sweep(tasks, out, workers=0, progress=False)
    again = run_sweep(tasks, out, workers=0, progress=False)
    assert (first.ran, again.skipped, again.ran) == (2, 2, 0)
    monkeypatch.setattr(sweep, "code_version", lambda: "0+other")
    changed = run_sweep(tasks, out, workers=0, progress=False)
    assert (changed.skipped, changed.ran) == (0, 2)
    rows = read_rows(out)
    assert sorted(r["code_version"] for r in rows) == sorted([code_version()] * 2 + ["0+other"] * 2)


@dask_test
def test_dask_worker_killed_midway_has_its_tasks_retried(tmp_path: Path) -> None:
    """SIGKILL one Dask worker process during a sweep: every task still yields one row."""
    from dask.distributed import Client, LocalCluster

    out = tmp_path / "dask.jsonl"
    tasks = expand(["m2n4"], range(10), solver_options={"resolution": "36"})
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=":0") as cluster, Client(cluster) as client:
        pids = list(client.run(os.getpid).values())
        killed: list[int] = []

        def kill_one(row: dict) -> None:
            if not killed:
                os.kill(pids[0], signal.SIGKILL)
                killed.append(pids[0])

        stats = run_sweep(tasks, out, client=client, progress=False, on_row=kill_one)
    assert killed and stats.ran == 10
    rows = read_rows(out)
    assert sorted(r["seed"] for r in rows) == list(range(10))


def test_summary_numbers_equal_the_rows(tmp_path: Path) -> None:
    """Every figure of the report is recomputed here from the JSONL rows and must match."""
    out = tmp_path / "s.jsonl"
    tasks = expand(["m2n4"], range(6), solvers=["grid"], formulations=["paper", "recommended"],
                   solver_options=FAST)
    run_sweep(tasks, out, workers=0, progress=False)
    rows = read_rows(out)
    # Give the rows a bound so the ratio columns are exercised (as a bound sweep would).
    for r in rows:
        r["bound"], r["bound_completion_time"] = 2 * r["reward"] + 1, 50.0
        r["reward_ratio"] = r["reward"] / r["bound"]
        r["time_ratio"] = (r["completion_time"] or 0) / 50.0
    summary = write_report(rows, tmp_path / "rep", "t", "cmd")
    doc = json.loads((tmp_path / "rep.json").read_text())
    assert doc["groups"] == json.loads(json.dumps(summary))
    for g in summary:
        rs = [r for r in rows if r["formulation"] == g["formulation"]]
        ratios = [r["reward_ratio"] for r in rs]
        assert g["missions"] == len(rs) == 6
        assert g["reward_ratio"]["mean"] == pytest.approx(sum(ratios) / len(ratios))
        assert g["reward_ratio"]["min"] == min(ratios)
        assert g["stationary_share"] == sum(r["all_visited"] for r in rs) / len(rs)
        assert g["solve_time_per_problem_s"] == pytest.approx(
            sum(r["solve_time_s"] for r in rs) / sum(r["problems_solved"] for r in rs))
        assert g["reversals"]["mean"] == pytest.approx(sum(r["reversals"] for r in rs) / 6)
    md = (tmp_path / "rep.md").read_text()
    assert "Command: `cmd`" in md and f"{summary[0]['reward_ratio']['mean']:.3f}" in md
    assert (tmp_path / "rep.png").stat().st_size > 1000
    assert summarize([]) == []


@dask_test
def test_cli_sweep_runs_unchanged_on_an_existing_cluster(cli: Cli, tmp_path: Path) -> None:
    """``crh-opt sweep --scheduler ADDRESS`` submits to a running dask.distributed cluster."""
    from dask.distributed import LocalCluster

    out = tmp_path / "cluster.jsonl"
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                      dashboard_address=":0") as cluster:
        args = _sweep_cmd(out, "0:4")[3:]  # in-process: `crh-opt sweep ...`
        args[args.index("--workers") + 1] = "2"  # ignored with --scheduler
        proc = cli(*args, "--scheduler", cluster.scheduler_address,
                   "--report", str(tmp_path / "rep"))
    assert proc.returncode == 0, proc.stderr
    assert sorted(r["seed"] for r in read_rows(out)) == [0, 1, 2, 3]
    assert "ran 4" in proc.stdout
    assert (tmp_path / "rep.md").read_text().startswith("# Sweep summary")
