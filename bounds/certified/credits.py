"""Step 1 of the certified bound: the capture profile ``pm_j``, ``D_j(r)`` and the helper rings.

A capture of j is worth at most ``R_j(tau) (pm_j + D_j(h))``, ``h`` its farthest helper's
distance; the rings ``r_1 < ... < r_L`` cut the helper distances where ``D_j`` falls to the
fractions ``helper_levels`` of ``D_j(0)`` (docs/bounds.md, *The certified bound*, Step 1).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from crh_opt.model import Scenario, capture_probability


def probability_profile(scenario: Scenario
                        ) -> tuple[np.ndarray, Callable[[np.ndarray], np.ndarray]]:
    """``pm_j`` and the function ``D(r)`` of Step 1 for every target (docs/bounds.md).

    Parameters
    ----------
    scenario : Scenario
        The mission.

    Returns
    -------
    tuple
        ``pm`` (N,) and a function mapping radii (N, L) to ``D_j(r)`` (N, L).
    """
    cap = scenario.capture_table
    m = len(scenario.vehicles)
    off = ~np.eye(m, dtype=bool)
    # Only distinct pairs capture together; (N, P) per parameter.
    d_star, p_max = cap.d_star[:, off], cap.p_max[:, off]
    p_min, decay = cap.p_min[:, off], cap.decay[:, off]
    pm = np.maximum(cap.single_p_min, p_min.max(axis=1) if m > 1 else 0.0)

    def lift(radii: np.ndarray) -> np.ndarray:
        r = np.asarray(radii, dtype=float)[:, :, None]
        if m < 2:
            return np.zeros(r.shape[:2])
        g = capture_probability(r, d_star[:, None, :], p_max[:, None, :], p_min[:, None, :],
                                decay[:, None, :]).max(axis=2)
        return np.maximum(g - pm[:, None], 0.0)

    return pm, lift


def helper_radii(scenario: Scenario, levels: tuple[float, ...]) -> np.ndarray:
    """Radii ``r_1 < ... < r_L`` where ``D_j`` falls to each fraction of ``D_j(0)``.

    The largest radius of any pair whose g is still at that value: ``d* + ln((p_max - p_min) /
    (v - p_min)) / decay`` (inf for a pair that never falls below it, e.g. decay 0).

    Parameters
    ----------
    scenario : Scenario
        The mission.
    levels : tuple of float
        Decreasing fractions in (0, 1).

    Returns
    -------
    numpy.ndarray
        (N, L) radii, each row non-decreasing, entries inf where no finite radius exists.
    """
    cap = scenario.capture_table
    m = len(scenario.vehicles)
    n = len(scenario.targets)
    pm, lift = probability_profile(scenario)
    if m < 2 or not levels:
        return np.full((n, len(levels)), np.inf)
    off = ~np.eye(m, dtype=bool)
    d_star, p_max = cap.d_star[:, off], cap.p_max[:, off]
    p_min, decay = cap.p_min[:, off], cap.decay[:, off]
    d0 = lift(np.zeros((n, 1)))[:, 0]
    out = np.empty((n, len(levels)))
    with np.errstate(divide="ignore", invalid="ignore"):
        for q, frac in enumerate(levels):
            v = (pm + frac * d0)[:, None]
            span = p_max - p_min
            r = d_star + np.log(span / (v - p_min)) / decay
            r = np.where(v <= p_min, np.inf, r)            # never falls that low
            r = np.where(v > p_max, -np.inf, r)            # never that high
            r = np.where((decay == 0) & (v <= p_max), np.inf, r)
            out[:, q] = r.max(axis=1)
    out = np.where(d0[:, None] > 0, out, np.inf)
    return np.maximum.accumulate(out, axis=1)
