"""Summaries of sweep rows: per (family or scenario file, solver, formulation, policy) group.

Rows of a family are grouped by family, rows of a scenario file by the file (its path as given
to the sweep); a family or file whose parameters or content changed between runs of a sweep
(another ``family_hash`` or ``scenario_hash``) is another group, labelled with its hash, so that
old and new missions are never averaged together. `crh_opt.render.sweep_report` writes a
summary out (Markdown, JSON and a plot).

Every number in a summary is computed from the JSONL rows passed in (tests check that), so a
report can always be regenerated from its sweep file with ``crh-opt sweep-report``.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Sequence
from typing import Any

GROUP_KEYS = ("family", "family_hash", "scenario_path", "scenario_hash", "solver", "formulation",
              "policy")
"""Row fields that make a group (absent fields count as None)."""


def _finite(values: Sequence[Any]) -> list[float]:
    return [float(v) for v in values if v is not None and math.isfinite(float(v))]


def _stats(values: Sequence[Any]) -> dict[str, float | None]:
    xs = _finite(values)
    if not xs:
        return {"mean": None, "min": None, "max": None, "std": None, "n": 0}
    return {
        "mean": statistics.fmean(xs),
        "min": min(xs),
        "max": max(xs),
        "std": statistics.pstdev(xs) if len(xs) > 1 else 0.0,
        "n": len(xs),
    }


def summarize(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Group rows and compute the sweep figures of each group.

    Parameters
    ----------
    rows : sequence of dict
        Sweep rows (`crh_opt.workflow.sweep.read_rows`).

    Returns
    -------
    list of dict
        One summary per group, sorted by group key: missions, reward, reward/bound and
        completion-time ratio statistics, stationarity share, oscillation and time figures.
    """
    out = []
    for rs in group_rows(rows):
        problems = sum(int(r["problems_solved"]) for r in rs)
        solve = math.fsum(float(r["solve_time_s"]) for r in rs)
        ratio = _stats([r.get("reward_ratio") for r in rs])
        out.append({
            **{k: rs[0].get(k) for k in GROUP_KEYS},
            "missions": len(rs),
            "reward": _stats([r["reward"] for r in rs]),
            "reward_ratio": ratio,
            "reward_ratio_below_0_85": sum(1 for x in _finite([r.get("reward_ratio")
                                                               for r in rs]) if x < 0.85),
            # Rows written before the key was split call it time_ratio (same meaning).
            "time_ratio_to_best": _stats([r.get("time_ratio_to_best", r.get("time_ratio"))
                                          for r in rs]),
            "stationary_share": sum(1 for r in rs if r["all_visited"]) / len(rs),
            "reversals": _stats([r["reversals"] for r in rs]),
            "distance_per_reward": _stats([r.get("distance_per_reward") for r in rs]),
            "solve_time_per_problem_s": solve / problems if problems else None,
            "mission_wall_s": _stats([r["wall_time_s"] for r in rs]),
        })
    return out


def group_rows(rows: Sequence[dict[str, Any]]) -> list[list[dict[str, Any]]]:
    """Rows grouped by `GROUP_KEYS`, groups sorted by their key (as text).

    Parameters
    ----------
    rows : sequence of dict
        Sweep rows.

    Returns
    -------
    list of list of dict
        The groups, in the order `summarize` lists them.
    """
    groups: dict[tuple[str, ...], list[dict[str, Any]]] = {}
    for row in rows:
        groups.setdefault(tuple(str(row.get(k)) for k in GROUP_KEYS), []).append(row)
    return [groups[key] for key in sorted(groups)]


