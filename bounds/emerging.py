"""A causal ceiling on what any controller can expect from targets that appear at random places.

The certified bound (`bounds.certified`) treats a target that appears during the mission as
known from the start, so it holds for every causal controller, but says nothing of how much of
such a target's value a controller that does *not* know where it will appear can collect. This
module bounds that, in expectation over the target's position, for the families' model of
emerging targets: target j appears at ``a_j`` at a point drawn uniformly from the square
``[0, L]^2`` (``L`` = ``area``), independently of everything before ``a_j``. Its reward (2) and
deadline may be known (conditioning on them only helps the controller).

Derivation
----------
Fix everything before ``a_j``: the vehicles' positions ``x_i`` at ``a_j`` (M of them not failed
by then; a vehicle that joins later is placed at its joining point, which it cannot leave before
it joins) are then independent of the target's position u. Let ``D2(u)`` be the second-smallest
of the ``|u - x_i|``. A capture happens at the lead's entry into the disk, at ``a_j + w`` for some
``w >= 0``, and is worth ``R_j(a_j + w) p(h)``, ``h`` the helper's distance from u then, p the
capture probability (5). Either the lead is the vehicle nearest to u at ``a_j``; then every other
vehicle, the helper included, was at least ``D2`` away and ``h >= (D2 - V w)^+`` (V the largest
speed). Or it is not; then the lead itself was at least ``D2`` away, so ``w >= (D2 - s_j)^+ / V``
(``s_j`` the disk's radius) and p is at most ``p_hat_j(0)``. Either way the capture is worth at
most

    phi_j(D2) = max( max_{w >= 0} R_j(a_j + w) p_hat_j((D2 - V w)^+),
                     R_j(a_j + (D2 - s_j)^+ / V) p_hat_j(0) ),

where ``p_hat_j(h)`` is the largest probability any pair (or a lone vehicle, ``single_p_min``)
has for target j at helper distance h, and ``R_j`` is 0 after T or once the target has gone.
``phi_j`` is non-increasing. For b_j > 2 the probability comes from the farthest helper, which
is at least as far as the nearest, so the same ``phi_j`` bounds it.

Now average over u. For every r, the points u of the square with at least two vehicles within r
are covered at least twice by the M disks of radius r, whose areas add up to ``M pi r^2``, so
``P(D2 <= r) <= min(1, M pi r^2 / (2 L^2))``: the distribution of ``D* = rho sqrt(U)``, U
uniform on [0, 1], ``rho = sqrt(2 L^2 / (pi M))``. For a non-increasing ``phi``,
``E[phi(D2)] = phi(inf) + int (-d phi)(r) P(D2 <= r)``, so ``E[phi_j(D2)] <= E[phi_j(D*)]``: the
best the vehicles can do is to have every pair's surroundings be disjoint disks of area
``2 L^2 / M``. With fewer than two vehicles, ``D2 = inf`` and the ceiling is
``R_j(a_j) p_hat_j(inf)``.

The sum over emerging targets of ``E[phi_j(D*)]`` bounds the expected reward of every causal
controller from them (linearity of expectation; each target's capture is worth at most its
``phi_j`` whatever else happens). It is a ceiling *in expectation*: on one mission a controller
may do better by luck, so it is compared with means over many missions of a family.

Numerics keep it a bound: the maximum over w is taken on a grid ``w_k = k W / K`` with
``R_j(a_j + w_k) p_hat_j((d - V w_{k+1})^+)`` on each cell (R non-increasing, p_hat
non-increasing in its argument), plus ``R_j(a_j + W) p_hat_j(0)`` for ``w >= W`` (``W = rho /
V``, where any helper can be at 0); the expectation over ``U`` is a left Riemann sum of a
non-increasing function of U.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from crh_opt.capture import capture_probability
from crh_opt.errors import OptionError
from crh_opt.reward import reward
from crh_opt.scenario import CaptureTable, Scenario, Target


@dataclass(frozen=True)
class EmergingCeiling:
    """A causal ceiling on the expected reward from a mission's emerging targets.

    Attributes
    ----------
    value : float
        Sum over emerging targets of their ceilings (module docstring).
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
