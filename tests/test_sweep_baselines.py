"""A baseline policy is one method of a sweep: run once per mission, naming no CRH solver."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import pytest
from conftest import CliRun

from crh_opt.render.sweep_report import markdown
from crh_opt.workflow.sweep import read_rows
from crh_opt.workflow.sweep_report import summarize
from crh_opt.workflow.tasks import expand

Cli = Callable[..., CliRun]


def test_k_formulations_and_m_baselines_over_s_seeds_are_k_plus_m_times_s_tasks() -> None:
    """Two formulations, two baselines, three seeds: 12 tasks, not 2 x 3 x 3 = 18."""
    tasks = expand(["m2n8"], range(3), solvers=[""], formulations=["paper", "recommended"],
                   policies=["crh", "routing", "assignment"])
    assert len(tasks) == (2 + 2) * 3
    base = [t for t in tasks if t.policy != "crh"]
    assert len(base) == 6 and {t.policy for t in base} == {"routing", "assignment"}
    assert all(t.solver is None and t.formulation is None and t.solver_options == ()
               for t in base)
    assert len({t.key("v") for t in tasks}) == len(tasks)
    assert "|-[]|-|routing|" in base[0].key("v")


def test_a_baseline_named_twice_runs_once() -> None:
    tasks = expand(["m2n4"], [0], solvers=["grid", "ipopt"], formulations=["paper"],
                   policies=["routing", "routing"])
    assert [(t.policy, t.solver) for t in tasks] == [("routing", None)]


def test_sweep_rows_of_a_baseline_compare_against_it_by_name(cli: Cli, tmp_path: Path) -> None:
    """The baseline's rows record no solver or formulation, and ``--baseline routing`` works."""
    out = tmp_path / "s.jsonl"
    run = cli("sweep", "--family", "m2n4", "--seeds", "0:3", "--formulation", "paper",
              "--solver", "grid:resolution=12", "--policy", "crh,routing", "--workers", "0",
              "--no-progress", "--out", str(out))
    assert run.returncode == 0, run.stderr
    rows = read_rows(out)
    assert len(rows) == 6
    base = [r for r in rows if r["policy"] == "routing"]
    assert len(base) == 3 and all(r["solver"] is None and r["formulation"] is None
                                  for r in base)
    cmp = cli("compare", str(out), "--baseline", "routing", "--format", "json",
              "--resamples", "99")
    assert cmp.returncode == 0, cmp.stderr
    doc = json.loads(cmp.stdout)
    (group,) = doc["groups"]
    assert group["baseline"] == "routing"
    (pair,) = group["pairs"]
    assert pair["n"] == 3
    report = cli("sweep-report", str(out), "--out", str(tmp_path / "rep"))
    assert report.returncode == 0, report.stderr
    md = (tmp_path / "rep.md").read_text()
    (line,) = [x for x in md.splitlines() if "| routing |" in x]
    assert line.split("|")[2:4] == [" - ", " - "]  # no solver, no formulation


def test_report_without_a_bound_shows_the_mean_reward_and_no_ratio_count() -> None:
    """No bound: the mean reward is there, and ``< 0.85`` is a dash, not a count of 0."""
    rows = [{"family": "m2n4", "seed": s, "solver": "grid", "formulation": "paper",
             "policy": "crh", "reward": r, "problems_solved": 3, "solve_time_s": 0.1,
             "all_visited": True, "reversals": 0, "wall_time_s": 1.0} for s, r in enumerate(
                 (10.0, 20.0, 33.0))]
    md = markdown(summarize(rows), "t", "cmd")
    header, _, line = md.splitlines()[4:7]
    cells = dict(zip([c.strip() for c in header.split("|")], [c.strip() for c in
                                                              line.split("|")], strict=True))
    assert cells["reward mean"] == "21.00"
    assert cells["< 0.85"] == "-" and cells["reward/bound mean"] == "-"
    with_bound = [{**r, "reward_ratio": 0.5} for r in rows]
    md = markdown(summarize(with_bound), "t", "cmd")
    header, _, line = md.splitlines()[4:7]
    cells = dict(zip([c.strip() for c in header.split("|")], [c.strip() for c in
                                                              line.split("|")], strict=True))
    assert cells["< 0.85"] == "3"


@pytest.mark.parametrize("policy", ["routing", "assignment"])
def test_run_task_of_a_baseline_records_no_crh_method(policy: str) -> None:
    from crh_opt.workflow.sweep import run_task

    (task,) = expand(["m2n4"], [1], solvers=[""], formulations=["paper"], policies=[policy])
    row = run_task(task)
    assert row["policy"] == policy and row["solver"] is None and row["formulation"] is None
    assert row["reward"] > 0


def test_a_family_without_formulation_sweeps_the_default_recommended() -> None:
    (task,) = expand(["m2n4"], [0], solvers=[""])
    assert task.formulation == "recommended" and task.solver == "rollout"
