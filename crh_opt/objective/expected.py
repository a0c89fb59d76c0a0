"""The expected-reward objective J, equations (7)-(9) with (3)-(5) and (8).

This is the one place where J is computed: every solver reports the value returned here at its
headings, so a number means the same thing everywhere. Fast solvers may evaluate J their own way
(a factored, compiled kernel) but are tested against `evaluate_positions`.

For projected positions ``w`` at time ``T = t_k + H_k`` and each target j:

- the proximity set (3)-(4) orders vehicles by travel time ``|w_i - y_j| / V_i`` (ties go to the
  vehicle listed first): lead ``a = kappa_j^1``, helper ``b = kappa_j^2``;
- both fly straight at y_j; the capture happens when the lead has covered ``d_a - c_j``, where
  ``c_j`` is the formulation's capture offset (0 in the paper: the lead reaches y_j itself;
  ``s_j`` when the capture is timed at the disk boundary, as the simulator does);
- ``tau_j = T + (d_a - c_j) / V_a`` and the helper is then at ``d_b - V_b (d_a - c_j) / V_a``, (8);
- ``J_j = R_j(tau_j) * p_{a,b,j}(helper distance)``, (9); ``J = sum_j J_j``, (7).

With a single vehicle alive the helper is missing and ``p = p_min`` of the target.

Targets that need b_j > 2 vehicles (``TargetArrays.team_size``) generalise the proximity set
to Z_j^b: the lead and the b_j - 1 helpers next in travel time; p is that of the farthest
helper at the capture (its distance ``d_h - V_h (d_a - c_j) / V_a`` is the largest; the first
of equals in travel order) with the lead's and that helper's capture parameters, and with
fewer than b_j vehicles ``p = p_min`` of the target. With b_j = 2 this is (8) exactly.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from crh_opt.model.capture import capture_probability
from crh_opt.model.reward import reward


@dataclass(frozen=True)
class Continuation:
    """Value of what remains after a first capture, for the ``lookahead`` formulations.

    ``values[j, k]`` is the reward the pair can still collect from the other targets when it is
    together at target j at time ``times[k]`` (see `crh_opt.objective.continuation`); J then scores
    the best first target: ``max_j (J_j + discount * V_j(t_j))`` with t_j the instant the helper
    reaches y_j, instead of the paper's sum over all targets.
    """

    times: np.ndarray
    values: np.ndarray
    discount: float = 1.0

    def at(self, t: np.ndarray) -> np.ndarray:
        """Interpolate V_j linearly at times ``t`` of shape (..., N) (one time per target).

        Parameters
        ----------
        t : numpy.ndarray
            Query times, last axis over the N targets.

        Returns
        -------
        numpy.ndarray
            V_j(t), same shape; clamped to the ends of the time grid.
        """
        grid = self.times
        q = np.clip(t, grid[0], grid[-1])
        k = np.clip(np.searchsorted(grid, q, side="right") - 1, 0, grid.size - 2)
        w = (q - grid[k]) / (grid[k + 1] - grid[k])
        j = np.arange(self.values.shape[0])
        return self.values[j, k] * (1.0 - w) + self.values[j, k + 1] * w


@dataclass(frozen=True)
class TargetArrays:
    """Per-target data for batch evaluation of J: every array has leading axis N.

    ``d_star``, ``p_max``, ``p_min``, ``decay`` have shape (N, M, M) over the vehicles being
    evaluated, in their order; ``single_p_min`` (N,) applies when only one vehicle is alive (or
    fewer than a target's team size). ``team_size`` (N,) int, when given, is b_j per target;
    None means 2 for every target (and the pair code path of (8)).
    """

    positions: np.ndarray
    r_max: np.ndarray
    deadline: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    size: np.ndarray
    capture_offset: np.ndarray
    d_star: np.ndarray
    p_max: np.ndarray
    p_min: np.ndarray
    decay: np.ndarray
    single_p_min: np.ndarray
    continuation: Continuation | None = None
    wait: bool = False
    team_size: np.ndarray | None = None

    @property
    def count(self) -> int:
        """Number of targets N."""
        return int(self.positions.shape[0])


@dataclass(frozen=True)
class TargetTerm:
    """One target's term J_j and how it arises (for ``crh-opt evaluate`` and tests)."""

    target: int
    lead: int
    helper: int | None
    tau: float
    distance: float
    probability: float
    reward: float
    value: float


def evaluate_positions(
    positions: np.ndarray,
    speeds: np.ndarray,
    time: float,
    targets: TargetArrays,
    forced: np.ndarray | None = None,
) -> np.ndarray:
    """Total expected reward J at a batch of vehicle configurations.

    Parameters
    ----------
    positions : numpy.ndarray
        Vehicle positions at ``time``, shape (B, M, 2) (or (M, 2) for one configuration).
    speeds : numpy.ndarray
        Vehicle speeds, shape (M,).
    time : float
        The instant the positions refer to (t_k + H_k in P_k).
    targets : TargetArrays
        The targets to score.
    forced : numpy.ndarray, optional
        Shape (B, N): targets visited on the way to ``positions`` (lookahead only). When a
        configuration has any, its first target must be one of them: the max over first
        targets is restricted to those.

    Returns
    -------
    numpy.ndarray
        J for each configuration, shape (B,) (a 0-d array for a single configuration).
    """
    _lead, helper, tau, dist, p, r = _terms(
        np.asarray(positions, dtype=float), speeds, time, targets
    )
    if targets.continuation is None:
        return (r * p).sum(axis=-1)
    # Lookahead: the pair first takes one target, then is together there when the helper
    # arrives; the best first target counts, not the sum of every target's term.
    speeds = np.asarray(speeds, dtype=float)
    together = tau + np.where(np.isfinite(dist), dist, 0.0) / speeds[helper]
    cont = targets.continuation
    value = r * p + cont.discount * cont.at(together)
    if forced is not None:
        hit = forced.any(axis=-1, keepdims=True)
        value = np.where(hit & ~forced, -np.inf, value)
    return value.max(axis=-1, initial=0.0)


def evaluate_terms(
    positions: np.ndarray, speeds: np.ndarray, time: float, targets: TargetArrays
) -> list[TargetTerm]:
    """Per-target breakdown of J for one configuration.

    Parameters
    ----------
    positions : numpy.ndarray
        Vehicle positions at ``time``, shape (M, 2).
    speeds : numpy.ndarray
        Vehicle speeds, shape (M,).
    time : float
        The instant the positions refer to.
    targets : TargetArrays
        The targets to score.

    Returns
    -------
    list of TargetTerm
        One entry per target, in the order of ``targets``.
    """
    lead, helper, tau, dist, p, r = _terms(
        np.asarray(positions, dtype=float), speeds, time, targets
    )
    m = np.asarray(positions).shape[-2]
    return [
        TargetTerm(
            target=j,
            lead=int(lead[j]),
            helper=int(helper[j]) if m >= 2 else None,
            tau=float(tau[j]),
            distance=float(dist[j]),
            probability=float(p[j]),
            reward=float(r[j]),
            value=float(r[j] * p[j]),
        )
        for j in range(targets.count)
    ]


def _terms(
    positions: np.ndarray, speeds: np.ndarray, time: float, targets: TargetArrays
) -> tuple[np.ndarray, ...]:
    """Lead, helper, tau, helper distance, p and R for every (configuration, target)."""
    speeds = np.asarray(speeds, dtype=float)
    y = targets.positions
    # dist[..., i, j]: distance of vehicle i to target j.
    diff = positions[..., :, None, :] - y
    dist = np.sqrt(np.einsum("...k,...k->...", diff, diff))
    travel = dist / speeds[:, None]
    m = positions.shape[-2]
    if m >= 2:
        # Stable sort: equal travel times keep file order, so ties go to the vehicle listed first.
        order = np.argsort(travel, axis=-2, kind="stable")
        lead = order[..., 0, :]
        helper = order[..., 1, :]
    else:
        lead = np.zeros(travel.shape[:-2] + travel.shape[-1:], dtype=int)
        helper = lead
    d_lead = np.take_along_axis(dist, lead[..., None, :], axis=-2)[..., 0, :]
    d_help = np.take_along_axis(dist, helper[..., None, :], axis=-2)[..., 0, :]
    lead_travel = np.maximum(d_lead - targets.capture_offset, 0.0) / speeds[lead]
    tau = time + lead_travel
    r = reward(tau, targets.r_max, targets.deadline, targets.alpha, targets.beta)
    if targets.team_size is not None and m >= 2:
        helper, d_help = _farthest_helper(order, dist, speeds, lead_travel, targets.team_size)
    if m >= 2:
        helper_dist = np.maximum(d_help - speeds[helper] * lead_travel, 0.0)
        j = np.arange(targets.count)
        p = capture_probability(
            helper_dist,
            targets.d_star[j, lead, helper],
            targets.p_max[j, lead, helper],
            targets.p_min[j, lead, helper],
            targets.decay[j, lead, helper],
        )
        if targets.wait:
            tau, helper_dist, p, r = _waited(targets, time, lead_travel, d_help, speeds[helper],
                                             lead, helper, _Straight(tau, helper_dist, p, r))
        if targets.team_size is not None:
            short = targets.team_size > m  # fewer vehicles than the target needs
            p = np.where(short, targets.single_p_min, p)
    else:
        helper_dist = np.full_like(tau, np.inf)
        p = np.broadcast_to(targets.single_p_min, tau.shape)
    return lead, helper, tau, helper_dist, p, r


def _farthest_helper(
    order: np.ndarray,
    dist: np.ndarray,
    speeds: np.ndarray,
    lead_travel: np.ndarray,
    team_size: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Per (configuration, target), the helper of Z_j^b farthest at the capture, and its d."""
    m = order.shape[-2]
    width = int(min(max(int(team_size.max()), 2), m)) - 1
    cand = order[..., 1 : 1 + width, :]  # (..., width, N): helpers in travel order
    d_c = np.take_along_axis(dist, cand, axis=-2)
    gap = d_c - speeds[cand] * lead_travel[..., None, :]
    # Only the first b_j - 1 helpers of each target count.
    rank = np.arange(width)[:, None]
    gap = np.where(rank < (team_size - 1)[None, :], gap, -np.inf)
    k = np.argmax(gap, axis=-2)[..., None, :]  # first of equals: the nearest in travel order
    return (np.take_along_axis(cand, k, axis=-2)[..., 0, :],
            np.take_along_axis(d_c, k, axis=-2)[..., 0, :])


class _Straight(NamedTuple):
    """The capture on the lead's arrival: time, helper distance, probability and reward.

    Each field has one entry per (configuration, target).
    """

    tau: np.ndarray
    helper_dist: np.ndarray
    p: np.ndarray
    r: np.ndarray


def _waited(
    targets: TargetArrays,
    time: float,
    lead_travel: np.ndarray,
    d_help: np.ndarray,
    v_help: np.ndarray,
    lead: np.ndarray,
    helper: np.ndarray,
    straight: _Straight,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The waiting strategy: the lead may loiter at the disk until the helper is within d*.

    The capture then happens when the helper reaches d* (or when the lead arrives, if later),
    with p = p_max; the lead waits only when that beats ``straight``, capturing on arrival.
    """
    tau, helper_dist, p, r = straight
    j = np.arange(targets.count)
    d_star = targets.d_star[j, lead, helper]
    p_max = targets.p_max[j, lead, helper]
    wait_travel = np.maximum(np.maximum(d_help - d_star, 0.0) / v_help, lead_travel)
    tau_w = time + wait_travel
    r_w = reward(tau_w, targets.r_max, targets.deadline, targets.alpha, targets.beta)
    better = r_w * p_max > r * p
    return (
        np.where(better, tau_w, tau),
        np.where(better, np.minimum(d_star, helper_dist), helper_dist),
        np.where(better, p_max, p),
        np.where(better, r_w, r),
    )
