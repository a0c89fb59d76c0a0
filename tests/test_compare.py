"""`crh-opt compare`: paired statistics with known answers, input kinds, formats and errors."""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import scipy.stats
from conftest import CliRun, assert_clean_error, make_scenario, target, vehicle

from crh_opt.compare import (
    CompareError,
    Run,
    compare,
    pair_stats,
    runs_from_results,
    runs_from_rows,
    varying_axes,
)

Cli = Callable[..., CliRun]

# The known-answer sweep: baseline `paper`, method `consistent`, six paired missions.
BASE = [10.0, 20.0, 30.0, 40.0, 50.0, 60.0]
METHOD = [12.0, 20.0, 27.0, 45.0, 50.0, 61.0]
DIFF = [2.0, 0.0, -3.0, 5.0, 0.0, 1.0]  # 3 wins, 2 ties, 1 loss


def _row(family: str, seed: int, formulation: str, reward: float | None, *,
         solver: str = "grid", policy: str = "crh", **extra: Any) -> dict[str, Any]:
    """A sweep row as `crh_opt.sweep.run_sweep` writes it (the fields compare reads)."""
    row = {"format": "crh-sweep-row/1",
           "key": f"{family}-s{seed}|{solver}[]|{formulation}|{policy}|{seed}|-|test",
           "family": family, "scenario": f"{family}-s{seed}", "seed": seed, "solver": solver,
           "solver_options": {}, "formulation": formulation, "policy": policy,
           "reward": reward, "completion_time": None if reward is None else 100.0 - reward}
    row.update(extra)
    return row


def _write(path: Path, rows: Sequence[dict[str, Any]]) -> Path:
    path.write_text("".join(json.dumps(r) + "\n" for r in rows))
    return path


def _known_rows() -> list[dict[str, Any]]:
    rows = [_row("m2n1", s, "paper", b) for s, b in enumerate(BASE)]
    rows += [_row("m2n1", s, "consistent", m) for s, m in enumerate(METHOD)]
    return rows


@pytest.fixture
def known(tmp_path: Path) -> Path:
    """The known-answer sweep file, plus one mission of each method without a partner."""
    rows = _known_rows()
    rows.append(_row("m2n1", 6, "paper", 70.0))       # no `consistent` run
    rows.append(_row("m2n1", 7, "consistent", 80.0))  # no `paper` run
    return _write(tmp_path / "known.jsonl", rows)


# -- the statistics -------------------------------------------------------------------------


def test_known_differences_wins_ties_losses_and_ratio() -> None:
    """Mean difference, wins/ties/losses and mean ratio equal the hand-computed answers."""
    c = compare(runs_from_rows(_known_rows()), n_resamples=999)
    assert c.by == ("formulation",) and c.baseline == "paper"
    assert c.methods == ("paper", "consistent")
    (p,) = c.pairs
    assert p.n == 6 and p.dropped == 0
    assert p.differences == tuple(DIFF)
    assert p.mean_difference == pytest.approx(sum(DIFF) / 6)
    assert (p.wins, p.ties, p.losses) == (3, 2, 1)
    assert p.mean_baseline == pytest.approx(35.0) and p.mean_method == pytest.approx(215 / 6)
    ratio = np.mean([m / b for b, m in zip(BASE, METHOD, strict=True)])
    assert p.mean_ratio == pytest.approx(ratio) and p.ratio_n == 6


def test_tolerance_turns_small_differences_into_ties() -> None:
    """With tolerance 1.5 the difference of 1 is a tie; the Wilcoxon test sees it as zero."""
    c = compare(runs_from_rows(_known_rows()), tolerance=1.5, n_resamples=999)
    (p,) = c.pairs
    assert (p.wins, p.ties, p.losses) == (2, 3, 1)
    expected = scipy.stats.wilcoxon([2.0, 0.0, -3.0, 5.0, 0.0, 0.0])
    assert p.p_value == pytest.approx(float(expected.pvalue))


def test_wilcoxon_matches_scipy_on_the_same_numbers() -> None:
    """The p-value and statistic are scipy.stats.wilcoxon's on the paired differences."""
    (p,) = compare(runs_from_rows(_known_rows()), n_resamples=999).pairs
    expected = scipy.stats.wilcoxon(np.array(METHOD) - np.array(BASE))
    assert p.p_value == pytest.approx(float(expected.pvalue), rel=1e-12)
    assert p.wilcoxon_statistic == pytest.approx(float(expected.statistic))


def test_bootstrap_interval_contains_the_mean_and_is_deterministic() -> None:
    """The CI holds the mean difference, repeats exactly for one seed, moves with another."""
    runs = runs_from_rows(_known_rows())

    def ci(seed: int) -> tuple[float | None, float | None]:
        (p,) = compare(runs, n_resamples=2000, rng=np.random.default_rng(seed)).pairs
        return p.ci_low, p.ci_high

    low, high = ci(3)
    assert low is not None and high is not None
    assert low <= sum(DIFF) / 6 <= high and low < high
    assert ci(3) == (low, high)
    # Six values put the interval on a coarse lattice of means; with 40 the seed shows.
    values = np.random.default_rng(0).normal(1.0, 2.0, size=40)
    base = {f"m{i}": 0.0 for i in range(40)}
    meth = {f"m{i}": float(v) for i, v in enumerate(values)}

    def wide(seed: int) -> tuple[float | None, float | None]:
        p = pair_stats(base, meth, n_resamples=2000, rng=np.random.default_rng(seed))
        return p.ci_low, p.ci_high

    assert wide(1) == wide(1) != wide(2)
    # The interval is scipy.stats.bootstrap's with the child generator compare hands it.
    child = np.random.default_rng(3).spawn(1)[0]
    ref = scipy.stats.bootstrap((np.array(DIFF),), np.mean, n_resamples=2000, rng=child)
    assert (low, high) == (ref.confidence_interval.low, ref.confidence_interval.high)


def test_bootstrap_leaves_global_random_state_alone() -> None:
    """A comparison neither reads nor advances numpy's global random state."""
    # The legacy global state is touched on purpose here: the test is that compare does not.
    before = np.random.get_state()  # noqa: NPY002
    compare(runs_from_rows(_known_rows()), n_resamples=500)
    after = np.random.get_state()  # noqa: NPY002
    assert np.array_equal(after[1], before[1]) and after[2] == before[2]


def test_degenerate_cases_are_stated() -> None:
    """n < 2, identical differences and all-zero differences give no p-value and say why."""
    one = pair_stats({"a": 1.0}, {"a": 3.0})
    assert one.n == 1 and one.mean_difference == 2.0 and one.wins == 1
    assert one.ci_low is None and one.p_value is None
    assert any("n < 2" in n for n in one.notes)

    same = pair_stats({"a": 1.0, "b": 2.0, "c": 5.0}, {"a": 2.0, "b": 3.0, "c": 6.0})
    assert (same.ci_low, same.ci_high, same.ci_method) == (1.0, 1.0, "degenerate")
    assert same.p_value is not None

    zero = pair_stats({"a": 1.0, "b": 2.0}, {"a": 1.0, "b": 2.0})
    assert zero.ties == 2 and zero.p_value is None and zero.mean_difference == 0.0
    assert any("within the tolerance" in n for n in zero.notes)

    ratio = pair_stats({"a": 0.0, "b": 2.0}, {"a": 1.0, "b": 3.0})
    assert ratio.mean_ratio == pytest.approx(1.5) and ratio.ratio_n == 1


def test_lower_is_better_metrics_swap_wins_and_losses() -> None:
    """completion_time: a shorter time wins (the known file has time = 100 - reward)."""
    c = compare(runs_from_rows(_known_rows(), metric="completion_time"),
                metric="completion_time", n_resamples=999)
    assert not c.higher_is_better
    (p,) = c.pairs
    assert (p.wins, p.ties, p.losses) == (3, 2, 1)
    assert p.mean_difference == pytest.approx(-sum(DIFF) / 6)


def test_unpaired_missions_and_missing_values_are_counted() -> None:
    """A mission with a run of only one method, or without a value, is dropped and counted."""
    rows = [*_known_rows(), _row("m2n1", 6, "paper", 70.0), _row("m2n1", 7, "consistent", 1.0),
            _row("m2n1", 8, "paper", 1.0), _row("m2n1", 8, "consistent", None)]
    c = compare(runs_from_rows(rows), n_resamples=999)
    (p,) = c.pairs
    assert p.n == 6 and (p.only_baseline, p.only_method) == (2, 1)
    assert c.missing_values == 1 and c.missions == 9


def test_baseline_choice_and_several_methods() -> None:
    """Each method is compared with the named baseline; the default is the first method."""
    rows = [*_known_rows(), *(_row("m2n1", s, "wait", b + 1.0) for s, b in enumerate(BASE))]
    c = compare(runs_from_rows(rows), baseline="consistent", n_resamples=999)
    assert [p.method for p in c.pairs] == ["paper", "wait"]
    assert c.pairs[0].differences == tuple(-d for d in DIFF)
    assert compare(runs_from_rows(rows), n_resamples=99).baseline == "paper"
    with pytest.raises(CompareError, match="--baseline 'nope'"):
        compare(runs_from_rows(rows), baseline="nope")


def test_methods_detected_from_what_varies() -> None:
    """A solver that follows the formulation adds nothing; a crossed one is an axis of its own."""
    follows = [_row("m2n1", 0, "paper", 1.0), _row("m2n1", 0, "recommended", 2.0,
                                                    solver="rollout")]
    assert varying_axes(runs_from_rows(follows)) == ("formulation",)
    crossed = [_row("m2n1", 0, f, 1.0, solver=s) for f in ("paper", "wait")
               for s in ("grid", "ipopt")]
    assert varying_axes(runs_from_rows(crossed)) == ("formulation", "solver")
    c = compare(runs_from_rows(crossed), n_resamples=99)
    assert c.methods == ("paper / grid", "paper / ipopt", "wait / grid", "wait / ipopt")
    with pytest.raises(CompareError, match="more than one run of method 'paper'"):
        compare(runs_from_rows(crossed), by=["formulation"])


def test_result_files_pair_on_the_scenario(tmp_path: Path) -> None:
    """crh-result/1 files of two formulations on two scenarios pair on the scenario name."""
    import crh_opt

    runs, rewards = [], {}
    for name, y in (("one", 4.0), ("two", 6.0)):
        sc = make_scenario(name=name, mission_time=40.0,
                           vehicles=[vehicle("v1", 0, 0), vehicle("v2", 0, y)],
                           targets=[target("t1", 10, 0), target("t2", 5, 8)])
        for f in ("paper", "consistent"):
            r = crh_opt.simulate(sc, solver_options={"resolution": 12}, formulation=f)
            path = tmp_path / f"{name}-{f}.json"
            path.write_text(r.to_json())
            runs.append(crh_opt.load_result(path))
            rewards[name, f] = r.total_reward
    c = compare(runs_from_results(runs), n_resamples=99)
    (p,) = c.pairs
    assert p.missions == ("one", "two")
    assert p.differences == pytest.approx(
        [rewards[m, "consistent"] - rewards[m, "paper"] for m in ("one", "two")])


# -- the command ----------------------------------------------------------------------------


def test_cli_markdown_reports_pairs_and_dropped_missions(cli: Cli, known: Path) -> None:
    """Default output: a Markdown table on stdout, and the unpaired missions named."""
    run = cli("compare", str(known), "--resamples", "999")
    assert run.returncode == 0, run.stderr
    line = next(x for x in run.stdout.splitlines() if x.startswith("| consistent |"))
    cells = [c.strip() for c in line.strip("|").split("|")]
    assert cells[:3] == ["consistent", "6", "2"]
    assert cells[5] == f"{sum(DIFF) / 6:.4f}"
    assert cells[7:10] == ["3", "2", "1"]
    p = float(scipy.stats.wilcoxon(DIFF).pvalue)
    assert cells[10] == f"{p:.3g}"
    assert "2 mission(s) dropped for lack of a partner (1 only with paper, 1 only with " \
        "consistent)" in run.stdout


def test_cli_json_csv_latex_agree(cli: Cli, known: Path, tmp_path: Path) -> None:
    """JSON, CSV and LaTeX carry the same figures; LaTeX says it needs booktabs."""
    out = tmp_path / "c.json"
    run = cli("compare", str(known), "--format", "json", "--out", str(out), "--seed", "5")
    assert run.returncode == 0, run.stderr
    doc = json.loads(out.read_text())
    assert doc["format"] == "crh-compare/1" and doc["seed"] == 5
    (pair,) = doc["pairs"]
    assert (pair["wins"], pair["ties"], pair["losses"], pair["dropped"]) == (3, 2, 1, 2)
    assert [m["difference"] for m in pair["per_mission"]] == DIFF
    assert pair["ci_low"] <= pair["mean_difference"] <= pair["ci_high"]

    run = cli("compare", str(known), "--format", "csv", "--seed", "5")
    (row,) = list(csv.DictReader(io.StringIO(run.stdout)))
    assert float(row["mean_difference"]) == pytest.approx(pair["mean_difference"])
    assert float(row["ci_low"]) == pair["ci_low"] and float(row["p_value"]) == pair["p_value"]
    assert (row["method"], row["baseline"], row["dropped"]) == ("consistent", "paper", "2")

    run = cli("compare", str(known), "--format", "latex")
    first = run.stdout.splitlines()[0]
    assert first.startswith("%") and r"\usepackage{booktabs}" in first
    assert r"\toprule" in run.stdout and r"\bottomrule" in run.stdout
    assert r"consistent & 6 & 2 &" in run.stdout


def test_cli_plots_both_kinds(cli: Cli, known: Path, tmp_path: Path) -> None:
    """--plot writes a PNG, as a scatter with y = x or as per-mission differences."""
    for kind in ("scatter", "difference"):
        png = tmp_path / f"{kind}.png"
        run = cli("compare", str(known), "--plot", str(png), "--plot-kind", kind,
                  "--resamples", "99")
        assert run.returncode == 0, run.stderr
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_by_where_and_result_files(cli: Cli, tmp_path: Path) -> None:
    """--by picks the axis, --where filters; result files and a sweep file mix."""
    rows = [*_known_rows(), *(_row("m2n1", s, "paper", b + 5.0, policy="routing")
                              for s, b in enumerate(BASE))]
    path = _write(tmp_path / "s.jsonl", rows)
    run = cli("compare", str(path), "--by", "policy", "--where", "formulation=paper",
              "--format", "json", "--resamples", "99")
    assert run.returncode == 0, run.stderr
    doc = json.loads(run.stdout)
    assert doc["methods"] == ["crh", "routing"]
    assert doc["pairs"][0]["mean_difference"] == pytest.approx(5.0)
    assert doc["pairs"][0]["wins"] == 6


def test_rows_without_a_key_are_all_read(cli: Cli, tmp_path: Path) -> None:
    """A hand-assembled file without row keys keeps every row (keys only de-duplicate)."""
    rows = [{k: v for k, v in r.items() if k != "key"} for r in _known_rows()]
    path = _write(tmp_path / "nokey.jsonl", rows)
    run = cli("compare", str(path), "--format", "json", "--resamples", "99")
    assert run.returncode == 0, run.stderr
    assert json.loads(run.stdout)["pairs"][0]["n"] == 6


def test_cli_on_a_real_sweep(cli: Cli, tmp_path: Path) -> None:
    """A sweep file written by run_sweep: every seed is a pair, rewards as in the rows."""
    from crh_opt.sweep import expand, read_rows, run_sweep

    out = tmp_path / "sweep.jsonl"
    run_sweep(expand(["m2n1"], range(4), formulations=("paper", "consistent"),
                     solver_options={"resolution": "12"}), out, workers=0, progress=False)
    run = cli("compare", str(out), "--format", "json", "--resamples", "99")
    assert run.returncode == 0, run.stderr
    (pair,) = json.loads(run.stdout)["pairs"]
    assert pair["n"] == 4 and pair["dropped"] == 0
    reward = {(r["formulation"], r["seed"]): r["reward"] for r in read_rows(out)}
    assert pair["mean_difference"] == pytest.approx(
        np.mean([reward["consistent", s] - reward["paper", s] for s in range(4)]))


def test_cli_errors_are_one_line(cli: Cli, known: Path, tmp_path: Path) -> None:
    """Bad input: exit 2, one line on stderr naming the problem, no traceback."""
    assert_clean_error(cli("compare", str(tmp_path / "missing.jsonl")), "missing.jsonl",
                       "no such file")
    assert_clean_error(cli("compare", str(known), "--baseline", "nope"), "--baseline",
                       "nope", "no such method")
    assert_clean_error(cli("compare", str(known), "--by", "colour"), "--by colour",
                       "unknown axis")
    assert_clean_error(cli("compare", str(known), "--metric", "speed"), "--metric speed")
    assert_clean_error(cli("compare", str(known), "--where", "seed=99"), "no input run")
    assert_clean_error(cli("compare", str(known), "--seed", "-1"), "--seed")
    assert_clean_error(cli("compare", str(known), "--plot", str(tmp_path / "p.jpg")), ".png")
    assert_clean_error(cli("compare", str(known), "--confidence", "1.5"), "--confidence")
    assert_clean_error(cli("compare", str(known), "--out", str(tmp_path / "no" / "x.md")),
                       "--out", "does not exist")
    other = tmp_path / "other.json"
    other.write_text('{"format": "crh-scenario/1"}\n')
    assert_clean_error(cli("compare", str(other)), "other.json", "neither a sweep")
    apart = _write(tmp_path / "apart.jsonl", [_row("m2n1", 0, "paper", 1.0),
                                              _row("m2n1", 1, "consistent", 2.0)])
    assert_clean_error(cli("compare", str(apart)), "no pairs", "'paper'")
    same = _write(tmp_path / "same.jsonl", [_row("m2n1", 0, "paper", 1.0)])
    assert_clean_error(cli("compare", str(same)), "nothing to compare")


def test_run_records_are_plain_values() -> None:
    """A Run is a frozen value: its mission and axes are what pairing uses."""
    (run,) = runs_from_rows([_row("m2n4", 3, "paper", 1.0, scenario_hash=None)])
    assert isinstance(run, Run) and run.mission == "m2n4-s3"
    assert run.axis("formulation") == "paper" and run.value == 1.0
    with pytest.raises(AttributeError):
        run.value = 2.0  # type: ignore[misc]
    (file_run,) = runs_from_rows([{**_row("x", 0, "paper", 1.0), "family": None,
                                   "scenario_path": "a.toml", "scenario_hash": "ab12"}])
    assert file_run.mission == "a.toml-s0#ab12"
