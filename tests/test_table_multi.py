"""`crh-opt table` with several formulations side by side, and its output directory and seed."""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Callable
from pathlib import Path

import pytest
from conftest import CliRun, assert_clean_error, make_doc, target, vehicle

from crh_opt.cli.table import formulation_list

Cli = Callable[..., CliRun]
FAST = ("--solver-opt", "resolution=12")

# The single-formulation headers; the bound's column is named for the method that gave it
# (the default, tightest, is the exhaustive search on these small missions).
MD_HEAD = ("| Case | exhaustive reward upper bound | CRH reward | CRH / bound | "
           "ES time lower bound | "
           "CRH time | CRH time / min time | certified bound | best feasible | "
           "certified / best feasible | bound method | solver s |")
TEX_HEAD = (r"Case & exhaustive bound & CRH reward & ratio & ES time bound & CRH time & ratio & "
            r"certified bound & best feasible & ratio \\")
CSV_HEAD = ("scenario,bound,reward,reward_ratio,time_ratio_to_min,time_ratio_to_best,"
            "time_lower_bound,completion_time,bound_completion_time,bound_method,bound_status,"
            "bound_elapsed_s,all_visited,formulation,problems_solved,solve_time_s,evaluations,"
            "certified_bound,certified_status,routing_reward,best_feasible,sandwich")


@pytest.fixture
def tiny(tmp_path: Path) -> list[str]:
    """Two small scenario files (2 vehicles, 2 targets, T = 40)."""
    paths = []
    for name, y in (("tiny_a", 4.0), ("tiny_b", 6.0)):
        doc = make_doc(vehicles=[vehicle("v1", 0, 0), vehicle("v2", 0, y)],
                       targets=[target("t1", 10, 0), target("t2", 5, 8)],
                       name=name, mission_time=40.0)
        path = tmp_path / f"{name}.json"
        path.write_text(json.dumps(doc))
        paths.append(str(path))
    return paths


def _table(cli: Cli, out: Path, *args: str) -> CliRun:
    run = cli("table", *args, *FAST, "--out", str(out))
    assert run.returncode == 0, run.stderr
    return run


def test_one_formulation_keeps_the_single_table(cli: Cli, tiny: list[str],
                                                tmp_path: Path) -> None:
    """One formulation: today's columns in Markdown, LaTeX, CSV and a flat crh-table/1 JSON."""
    out = tmp_path / "one"
    run = _table(cli, out, *tiny, "--formulation", "paper")
    assert MD_HEAD in run.stdout.splitlines()
    assert "column group" not in run.stdout
    tex = (out / "table1.tex").read_text().splitlines()
    assert TEX_HEAD in tex and not any("multicolumn" in line for line in tex)
    assert (out / "table1.csv").read_text().splitlines()[0] == CSV_HEAD
    doc = json.loads((out / "table1.json").read_text())
    assert doc["format"] == "crh-table/1" and "formulations" not in doc
    assert [r["scenario"] for r in doc["rows"]] == ["tiny_a", "tiny_b"]
    assert all(r["formulation"] == "paper" for r in doc["rows"])
    # No --formulation at all (each scenario's own: paper) gives the same figures.
    _table(cli, tmp_path / "default", *tiny)
    default = json.loads((tmp_path / "default" / "table1.json").read_text())
    assert [r["reward"] for r in default["rows"]] == [r["reward"] for r in doc["rows"]]


def test_several_formulations_side_by_side(cli: Cli, tiny: list[str], tmp_path: Path) -> None:
    """Two formulations: one column group each in every format, figures as run alone."""
    out = tmp_path / "multi"
    run = _table(cli, out, *tiny, "--formulation", "paper", "--formulation", "consistent")
    head = next(line for line in run.stdout.splitlines() if line.startswith("| Case"))
    assert "paper: CRH reward" in head and "consistent: CRH reward" in head
    assert head.index("paper: CRH reward") < head.index("consistent: CRH reward")

    tex = (out / "table1.tex").read_text()
    assert r"\multicolumn{4}{c}{paper}" in tex and r"\multicolumn{4}{c}{consistent}" in tex
    assert r"\cmidrule(lr){7-10} \cmidrule(lr){11-14}" in tex

    rows = list(csv.DictReader(io.StringIO((out / "table1.csv").read_text())))
    assert [r["scenario"] for r in rows] == ["tiny_a", "tiny_b"]
    assert {"reward[paper]", "reward[consistent]", "bound"} <= set(rows[0])

    doc = json.loads((out / "table1.json").read_text())
    assert doc["format"] == "crh-table-multi/1"
    assert doc["formulations"] == ["paper", "consistent"]
    assert (out / "table1.png").read_bytes()[:4] == b"\x89PNG"

    # Each group holds what the formulation gives on its own.
    alone = tmp_path / "alone"
    _table(cli, alone, *tiny, "--formulation", "consistent")
    single = json.loads((alone / "table1.json").read_text())["rows"]
    for multi, one in zip(doc["rows"], single, strict=True):
        group = multi["formulations"]["consistent"]
        assert group["reward"] == one["reward"]
        assert group["completion_time"] == one["completion_time"]
        assert multi["bound"] == one["bound"]
        assert float(rows[doc["rows"].index(multi)]["reward[consistent]"]) == one["reward"]


def test_bound_is_computed_once_per_scenario(cli: Cli, tiny: list[str], tmp_path: Path,
                                             monkeypatch: pytest.MonkeyPatch) -> None:
    """Formulations side by side share the scenario's bounds (one computation of each, the
    step bound and the certified one, not one per formulation)."""
    import crh_opt.workflow.bounding
    import crh_opt.workflow.table

    calls: list[str] = []
    real = crh_opt.workflow.bounding.compute_bound

    def counting(scenario, method, *a, **kw):  # type: ignore[no-untyped-def]
        calls.append(f"{scenario.name}:{method}")
        return real(scenario, method, *a, **kw)

    # The table's own calls (the certified bound) and the tightest bound's (`iter_bounds`).
    monkeypatch.setattr(crh_opt.workflow.table, "compute_bound", counting)
    monkeypatch.setattr(crh_opt.workflow.bounding, "compute_bound", counting)
    _table(cli, tmp_path / "o", *tiny, "--formulation", "paper,consistent,wait")
    assert calls == ["tiny_a:exhaustive", "tiny_a:certified", "tiny_b:exhaustive",
                     "tiny_b:certified"]


def test_formulation_lists_split_like_sweep() -> None:
    """Comma-separated names, and ';' once a name carries ',' overrides."""
    assert formulation_list("paper,consistent") == ["paper", "consistent"]
    assert formulation_list("turn-cost:turn_weight=3;paper") == ["turn-cost:turn_weight=3",
                                                                  "paper"]
    assert formulation_list("paper") == ["paper"]


def test_comma_list_equals_repeated_flags(cli: Cli, tiny: list[str], tmp_path: Path) -> None:
    """``--formulation a,b`` and ``--formulation a --formulation b`` make the same groups."""
    _table(cli, tmp_path / "s", tiny[0], "--formulation", "paper;turn-cost:turn_weight=3")
    _table(cli, tmp_path / "r", tiny[0], "--formulation", "paper",
           "--formulation", "turn-cost:turn_weight=3")
    groups = [json.loads((tmp_path / d / "table1.json").read_text())["formulations"]
              for d in ("s", "r")]
    assert groups[0] == groups[1] == ["paper", "turn-cost:turn_weight=3"]
    # With ':' present, ',' belongs to the overrides (as in sweep): this names one, invalid.
    assert_clean_error(cli("table", tiny[0], "--formulation", "paper,turn-cost:turn_weight=3"),
                       "--formulation")


def test_out_directory_is_created(cli: Cli, tiny: list[str], tmp_path: Path) -> None:
    """--out names a directory that does not exist yet: it is made, parents included."""
    out = tmp_path / "new" / "deeper"
    _table(cli, out, tiny[0], "--stem", "t")
    assert sorted(p.name for p in out.iterdir()) == ["t.csv", "t.json", "t.md", "t.png",
                                                      "t.tex"]


def test_latex_says_it_needs_booktabs(cli: Cli, tiny: list[str], tmp_path: Path) -> None:
    """The .tex file starts with a comment naming booktabs, single and side by side."""
    for name, forms in (("one", "paper"), ("two", "paper,consistent")):
        _table(cli, tmp_path / name, tiny[0], "--formulation", forms)
        first = (tmp_path / name / "table1.tex").read_text().splitlines()[0]
        assert first.startswith("%") and r"\usepackage{booktabs}" in first


def test_table_errors_are_one_line(cli: Cli, tiny: list[str], tmp_path: Path) -> None:
    """Bad seed, repeated or unknown formulation, --out a file: exit 2, one line."""
    assert_clean_error(cli("table", tiny[0], "--seed", "-1"), "--seed", ">= 0")
    assert_clean_error(cli("table", tiny[0], "--seed", "x"), "--seed", "integer")
    assert_clean_error(cli("table", tiny[0], "--formulation", "paper,paper", "--out",
                           str(tmp_path / "d")), "paper", "more than once")
    assert_clean_error(cli("table", tiny[0], "--formulation", "paper,nope"), "nope")
    afile = tmp_path / "afile"
    afile.write_text("")
    assert_clean_error(cli("table", tiny[0], "--out", str(afile)), "--out",
                       "not a directory")
    assert not (tmp_path / "d").exists()
