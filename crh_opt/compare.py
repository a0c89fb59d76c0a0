"""Paired comparison of methods over the same missions (``crh-opt compare``).

A *run* is one mission solved by one *method*: a combination of the axes `AXES` (policy,
formulation, solver, solver options). Runs are paired on their mission (a family member, i.e.
family and seed, or a scenario), and every method is compared with a baseline method on the
missions both solved. Per method the comparison gives the mean difference (method minus
baseline) with a bootstrap confidence interval, wins, ties and losses (a tie: the two values are
within a tolerance), a Wilcoxon signed-rank p-value and the mean per-mission ratio. Missions that
only one of the two methods solved are counted, never silently dropped.

Everything here is pure: runs come in as `Run` values (`runs_from_rows`, `runs_from_results`),
randomness only from the `numpy.random.Generator` passed in.
"""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from crh_opt.errors import CrhError

COMPARE_FORMAT = "crh-compare/1"

AXES: tuple[str, ...] = ("policy", "formulation", "solver", "solver_options")
"""The axes a method is made of, in the order method labels list them."""

LOWER_IS_BETTER = frozenset({
    "completion_time", "end_time", "solve_time_s", "wall_time_s", "time_ratio_to_min",
    "time_ratio_to_best", "reversals", "distance", "distance_per_reward", "fallbacks",
    "problems_solved",
})
"""Metrics where a smaller value is the better one (every other metric: larger is better)."""

RESULT_METRICS: dict[str, str] = {
    "reward": "total_reward", "total_reward": "total_reward",
    "realized_reward": "realized_reward", "completion_time": "completion_time",
    "end_time": "end_time", "solve_time_s": "solve_time_s",
    "problems_solved": "problems_solved", "fallbacks": "fallbacks",
}
"""Metric name -> `MissionResult` attribute, for ``crh-result/1`` input."""


class CompareError(CrhError, ValueError):
    """Input that cannot be compared: no pairs, an unknown baseline, axis or metric."""


@dataclass(frozen=True)
class Run:
    """One mission solved by one method.

    Attributes
    ----------
    mission : str
        What pairs runs: the family member or scenario file and seed of a sweep row
        (`runs_from_rows`), the scenario name of a result (`runs_from_results`).
    axes : tuple of (str, str)
        The run's value of each axis of `AXES`, as text.
    value : float or None
        The compared metric (None when the run has no finite value of it).
    origin : str
        Where the run came from (file and line or file), for messages.
    """

    mission: str
    axes: tuple[tuple[str, str], ...]
    value: float | None
    origin: str = ""

    def axis(self, name: str) -> str:
        """The run's value of axis ``name``.

        Parameters
        ----------
        name : str
            One of `AXES`.

        Returns
        -------
        str
            Its value as text.
        """
        return dict(self.axes)[name]


@dataclass(frozen=True)
class PairStats:
    """One method against the baseline, over the missions both solved.

    Attributes
    ----------
    method : str
        The method's label.
    baseline : str
        The baseline's label.
    n : int
        Paired missions.
    only_baseline : int
        Missions the baseline solved and the method did not (dropped: no partner).
    only_method : int
        Missions the method solved and the baseline did not (dropped: no partner).
    mean_baseline, mean_method : float or None
        Means of the metric over the paired missions.
    mean_difference : float or None
        Mean of method minus baseline.
    ci_low, ci_high : float or None
        Bootstrap confidence interval of the mean difference (None when n < 2).
    ci_method : str or None
        The bootstrap method that produced it (``BCa``, ``percentile``, ``basic``), or
        ``degenerate`` when every difference is the same.
    wins, ties, losses : int
        Missions where the method is better than the baseline by more than the tolerance,
        within it, worse by more than it ("better" per the comparison's direction).
    wilcoxon_statistic, p_value : float or None
        Wilcoxon signed-rank statistic and two-sided p-value (None when undefined).
    mean_ratio : float or None
        Mean over missions of method / baseline, over missions with a non-zero baseline.
    ratio_n : int
        Missions the mean ratio is over.
    notes : tuple of str
        Why a figure is missing, or how it was computed when that is not the default.
    missions : tuple of str
        The paired missions, in input order.
    baseline_values, method_values : tuple of float
        The metric of the baseline and of the method on each paired mission.
    """

    method: str
    baseline: str
    n: int
    only_baseline: int
    only_method: int
    mean_baseline: float | None
    mean_method: float | None
    mean_difference: float | None
    ci_low: float | None
    ci_high: float | None
    ci_method: str | None
    wins: int
    ties: int
    losses: int
    wilcoxon_statistic: float | None
    p_value: float | None
    mean_ratio: float | None
    ratio_n: int
    notes: tuple[str, ...]
    missions: tuple[str, ...]
    baseline_values: tuple[float, ...]
    method_values: tuple[float, ...]

    @property
    def dropped(self) -> int:
        """Missions of either method left out for lack of a partner."""
        return self.only_baseline + self.only_method

    @property
    def differences(self) -> tuple[float, ...]:
        """Method minus baseline on each paired mission."""
        return tuple(m - b for b, m in zip(self.baseline_values, self.method_values, strict=True))


@dataclass(frozen=True)
class Comparison:
    """Every method against one baseline.

    Attributes
    ----------
    metric : str
        The compared figure (e.g. ``reward``).
    higher_is_better : bool
        Direction of wins and losses.
    by : tuple of str
        The axes that make a method.
    baseline : str
        The baseline method's label.
    methods : tuple of str
        Every method's label, baseline included, in input order.
    tolerance : float
        Differences with absolute value at most this are ties (and zero for the Wilcoxon test).
    confidence : float
        Confidence level of the intervals.
    n_resamples : int
        Bootstrap resamples.
    ci_method : str
        The bootstrap interval asked for (`PairStats.ci_method` says which one each pair got).
    missions : int
        Distinct missions in the input.
    runs : int
        Runs in the input.
    missing_values : int
        Runs without a finite value of the metric (left out before pairing).
    pairs : tuple of PairStats
        One per method other than the baseline, in `methods` order.
    """

    metric: str
    higher_is_better: bool
    by: tuple[str, ...]
    baseline: str
    methods: tuple[str, ...]
    tolerance: float
    confidence: float
    n_resamples: int
    ci_method: str
    missions: int
    runs: int
    missing_values: int
    pairs: tuple[PairStats, ...]

    def to_dict(self) -> dict[str, Any]:
        """The comparison as a ``crh-compare/1`` JSON document.

        Returns
        -------
        dict
            Settings, then one entry per pair with its statistics and per-mission values.
        """
        doc = {k: v for k, v in asdict(self).items() if k != "pairs"}
        pairs = []
        for p in self.pairs:
            entry = {k: v for k, v in asdict(p).items()
                     if k not in ("missions", "baseline_values", "method_values")}
            entry["dropped"] = p.dropped
            entry["notes"] = list(p.notes)
            entry["per_mission"] = [
                {"mission": m, "baseline": b, "method": v, "difference": v - b}
                for m, b, v in zip(p.missions, p.baseline_values, p.method_values, strict=True)]
            pairs.append(entry)
        return {"format": COMPARE_FORMAT, **doc, "by": list(self.by),
                "methods": list(self.methods), "pairs": pairs}


# -- runs from input ------------------------------------------------------------------------


def _finite_or_none(value: Any) -> float | None:
    if value is None or isinstance(value, bool | str):
        return None
    try:
        x = float(value)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def _options_text(options: Any) -> str:
    return json.dumps(options or {}, sort_keys=True)


def runs_from_rows(rows: Iterable[Mapping[str, Any]], metric: str = "reward",
                   origin: str = "") -> list[Run]:
    """Runs from sweep rows (`crh_opt.sweep.read_rows`).

    Parameters
    ----------
    rows : iterable of Mapping
        ``crh-sweep-row/1`` rows.
    metric : str
        The row field to compare (``total_reward`` is read as ``reward``).
    origin : str
        The file the rows came from, for messages.

    Returns
    -------
    list of Run
        One per row, in row order. A family member's mission is ``FAMILY-sSEED``, a scenario
        file's ``PATH-sSEED`` (the scenario name for rows that do not record the path; the seed
        seeds the solver), either followed by ``#HASH`` when the row records the hash of the
        family's parameters or of the scenario (a changed file is another mission).
    """
    field = "reward" if metric == "total_reward" else metric
    runs = []
    for i, row in enumerate(rows, start=1):
        if row.get("family"):
            mission = f"{row['family']}-s{row.get('seed')}"
            digest = row.get("family_hash")
        else:
            mission = f"{row.get('scenario_path') or row.get('scenario')}-s{row.get('seed')}"
            digest = row.get("scenario_hash")
        if digest:
            mission += f"#{digest}"
        axes = (("policy", str(row.get("policy", "crh"))),
                ("formulation", str(row.get("formulation"))),
                ("solver", str(row.get("solver"))),
                ("solver_options", _options_text(row.get("solver_options"))))
        runs.append(Run(mission, axes, _finite_or_none(row.get(field)), f"{origin} row {i}"))
    return runs


def runs_from_results(results: Iterable[Any], metric: str = "reward",
                      origins: Sequence[str] = ()) -> list[Run]:
    """Runs from `crh_opt.result.MissionResult` values (``crh-result/1`` files).

    Parameters
    ----------
    results : iterable of MissionResult
        The results; each one's mission is its scenario name.
    metric : str
        A key of `RESULT_METRICS`.
    origins : sequence of str
        The file of each result, for messages.

    Returns
    -------
    list of Run
        One per result, in order.

    Raises
    ------
    CompareError
        If ``metric`` is not a result figure.
    """
    if metric not in RESULT_METRICS:
        raise CompareError(f"--metric {metric}: not a figure of crh-result/1 files (choose from "
                           f"{', '.join(RESULT_METRICS)})")
    runs = []
    for i, r in enumerate(results):
        axes = (("policy", str(r.policy)), ("formulation", str(r.formulation)),
                ("solver", str(r.solver.get("name"))),
                ("solver_options", _options_text(r.solver.get("options"))))
        origin = origins[i] if i < len(origins) else f"result {i + 1}"
        runs.append(Run(str(r.scenario), axes,
                        _finite_or_none(getattr(r, RESULT_METRICS[metric])), origin))
    return runs


# -- methods --------------------------------------------------------------------------------


def varying_axes(runs: Sequence[Run]) -> tuple[str, ...]:
    """The axes that tell the methods of ``runs`` apart (the default of ``--by``).

    An axis is kept when it takes more than one value and the axes kept before it do not
    already determine its value (a sweep over formulations with each formulation's default
    solver varies the solver too, but the formulation alone names the method).

    Parameters
    ----------
    runs : sequence of Run
        The input.

    Returns
    -------
    tuple of str
        Axes of `AXES`, in that order; empty when every run uses the same method.
    """
    kept: list[str] = []
    for axis in AXES:
        if len({r.axis(axis) for r in runs}) < 2:
            continue
        seen: dict[tuple[str, ...], str] = {}
        determined = bool(kept)
        for r in runs:
            key = tuple(r.axis(a) for a in kept)
            if seen.setdefault(key, r.axis(axis)) != r.axis(axis):
                determined = False
                break
        if not determined:
            kept.append(axis)
    return tuple(kept)


def method_label(run: Run, by: Sequence[str]) -> str:
    """The label of ``run``'s method: its values of the axes ``by``, joined by ``" / "``.

    Parameters
    ----------
    run : Run
        A run.
    by : sequence of str
        Axes of `AXES`.

    Returns
    -------
    str
        E.g. ``recommended`` or ``crh / paper``.
    """
    return " / ".join(run.axis(a) for a in by)


def _by_method(runs: Sequence[Run], by: Sequence[str]) -> dict[str, dict[str, float]]:
    """Method -> mission -> value, in input order; one run per (method, mission)."""
    table: dict[str, dict[str, float]] = {}
    origins: dict[tuple[str, str], str] = {}
    for r in runs:
        label = method_label(r, by)
        table.setdefault(label, {})
        if (label, r.mission) in origins:
            raise CompareError(
                f"mission {r.mission} has more than one run of method {label!r} "
                f"({origins[label, r.mission]} and {r.origin}): name the axes that tell them "
                f"apart with --by ({', '.join(AXES)}) or keep one with --where KEY=VALUE")
        origins[label, r.mission] = r.origin
        if r.value is not None:
            table[label][r.mission] = r.value
    return table


# -- statistics -----------------------------------------------------------------------------


def _bootstrap(d: np.ndarray, confidence: float, n_resamples: int, method: str,
               rng: np.random.Generator) -> tuple[float | None, float | None, str | None, str]:
    """CI of the mean of ``d``: (low, high, method used, note)."""
    from scipy.stats import bootstrap

    if d.size < 2:
        return None, None, None, "n < 2: no confidence interval"
    if np.all(d == d[0]):
        x = float(d[0])
        return x, x, "degenerate", "every difference is the same: the interval is that value"
    note = ""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = bootstrap((d,), np.mean, n_resamples=n_resamples, confidence_level=confidence,
                        method=method, rng=rng)
        low, high = float(res.confidence_interval.low), float(res.confidence_interval.high)
        if not (math.isfinite(low) and math.isfinite(high)) and method != "percentile":
            note = f"{method} interval undefined for these differences: percentile interval"
            method = "percentile"
            res = bootstrap((d,), np.mean, n_resamples=n_resamples,
                            confidence_level=confidence, method=method, rng=rng)
            low, high = float(res.confidence_interval.low), float(res.confidence_interval.high)
    if not (math.isfinite(low) and math.isfinite(high)):
        return None, None, None, "bootstrap interval undefined for these differences"
    return low, high, method, note


def _wilcoxon(d: np.ndarray) -> tuple[float | None, float | None, str]:
    """Wilcoxon signed-rank test of ``d`` (ties already zeroed): (statistic, p, note)."""
    from scipy.stats import wilcoxon

    if d.size < 2:
        return None, None, "n < 2: no Wilcoxon test"
    if not np.any(d):
        return None, None, "every difference is within the tolerance: no Wilcoxon test"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = wilcoxon(d)
    stat, p = float(res.statistic), float(res.pvalue)
    if not math.isfinite(p):
        return None, None, "Wilcoxon p-value undefined for these differences"
    return stat, p, ""


def pair_stats(
    baseline: Mapping[str, float],
    method: Mapping[str, float],
    *,
    baseline_name: str = "baseline",
    method_name: str = "method",
    higher_is_better: bool = True,
    tolerance: float = 1e-9,
    confidence: float = 0.95,
    n_resamples: int = 9999,
    ci_method: str = "BCa",
    rng: np.random.Generator | None = None,
) -> PairStats:
    """Compare one method with the baseline over the missions both solved.

    Parameters
    ----------
    baseline, method : Mapping
        Mission -> metric value of the baseline and of the method.
    baseline_name, method_name : str
        Their labels.
    higher_is_better : bool
        Whether a larger value wins.
    tolerance : float
        Absolute differences up to this are ties; they count as zero in the Wilcoxon test.
    confidence : float
        Confidence level of the bootstrap interval, in (0, 1).
    n_resamples : int
        Bootstrap resamples.
    ci_method : str
        ``BCa``, ``percentile`` or ``basic`` (`scipy.stats.bootstrap`); BCa falls back to the
        percentile interval where it is undefined.
    rng : numpy.random.Generator, optional
        Source of the resamples (default ``numpy.random.default_rng(0)``).

    Returns
    -------
    PairStats
        The statistics. Differences are method minus baseline; the Wilcoxon test is
        `scipy.stats.wilcoxon` (two-sided, zero differences dropped) on them.
    """
    rng = np.random.default_rng(0) if rng is None else rng
    missions = tuple(m for m in baseline if m in method)
    b = np.array([baseline[m] for m in missions], dtype=float)
    v = np.array([method[m] for m in missions], dtype=float)
    d = v - b
    notes: list[str] = []
    sign = 1.0 if higher_is_better else -1.0
    tied = np.abs(d) <= tolerance
    wins = int(np.sum(~tied & (sign * d > 0)))
    losses = int(np.sum(~tied & (sign * d < 0)))
    n = len(missions)
    if n == 0:
        notes.append("no mission solved by both")
    low, high, used, note = _bootstrap(d, confidence, n_resamples, ci_method, rng)
    stat, p, wnote = _wilcoxon(np.where(tied, 0.0, d))
    nonzero = b != 0
    ratio = float(np.mean(v[nonzero] / b[nonzero])) if np.any(nonzero) else None
    if n and not np.all(nonzero):
        notes.append(f"mean ratio over the {int(nonzero.sum())} missions with a non-zero "
                     "baseline")
    notes += [x for x in (note, wnote) if x and n]
    return PairStats(
        method=method_name, baseline=baseline_name, n=n,
        only_baseline=sum(1 for m in baseline if m not in method),
        only_method=sum(1 for m in method if m not in baseline),
        mean_baseline=float(b.mean()) if n else None,
        mean_method=float(v.mean()) if n else None,
        mean_difference=float(d.mean()) if n else None,
        ci_low=low, ci_high=high, ci_method=used,
        wins=wins, ties=int(tied.sum()), losses=losses,
        wilcoxon_statistic=stat, p_value=p,
        mean_ratio=ratio, ratio_n=int(nonzero.sum()),
        notes=tuple(notes), missions=missions,
        baseline_values=tuple(float(x) for x in b), method_values=tuple(float(x) for x in v),
    )


def compare(
    runs: Sequence[Run],
    *,
    metric: str = "reward",
    by: Sequence[str] | None = None,
    baseline: str | None = None,
    higher_is_better: bool | None = None,
    tolerance: float = 1e-9,
    confidence: float = 0.95,
    n_resamples: int = 9999,
    ci_method: str = "BCa",
    rng: np.random.Generator | None = None,
) -> Comparison:
    """Pair the runs on their missions and compare every method with the baseline.

    Parameters
    ----------
    runs : sequence of Run
        The input (`runs_from_rows`, `runs_from_results`).
    metric : str
        Name of the compared figure (the runs already hold its values).
    by : sequence of str, optional
        Axes of `AXES` that make a method (default: `varying_axes`).
    baseline : str, optional
        The baseline's label (default: the first method in input order).
    higher_is_better : bool, optional
        Direction of wins (default: False for `LOWER_IS_BETTER` metrics, else True).
    tolerance : float
        Absolute differences up to this are ties.
    confidence : float
        Confidence level, in (0, 1).
    n_resamples : int
        Bootstrap resamples, at least 1.
    ci_method : str
        ``BCa``, ``percentile`` or ``basic``.
    rng : numpy.random.Generator, optional
        Source of every resample (default ``numpy.random.default_rng(0)``); each method gets
        its own child generator, in `Comparison.methods` order.

    Returns
    -------
    Comparison
        One `PairStats` per method other than the baseline.

    Raises
    ------
    CompareError
        If there are no runs, a bad option, an unknown axis or baseline, a single method, two
        runs of one method on one mission, or no mission solved by the baseline and another
        method.
    """
    if not runs:
        raise CompareError("no runs to compare")
    if not 0.0 < confidence < 1.0:
        raise CompareError(f"--confidence {confidence}: must be between 0 and 1")
    if not tolerance >= 0.0:
        raise CompareError(f"--tolerance {tolerance}: must be >= 0")
    if n_resamples < 1:
        raise CompareError(f"--resamples {n_resamples}: must be >= 1")
    if ci_method not in ("BCa", "percentile", "basic"):
        raise CompareError(f"--ci-method {ci_method}: choose BCa, percentile or basic")
    if by is None:
        by = varying_axes(runs)
        if not by:
            only = ", ".join(f"{a} {runs[0].axis(a)}" for a in AXES)
            raise CompareError(f"every run uses the same method ({only}): nothing to compare")
    by = tuple(by)
    for a in by:
        if a not in AXES:
            raise CompareError(f"--by {a}: unknown axis (choose from {', '.join(AXES)})")
    if not by:
        raise CompareError("--by: no axis given")
    table = _by_method(runs, by)
    methods = tuple(table)
    if len(methods) < 2:
        raise CompareError(f"only one method ({methods[0]!r}) along --by {','.join(by)}: "
                           "nothing to compare")
    if baseline is None:
        baseline = methods[0]
    elif baseline not in table:
        raise CompareError(f"--baseline {baseline!r}: no such method (methods: "
                           f"{', '.join(repr(m) for m in methods)})")
    if higher_is_better is None:
        higher_is_better = metric not in LOWER_IS_BETTER
    rng = np.random.default_rng(0) if rng is None else rng
    others = [m for m in methods if m != baseline]
    pairs = tuple(
        pair_stats(table[baseline], table[m], baseline_name=baseline, method_name=m,
                   higher_is_better=higher_is_better, tolerance=tolerance,
                   confidence=confidence, n_resamples=n_resamples, ci_method=ci_method,
                   rng=child)
        for m, child in zip(others, rng.spawn(len(others)), strict=True))
    if not any(p.n for p in pairs):
        raise CompareError(f"no pairs: no mission has runs of both the baseline {baseline!r} "
                           "and another method")
    return Comparison(
        metric=metric, higher_is_better=higher_is_better, by=by, baseline=baseline,
        methods=methods, tolerance=tolerance, confidence=confidence, n_resamples=n_resamples,
        ci_method=ci_method, missions=len({r.mission for r in runs}), runs=len(runs),
        missing_values=sum(1 for r in runs if r.value is None), pairs=pairs)
