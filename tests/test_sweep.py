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
from typing import Any

import pytest
from conftest import CliRun

from crh_opt.render.sweep_report import write_report
from crh_opt.workflow.sweep import code_version, read_rows, run_sweep
from crh_opt.workflow.sweep_report import summarize
from crh_opt.workflow.tasks import expand

FAST = {"resolution": "12"}
# Tests that start a Dask cluster: slow, and run one at a time on one xdist worker (two
# clusters at once oversubscribe the machine and time out).
Cli = Callable[..., CliRun]


def dask_test(test: Callable[..., None]) -> Callable[..., None]:
    """Mark a test that starts a Dask cluster (see above)."""
    return pytest.mark.slow(pytest.mark.xdist_group("dask")(test))


def _sweep_cmd(out: Path, seeds: str) -> list[str]:
    return [sys.executable, "-m", "crh_opt", "sweep", "--family", "m2n4", "--seeds", seeds,
            "--workers", "0", "--solver-opt", "resolution=12", "--formulation", "paper",
            "--no-progress",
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
    tasks = expand(["m2n1"], range(3), formulations=["paper"], solver_options=FAST)
    run_sweep(tasks[:2], out, workers=0, progress=False)
    with out.open("ab") as fh:
        fh.write(b'{"key": "torn')
    stats = run_sweep(tasks, out, workers=0, progress=False)
    assert (stats.skipped, stats.ran) == (2, 1)
    assert len(read_rows(out)) == 3
    assert all(json.loads(line) for line in out.read_text().splitlines())


def _relocate(monkeypatch: pytest.MonkeyPatch, where: dict[str, Path]) -> None:
    """Make `code_version` find the packages named in ``where`` at those directories."""
    import importlib.machinery
    import importlib.util

    real = importlib.util.find_spec

    def find_spec(name: str, *args: Any) -> Any:
        if name in where:
            spec = importlib.machinery.ModuleSpec(name, None, is_package=True)
            spec.submodule_search_locations = [str(where[name])]
            return spec
        return real(name, *args)

    monkeypatch.setattr(importlib.util, "find_spec", find_spec)


@pytest.mark.parametrize("package", ["crh_opt", "solvers", "bounds", "policies"])
def test_code_version_changes_with_the_source_of_every_package(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, package: str
) -> None:
    """Editing any source file of the toolkit's packages changes `code_version`; undoing the
    edit restores it. Checked on a copy of the source tree."""
    import crh_opt

    root = Path(crh_opt.__file__).resolve().parent.parent
    where = {}
    for pkg in ("crh_opt", "solvers", "bounds", "policies"):
        shutil.copytree(root / pkg, tmp_path / pkg, ignore=shutil.ignore_patterns("__pycache__"))
        where[pkg] = tmp_path / pkg
    _relocate(monkeypatch, where)
    before = code_version()
    source = tmp_path / package / "__init__.py"
    text = source.read_text()
    source.write_text(text + "\n# an edit\n")
    assert code_version() != before
    source.write_text(text)
    assert code_version() == before


def test_code_version_changes_with_a_plugins_source(tmp_path: Path,
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    """A registered plugin's code is part of the version: editing its module (which is never
    imported for this) invalidates the rows it made; an unregistered package is not."""
    import importlib.metadata

    plugin = tmp_path / "my_plugin"
    plugin.mkdir()
    (plugin / "__init__.py").write_text("")
    solver = plugin / "solver.py"
    solver.write_text("SPEC = None\n")
    (tmp_path / "bystander.py").write_text("x = 1\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    real = importlib.metadata.entry_points

    def entry_points(**kw: Any) -> Any:
        found = list(real(**kw))
        if kw.get("group") == "crh_opt.solvers":
            found.append(importlib.metadata.EntryPoint("mine", "my_plugin.solver:SPEC",
                                                       "crh_opt.solvers"))
        return importlib.metadata.EntryPoints(found)

    before = code_version()
    monkeypatch.setattr(importlib.metadata, "entry_points", entry_points)
    registered = code_version()
    assert registered != before
    solver.write_text("SPEC = None  # edited\n")
    assert code_version() != registered
    (tmp_path / "bystander.py").write_text("x = 2\n")
    edited = code_version()
    (tmp_path / "bystander.py").write_text("x = 3\n")
    assert code_version() == edited


def test_rows_of_other_code_are_rerun_not_reused(tmp_path: Path,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    """A rerun under the same code skips every task; under changed code it runs every task
    again (the old rows stay in the file, keyed by their own version)."""
    import crh_opt.workflow.sweep as sweep

    out = tmp_path / "s.jsonl"
    tasks = expand(["m2n1"], range(2), formulations=["paper"], solver_options=FAST)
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
    tasks = expand(["m2n4"], range(10), formulations=["paper"],
                   solver_options={"resolution": "36"})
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


def test_an_unreachable_scheduler_is_one_line_and_writes_nothing(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, cli: Any) -> None:
    """`--scheduler` at an address where nothing listens: the sweep says what it is trying,
    gives up after the connect timeout with one line naming the option, and leaves no output
    file behind (nor a report)."""
    from conftest import assert_clean_error

    from crh_opt.workflow import sweep

    monkeypatch.setattr(sweep, "CONNECT_TIMEOUT", 0.5)
    out = tmp_path / "rows.jsonl"
    run = cli("sweep", "--family", "m2n1", "--seeds", "0:2", "--out", str(out),
              "--report", str(tmp_path / "report"), "--scheduler", "tcp://127.0.0.1:9")
    lines = run.stderr.strip().splitlines()
    assert lines[0] == "sweep: connecting to the dask scheduler at tcp://127.0.0.1:9 ..."
    assert_clean_error(type(run)(run.returncode, run.stdout, "\n".join(lines[1:])),
                       "--scheduler tcp://127.0.0.1:9", "cannot connect within 0.5 s")
    assert not out.exists() and not list(tmp_path.iterdir())


def test_the_progress_bar_is_drawn_only_on_a_terminal(tmp_path: Path, cli: Any) -> None:
    """Redirected stderr (a log file, a pipe) gets no progress bar: only the summary line."""
    run = cli("sweep", "--family", "m2n1", "--seeds", "0:2", "--out", str(tmp_path / "r.jsonl"),
              "--workers", "0", "--solver-opt", "resolution=12", "--formulation", "paper")
    assert run.returncode == 0, run.stderr
    assert "mission" not in run.stderr and "%|" not in run.stderr, run.stderr
    assert "sweep: 2 tasks" in run.stdout
