"""Mission metrics: ratios to a bound, stationarity and oscillation measures."""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np

from crh_opt.sim.result import MissionResult

# A heading change of more than this between consecutive steps counts as a reversal.
REVERSAL_ANGLE = math.pi / 2


def path_lengths(result: MissionResult) -> np.ndarray:
    """Distance each vehicle flew, shape (M,).

    Parameters
    ----------
    result : MissionResult
        The mission.

    Returns
    -------
    numpy.ndarray
        Path length per vehicle (up to its failure, if it failed).
    """
    m = len(result.vehicles)
    total = np.zeros(m)
    for prev, row in itertools.pairwise(result.positions):
        for i in range(m):
            a, b = prev[i], row[i]
            if a is not None and b is not None:
                total[i] += math.dist(a, b)
    return total


def heading_reversals(result: MissionResult) -> int:
    """Number of times a vehicle's heading changed by more than 90 degrees between steps.

    Parameters
    ----------
    result : MissionResult
        The mission.

    Returns
    -------
    int
        Reversals summed over vehicles (idle steps hold headings and add none).
    """
    count = 0
    steps = [s for s in result.steps if s.applied > 0]
    for a, b in itertools.pairwise(steps):
        for ua, ub in zip(a.headings, b.headings, strict=True):
            if ua is None or ub is None:
                continue
            d = abs((ub - ua + math.pi) % (2 * math.pi) - math.pi)
            count += d > REVERSAL_ANGLE
    return count


def mission_metrics(result: MissionResult) -> dict[str, float | int | bool | None]:
    """Stationarity and oscillation figures of one mission.

    Parameters
    ----------
    result : MissionResult
        The mission.

    Returns
    -------
    dict
        ``all_visited`` (stationarity in the sense of every target visited), ``visited``
        (visits), ``expected_captures`` (the visits' capture probabilities summed),
        ``visits_possible`` (visits with a capture probability above 0), ``reversals``,
        ``distance`` (total flown), ``distance_per_reward`` (None when nothing was collected).
    """
    distance = float(path_lengths(result).sum())
    reward = result.total_reward
    return {
        "all_visited": result.all_visited,
        "visited": len(result.captures),
        # A visit is not a capture: it succeeds with its probability, which is 0 when the
        # target's team could never be formed.
        "expected_captures": math.fsum(c.probability for c in result.captures),
        "visits_possible": sum(1 for c in result.captures if c.probability > 0.0),
        "reversals": heading_reversals(result),
        "distance": distance,
        "distance_per_reward": distance / reward if reward > 0 else None,
    }


def bound_ratios(reward: float, completion: float | None, bound: Any) -> dict[str, float | None]:
    """How a mission compares with a bound result: the one place these ratios are computed.

    Parameters
    ----------
    reward : float
        The mission's total expected reward.
    completion : float or None
        Its completion time (None when nothing was captured).
    bound : object
        A bound result with ``bound``, ``min_completion_time`` and ``completion_time_of_best``.

    Returns
    -------
    dict
        ``reward_ratio`` (reward / bound), ``time_ratio_to_min`` (completion / the lower bound
        on the minimum completion time) and ``time_ratio_to_best`` (completion / the bound's
        best sequence's completion time); None where a figure is missing or not positive.
    """
    value = bound.bound
    ok = value is not None and math.isfinite(value) and value > 0

    def ratio(den: float | None) -> float | None:
        return completion / den if ok and completion is not None and den else None

    return {
        "reward_ratio": reward / value if ok else None,
        "time_ratio_to_min": ratio(bound.min_completion_time),
        "time_ratio_to_best": ratio(bound.completion_time_of_best),
    }
