"""What the certified bound reads from a scenario, and its horizon: the simple bound and the tail.

`CertifiedMission` gathers the targets' windows, the fleet (the vehicles ever in the mission)
and the capture profile of Step 1; `earliest_entries`, `simple_bound` and `tail_cut` are the
pieces of Steps 3 and 4 that need no paths (docs/bounds.md, *The certified bound*).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from bounds.certified.credits import probability_profile
from crh_opt.model import Scenario, reward

# The tail cut is searched on this many equal intervals of [0, T].
TAIL_GRID = 2000
# Guards a ratio against a zero denominator (a mission worth nothing).
TINY = 1e-300


@dataclass(frozen=True)
class CertifiedMission:
    """The scenario as the certified bound sees it (notation of docs/bounds.md).

    Attributes
    ----------
    mission_time : float
        T.
    appear : numpy.ndarray
        ``a_j``, (N,).
    close : numpy.ndarray
        ``min(v_j, T)``, the last instant a visit of j may happen, (N,).
    size : numpy.ndarray
        ``s_j``, the disk radii, (N,).
    targets : numpy.ndarray
        ``y_j``, (N, 2).
    reward_params : tuple of numpy.ndarray
        ``R_max``, deadline, alpha, beta of (2), (N,) each.
    positions, speeds : numpy.ndarray
        ``x_i`` (M, 2) and ``V_i`` (M,) of every scenario vehicle.
    starts_at, ends_at : numpy.ndarray
        ``s_i`` (join time, at least 0) and ``e_i`` (failure time), (M,).
    fleet : numpy.ndarray
        Indices of the vehicles ever in the mission (``s_i <= T``, ``e_i > s_i``).
    pm : numpy.ndarray
        ``pm_j`` of Step 1, (N,).
    lift : callable
        ``D_j(r)`` of Step 1, radii (N, L) to (N, L).
    alone : numpy.ndarray
        Targets whose team is larger than the fleet: lone captures only, (N,) bool.
    capacity : numpy.ndarray
        ``b_j``, 1 for a target captured alone, int64 (N,).
    d0 : numpy.ndarray
        ``D_j(0)``, 0 for a target captured alone, (N,).
    """

    mission_time: float
    appear: np.ndarray
    close: np.ndarray
    size: np.ndarray
    targets: np.ndarray
    reward_params: tuple[np.ndarray, ...]
    positions: np.ndarray
    speeds: np.ndarray
    starts_at: np.ndarray
    ends_at: np.ndarray
    fleet: np.ndarray
    pm: np.ndarray
    lift: Callable[[np.ndarray], np.ndarray]
    alone: np.ndarray
    capacity: np.ndarray
    d0: np.ndarray

    @property
    def num_targets(self) -> int:
        """N."""
        return int(self.appear.size)

    @property
    def pair(self) -> bool:
        """Whether exactly two vehicles are ever in the mission (Step 5: one path for both)."""
        return self.fleet.size == 2

    @property
    def top(self) -> np.ndarray:
        """``pm_j + D_j(0)``: the most one capture of j is worth per unit of reward, (N,)."""
        return self.pm + self.d0

    def reward(self, t: np.ndarray) -> np.ndarray:
        """``R_j(t)``: for t of shape (N,), target j at ``t[j]``; for (N, K), row j at row j.

        Parameters
        ----------
        t : numpy.ndarray
            Times, (N,) or (N, K).

        Returns
        -------
        numpy.ndarray
            Rewards of the same shape.
        """
        return reward(t, *(a[:, None] if np.ndim(t) == 2 else a for a in self.reward_params))


def certified_mission(scenario: Scenario) -> CertifiedMission:
    """The scenario's data for the certified bound.

    Parameters
    ----------
    scenario : Scenario
        The mission.

    Returns
    -------
    CertifiedMission
        Windows, fleet and capture profile.
    """
    sc = scenario
    n = len(sc.targets)
    big_t = float(sc.mission_time)
    starts_at = np.maximum(sc.join_times, 0.0)
    ends_at = np.array(sc.fail_times, dtype=float)
    fleet = np.flatnonzero((starts_at <= big_t) & (ends_at > starts_at))
    pm, lift = probability_profile(sc)
    # A team larger than the vehicles ever in the mission never forms: lone captures only.
    alone = sc.team_sizes > fleet.size
    return CertifiedMission(
        mission_time=big_t, appear=sc.target_array("appears_at"),
        close=np.minimum(sc.vanish_times, big_t), size=sc.target_array("size"),
        targets=sc.target_positions,
        reward_params=tuple(sc.target_array(k) for k in ("reward", "deadline", "alpha", "beta")),
        positions=sc.vehicle_positions, speeds=sc.speeds, starts_at=starts_at, ends_at=ends_at,
        fleet=fleet, pm=pm, lift=lift, alone=alone,
        capacity=np.where(alone, 1, sc.team_sizes).astype(np.int64),
        d0=np.where(alone, 0.0, lift(np.zeros((n, 1)))[:, 0]))


def earliest_entries(mis: CertifiedMission) -> tuple[np.ndarray, np.ndarray]:
    """``E_j``, the earliest entry of any vehicle into the disk of j after ``a_j``.

    A target is *possible* when some vehicle can enter its disk while both are there.

    Parameters
    ----------
    mis : CertifiedMission
        The mission.

    Returns
    -------
    tuple of numpy.ndarray
        ``earliest`` (N,) (inf without vehicles) and ``possible`` (N,) bool.
    """
    veh, x, y = mis.fleet, mis.positions, mis.targets
    if not veh.size:
        earliest = np.full(mis.num_targets, np.inf)
        return earliest, earliest <= mis.close
    reach = np.maximum(np.hypot(*(x[veh][:, None, :] - y[None, :, :]).transpose(2, 0, 1))
                       - mis.size[None, :], 0.0) / mis.speeds[veh][:, None] \
        + mis.starts_at[veh][:, None]
    earliest = np.maximum(reach.min(axis=0), mis.appear)
    possible = earliest <= mis.close
    # Entry needs the vehicle alive at that instant.
    ok = (reach <= mis.close[None, :]) & (np.maximum(reach, mis.appear[None, :])
                                          < mis.ends_at[veh][:, None])
    possible &= ok.any(axis=0)
    return earliest, possible


def simple_bound(mis: CertifiedMission, earliest: np.ndarray, possible: np.ndarray) -> float:
    """The simple bound ``sum_j R_j(E_j) (pm_j + D_j(0))`` over the targets that can be entered.

    Parameters
    ----------
    mis : CertifiedMission
        The mission.
    earliest, possible : numpy.ndarray
        From `earliest_entries`.

    Returns
    -------
    float
        The bound.
    """
    return math.fsum(float(v) for v in np.where(possible, mis.top * mis.reward(np.where(
        possible, earliest, 0.0)), 0.0))


def tail_cut(mis: CertifiedMission, possible: np.ndarray, tolerance: float
             ) -> tuple[float, float]:
    """``t_c`` and the tail of Step 3.

    ``t_c`` is the least grid time after which the most left to collect is below ``tolerance``
    of the total reward, and the tail that most (or T, with the visits at T).

    Parameters
    ----------
    mis : CertifiedMission
        The mission.
    possible : numpy.ndarray
        From `earliest_entries`.
    tolerance : float
        The fraction of the total.

    Returns
    -------
    tuple of float
        ``(cut, tail)``.
    """
    big_t, appear, top = mis.mission_time, mis.appear, mis.top
    total = math.fsum(float(v) for v in np.where(possible, top * mis.reward(np.maximum(appear,
                                                                                     0.0)),
                                                 0.0))
    grid = np.linspace(0.0, big_t, TAIL_GRID + 1)
    at = np.maximum(grid[None, :], appear[:, None])
    left = np.where(possible[:, None] & (at <= mis.close[:, None]), top[:, None] * mis.reward(at),
                    0.0)
    left_sum = left.sum(axis=0)
    below = np.flatnonzero(left_sum <= tolerance * max(total, TINY))
    cut = float(grid[below[0]]) if below.size else big_t
    cut = max(cut, big_t / TAIL_GRID)
    tail = float(left_sum[below[0]]) if below.size else 0.0
    if not below.size:
        # Visits at exactly T: the last slot ends at T, so count them in the tail too.
        at_t = np.maximum(big_t, appear)
        tail = math.fsum(float(v) for v in np.where(possible & (at_t <= mis.close),
                                                    top * mis.reward(at_t), 0.0))
    return cut, tail
