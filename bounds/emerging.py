"""A causal ceiling on what any controller can expect from targets that appear at random places.

For the families' model of emerging targets (target j appears at ``a_j`` at a uniform point of
the square ``[0, L]^2``, independent of the mission so far), a capture is worth at most a
non-increasing ``phi_j(D2)`` of the distance ``D2`` to the second-nearest vehicle, and
``P(D2 <= r) <= M pi r^2 / (2 L^2)``, so ``E[phi_j(D2)] <= E[phi_j(rho sqrt(U))]`` with ``rho =
sqrt(2 L^2 / (pi M))``: that expectation is the ceiling, a bound *in expectation* for every
causal controller. The grids keep it a bound (cell-wise maxima, a left Riemann sum of a
non-increasing function). Derivation: docs/bounds.md, *Emerging targets: the causal ceiling*.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from crh_opt.errors import OptionError
from crh_opt.model import CaptureTable, Scenario, Target, capture_probability, reward


@dataclass(frozen=True)
class EmergingCeiling:
    """A causal ceiling on the expected reward from a mission's emerging targets.

    Attributes
    ----------
    value : float
        Sum over emerging targets of their ceilings (docs/bounds.md).
    per_target : dict
        Target id -> its ceiling.
    hindsight : float
        Sum of ``R_j(a_j) p_hat_j(0)``: the most a controller that knew where the targets would
        appear could collect from them (for comparison).
    evaluations : int
        Grid evaluations of ``R_j p_hat_j``.
    wall_time_s : float
        Time to compute it.
    status : str
        ``ok``, or ``none`` when the mission has no emerging target.
    """

    value: float
    per_target: dict[str, float] = field(default_factory=dict)
    hindsight: float = 0.0
    evaluations: int = 0
    wall_time_s: float = 0.0
    status: str = "ok"


def emerging_ceiling(scenario: Scenario, area: float, *, radii: int = 2000,
                     waits: int = 400) -> EmergingCeiling:
    """The causal ceiling of the targets that appear after the start, at uniform places.

    Parameters
    ----------
    scenario : Scenario
        The mission; its targets with ``appears_at > 0`` are the emerging ones.
    area : float
        Side L of the square ``[0, L]^2`` their positions are drawn from (a family's ``area``).
    radii, waits : int
        Grid sizes of the expectation over the distance and of the maximum over the wait
        (finer is tighter; every size gives a bound).

    Returns
    -------
    EmergingCeiling
        The ceiling, per target and in total.

    Raises
    ------
    OptionError
        If ``area``, ``radii`` or ``waits`` is not positive, or an emerging target moves (the
        derivation takes the target where it appears).
    """
    if not area > 0 or radii < 1 or waits < 1:
        raise OptionError("emerging_ceiling: area, radii and waits must be > 0")
    started = time.perf_counter()
    table = scenario.capture_table
    speed = max(v.speed for v in scenario.vehicles)
    per: dict[str, float] = {}
    hindsight = 0.0
    evals = 0
    zero, far = np.zeros(1), np.full(1, np.inf)
    for j, target in enumerate(scenario.targets):
        if target.appears_at <= 0.0:
            continue
        if target.motion is not None:
            raise OptionError(f"emerging_ceiling: target {target.id} moves; the ceiling is for "
                              "targets that stay where they appear")
        alive = sum(1 for v in scenario.vehicles
                    if v.fails_at is None or v.fails_at > target.appears_at)
        p_hat = _best_probability(table, j)
        worth = _worth(scenario, target)
        hindsight += float(worth(zero)[0] * p_hat(zero)[0])
        if alive < 2:
            per[target.id] = float(worth(zero)[0] * p_hat(far)[0])
            continue
        rho = math.sqrt(2.0 * area * area / (math.pi * alive))
        big_w = rho / speed
        d = rho * np.sqrt(np.arange(radii) / radii)
        w = np.linspace(0.0, big_w, waits + 1)
        cells = worth(w[:-1])[None, :] * p_hat(np.maximum(d[:, None] - speed * w[None, 1:], 0.0))
        tail = worth(np.full(1, big_w))[0] * p_hat(zero)[0]
        lead_far = worth(np.maximum(d - target.size, 0.0) / speed) * p_hat(zero)[0]
        phi = np.maximum(np.maximum(cells.max(axis=1), tail), lead_far)
        evals += cells.size + d.size
        per[target.id] = float(phi.mean())
    status = "ok" if per else "none"
    return EmergingCeiling(value=float(sum(per.values())), per_target=per, hindsight=hindsight,
                           evaluations=evals, wall_time_s=time.perf_counter() - started,
                           status=status)


def _worth(scenario: Scenario, target: Target) -> Callable[[np.ndarray], np.ndarray]:
    """``w -> R_j(a_j + w)``, 0 after T and once the target has gone (a capture at T counts)."""
    a = target.appears_at
    gone = math.inf if target.disappears_at is None else target.disappears_at

    def worth(w: np.ndarray) -> np.ndarray:
        t = a + w
        r = reward(t, target.reward, target.deadline, target.alpha, target.beta)
        return np.where((t > scenario.mission_time) | (t >= gone), 0.0, r)

    return worth


def _best_probability(table: CaptureTable, j: int) -> Callable[[np.ndarray], np.ndarray]:
    """``p_hat_j``: the largest capture probability of any pair or a lone vehicle, vectorised."""
    m = table.d_star.shape[1]
    off = ~np.eye(m, dtype=bool)
    params = (np.unique(np.stack([table.d_star[j][off], table.p_max[j][off], table.p_min[j][off],
                                  table.decay[j][off]], axis=1), axis=0)
              if m > 1 else np.empty((0, 4)))
    single = float(table.single_p_min[j])

    def p_hat(h: np.ndarray) -> np.ndarray:
        out = np.full(h.shape, single)
        for ds, px, pn, dc in params:
            out = np.maximum(out, capture_probability(h, ds, px, pn, dc))
        return out

    return p_hat
