"""Paired comparison of methods over the same missions (``crh-opt compare``).

A *run* is one mission solved by one *method*. A CRH run's method is a combination of the axes
`AXES` (policy, formulation, solver, solver options); a baseline policy's run (any policy but
``crh``) is labelled by its policy spec alone (``routing``, ``routing:grouping=search``), since a
baseline is one method whatever formulation or solver a row records. Runs are paired on their
mission, a (scenario, seed): a family member, or a scenario file or result's scenario and the
seed of the run. They are compared per *group*: one family, or the set of missions from
scenario files and result files (`SCENARIO_SET`), so that families are never pooled unless
asked for.

In each group every method is compared with a baseline method on the missions both solved
(`crh_opt.workflow.stats.pair_stats`: mean difference with a confidence interval, spread, wins,
ties and losses, Wilcoxon signed-rank test, rank-biserial correlation, mean ratio); the Wilcoxon
p-values of the methods of a group are Holm-adjusted together. Missions that only one of the two
methods solved are counted, never silently dropped.

Everything here is pure: runs come in as `Run` values (`runs_from_rows`, `runs_from_results`),
randomness only from the seed passed in, one bootstrap stream per (method, metric)
(`crh_opt.workflow.stats.bootstrap_stream`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, replace
from typing import Any

from crh_opt.workflow.stats import (
    CompareError,
    PairStats,
    StatsOptions,
    bootstrap_stream,
    holm,
    pair_stats,
)

COMPARE_FORMAT = "crh-compare/2"
"""Format of `to_document`: the settings, then one entry per group."""

AXES: tuple[str, ...] = ("policy", "formulation", "solver", "solver_options")
"""The axes a method is made of, in the order method labels list them."""

GROUP_AXIS = "family"
"""The axis that splits the input into groups (``--by family``; the default grouping)."""

CRH_POLICY = "crh"
"""The policy whose runs are labelled by their axes; every other policy is a baseline."""

SCENARIO_SET = "scenario files"
"""The group of the missions that are not family members (scenario files, result files)."""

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


@dataclass(frozen=True)
class Run:
    """One mission solved by one method.

    Attributes
    ----------
    mission : str
        What pairs runs, a (scenario, seed): ``FAMILY-sSEED`` for a family member,
        ``PATH-sSEED`` for a scenario file (`runs_from_rows`), ``NAME-sSEED`` for a result
        (`runs_from_results`), followed by ``#HASH`` when a row records the hash of its
        family or scenario file.
    axes : tuple of (str, str)
        The run's value of each axis of `AXES`, as text (``None`` for a field a row leaves
        null or out).
    value : float or None
        The compared metric (None when the run has no finite value of it).
    origin : str
        Where the run came from (file and line or file), for messages.
    group : str
        The family of a family member, else `SCENARIO_SET`: runs are compared per group.
    group_hash : str
        The family's hash when the row records one (a family whose parameters changed is
        another group), else empty.
    """

    mission: str
    axes: tuple[tuple[str, str], ...]
    value: float | None
    origin: str = ""
    group: str = SCENARIO_SET
    group_hash: str = ""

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
class Comparison:
    """Every method of one group against one baseline.

    Attributes
    ----------
    metric : str
        The compared figure (e.g. ``reward``).
    higher_is_better : bool
        Direction of wins and losses.
    group : str
        The family or scenario set compared (``"m2n8"``, `SCENARIO_SET`; several names joined
        by ``" + "`` when pooled).
    grouping : str
        ``family`` (one comparison per family or scenario set) or ``pooled``.
    by : tuple of str
        The axes that make a CRH method.
    baseline : str
        The baseline's label.
    methods : tuple of str
        The label of every method with a run in the group, baseline included, in input order.
    tolerance : float
        Differences with absolute value at most this are ties (and zero for the Wilcoxon test).
    confidence : float
        Confidence level of the intervals.
    n_resamples : int
        Bootstrap resamples.
    ci_method : str
        The bootstrap interval asked for (`PairStats.ci_method` says which one each pair got).
    bootstrap_min_n : int
        Pairs below this get the Student t interval instead of a bootstrap one.
    seed : int
        The seed every bootstrap stream is derived from.
    missions : int
        Distinct missions in the group.
    runs : int
        Runs in the group (merged duplicates not counted).
    missing_values : int
        Runs without a finite value of the metric (left out before pairing).
    merged_runs : int
        Duplicate baseline-policy runs merged because they agree (rows written when a
        baseline still ran once per formulation).
    pairs : tuple of PairStats
        One per method other than the baseline, in `methods` order; ``p_holm`` adjusted over
        them.
    """

    metric: str
    higher_is_better: bool
    group: str
    grouping: str
    by: tuple[str, ...]
    baseline: str
    methods: tuple[str, ...]
    tolerance: float
    confidence: float
    n_resamples: int
    ci_method: str
    bootstrap_min_n: int
    seed: int
    missions: int
    runs: int
    missing_values: int
    merged_runs: int
    pairs: tuple[PairStats, ...]

    @property
    def holm_tests(self) -> int:
        """How many Wilcoxon p-values the Holm adjustment is over (pairs with a p-value)."""
        return sum(1 for p in self.pairs if p.p_value is not None)

    def to_dict(self) -> dict[str, Any]:
        """The comparison as one group of a ``crh-compare/2`` document (`to_document`).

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
        return {**doc, "by": list(self.by), "methods": list(self.methods), "pairs": pairs}


def to_document(comparisons: Sequence[Comparison], inputs: Sequence[str]) -> dict[str, Any]:
    """The ``crh-compare/2`` JSON document of the comparisons `compare` returned.

    Parameters
    ----------
    comparisons : sequence of Comparison
        One per group.
    inputs : sequence of str
        The input files.

    Returns
    -------
    dict
        ``format``, ``inputs``, ``metric``, ``seed``, then ``groups``: each comparison's
        `Comparison.to_dict`.
    """
    first = comparisons[0] if comparisons else None
    return {"format": COMPARE_FORMAT, "inputs": list(inputs),
            "metric": first.metric if first else None, "seed": first.seed if first else None,
            "groups": [c.to_dict() for c in comparisons]}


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


def policy_spec(policy: Any, options: Any = None) -> str:
    """A policy as ``NAME`` or ``NAME:key=value,...``: the label of a baseline's runs.

    Parameters
    ----------
    policy : str or None
        The recorded policy (a name or a whole spec; None or empty: ``crh``).
    options : Mapping, optional
        Policy options recorded beside a bare name (sorted into the spec).

    Returns
    -------
    str
        E.g. ``routing`` or ``routing:grouping=search``.
    """
    name = str(policy) if policy else CRH_POLICY
    if isinstance(options, Mapping) and options and ":" not in name:
        name += ":" + ",".join(f"{k}={options[k]}" for k in sorted(options))
    return name


def runs_from_rows(rows: Iterable[Mapping[str, Any]], metric: str = "reward",
                   origin: str = "") -> list[Run]:
    """Runs from sweep rows (`crh_opt.workflow.sweep.read_rows`).

    Parameters
    ----------
    rows : iterable of Mapping
        ``crh-sweep-row/1`` rows. ``solver``, ``formulation`` and ``solver_options`` may be
        null or missing (a baseline policy's row).
    metric : str
        The row field to compare (``total_reward`` is read as ``reward``).
    origin : str
        The file the rows came from, for messages.

    Returns
    -------
    list of Run
        One per row, in row order. A family member's mission is ``FAMILY-sSEED`` and its group
        the family; a scenario file's mission is ``PATH-sSEED`` (the scenario name for rows that
        do not record the path; the seed seeds the solver or policy) and its group
        `SCENARIO_SET`; either mission is followed by ``#HASH`` when the row records the hash
        of the family's parameters or of the scenario (a changed file is another mission).
    """
    field = "reward" if metric == "total_reward" else metric
    runs = []
    for i, row in enumerate(rows, start=1):
        group, group_hash = SCENARIO_SET, ""
        if row.get("family"):
            mission = f"{row['family']}-s{row.get('seed')}"
            digest = row.get("family_hash")
            group, group_hash = str(row["family"]), str(digest or "")
        else:
            mission = f"{row.get('scenario_path') or row.get('scenario')}-s{row.get('seed')}"
            digest = row.get("scenario_hash")
        if digest:
            mission += f"#{digest}"
        axes = (("policy", policy_spec(row.get("policy"), row.get("policy_options"))),
                ("formulation", str(row.get("formulation"))),
                ("solver", str(row.get("solver"))),
                ("solver_options", _options_text(row.get("solver_options"))))
        runs.append(Run(mission, axes, _finite_or_none(row.get(field)), f"{origin} row {i}",
                        group, group_hash))
    return runs


def runs_from_results(results: Iterable[Any], metric: str = "reward",
                      origins: Sequence[str] = ()) -> list[Run]:
    """Runs from `crh_opt.sim.result.MissionResult` values (``crh-result/1`` files).

    Parameters
    ----------
    results : iterable of MissionResult
        The results; each one's mission is its scenario name and seed (``NAME-sSEED``, or
        ``NAME`` for a result without a seed), its group `SCENARIO_SET`.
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
        solver = r.solver if isinstance(r.solver, Mapping) else {}
        axes = (("policy", policy_spec(r.policy)), ("formulation", str(r.formulation)),
                ("solver", str(solver.get("name"))),
                ("solver_options", _options_text(solver.get("options"))))
        origin = origins[i] if i < len(origins) else f"result {i + 1}"
        mission = str(r.scenario) if r.seed is None else f"{r.scenario}-s{r.seed}"
        runs.append(Run(mission, axes, _finite_or_none(getattr(r, RESULT_METRICS[metric])),
                        origin, SCENARIO_SET))
    return runs


# -- methods --------------------------------------------------------------------------------


def _is_crh(run: Run) -> bool:
    return run.axis("policy") == CRH_POLICY


def varying_axes(runs: Sequence[Run]) -> tuple[str, ...]:
    """The axes that tell the methods of ``runs`` apart (the default of ``--by``).

    An axis is kept when it takes more than one value and the axes kept before it do not
    already determine its value (a sweep over formulations with each formulation's default
    solver varies the solver too, but the formulation alone names the method). ``policy`` is
    looked at over every run; the other axes only over CRH runs, since a baseline policy's
    runs are labelled by the policy alone.

    Parameters
    ----------
    runs : sequence of Run
        The input.

    Returns
    -------
    tuple of str
        Axes of `AXES`, in that order; empty when every run uses the same method.
    """
    crh = [r for r in runs if _is_crh(r)]
    kept: list[str] = []
    for axis in AXES:
        among = runs if axis == "policy" else crh
        if len({r.axis(axis) for r in among}) < 2:
            continue
        seen: dict[tuple[str, ...], str] = {}
        determined = bool(kept)
        for r in among:
            key = tuple(r.axis(a) for a in kept)
            if seen.setdefault(key, r.axis(axis)) != r.axis(axis):
                determined = False
                break
        if not determined:
            kept.append(axis)
    return tuple(kept)


def method_label(run: Run, by: Sequence[str]) -> str:
    """The label of ``run``'s method.

    Parameters
    ----------
    run : Run
        A run.
    by : sequence of str
        Axes of `AXES`.

    Returns
    -------
    str
        A CRH run's values of the axes ``by``, joined by ``" / "`` (``recommended``,
        ``crh / paper``); a baseline policy's run: its policy spec (``routing``).
    """
    if not _is_crh(run):
        return run.axis("policy")
    return " / ".join(run.axis(a) for a in by)


def _axes(runs: Sequence[Run], by: Sequence[str] | None, pool: bool) -> tuple[str, ...]:
    """The axes that make a method: ``by`` checked (``family`` left out), or `varying_axes`."""
    if by is not None:
        for a in by:
            if a not in AXES and a != GROUP_AXIS:
                raise CompareError(f"--by {a}: unknown axis (choose from "
                                   f"{', '.join((*AXES, GROUP_AXIS))})")
        if pool and GROUP_AXIS in by:
            raise CompareError(f"--by {GROUP_AXIS} and --pool: one groups by family, the other "
                               "pools the families; give one")
        if not by:
            raise CompareError("--by: no axis given")
        by = [a for a in by if a != GROUP_AXIS] or None
    if by is None:
        by = varying_axes(runs)
        if not by:
            only = ", ".join(f"{a} {runs[0].axis(a)}" for a in AXES)
            raise CompareError(f"every run uses the same method ({only}): nothing to compare")
    return tuple(by)


def _group_labels(runs: Sequence[Run], pool: bool) -> list[str]:
    """Each run's group label: its group, with `` @HASH`` where one family has several hashes."""
    hashes: dict[str, set[str]] = {}
    for r in runs:
        hashes.setdefault(r.group, set()).add(r.group_hash)
    labels = [f"{r.group} @{r.group_hash[:8] or '-'}" if len(hashes[r.group]) > 1 else r.group
              for r in runs]
    if pool:
        return [" + ".join(dict.fromkeys(labels))] * len(runs)
    return labels


@dataclass
class _Group:
    """The runs of one group, indexed: method -> mission -> value."""

    table: dict[str, dict[str, float]]
    missions: set[str]
    runs: int = 0
    missing: int = 0
    merged: int = 0


def _index(runs: Sequence[Run], by: Sequence[str], pool: bool) -> dict[str, _Group]:
    """Group -> its runs by method and mission, in input order; one run per (method, mission).

    Runs of a baseline policy that repeat a (method, mission) with the same value are merged
    (rows of a sweep that ran a baseline once per formulation); any other repeat is an error.
    """
    groups: dict[str, _Group] = {}
    first: dict[tuple[str, str, str], Run] = {}
    for r, g in zip(runs, _group_labels(runs, pool), strict=True):
        label = method_label(r, by)
        group = groups.setdefault(g, _Group({}, set()))
        group.table.setdefault(label, {})
        group.missions.add(r.mission)
        seen = first.get((g, label, r.mission))
        if seen is not None:
            if not _is_crh(r) and seen.value == r.value:
                group.merged += 1
                continue
            raise CompareError(
                f"mission {r.mission} has more than one run of method {label!r} "
                f"({seen.origin} and {r.origin}): name the axes that tell them "
                f"apart with --by ({', '.join(AXES)}) or keep one with --where KEY=VALUE")
        first[g, label, r.mission] = r
        group.runs += 1
        if r.value is None:
            group.missing += 1
        else:
            group.table[label][r.mission] = r.value
    return groups


def _baseline(methods: tuple[str, ...], axes: Sequence[str], baseline: str | None) -> str:
    """The baseline's label: the one asked for, else the first method; at least two methods."""
    if len(methods) < 2:
        raise CompareError(f"only one method ({methods[0]!r}) along --by {','.join(axes)}: "
                           "nothing to compare")
    if baseline is None:
        return methods[0]
    if baseline not in methods:
        raise CompareError(f"--baseline {baseline!r}: no such method (methods: "
                           f"{', '.join(repr(m) for m in methods)})")
    return baseline


def compare(
    runs: Sequence[Run],
    *,
    metric: str = "reward",
    by: Sequence[str] | None = None,
    baseline: str | None = None,
    higher_is_better: bool | None = None,
    options: StatsOptions | None = None,
    seed: int = 0,
    pool: bool = False,
) -> tuple[Comparison, ...]:
    """Pair the runs on their missions and compare every method with the baseline, per group.

    Parameters
    ----------
    runs : sequence of Run
        The input (`runs_from_rows`, `runs_from_results`).
    metric : str
        Name of the compared figure (the runs already hold its values).
    by : sequence of str, optional
        Axes of `AXES` that make a CRH method (default: `varying_axes`); `GROUP_AXIS`
        (``family``) may be among them and names the grouping, which is the default anyway.
    baseline : str, optional
        The baseline's label (default: the first method in input order).
    higher_is_better : bool, optional
        Direction of wins (default: False for `LOWER_IS_BETTER` metrics, else True).
    options : StatsOptions, optional
        Tie tolerance, confidence level, resamples, interval method, the fewest pairs for a
        bootstrap (`StatsOptions`).
    seed : int
        Seed of the bootstrap resamples, >= 0: method ``m`` gets
        ``bootstrap_stream(seed, m, metric)`` whatever the other methods and their order.
    pool : bool
        Compare every run in one group instead of one group per family or scenario set.

    Returns
    -------
    tuple of Comparison
        One per group (family or `SCENARIO_SET`), in order of first appearance in ``runs``.

    Raises
    ------
    CompareError
        If there are no runs, a bad option or seed, an unknown axis or baseline, a single
        method, two differing runs of one method on one mission, or no mission solved by the
        baseline and another method in any group.
    """
    if not runs:
        raise CompareError("no runs to compare")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise CompareError(f"--seed {seed!r}: must be an integer >= 0")
    o = options or StatsOptions()
    axes = _axes(runs, by, pool)
    groups = _index(runs, axes, pool)
    methods = tuple(dict.fromkeys(m for g in groups.values() for m in g.table))
    baseline = _baseline(methods, axes, baseline)
    if higher_is_better is None:
        higher_is_better = metric not in LOWER_IS_BETTER
    out = []
    for name, g in groups.items():
        pairs = tuple(
            pair_stats(g.table.get(baseline, {}), g.table[m], names=(baseline, m),
                       higher_is_better=higher_is_better, options=o,
                       rng=bootstrap_stream(seed, m, metric))
            for m in g.table if m != baseline)
        adjusted = holm([p.p_value for p in pairs])
        out.append(Comparison(
            metric=metric, higher_is_better=higher_is_better, group=name,
            grouping="pooled" if pool else GROUP_AXIS, by=axes, baseline=baseline,
            methods=tuple(g.table), tolerance=o.tolerance, confidence=o.confidence,
            n_resamples=o.n_resamples, ci_method=o.ci_method,
            bootstrap_min_n=o.bootstrap_min_n, seed=seed, missions=len(g.missions),
            runs=g.runs, missing_values=g.missing, merged_runs=g.merged,
            pairs=tuple(replace(p, p_holm=a) for p, a in zip(pairs, adjusted, strict=True))))
    if not any(p.n for c in out for p in c.pairs):
        raise CompareError(f"no pairs: no mission has runs of both the baseline {baseline!r} "
                           "and another method")
    return tuple(out)
