"""The bound column of `crh-opt table`: the tightest bound that answers, statuses in notes."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

from conftest import CliRun, make_doc, target, vehicle

from crh_opt.render.tables import bound_heading, status_notes

Cli = Callable[..., CliRun]
FAST = ("--solver-opt", "resolution=12")


def _write(tmp_path: Path, name: str, **kw: object) -> str:
    path = tmp_path / f"{name}.json"
    path.write_text(json.dumps(make_doc(name=name, **kw)))  # type: ignore[arg-type]
    return str(path)


def _table(cli: Cli, out: Path, *args: str) -> tuple[CliRun, dict[str, object]]:
    run = cli("table", *args, *FAST, "--out", str(out))
    assert run.returncode == 0, run.stderr
    return run, json.loads((out / "table1.json").read_text())


def test_past_the_exhaustive_size_the_default_takes_the_least_other_bound(
        cli: Cli, tmp_path: Path) -> None:
    """15 targets (the exhaustive search stops at 14): a finite bound, the least of the others,
    and the column says which; the exhaustive search's refusal is not in a cell."""
    from crh_opt.model import load_scenario
    from crh_opt.workflow.bounding import compute_bound

    targets = [target(f"t{k}", 3 + 2 * (k % 5), 2 * (k // 5)) for k in range(15)]
    path = _write(tmp_path, "fifteen", targets=targets, mission_time=30.0)
    run, doc = _table(cli, tmp_path / "o", path, "--formulation", "paper")
    (row,) = doc["rows"]  # type: ignore[attr-defined]
    sc = load_scenario(path)
    others = {m: compute_bound(sc, m).bound for m in ("assignment", "lp", "route")}
    assert row["bound"] == min(others.values())
    assert row["bound_method"] == min(others, key=lambda m: others[m])
    head = next(line for line in run.stdout.splitlines() if line.startswith("| Case"))
    assert f"| {row['bound_method']} reward upper bound |" in head
    line = next(x for x in run.stdout.splitlines() if x.startswith("| fifteen"))
    assert len(line) < 300 and "exhaustive" not in line


def test_an_unsupported_mission_gets_a_dash_and_a_footnote(cli: Cli, tmp_path: Path) -> None:
    """A moving target: no step-model bound; the cell says ``method [1]``, note 1 says why."""
    moving = target("t1", 10, 0, motion={"velocity": [0.2, 0.0]})
    path = _write(tmp_path, "moving", targets=[moving, target("t2", 5, 8)], mission_time=40.0)
    run, doc = _table(cli, tmp_path / "o", path, "--formulation", "paper")
    (row,) = doc["rows"]  # type: ignore[attr-defined]
    assert row["bound"] is None and row["bound_status"] != "ok"
    line = next(x for x in run.stdout.splitlines() if x.startswith("| moving"))
    assert f"| {row['bound_method']} [1] |" in line and row["bound_status"] not in line
    assert f"[1] {row['bound_method']}: {row['bound_status']}" in run.stdout
    tex = (tmp_path / "o" / "table1.tex").read_text()
    assert "-$^{1}$" in tex and r"\footnotesize [1]" in tex


def test_a_named_bound_heads_its_column(cli: Cli, tmp_path: Path) -> None:
    path = _write(tmp_path, "small", vehicles=[vehicle("v1", 0, 0), vehicle("v2", 0, 4)],
                  targets=[target("t1", 10, 0), target("t2", 5, 8)], mission_time=40.0)
    run, _ = _table(cli, tmp_path / "o", path, "--bound", "lp", "--formulation", "paper")
    assert "| lp reward upper bound |" in run.stdout
    assert "ES reward upper bound" not in run.stdout
    assert r"lp bound" in (tmp_path / "o" / "table1.tex").read_text()


def test_rows_with_different_methods_share_a_plain_heading_and_their_notes() -> None:
    rows = [{"bound_method": "exhaustive", "bound_status": "ok"},
            {"bound_method": "lp", "bound_status": "ok"},
            {"bound_method": "exhaustive", "bound_status": "unsupported: moving targets"},
            {"bound_method": "exhaustive", "bound_status": "unsupported: moving targets"}]
    assert bound_heading(rows) == "reward upper bound"
    assert bound_heading(rows[:1], short=True) == "exhaustive bound"
    cells, notes = status_notes(rows)
    assert cells == ["exhaustive", "lp", "exhaustive [1]", "exhaustive [1]"]
    assert notes == ["[1] exhaustive: unsupported: moving targets"]
