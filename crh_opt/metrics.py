"""Mission metrics beyond reward: stationarity and oscillation measures."""

from __future__ import annotations

import itertools
import math

import numpy as np

from crh_opt.result import MissionResult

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
        ``all_visited`` (stationarity in the sense of every target visited), ``visited``,
        ``reversals``, ``distance`` (total flown), ``distance_per_reward`` (None when nothing
        was collected).
    """
    distance = float(path_lengths(result).sum())
    reward = result.total_reward
    return {
        "all_visited": result.all_visited,
        "visited": len(result.captures),
        "reversals": heading_reversals(result),
        "distance": distance,
        "distance_per_reward": distance / reward if reward > 0 else None,
    }
