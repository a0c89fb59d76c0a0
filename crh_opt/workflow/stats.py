"""The statistics of one paired comparison: a method against the baseline on shared missions.

`pair_stats` gives, over the differences method minus baseline: their mean with a confidence
interval (`scipy.stats.bootstrap` from `StatsOptions.bootstrap_min_n` pairs up, the Student t
interval below), their standard deviation and interquartile range, wins, ties and losses within
a tolerance, the Wilcoxon signed-rank test (`scipy.stats.wilcoxon`), the matched-pairs
rank-biserial correlation (`rank_biserial`) and the mean per-mission ratio. `holm` adjusts the
p-values of several methods against one baseline; `bootstrap_stream` gives each (method,
metric) its own generator, derived from one seed. `StatsOptions` holds the validated settings.
Randomness only from the `numpy.random.Generator` passed in.
"""

from __future__ import annotations

import math
import warnings
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from crh_opt.errors import CrhError

BOOTSTRAP_METHODS = ("BCa", "percentile", "basic")
"""Interval methods of `scipy.stats.bootstrap` that ``--ci-method`` accepts."""


class CompareError(CrhError, ValueError):
    """Input that cannot be compared: no pairs, an unknown baseline, axis or metric."""


@dataclass(frozen=True)
class StatsOptions:
    """How a method is compared with the baseline, validated on construction.

    Attributes
    ----------
    tolerance : float
        Absolute differences up to this are ties; they count as zero in the Wilcoxon test and
        the rank-biserial correlation.
    confidence : float
        Confidence level of the interval, in (0, 1).
    n_resamples : int
        Bootstrap resamples, at least 1.
    ci_method : str
        ``BCa``, ``percentile`` or ``basic`` (`scipy.stats.bootstrap`); BCa falls back to the
        percentile interval where it is undefined.
    bootstrap_min_n : int
        The fewest pairs that get a bootstrap interval (at least 2); below it the interval is
        the Student t interval, since a bootstrap of a handful of values cannot reach beyond
        them (at n = 3 a BCa interval ends at the largest difference).
    """

    tolerance: float = 1e-9
    confidence: float = 0.95
    n_resamples: int = 9999
    ci_method: str = "BCa"
    bootstrap_min_n: int = 10

    def __post_init__(self) -> None:
        if not 0.0 < self.confidence < 1.0:
            raise CompareError(f"--confidence {self.confidence}: must be between 0 and 1")
        if not self.tolerance >= 0.0:
            raise CompareError(f"--tolerance {self.tolerance}: must be >= 0")
        if self.n_resamples < 1:
            raise CompareError(f"--resamples {self.n_resamples}: must be >= 1")
        if self.ci_method not in BOOTSTRAP_METHODS:
            raise CompareError(f"--ci-method {self.ci_method}: choose BCa, percentile or basic")
        if self.bootstrap_min_n < 2:
            raise CompareError(f"--bootstrap-min-n {self.bootstrap_min_n}: must be >= 2")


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
    sd_difference : float or None
        Sample standard deviation of the differences (``ddof=1``; None when n < 2).
    iqr_difference : float or None
        Interquartile range of the differences (75th minus 25th percentile, linear
        interpolation as `numpy.percentile`; None when n < 2).
    ci_low, ci_high : float or None
        Confidence interval of the mean difference (None when n < 2).
    ci_method : str or None
        How it was computed: ``BCa``, ``percentile`` or ``basic`` (bootstrap), ``t`` (Student
        t, below `StatsOptions.bootstrap_min_n` pairs), or ``degenerate`` when every
        difference is the same.
    wins, ties, losses : int
        Missions where the method is better than the baseline by more than the tolerance,
        within it, worse by more than it ("better" per the comparison's direction).
    wilcoxon_statistic, p_value : float or None
        Wilcoxon signed-rank statistic and two-sided p-value (None when undefined).
    p_holm : float or None
        ``p_value`` Holm-adjusted over the methods compared with the same baseline
        (`crh_opt.workflow.compare.compare` sets it; on its own a pair is one test, so it
        equals ``p_value``).
    rank_biserial : float or None
        Matched-pairs rank-biserial correlation of the differences (`rank_biserial`): from -1
        (every method value below the baseline's) to 1 (every one above).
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
    sd_difference: float | None
    iqr_difference: float | None
    ci_low: float | None
    ci_high: float | None
    ci_method: str | None
    wins: int
    ties: int
    losses: int
    wilcoxon_statistic: float | None
    p_value: float | None
    p_holm: float | None
    rank_biserial: float | None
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


def bootstrap_stream(seed: int, method: str, metric: str) -> np.random.Generator:
    """The bootstrap generator of one (method, metric): the same whatever else is compared.

    Parameters
    ----------
    seed : int
        The comparison's seed (``--seed``), >= 0.
    method : str
        The method's label.
    metric : str
        The compared figure.

    Returns
    -------
    numpy.random.Generator
        ``default_rng(SeedSequence([seed, crc32(method), crc32(metric)]))``, names UTF-8.
    """
    entropy = [seed, zlib.crc32(method.encode("utf-8")), zlib.crc32(metric.encode("utf-8"))]
    return np.random.default_rng(np.random.SeedSequence(entropy))


def t_interval(d: np.ndarray, confidence: float) -> tuple[float, float]:
    """Student t interval of the mean of ``d``: mean -/+ t_{(1+c)/2, n-1} s / sqrt(n).

    Parameters
    ----------
    d : numpy.ndarray
        At least two values, not all equal.
    confidence : float
        Confidence level, in (0, 1).

    Returns
    -------
    tuple of float
        (low, high), from `scipy.stats.t`.
    """
    from scipy.stats import t

    n = d.size
    half = float(t.ppf(0.5 + confidence / 2.0, n - 1)) * float(np.std(d, ddof=1)) / math.sqrt(n)
    mean = float(np.mean(d))
    return mean - half, mean + half


def rank_biserial(d: np.ndarray) -> float | None:
    """Matched-pairs rank-biserial correlation of the differences ``d``.

    ``(T+ - T-) / (T+ + T-)``, where T+ and T- are the sums of the ranks of ``|d|`` (average
    ranks for ties) over the positive and the negative differences; zero differences are left
    out, as in the Wilcoxon test (Kerby 2014, "The simple difference formula").

    Parameters
    ----------
    d : numpy.ndarray
        Differences, ties already set to zero.

    Returns
    -------
    float or None
        In [-1, 1]; None when every difference is zero.
    """
    from scipy.stats import rankdata

    nz = d[d != 0]
    if nz.size == 0:
        return None
    ranks = rankdata(np.abs(nz))
    plus, minus = float(ranks[nz > 0].sum()), float(ranks[nz < 0].sum())
    return (plus - minus) / (plus + minus)


def holm(p_values: Sequence[float | None]) -> tuple[float | None, ...]:
    """Holm's step-down adjustment of p-values (None entries are not tests and stay None).

    The m defined p-values sorted ascending, p_(i) (i = 1..m) becomes
    ``max over j <= i of min(1, (m - j + 1) p_(j))``; it controls the family-wise error rate.
    Equal p-values keep input order.

    Parameters
    ----------
    p_values : sequence of float or None
        One p-value per test.

    Returns
    -------
    tuple of float or None
        The adjusted p-values, in input order.
    """
    tests = sorted((p, i) for i, p in enumerate(p_values) if p is not None)
    out: list[float | None] = [None] * len(p_values)
    running = 0.0
    for j, (p, i) in enumerate(tests):
        running = max(running, min(1.0, (len(tests) - j) * p))
        out[i] = running
    return tuple(out)


def _interval(d: np.ndarray, options: StatsOptions, rng: np.random.Generator
              ) -> tuple[float | None, float | None, str | None, str]:
    """CI of the mean of ``d``: (low, high, method used, note)."""
    if d.size < 2:
        return None, None, None, "n < 2: no confidence interval"
    if np.all(d == d[0]):
        x = float(d[0])
        return x, x, "degenerate", "every difference is the same: the interval is that value"
    if d.size < options.bootstrap_min_n:
        low, high = t_interval(d, options.confidence)
        return low, high, "t", (f"n = {d.size} < {options.bootstrap_min_n}: Student t interval "
                                "(a bootstrap interval is unreliable with so few pairs)")
    return _bootstrap(d, options, rng)


def _bootstrap(d: np.ndarray, options: StatsOptions, rng: np.random.Generator
               ) -> tuple[float | None, float | None, str | None, str]:
    """Bootstrap CI of the mean of ``d``: (low, high, method used, note)."""
    from scipy.stats import bootstrap

    confidence, n_resamples, method = options.confidence, options.n_resamples, options.ci_method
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


def _spread(d: np.ndarray) -> tuple[float | None, float | None]:
    """(standard deviation, interquartile range) of ``d``; None for both when n < 2."""
    if d.size < 2:
        return None, None
    q1, q3 = np.percentile(d, [25.0, 75.0])
    return float(np.std(d, ddof=1)), float(q3 - q1)


def pair_stats(
    baseline: Mapping[str, float],
    method: Mapping[str, float],
    *,
    names: tuple[str, str] = ("baseline", "method"),
    higher_is_better: bool = True,
    options: StatsOptions | None = None,
    rng: np.random.Generator | None = None,
) -> PairStats:
    """Compare one method with the baseline over the missions both solved.

    Parameters
    ----------
    baseline, method : Mapping
        Mission -> metric value of the baseline and of the method.
    names : tuple of str
        The baseline's and the method's labels.
    higher_is_better : bool
        Whether a larger value wins.
    options : StatsOptions, optional
        Tolerance of a tie, confidence level, resamples, interval method and the fewest pairs
        for a bootstrap (defaults: `StatsOptions`).
    rng : numpy.random.Generator, optional
        Source of the resamples (default ``numpy.random.default_rng(0)``;
        `crh_opt.workflow.compare.compare` passes `bootstrap_stream`).

    Returns
    -------
    PairStats
        The statistics. Differences are method minus baseline; the Wilcoxon test is
        `scipy.stats.wilcoxon` (two-sided, zero differences dropped) on them; ``p_holm`` is
        ``p_value`` (a single test).
    """
    o = options or StatsOptions()
    baseline_name, method_name = names
    rng = np.random.default_rng(0) if rng is None else rng
    missions = tuple(m for m in baseline if m in method)
    b = np.array([baseline[m] for m in missions], dtype=float)
    v = np.array([method[m] for m in missions], dtype=float)
    d = v - b
    notes: list[str] = []
    sign = 1.0 if higher_is_better else -1.0
    tied = np.abs(d) <= o.tolerance
    zeroed = np.where(tied, 0.0, d)
    wins = int(np.sum(~tied & (sign * d > 0)))
    losses = int(np.sum(~tied & (sign * d < 0)))
    n = len(missions)
    if n == 0:
        notes.append("no mission solved by both")
    low, high, used, note = _interval(d, o, rng)
    stat, p, wnote = _wilcoxon(zeroed)
    sd, iqr = _spread(d)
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
        sd_difference=sd, iqr_difference=iqr,
        ci_low=low, ci_high=high, ci_method=used,
        wins=wins, ties=int(tied.sum()), losses=losses,
        wilcoxon_statistic=stat, p_value=p, p_holm=p,
        rank_biserial=rank_biserial(zeroed) if n else None,
        mean_ratio=ratio, ratio_n=int(nonzero.sum()),
        notes=tuple(notes), missions=missions,
        baseline_values=tuple(float(x) for x in b), method_values=tuple(float(x) for x in v),
    )
