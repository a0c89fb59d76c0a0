"""`crh-opt compare`: paired statistics with known answers, groups, input kinds, formats, errors."""

from __future__ import annotations

import csv
import io
import json
import math
import re
import statistics
import zlib
from collections.abc import Callable, Sequence
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest
import scipy.stats
from conftest import CliRun, assert_clean_error, make_scenario, target, vehicle

from crh_opt.workflow.compare import (
    SCENARIO_SET,
    Comparison,
    Run,
    compare,
    runs_from_results,
    runs_from_rows,
    varying_axes,
)
from crh_opt.workflow.stats import (
    CompareError,
    StatsOptions,
    holm,
    pair_stats,
    rank_biserial,
)

Cli = Callable[..., CliRun]

# The known-answer sweep: baseline `paper`, method `consistent`, six paired missions.
BASE = [10.0, 20.0, 30.0, 40.0, 50.0, 60.0]
METHOD = [12.0, 20.0, 27.0, 45.0, 50.0, 61.0]
DIFF = [2.0, 0.0, -3.0, 5.0, 0.0, 1.0]  # 3 wins, 2 ties, 1 loss

# Twelve paired missions (enough for a bootstrap interval) for the stream tests.
WIDE = [3.1, -0.4, 2.2, 5.0, 1.7, -1.2, 0.9, 4.4, 2.8, 0.3, 3.6, 1.1]


def _row(family: str | None, seed: int, formulation: str | None, reward: float | None, *,
         solver: str | None = "grid", policy: str = "crh", **extra: Any) -> dict[str, Any]:
    """A sweep row as `crh_opt.workflow.sweep.run_sweep` writes it (the fields compare reads)."""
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


def _known_rows(family: str = "m2n1") -> list[dict[str, Any]]:
    rows = [_row(family, s, "paper", b) for s, b in enumerate(BASE)]
    rows += [_row(family, s, "consistent", m) for s, m in enumerate(METHOD)]
    return rows


def _one(runs: Sequence[Run], **kwargs: Any) -> Comparison:
    """The single group's comparison."""
    (c,) = compare(runs, **kwargs)
    return c


@pytest.fixture
def known(tmp_path: Path) -> Path:
    """The known-answer sweep file, plus one mission of each method without a partner."""
    rows = _known_rows()
    rows.append(_row("m2n1", 6, "paper", 70.0))       # no `consistent` run
    rows.append(_row("m2n1", 7, "consistent", 80.0))  # no `paper` run
    return _write(tmp_path / "known.jsonl", rows)


def _table(text: str, heading: str | None = None) -> list[dict[str, str]]:
    """The rows of the first Markdown table (after ``## heading`` if given), by header."""
    lines = text.splitlines()
    if heading is not None:
        lines = lines[lines.index(f"## {heading}"):]
    start = next(i for i, x in enumerate(lines) if x.startswith("| method |"))
    header = [c.strip() for c in lines[start].strip("|").split("|")]
    rows = []
    for line in lines[start + 2:]:
        if not line.startswith("|"):
            break
        rows.append(dict(zip(header, [c.strip() for c in line.strip("|").split("|")],
                             strict=True)))
    return rows


# -- the statistics -------------------------------------------------------------------------


def test_known_differences_wins_ties_losses_and_ratio() -> None:
    """Mean difference, wins/ties/losses and mean ratio equal the hand-computed answers."""
    c = _one(runs_from_rows(_known_rows()), options=StatsOptions(n_resamples=999))
    assert c.by == ("formulation",) and c.baseline == "paper" and c.group == "m2n1"
    assert c.methods == ("paper", "consistent")
    (p,) = c.pairs
    assert p.n == 6 and p.dropped == 0
    assert p.differences == tuple(DIFF)
    assert p.mean_difference == pytest.approx(sum(DIFF) / 6, abs=1e-12)
    assert (p.wins, p.ties, p.losses) == (3, 2, 1)
    assert p.mean_baseline == pytest.approx(35.0) and p.mean_method == pytest.approx(215 / 6)
    ratio = np.mean([m / b for b, m in zip(BASE, METHOD, strict=True)])
    assert p.mean_ratio == pytest.approx(ratio, rel=1e-12) and p.ratio_n == 6


def test_spread_of_the_differences() -> None:
    """SD (ddof 1) and IQR (linear percentiles) of DIFF: by hand, statistics and scipy."""
    (p,) = _one(runs_from_rows(_known_rows()), options=StatsOptions(n_resamples=99)).pairs
    # Sorted DIFF: -3 0 0 1 2 5. Q1 at position 1.25 is 0, Q3 at 3.75 is 1 + 0.75 = 1.75.
    assert p.iqr_difference == pytest.approx(1.75, abs=1e-12)
    assert p.iqr_difference == pytest.approx(float(scipy.stats.iqr(DIFF)), abs=1e-12)
    # Mean 5/6; sum of squares about it 39 - 6 (5/6)^2 = 209/6, over 5.
    assert p.sd_difference == pytest.approx(math.sqrt(209 / 30), rel=1e-12)
    assert p.sd_difference == pytest.approx(statistics.stdev(DIFF), rel=1e-12)
    one = pair_stats({"a": 1.0}, {"a": 3.0})
    assert one.sd_difference is None and one.iqr_difference is None


def test_rank_biserial_known_answers() -> None:
    """(T+ - T-) / (T+ + T-) over the ranks of |d|, zeros left out, by hand and via scipy."""
    # DIFF without its zeros: 2 -3 5 1, |d| ranks 2 3 4 1: T+ = 2 + 4 + 1 = 7, T- = 3.
    assert rank_biserial(np.array(DIFF)) == pytest.approx(0.4, abs=1e-12)
    # Tied |d|: 1 -1 2 ranks 1.5 1.5 3: T+ = 4.5, T- = 1.5.
    assert rank_biserial(np.array([1.0, -1.0, 2.0])) == pytest.approx(0.5, abs=1e-12)
    assert rank_biserial(np.array([0.0, 0.0])) is None
    assert rank_biserial(np.array([-1.0, -2.0])) == -1.0
    # scipy's two-sided statistic is min(T+, T-) = T- here, and T+ + T- = n(n + 1) / 2.
    w = float(scipy.stats.wilcoxon(DIFF).statistic)
    (p,) = _one(runs_from_rows(_known_rows()), options=StatsOptions(n_resamples=99)).pairs
    assert p.rank_biserial == pytest.approx(1 - 2 * w / 10, abs=1e-12)
    # Ties within the tolerance are zeros: with tolerance 1.5 the 1 drops out, T+ = 1 + 3.
    (q,) = _one(runs_from_rows(_known_rows()),
                options=StatsOptions(tolerance=1.5, n_resamples=99)).pairs
    assert q.rank_biserial == pytest.approx((4 - 2) / 6, abs=1e-12)


def test_holm_known_answers() -> None:
    """Holm's step-down adjustment by hand (not Bonferroni; running maximum; None kept)."""
    # Sorted 0.01, 0.03, 0.04: x3, x2, x1 = 0.03, 0.06, 0.04 -> running max 0.06.
    assert holm([0.01, 0.04, 0.03, None]) == pytest.approx((0.03, 0.06, 0.06, None))
    # Sorted 0.01 0.04 0.045: 0.03, 0.08, 0.045 -> 0.08.
    assert holm([0.04, 0.01, 0.045]) == pytest.approx((0.08, 0.03, 0.08))
    assert holm([0.6, 0.5]) == pytest.approx((1.0, 1.0))
    assert holm([0.02]) == (0.02,) and holm([None]) == (None,) and holm([]) == ()


def test_holm_over_the_methods_against_one_baseline() -> None:
    """Three methods against `paper`: p_holm is the Holm adjustment of their Wilcoxon p."""
    rows = _known_rows()
    rows += [_row("m2n1", s, "wait", b + d) for s, (b, d) in
             enumerate(zip(BASE, [1.0, 2.0, 3.0, 4.0, 5.0, 6.0], strict=True))]
    rows += [_row("m2n1", s, "turn-cost", b) for s, b in enumerate(BASE)]  # all ties: no p
    c = _one(runs_from_rows(rows), options=StatsOptions(n_resamples=99))
    p = [x.p_value for x in c.pairs]
    assert [x.method for x in c.pairs] == ["consistent", "wait", "turn-cost"]
    assert p[2] is None and c.holm_tests == 2
    raw = [float(scipy.stats.wilcoxon(DIFF).pvalue),
           float(scipy.stats.wilcoxon([1.0, 2.0, 3.0, 4.0, 5.0, 6.0]).pvalue)]
    assert p[:2] == pytest.approx(raw, rel=1e-12)
    low, high = sorted(raw)
    expected = {low: min(1.0, 2 * low), high: max(min(1.0, 2 * low), high)}
    assert [x.p_holm for x in c.pairs] == pytest.approx([expected[raw[0]], expected[raw[1]],
                                                         None])
    assert pair_stats({"a": 1.0, "b": 2.0}, {"a": 3.0, "b": 5.0}).p_holm is not None


def test_tolerance_turns_small_differences_into_ties() -> None:
    """With tolerance 1.5 the difference of 1 is a tie; the Wilcoxon test sees it as zero."""
    c = _one(runs_from_rows(_known_rows()),
             options=StatsOptions(tolerance=1.5, n_resamples=999))
    (p,) = c.pairs
    assert (p.wins, p.ties, p.losses) == (2, 3, 1)
    expected = scipy.stats.wilcoxon([2.0, 0.0, -3.0, 5.0, 0.0, 0.0])
    assert p.p_value == pytest.approx(float(expected.pvalue), rel=1e-12)


def test_wilcoxon_matches_scipy_on_the_same_numbers() -> None:
    """The p-value and statistic are scipy.stats.wilcoxon's on the paired differences."""
    (p,) = _one(runs_from_rows(_known_rows()), options=StatsOptions(n_resamples=999)).pairs
    expected = scipy.stats.wilcoxon(np.array(METHOD) - np.array(BASE))
    assert p.p_value == pytest.approx(float(expected.pvalue), rel=1e-12)
    assert p.wilcoxon_statistic == pytest.approx(float(expected.statistic), abs=1e-12)


def test_small_samples_get_the_student_t_interval() -> None:
    """Below 10 pairs the interval is mean -/+ t s / sqrt(n), said in ci_method and a note."""
    d = [6.95, 8.74, 23.91]
    base = {f"m{i}": 0.0 for i in range(3)}
    meth = {f"m{i}": x for i, x in enumerate(d)}
    p = pair_stats(base, meth)
    mean, s = sum(d) / 3, statistics.stdev(d)
    half = float(scipy.stats.t.ppf(0.975, 2)) * s / math.sqrt(3)
    assert p.ci_method == "t"
    assert (p.ci_low, p.ci_high) == pytest.approx((mean - half, mean + half), rel=1e-12)
    assert p.ci_low is not None and p.ci_low < 0 < p.ci_high  # the bootstrap's is > 6.95
    assert any("n = 3 < 10: Student t interval" in n for n in p.notes)
    # What the fallback avoids: the BCa interval at n = 3 stops at the largest difference.
    boot = pair_stats(base, meth, options=StatsOptions(bootstrap_min_n=3))
    assert boot.ci_method == "BCa" and boot.ci_high == pytest.approx(max(d), abs=1e-9)
    # The threshold: 9 pairs get t, 10 get the bootstrap.
    nine = pair_stats({f"m{i}": 0.0 for i in range(9)}, {f"m{i}": x for i, x in
                                                         enumerate(WIDE[:9])})
    ten = pair_stats({f"m{i}": 0.0 for i in range(10)}, {f"m{i}": x for i, x in
                                                         enumerate(WIDE[:10])})
    assert (nine.ci_method, ten.ci_method) == ("t", "BCa")
    with pytest.raises(CompareError, match="--bootstrap-min-n"):
        StatsOptions(bootstrap_min_n=1)


def _stream(seed: int, method: str, metric: str) -> np.random.Generator:
    """The documented derivation, written out independently of the code."""
    return np.random.default_rng(np.random.SeedSequence(
        [seed, zlib.crc32(method.encode()), zlib.crc32(metric.encode())]))


def _wide_rows(methods: Sequence[str], family: str = "m2n1") -> list[dict[str, Any]]:
    rows = [_row(family, s, "paper", 50.0) for s in range(len(WIDE))]
    for m in methods:
        rows += [_row(family, s, m, 50.0 + d) for s, d in enumerate(WIDE)]
    return rows


def test_bootstrap_interval_is_scipys_on_the_method_and_metric_stream() -> None:
    """From 10 pairs: scipy's bootstrap on SeedSequence([seed, crc32(method), crc32(metric)])."""
    runs = runs_from_rows(_wide_rows(["consistent"]))

    def ci(seed: int) -> tuple[float | None, float | None]:
        (p,) = _one(runs, options=StatsOptions(n_resamples=2000), seed=seed).pairs
        assert p.ci_method == "BCa"
        return p.ci_low, p.ci_high

    low, high = ci(3)
    assert low is not None and high is not None
    assert low <= float(np.mean(WIDE)) <= high and low < high
    assert ci(3) == (low, high) != ci(4)
    (p,) = _one(runs, options=StatsOptions(n_resamples=2000), seed=3).pairs
    assert p.differences == pytest.approx(WIDE, abs=1e-12)
    ref = scipy.stats.bootstrap((np.array(p.differences),), np.mean, n_resamples=2000,
                                rng=_stream(3, "consistent", "reward"))
    assert (low, high) == (ref.confidence_interval.low, ref.confidence_interval.high)
    # Another metric is another stream (same values, read as completion_time here).
    runs_t = runs_from_rows(_wide_rows(["consistent"]), metric="completion_time")
    (q,) = _one(runs_t, metric="completion_time", options=StatsOptions(n_resamples=2000),
                seed=3).pairs
    ref_t = scipy.stats.bootstrap((np.array(q.differences),), np.mean, n_resamples=2000,
                                  rng=_stream(3, "consistent", "completion_time"))
    assert (q.ci_low, q.ci_high) == (ref_t.confidence_interval.low,
                                     ref_t.confidence_interval.high)
    with pytest.raises(CompareError, match="--seed"):
        compare(runs, seed=-1)


def test_intervals_do_not_depend_on_table_order_or_other_methods() -> None:
    """A method's interval is the same whatever comes before it or beside it in the table."""
    options = StatsOptions(n_resamples=1000)

    def interval(methods: Sequence[str]) -> dict[str, tuple[float | None, float | None]]:
        c = _one(runs_from_rows(_wide_rows(methods)), options=options)
        return {p.method: (p.ci_low, p.ci_high) for p in c.pairs}

    alone = interval(["wait"])
    assert interval(["consistent", "wait"])["wait"] == alone["wait"]
    assert interval(["wait", "consistent"])["wait"] == alone["wait"]
    assert interval(["turn-cost", "consistent", "wait"])["wait"] == alone["wait"]
    # The same method in another group (family) on the same differences: the same interval.
    rows = _wide_rows(["consistent", "wait"]) + _wide_rows(["wait"], family="m4n16")
    by_group = {c.group: c.pairs[-1] for c in compare(runs_from_rows(rows), options=options)}
    assert (by_group["m4n16"].ci_low, by_group["m4n16"].ci_high) == alone["wait"]


def test_bootstrap_leaves_global_random_state_alone() -> None:
    """A comparison neither reads nor advances numpy's global random state."""
    # The legacy global state is touched on purpose here: the test is that compare does not.
    before = np.random.get_state()  # noqa: NPY002
    compare(runs_from_rows(_wide_rows(["consistent"])), options=StatsOptions(n_resamples=500))
    after = np.random.get_state()  # noqa: NPY002
    assert np.array_equal(after[1], before[1]) and after[2] == before[2]


def test_degenerate_cases_are_stated() -> None:
    """n < 2, identical differences and all-zero differences give no p-value and say why."""
    one = pair_stats({"a": 1.0}, {"a": 3.0})
    assert one.n == 1 and one.mean_difference == 2.0 and one.wins == 1
    assert one.ci_low is None and one.p_value is None and one.p_holm is None
    assert any("n < 2" in n for n in one.notes)

    same = pair_stats({"a": 1.0, "b": 2.0, "c": 5.0}, {"a": 2.0, "b": 3.0, "c": 6.0})
    assert (same.ci_low, same.ci_high, same.ci_method) == (1.0, 1.0, "degenerate")
    assert same.p_value is not None and same.rank_biserial == 1.0

    zero = pair_stats({"a": 1.0, "b": 2.0}, {"a": 1.0, "b": 2.0})
    assert zero.ties == 2 and zero.p_value is None and zero.mean_difference == 0.0
    assert zero.rank_biserial is None
    assert any("within the tolerance" in n for n in zero.notes)

    ratio = pair_stats({"a": 0.0, "b": 2.0}, {"a": 1.0, "b": 3.0})
    assert ratio.mean_ratio == pytest.approx(1.5) and ratio.ratio_n == 1


def test_lower_is_better_metrics_swap_wins_and_losses() -> None:
    """completion_time: a shorter time wins (the known file has time = 100 - reward)."""
    c = _one(runs_from_rows(_known_rows(), metric="completion_time"),
             metric="completion_time", options=StatsOptions(n_resamples=999))
    assert not c.higher_is_better
    (p,) = c.pairs
    assert (p.wins, p.ties, p.losses) == (3, 2, 1)
    assert p.mean_difference == pytest.approx(-sum(DIFF) / 6)


def test_unpaired_missions_and_missing_values_are_counted() -> None:
    """A mission with a run of only one method, or without a value, is dropped and counted."""
    rows = [*_known_rows(), _row("m2n1", 6, "paper", 70.0), _row("m2n1", 7, "consistent", 1.0),
            _row("m2n1", 8, "paper", 1.0), _row("m2n1", 8, "consistent", None)]
    c = _one(runs_from_rows(rows), options=StatsOptions(n_resamples=999))
    (p,) = c.pairs
    assert p.n == 6 and (p.only_baseline, p.only_method) == (2, 1)
    assert c.missing_values == 1 and c.missions == 9


def test_baseline_choice_and_several_methods() -> None:
    """Each method is compared with the named baseline; the default is the first method."""
    rows = [*_known_rows(), *(_row("m2n1", s, "wait", b + 1.0) for s, b in enumerate(BASE))]
    c = _one(runs_from_rows(rows), baseline="consistent", options=StatsOptions(n_resamples=999))
    assert [p.method for p in c.pairs] == ["paper", "wait"]
    assert c.pairs[0].differences == tuple(-d for d in DIFF)
    assert _one(runs_from_rows(rows), options=StatsOptions(n_resamples=99)).baseline == "paper"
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
    c = _one(runs_from_rows(crossed), options=StatsOptions(n_resamples=99))
    assert c.methods == ("paper / grid", "paper / ipopt", "wait / grid", "wait / ipopt")
    with pytest.raises(CompareError, match="more than one run of method 'paper'"):
        compare(runs_from_rows(crossed), by=["formulation"])


# -- groups and pairing ---------------------------------------------------------------------


def test_families_are_compared_apart_by_default() -> None:
    """Two families: one comparison each, in input order; pooled only when asked."""
    rows = _known_rows("m2n8") + _wide_rows(["consistent"], family="m4n16")
    runs = runs_from_rows(rows)
    options = StatsOptions(n_resamples=99)
    small, large = compare(runs, options=options)
    assert (small.group, large.group) == ("m2n8", "m4n16")
    assert (small.grouping, large.grouping) == ("family", "family")
    assert (small.pairs[0].n, large.pairs[0].n) == (6, 12)
    assert small.pairs[0].differences == tuple(DIFF)
    assert (small.missions, small.runs, large.missions, large.runs) == (6, 12, 12, 24)
    assert compare(runs, by=["family"], options=options) == (small, large)
    assert compare(runs, by=["family", "formulation"], options=options) == (small, large)
    (pooled,) = compare(runs, options=options, pool=True)
    assert pooled.group == "m2n8 + m4n16" and pooled.grouping == "pooled"
    assert pooled.pairs[0].n == 18 and pooled.missions == 18
    with pytest.raises(CompareError, match="--pool"):
        compare(runs, by=["family"], pool=True)


def test_scenario_files_and_results_form_the_scenario_set() -> None:
    """Rows of scenario files are one group apart from the families; a changed family is two."""
    files = [_row(None, s, f, float(s + (f == "wait")), scenario_path=f"m/{name}.toml",
                  scenario=name)
             for name in ("a", "b") for s in range(2) for f in ("paper", "wait")]
    fam = _known_rows("m4n16")
    for r in fam[:3] + fam[6:9]:
        r["family_hash"] = "aaaa1111bbbb"
    for r in fam[3:6] + fam[9:]:
        r["family_hash"] = "cccc2222dddd"
    groups = compare(runs_from_rows(files + fam), options=StatsOptions(n_resamples=99))
    assert [c.group for c in groups] == [SCENARIO_SET, "m4n16 @aaaa1111", "m4n16 @cccc2222"]
    assert [c.pairs[0].n for c in groups] == [4, 3, 3]
    assert groups[0].pairs[0].missions == ("m/a.toml-s0", "m/a.toml-s1", "m/b.toml-s0",
                                           "m/b.toml-s1")


def _result(scenario: str, seed: int | None, formulation: str, reward: float,
            policy: str = "crh") -> SimpleNamespace:
    """The fields of a MissionResult that compare reads."""
    return SimpleNamespace(scenario=scenario, seed=seed, policy=policy, formulation=formulation,
                           solver={"name": "grid", "options": {}}, total_reward=reward)


def test_results_pair_by_scenario_and_seed() -> None:
    """Several seeds of one method on one scenario are pairs, not duplicates."""
    results = [_result("one", s, f, 10.0 * s + (f == "wait"))
               for s in range(3) for f in ("paper", "wait")]
    c = _one(runs_from_results(results), options=StatsOptions(n_resamples=99))
    assert c.group == SCENARIO_SET
    (p,) = c.pairs
    assert p.missions == ("one-s0", "one-s1", "one-s2") and p.differences == (1.0, 1.0, 1.0)
    # The same seed twice is still a duplicate.
    with pytest.raises(CompareError, match="more than one run"):
        compare(runs_from_results([*results, _result("one", 0, "paper", 3.0)]))


def test_result_files_pair_on_the_scenario_and_seed(tmp_path: Path) -> None:
    """crh-result/1 files of two formulations on two scenarios pair on (scenario, seed)."""
    import crh_opt

    runs, rewards = [], {}
    for name, y in (("one", 4.0), ("two", 6.0)):
        sc = make_scenario(name=name, mission_time=40.0,
                           vehicles=[vehicle("v1", 0, 0), vehicle("v2", 0, y)],
                           targets=[target("t1", 10, 0), target("t2", 5, 8)])
        for f in ("paper", "consistent"):
            r = crh_opt.simulate(sc, solver_options={"resolution": 12}, formulation=f, seed=5)
            path = tmp_path / f"{name}-{f}.json"
            path.write_text(r.to_json())
            runs.append(crh_opt.load_result(path))
            rewards[name, f] = r.total_reward
    c = _one(runs_from_results(runs), options=StatsOptions(n_resamples=99))
    (p,) = c.pairs
    assert p.missions == ("one-s5", "two-s5")
    assert p.differences == pytest.approx(
        [rewards[m, "consistent"] - rewards[m, "paper"] for m in ("one", "two")])


# -- baselines ------------------------------------------------------------------------------


def _baseline_rows() -> list[dict[str, Any]]:
    """CRH with two formulations and `routing`, whose rows record no solver or formulation."""
    rows = [_row("m2n1", s, "paper", b) for s, b in enumerate(BASE)]
    rows += [_row("m2n1", s, "recommended", m, solver="rollout") for s, m in enumerate(METHOD)]
    rows += [_row("m2n1", s, None, b - 1.0, solver=None, policy="routing", solver_options=None)
             for s, b in enumerate(BASE)]
    return rows


def test_baseline_policy_rows_without_solver_or_formulation() -> None:
    """A baseline is labelled by its policy alone; CRH runs by their axes, as before."""
    rows = _baseline_rows()
    c = _one(runs_from_rows(rows), baseline="routing", options=StatsOptions(n_resamples=99))
    assert c.by == ("policy", "formulation")
    assert c.methods == ("crh / paper", "crh / recommended", "routing")
    assert [p.differences for p in c.pairs] == [
        (1.0,) * 6, tuple(m - b + 1.0 for b, m in zip(BASE, METHOD, strict=True))]
    # Missing fields read like null ones; --by formulation still labels routing by its policy.
    bare = [{k: v for k, v in r.items() if k not in ("solver", "formulation", "solver_options")}
            if r["policy"] == "routing" else r for r in rows]
    c2 = _one(runs_from_rows(bare), by=["formulation"], baseline="routing",
              options=StatsOptions(n_resamples=99))
    assert c2.methods == ("paper", "recommended", "routing")
    # A policy spec, recorded as the policy or as policy options, is the label.
    spec = [*_known_rows(), *(_row("m2n1", s, None, 1.0, solver=None,
                                   policy="routing:grouping=search") for s in range(6)),
            *(_row("m2n1", s, None, 2.0, solver=None, policy="routing",
                   policy_options={"grouping": "fixed"}) for s in range(6))]
    c3 = _one(runs_from_rows(spec), baseline="routing:grouping=search",
              options=StatsOptions(n_resamples=99))
    assert c3.methods == ("crh / paper", "crh / consistent", "routing:grouping=search",
                          "routing:grouping=fixed")


def test_old_baseline_rows_once_per_formulation_are_merged() -> None:
    """A baseline recorded under each formulation with the same value is one run; else an error."""
    rows = [_row("m2n1", s, f, b + (f == "recommended"), solver=sv) for s, b in enumerate(BASE)
            for f, sv in (("paper", "grid"), ("recommended", "rollout"))]
    old = [_row("m2n1", s, f, b - 2.0, solver=sv, policy="routing") for s, b in enumerate(BASE)
           for f, sv in (("paper", "grid"), ("recommended", "rollout"))]
    c = _one(runs_from_rows(rows + old), baseline="routing", options=StatsOptions(n_resamples=99))
    assert c.merged_runs == 6 and c.runs == 18
    assert [p.differences for p in c.pairs] == [(2.0,) * 6, (3.0,) * 6]
    old[1]["reward"] = 0.0
    with pytest.raises(CompareError, match="more than one run of method 'routing'"):
        compare(runs_from_rows(rows + old))


# -- the command ----------------------------------------------------------------------------


def test_cli_markdown_reports_pairs_and_dropped_missions(cli: Cli, known: Path) -> None:
    """Default output: a Markdown table on stdout, and the unpaired missions named."""
    run = cli("compare", str(known), "--resamples", "999")
    assert run.returncode == 0, run.stderr
    (row,) = _table(run.stdout, "m2n1")
    assert (row["method"], row["pairs"], row["dropped"]) == ("consistent", "6", "2")
    assert row["mean difference"] == f"{sum(DIFF) / 6:.4f}"
    assert (row["wins"], row["ties"], row["losses"]) == ("3", "2", "1")
    p = float(scipy.stats.wilcoxon(DIFF).pvalue)
    assert row["Wilcoxon p"] == row["Holm p"] == f"{p:.3g}"
    assert row["CI method"] == "t" and row["rank-biserial r"] == "0.4000"
    assert row["SD"] == f"{statistics.stdev(DIFF):.4f}" and row["IQR"] == "1.7500"
    assert "2 mission(s) dropped for lack of a partner (1 only with paper, 1 only with " \
        "consistent)" in run.stdout
    assert "n = 6 < 10: Student t interval" in run.stdout
    assert "one test in this table" in run.stdout


def test_cli_one_section_per_family_and_by_family(cli: Cli, tmp_path: Path) -> None:
    """--by family is accepted; the default already gives one table per family."""
    path = _write(tmp_path / "two.jsonl", _known_rows("m2n8") + _known_rows("m4n16"))
    run = cli("compare", str(path), "--resamples", "99")
    assert run.returncode == 0, run.stderr
    assert "## m2n8" in run.stdout and "## m4n16" in run.stdout
    assert [r["pairs"] for h in ("m2n8", "m4n16") for r in _table(run.stdout, h)] == ["6", "6"]
    assert cli("compare", str(path), "--resamples", "99", "--by", "family").stdout == run.stdout
    pooled = cli("compare", str(path), "--resamples", "99", "--pool", "--format", "json")
    (group,) = json.loads(pooled.stdout)["groups"]
    assert group["group"] == "m2n8 + m4n16" and group["pairs"][0]["n"] == 12


def test_cli_baseline_routing_with_null_solver_and_formulation(cli: Cli, tmp_path: Path) -> None:
    """--baseline routing works on rows where the baseline records no solver or formulation."""
    path = _write(tmp_path / "b.jsonl", _baseline_rows())
    run = cli("compare", str(path), "--baseline", "routing", "--format", "json",
              "--resamples", "99")
    assert run.returncode == 0, run.stderr
    (group,) = json.loads(run.stdout)["groups"]
    assert group["baseline"] == "routing"
    assert [p["method"] for p in group["pairs"]] == ["crh / paper", "crh / recommended"]
    assert group["pairs"][0]["mean_difference"] == pytest.approx(1.0)


def test_cli_json_csv_agree_at_full_precision(cli: Cli, known: Path, tmp_path: Path) -> None:
    """JSON and CSV carry the same figures, every one at full precision."""
    out = tmp_path / "c.json"
    run = cli("compare", str(known), "--format", "json", "--out", str(out), "--seed", "5")
    assert run.returncode == 0, run.stderr
    doc = json.loads(out.read_text())
    assert doc["format"] == "crh-compare/2" and doc["seed"] == 5
    (group,) = doc["groups"]
    assert group["group"] == "m2n1" and group["seed"] == 5 and group["bootstrap_min_n"] == 10
    (pair,) = group["pairs"]
    assert (pair["wins"], pair["ties"], pair["losses"], pair["dropped"]) == (3, 2, 1, 2)
    assert [m["difference"] for m in pair["per_mission"]] == DIFF
    assert pair["ci_low"] <= pair["mean_difference"] <= pair["ci_high"]
    assert pair["ci_method"] == "t" and pair["rank_biserial"] == pytest.approx(0.4)

    run = cli("compare", str(known), "--format", "csv", "--seed", "5")
    (row,) = list(csv.DictReader(io.StringIO(run.stdout)))
    for key in ("mean_difference", "ci_low", "ci_high", "p_value", "p_holm", "sd_difference",
                "iqr_difference", "rank_biserial", "mean_ratio"):
        assert float(row[key]) == pair[key], key
    assert (row["group"], row["method"], row["baseline"], row["dropped"]) == (
        "m2n1", "consistent", "paper", "2")
    assert (row["ci_method"], row["holm_tests"], row["seed"]) == ("t", "1", "5")


def _latex_tables(text: str) -> list[str]:
    return re.findall(r"\\begin\{table\}.*?\\end\{table\}", text, flags=re.S)


def _latex_header(table: str) -> list[str]:
    line = table.split("\\toprule\n", 1)[1].split("\n", 1)[0]
    return [h.strip() for h in line.removesuffix(r"\\").split(" & ")]


def test_cli_latex_tables_labels_columns_and_decimals(cli: Cli, tmp_path: Path) -> None:
    """One booktabs table per family, captioned and labelled; short columns; 2 decimals."""
    rows = _known_rows("m2n8") + _known_rows("m4n16")
    rows += [_row("m4n16", s, "wait", b + s) for s, b in enumerate(BASE)]
    path = _write(tmp_path / "two.jsonl", rows)
    run = cli("compare", str(path), "--format", "latex", "--resamples", "99")
    assert run.returncode == 0, run.stderr
    first = run.stdout.splitlines()[0]
    assert first.startswith("%") and r"\usepackage{booktabs}" in first
    tables = _latex_tables(run.stdout)
    assert len(tables) == 2
    for t, family in zip(tables, ("m2n8", "m4n16"), strict=True):
        assert rf"\label{{tab:compare-reward-{family}}}" in t
        assert f"on family {family}:" in t.split(r"\caption{", 1)[1]
        assert r"\toprule" in t and r"\midrule" in t and r"\bottomrule" in t
        assert _latex_header(t) == ["Method", "$n$", r"$\Delta$ mean", r"95\% CI", "W/T/L",
                                    "Holm $p$", r"$r_{\mathrm{rb}}$"]
    assert r"\begin{tabular}{lrrccrr}" in tables[0]
    p = float(scipy.stats.wilcoxon(DIFF).pvalue)
    assert "consistent & 6 & 0.83 & [" in tables[0]
    assert f"& 3/2/1 & {p:.2f} & 0.40 \\\\" in tables[0]
    assert "Holm-adjusted over the 2 methods" in tables[1]
    # Decimals, the full column set (distinct headers), and a label template.
    run = cli("compare", str(path), "--format", "latex", "--resamples", "99", "--decimals",
              "3", "--full", "--label", "tab:{metric}-study")
    tables = _latex_tables(run.stdout)
    header = _latex_header(tables[0])
    assert len(header) == 15 and len(set(header)) == 15
    assert {"Baseline mean", "Method mean", "Mean ratio", "SD", "IQR", "CI method",
            "Wilcoxon $p$", "Holm $p$", "Dropped"} <= set(header)
    assert "consistent & 6 & 0 & 35.000 & 35.833 & 0.833 & " in tables[0]
    assert [re.search(r"\\label\{(.*?)\}", t).group(1) for t in tables] == [  # type: ignore[union-attr]
        "tab:reward-study-m2n8", "tab:reward-study-m4n16"]
    one = _write(tmp_path / "one.jsonl", _known_rows("m2n8"))
    run = cli("compare", str(one), "--format", "latex", "--label", "tab:mine")
    assert r"\label{tab:mine}" in run.stdout


def test_cli_latex_negative_numbers_and_mixed_intervals(cli: Cli, tmp_path: Path) -> None:
    """A math minus, never -0.00; a table mixing t and bootstrap rows shows the CI method."""
    rows = [_row("m2n1", s, "paper", 50.0) for s in range(len(WIDE))]
    rows += [_row("m2n1", s, "wait", 50.0 - d) for s, d in enumerate(WIDE)]
    rows += [_row("m2n1", s, "consistent", 50.0 + d) for s, d in enumerate(WIDE[:4])]
    run = cli("compare", str(_write(tmp_path / "m.jsonl", rows)), "--format", "latex",
              "--resamples", "99")
    (table,) = _latex_tables(run.stdout)
    assert "CI method" in _latex_header(table)
    assert f"wait & 12 & $-${np.mean(WIDE):.2f} &" in table and "& BCa &" in table
    assert "& t &" in table and "-0.00" not in table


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
    (group,) = json.loads(run.stdout)["groups"]
    assert group["methods"] == ["crh", "routing"]
    assert group["pairs"][0]["mean_difference"] == pytest.approx(5.0)
    assert group["pairs"][0]["wins"] == 6


def test_rows_without_a_key_are_all_read(cli: Cli, tmp_path: Path) -> None:
    """A hand-assembled file without row keys keeps every row (keys only de-duplicate)."""
    rows = [{k: v for k, v in r.items() if k != "key"} for r in _known_rows()]
    path = _write(tmp_path / "nokey.jsonl", rows)
    run = cli("compare", str(path), "--format", "json", "--resamples", "99")
    assert run.returncode == 0, run.stderr
    assert json.loads(run.stdout)["groups"][0]["pairs"][0]["n"] == 6


def test_cli_on_a_real_sweep(cli: Cli, tmp_path: Path) -> None:
    """A sweep file written by run_sweep: every seed is a pair, rewards as in the rows."""
    from crh_opt.workflow.sweep import read_rows, run_sweep
    from crh_opt.workflow.tasks import expand

    out = tmp_path / "sweep.jsonl"
    run_sweep(expand(["m2n1"], range(4), formulations=("paper", "consistent"),
                     solver_options={"resolution": "12"}), out, workers=0, progress=False)
    run = cli("compare", str(out), "--format", "json", "--resamples", "99")
    assert run.returncode == 0, run.stderr
    (group,) = json.loads(run.stdout)["groups"]
    (pair,) = group["pairs"]
    assert group["group"] == "m2n1" and pair["n"] == 4 and pair["dropped"] == 0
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
    assert_clean_error(cli("compare", str(known), "--by", "family", "--pool"), "--pool")
    assert_clean_error(cli("compare", str(known), "--metric", "speed"), "--metric speed")
    assert_clean_error(cli("compare", str(known), "--where", "seed=99"), "no input run")
    assert_clean_error(cli("compare", str(known), "--seed", "-1"), "--seed")
    assert_clean_error(cli("compare", str(known), "--plot", str(tmp_path / "p.jpg")), ".png")
    assert_clean_error(cli("compare", str(known), "--confidence", "1.5"), "--confidence")
    assert_clean_error(cli("compare", str(known), "--bootstrap-min-n", "1"),
                       "--bootstrap-min-n")
    assert_clean_error(cli("compare", str(known), "--decimals", "20"), "--decimals")
    assert_clean_error(cli("compare", str(known), "--label", "{}"), "--label")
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
    """A Run is a frozen value: its mission, group and axes are what pairing uses."""
    (run,) = runs_from_rows([_row("m2n4", 3, "paper", 1.0, scenario_hash=None)])
    assert isinstance(run, Run) and run.mission == "m2n4-s3" and run.group == "m2n4"
    assert run.axis("formulation") == "paper" and run.value == 1.0
    with pytest.raises(AttributeError):
        run.value = 2.0  # type: ignore[misc]
    (file_run,) = runs_from_rows([{**_row("x", 0, "paper", 1.0), "family": None,
                                   "scenario_path": "a.toml", "scenario_hash": "ab12"}])
    assert file_run.mission == "a.toml-s0#ab12" and file_run.group == SCENARIO_SET
