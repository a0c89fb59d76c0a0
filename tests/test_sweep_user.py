"""Sweeps over a researcher's own missions: scenario files, TOML families, overridden families."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from conftest import CliRun, assert_clean_error, make_doc, target, vehicle

from crh_opt.api import simulate
from crh_opt.cli.sweep import parse_seeds
from crh_opt.errors import OptionError
from crh_opt.model import load_scenario
from crh_opt.workflow.families import (
    FAMILIES,
    family_from_spec,
    family_params,
    family_spec,
    get_family,
    resolve_family,
)
from crh_opt.workflow.family import Family
from crh_opt.workflow.sweep import read_rows, run_sweep, run_task
from crh_opt.workflow.tasks import ScenarioFile, Task, expand

Cli = Callable[..., CliRun]
FAST = ["--workers", "0", "--no-progress", "--solver-opt", "resolution=12"]
# Families default to `recommended` (the rollout solver); these tests sweep them under paper.
PAPER = ["--formulation", "paper"]
TIMING = ("wall_time_s", "solve_time_s")


def _mission(name: str, mission_time: float = 30.0, shift: float = 0.0) -> dict[str, Any]:
    """A two-vehicle, three-target scenario document that flies in well under a second."""
    return make_doc(
        vehicles=[vehicle("v1", 0.0, 0.0), vehicle("v2", 0.0, 4.0)],
        targets=[target("t1", 8.0 + shift, 1.0), target("t2", 5.0, 9.0),
                 target("t3", 12.0, 6.0, deadline=20.0)],
        name=name, mission_time=mission_time)


def _write_json(path: Path, doc: dict[str, Any]) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(doc, indent=1))
    return path


def _write_toml(path: Path, doc: dict[str, Any]) -> Path:
    """The same document as TOML (arrays of tables for vehicles and targets)."""
    def value(v: Any) -> str:
        return json.dumps(v)  # numbers, strings and lists of numbers read the same in TOML

    lines = [f"{k} = {value(v)}" for k, v in doc.items() if not isinstance(v, (dict, list))]
    lines += ["[capture]", *(f"{k} = {value(v)}" for k, v in doc["capture"].items())]
    lines += ["[controller]", *(f"{k} = {value(v)}" for k, v in doc["controller"].items())]
    for table in ("vehicles", "targets"):
        for item in doc[table]:
            lines += [f"[[{table}]]", *(f"{k} = {value(v)}" for k, v in item.items())]
    path.write_text("\n".join(lines) + "\n")
    return path


def _strip(row: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in row.items() if k not in TIMING}


# -- scenario files -------------------------------------------------------------------------


def test_sweep_over_two_scenario_files_json_and_toml(cli: Cli, tmp_path: Path) -> None:
    """Two scenario files (one JSON, one TOML) give one row each (default seed 0), carrying the
    path as given and the document's hash, with the figures of a direct `simulate`."""
    a = _write_json(tmp_path / "a.json", _mission("alpha"))
    b = _write_toml(tmp_path / "b.toml", _mission("beta", shift=2.0))
    out = tmp_path / "s.jsonl"
    run = cli("sweep", "--scenarios", str(a), str(b), "--out", str(out), *FAST)
    assert run.returncode == 0, run.stderr
    rows = read_rows(out)
    assert [(r["scenario_path"], r["scenario"], r["seed"]) for r in rows] == [
        (str(a), "alpha", 0), (str(b), "beta", 0)]
    for r, path in zip(rows, (a, b), strict=True):
        assert r["family"] is None and "family_params" not in r
        assert r["scenario_hash"] == ScenarioFile.load(path).digest
        assert r["key"].startswith(f"{path}#{r['scenario_hash']}|grid[resolution=12]|paper|")
        direct = simulate(load_scenario(path), solver="grid", solver_options={"resolution": 12},
                          seed=0)
        assert r["reward"] == direct.total_reward
        assert r["problems_solved"] == direct.problems_solved


def test_quoted_glob_is_expanded_by_the_program(cli: Cli, tmp_path: Path) -> None:
    """A quoted glob is expanded in sorted order, non-matching files are ignored and a file
    named twice (directly and through the glob) runs once."""
    m = tmp_path / "missions"
    names = ["e", "b", "d", "a", "c"]
    for name in names:
        _write_json(m / f"{name}.json", _mission(name, mission_time=10.0))
    (m / "notes.txt").write_text("not a scenario")
    out = tmp_path / "g.jsonl"
    run = cli("sweep", "--scenarios", str(m / "d.json"), str(m / "*.json"), "--out", str(out),
              *FAST)
    assert run.returncode == 0, run.stderr
    assert [r["scenario_path"] for r in read_rows(out)] == [
        str(m / f"{name}.json") for name in ("d", "a", "b", "c", "e")]
    assert "5 tasks" in run.stdout


def test_seeds_of_a_scenario_file_seed_the_solver_only(tmp_path: Path) -> None:
    """Explicit seeds apply to scenario files: one row per seed, the same mission each time;
    with the deterministic grid solver every seed gives the same figures."""
    a = _write_json(tmp_path / "a.json", _mission("alpha"))
    tasks = expand([], [0, 1, 2], solvers=["grid"], solver_options={"resolution": "12"},
                   scenarios=[str(a)])
    rows = [run_task(t) for t in tasks]
    assert [r["seed"] for r in rows] == [0, 1, 2]
    assert len({(r["reward"], r["distance"], r["problems_solved"]) for r in rows}) == 1
    assert len({t.key("v") for t in tasks}) == 3


def test_scenario_file_formulation_is_the_default(cli: Cli, tmp_path: Path) -> None:
    """Without --formulation a scenario file runs under its own controller.formulation (as
    `crh-opt simulate` does); families get the default, recommended."""
    doc = _mission("own")
    doc["controller"] = {"formulation": "consistent"}
    a = _write_json(tmp_path / "own.json", doc)
    out = tmp_path / "f.jsonl"
    run = cli("sweep", "--scenarios", str(a), "--family", "m2n1:mission_time=30",
              "--seeds", "0", "--out", str(out), "--workers", "0", "--no-progress")
    assert run.returncode == 0, run.stderr
    assert {(r["family"], r["formulation"]) for r in read_rows(out)} == {
        (None, "consistent"), ("m2n1:mission_time=30", "recommended")}


# -- the user's own families ------------------------------------------------------------------


def test_sweep_over_a_toml_family(cli: Cli, tmp_path: Path) -> None:
    """A TOML file of Family parameters: rows record the resolved parameters (file values plus
    defaults), the missions are that family's, and the key carries the parameters' hash."""
    fam = tmp_path / "wide.toml"
    fam.write_text('name = "wide"\nvehicles = 3\ntargets = 5\narea = 30\nmission_time = 40\n'
                   "reward = [50, 90]\n")
    out = tmp_path / "t.jsonl"
    run = cli("sweep", "--family", str(fam), "--seeds", "0:2", "--out", str(out), *FAST, *PAPER)
    assert run.returncode == 0, run.stderr
    rows = read_rows(out)
    expected = Family("wide", vehicles=3, targets=5, area=30.0, mission_time=40.0,
                      reward=(50.0, 90.0))
    assert [r["scenario"] for r in rows] == ["wide-s0", "wide-s1"]
    for r in rows:
        assert r["family"] == "wide" and r["family_params"] == family_params(expected)
        assert (r["vehicles"], r["targets"]) == (3, 5) and r["end_time"] <= 40.0
        assert r["key"].startswith(f"wide-s{r['seed']}#{r['family_hash']}|")
        sc = expected.generate(r["seed"])
        direct = simulate(sc, solver="grid", solver_options={"resolution": 12},
                          formulation="paper", seed=r["seed"])
        assert r["reward"] == direct.total_reward


def test_override_family_changes_the_missions(cli: Cli, tmp_path: Path) -> None:
    """``NAME:key=value,...`` derives a family: its rows record the resolved parameters and its
    missions really have the new parameters, while the base family's are unchanged."""
    out = tmp_path / "o.jsonl"
    spec = "m2n4:targets=6,mission_time=50,reward=30..40"
    run = cli("sweep", "--family", f"{spec};m2n4", "--seeds", "0", "--out", str(out), *FAST,
              *PAPER)
    assert run.returncode == 0, run.stderr
    derived, base = sorted(read_rows(out), key=lambda r: r["family"] != spec)
    assert derived["family"] == spec and base["family"] == "m2n4"
    params = derived["family_params"]
    assert (params["targets"], params["mission_time"], params["reward"]) == (6, 50.0, [30.0, 40.0])
    assert {k: v for k, v in params.items() if k not in ("name", "targets", "mission_time",
                                                         "reward")} == {
        k: v for k, v in base["family_params"].items() if k not in ("name", "targets",
                                                                     "mission_time", "reward")}
    assert (derived["targets"], base["targets"]) == (6, 4)
    assert derived["end_time"] <= 50.0 < 120.0 == get_family("m2n4").mission_time
    rewards = [t.reward for t in resolve_family(spec).generate(0).targets]
    assert all(30.0 <= x <= 40.0 for x in rewards)
    # A registered family keeps its old key (no hash); a derived one carries its hash.
    assert base["key"].startswith("m2n4-s0|") and "family_hash" not in base
    assert derived["key"].startswith(f"{spec}-s0#{derived['family_hash']}|")


def test_registered_family_rows_are_unchanged(tmp_path: Path) -> None:
    """A registered family (and an alias) gives the rows it gave before user families existed:
    the row of a task that carries the family's spec equals the row of a task that looks the
    family up by name, apart from the new ``family_params`` field."""
    for family in FAMILIES.values():
        assert family_from_spec(family_spec(family)) == family
    for name in ("m2n4", "m2n6-emerging-failures"):
        (task,) = expand([name], [3], formulations=["paper"], solver_options={"resolution": "12"})
        assert task.family_spec is not None and task.family_hash is None
        legacy = Task(family=name, seed=3, solver_options=task.solver_options)
        assert task.key("v") == legacy.key("v") == f"{name}-s3|grid[resolution=12]|paper|crh|3|-|v"
        new, old = _strip(run_task(task)), _strip(run_task(legacy))
        assert new == old
        assert new["family_params"] == family_params(get_family(name))


# -- resuming -------------------------------------------------------------------------------


def test_resume_after_partial_run_then_a_changed_file_is_rerun(cli: Cli, tmp_path: Path) -> None:
    """Interrupt a scenario sweep after one row; rerunning completes it with no duplicate.
    Editing one file afterwards reruns that file's missions only (and says so); whitespace
    alone is not a change."""
    a = _write_json(tmp_path / "a.json", _mission("alpha"))
    b = _write_json(tmp_path / "b.json", _mission("beta", shift=1.0))
    out = tmp_path / "r.jsonl"
    tasks = expand([], [0, 1], solver_options={"resolution": "12"}, scenarios=[str(a), str(b)])

    def stop(row: dict[str, Any]) -> None:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(tasks, out, workers=0, progress=False, on_row=stop)
    assert len(read_rows(out)) == 1
    args = ["sweep", "--scenarios", str(a), str(b), "--seeds", "0,1", "--out", str(out), *FAST]
    run = cli(*args)
    assert run.returncode == 0, run.stderr
    assert "4 tasks, 1 already in" in run.stdout and "changed" not in run.stdout
    lines = out.read_text().splitlines()
    assert len(lines) == len(set(lines)) == 4
    a.write_text(a.read_text().replace("\n", "\n  "))  # reformatted, same mission
    assert "4 already in" in cli(*args).stdout
    _write_json(a, _mission("alpha", mission_time=25.0))
    run = cli(*args)
    assert run.returncode == 0, run.stderr
    assert f"scenario {a} changed since its rows were written" in run.stdout
    assert "4 tasks, 2 already in" in run.stdout
    rows = read_rows(out)
    assert len(rows) == 6 and len({r["key"] for r in rows}) == 6
    hashes = {r["scenario_hash"] for r in rows if r["scenario_path"] == str(a)}
    assert len(hashes) == 2


def test_changed_toml_family_is_rerun(cli: Cli, tmp_path: Path) -> None:
    """Editing a TOML family's parameters gives new keys, so a resumed sweep reruns it."""
    fam = tmp_path / "f.toml"
    fam.write_text("targets = 2\nmission_time = 30\n")
    out = tmp_path / "f.jsonl"
    args = ["sweep", "--family", str(fam), "--seeds", "0:2", "--out", str(out), *FAST, *PAPER]
    assert "2 tasks, 0 already in" in cli(*args).stdout
    assert "2 tasks, 2 already in" in cli(*args).stdout
    fam.write_text("targets = 3\nmission_time = 30\n")
    run = cli(*args)
    assert "family f changed" in run.stdout and "2 tasks, 0 already in" in run.stdout
    assert sorted(r["targets"] for r in read_rows(out)) == [2, 2, 3, 3]


# -- reports ----------------------------------------------------------------------------------


def test_sweep_report_groups_per_scenario_file(cli: Cli, tmp_path: Path) -> None:
    """``crh-opt sweep-report`` has one group per scenario file (beside family groups), with the
    numbers of that file's rows; a changed file's old rows are a group of their own."""
    a = _write_json(tmp_path / "a.json", _mission("alpha"))
    b = _write_json(tmp_path / "b.json", _mission("beta", shift=1.0))
    out = tmp_path / "s.jsonl"
    args = ["sweep", "--scenarios", str(a), str(b), "--family", "m2n1:mission_time=30",
            "--seeds", "0:2", "--out", str(out), *FAST, *PAPER]
    assert cli(*args).returncode == 0
    run = cli("sweep-report", str(out), "--out", str(tmp_path / "rep"))
    assert run.returncode == 0, run.stderr
    groups = json.loads((tmp_path / "rep.json").read_text())["groups"]
    assert [(g["family"], g["scenario_path"], g["missions"]) for g in groups] == [
        (None, str(a), 2), (None, str(b), 2), ("m2n1:mission_time=30", None, 2)]
    rows = read_rows(out)
    for g in groups:
        rs = [r for r in rows if r.get("scenario_path") == g["scenario_path"]
              and r["family"] == g["family"]]
        assert g["reward"]["mean"] == pytest.approx(sum(r["reward"] for r in rs) / len(rs))
    md = (tmp_path / "rep.md").read_text()
    assert "| family / scenario |" in md
    assert f"| {a} | grid |" in md and f"| {b} | grid |" in md
    _write_json(a, _mission("alpha", mission_time=20.0))
    assert cli(*args).returncode == 0
    cli("sweep-report", str(out), "--out", str(tmp_path / "rep2"))
    groups = json.loads((tmp_path / "rep2.json").read_text())["groups"]
    assert sorted(g["missions"] for g in groups if g["scenario_path"] == str(a)) == [2, 2]
    md = (tmp_path / "rep2.md").read_text()
    assert md.count(f"| {a} @") == 2 and f"| {b} | grid |" in md


# -- Dask -------------------------------------------------------------------------------------


@pytest.mark.xdist_group("dask")  # one Dask cluster at a time (as in test_sweep.py)
def test_user_missions_run_on_dask_worker_processes(tmp_path: Path) -> None:
    """On two local Dask worker processes (``workers=2``, what ``--workers 2`` does), scenario
    files, a TOML family and an overridden family give the rows they give in process, even
    with every user file deleted before the sweep starts: tasks carry what the workers need."""
    a = _write_json(tmp_path / "a.json", _mission("alpha"))
    b = _write_toml(tmp_path / "b.toml", _mission("beta", shift=2.0))
    fam = tmp_path / "fam.toml"
    fam.write_text('name = "own"\ntargets = 3\nmission_time = 30\n')
    tasks = expand([str(fam), "m2n4:targets=2,mission_time=30"], [0, 1], formulations=["paper"],
                   solver_options={"resolution": "12"}, scenarios=[str(a), str(b)])
    for f in (a, b, fam):
        f.unlink()
    local, dask = tmp_path / "local.jsonl", tmp_path / "dask.jsonl"
    run_sweep(tasks, local, workers=0, progress=False)
    stats = run_sweep(tasks, dask, workers=2, progress=False)
    assert stats.ran == len(tasks) == 8
    by_key = {r["key"]: _strip(r) for r in read_rows(local)}
    assert {r["key"]: _strip(r) for r in read_rows(dask)} == by_key


# -- errors -----------------------------------------------------------------------------------


BAD_INPUT = [
    (["--scenarios", "{tmp}/missing.json"], ["missing.json", "no such file"]),
    (["--scenarios", "{tmp}/nowhere/*.json"], ["*.json", "no file matches"]),
    (["--scenarios", "{tmp}"], ["is a directory"]),
    (["--scenarios", "{tmp}/bad.json"], ["bad.json", "targets[0].alpha", "<= 1"]),
    (["--family", "{tmp}/typo.toml"], ["typo.toml", "vehicels", "did you mean 'vehicles'"]),
    (["--family", "{tmp}/type.toml"], ["type.toml", "targets", "must be an integer"]),
    (["--family", "{tmp}/range.toml"], ["range.toml", "alpha", "<= 1"]),
    (["--family", "{tmp}/absent.toml"], ["absent.toml", "no such family file"]),
    (["--family", "m4n16:tragets=20"], ["tragets", "did you mean 'targets'"]),
    (["--family", "m4n16:name=x"], ["name", "unknown family parameter"]),
    (["--family", "m4n16:targets=many"], ["targets", "expected an integer", "many"]),
    (["--family", "m4n61"], ["unknown family", "m4n61"]),
    (["--family", "m2n4", "--seeds=-1:3"], ["--seeds", "integer >= 0", "-1"]),
    (["--family", "m2n4", "--seeds", "0,x"], ["--seeds", "integer >= 0", "'x'"]),
    (["--family", "m2n4", "--seeds", "1.5"], ["--seeds", "integer >= 0"]),
    (["--family", "m2n4", "--seeds", "5:5"], ["--seeds", "greater than A"]),
    (["--seeds", "0:3"], ["--family and/or --scenarios"]),
]


@pytest.mark.parametrize(("args", "words"), BAD_INPUT, ids=[" ".join(a) for a, _ in BAD_INPUT])
def test_bad_input_is_one_line_and_exit_2(cli: Cli, tmp_path: Path, args: list[str],
                                          words: list[str]) -> None:
    """Every bad scenario file, glob, family file, override and seed list is refused before
    any work: exit 2, one line on stderr naming the problem, no traceback, no output file."""
    bad = _mission("bad")
    bad["targets"][0]["alpha"] = 1.5
    _write_json(tmp_path / "bad.json", bad)
    (tmp_path / "typo.toml").write_text("vehicels = 3\n")
    (tmp_path / "type.toml").write_text('targets = "five"\n')
    (tmp_path / "range.toml").write_text("alpha = 1.5\n")
    out = tmp_path / "never.jsonl"
    run = cli("sweep", *(a.format(tmp=tmp_path) for a in args), "--out", str(out), *FAST)
    assert_clean_error(run, *words)
    assert not out.exists()


def test_parse_seeds_has_seed_value_semantics() -> None:
    """``--seeds`` accepts what ``--seed`` accepts (integers >= 0, spaces allowed), in the order
    given, each seed once; anything else is an OptionError."""
    assert parse_seeds("0:3") == [0, 1, 2]
    assert parse_seeds(" 2, 0 ,2") == [2, 0]
    assert parse_seeds("7") == [7]
    for bad in ("-1", "1:-1", "a:3", "1.0", "", "4:2", "True"):
        with pytest.raises(OptionError):
            parse_seeds(bad)


def test_family_file_name_cannot_shadow_a_registered_family(tmp_path: Path) -> None:
    """A TOML family named like a registered one is refused unless its parameters are the
    registered ones (then it is that family, with the same keys)."""
    clash = tmp_path / "clash.toml"
    clash.write_text('name = "m2n4"\ntargets = 5\n')
    with pytest.raises(OptionError, match="registered family"):
        resolve_family(str(clash))
    same = tmp_path / "same.toml"
    same.write_text('name = "m2n4"\n')
    assert resolve_family(str(same)) == get_family("m2n4")
    (task,) = expand([str(same)], [0])
    assert task.family_hash is None


def test_row_splits_out_the_reward_of_emerging_targets() -> None:
    """``reward_emerging`` is the expected reward of the captures of targets that appear after
    the start: the mission's captures re-added by hand, and 0 on a family without them."""
    from crh_opt.api import simulate
    from crh_opt.workflow.families import get_family

    task = expand(["m2n6-emerging"], [3], formulations=["team"])[0]
    row = run_task(task)
    sc = get_family("m2n6-emerging").generate(3)
    late = {t.id for t in sc.targets if t.appears_at > 0}
    res = simulate(sc, formulation="team", seed=3)
    want = sum(c.reward for c in res.captures if c.target in late)
    assert want > 0 and row["reward_emerging"] == pytest.approx(want, rel=1e-12)
    assert row["reward_emerging"] < row["reward"]
    plain = run_task(expand(["m2n1"], [0], formulations=["paper"])[0])
    assert plain["reward_emerging"] == 0
