"""The offline planning problem: a scenario as flat arrays for the compiled kernels.

Everything the planner is told ahead is here: vehicle start points, speeds, join and failure
times (failures known in advance: *clairvoyant*), target points, rewards (2), appearance and
disappearance times, team sizes b_j and the capture parameters (5) per (target, lead, helper).
Moving targets are not modelled (the policy refuses them before building a problem).

Fixed teams (``pairing=fixed``) are expressed by ``team_of`` and ``orphan``: a capture by lead
l and helper h is allowed when ``team_of[l] == team_of[h]``, or when one of them is an orphan
at the capture (its team mates have all failed, ``tau >= orphan[i]``). Free re-pairing is
``team_of`` all 0.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from crh_opt.model import Scenario

#: Helpers stop this far inside d* (so p = p_max whatever rounding the simulator meets).
HELPER_MARGIN = 0.02
#: Points where a vehicle waits or passes stay this far outside target disks.
DISK_GAP = 0.02


class OfflineProblem(NamedTuple):
    """Flat arrays of one mission (all float64 / int64, contiguous).

    Attributes
    ----------
    vpos : numpy.ndarray
        (M, 2) start (or joining) points.
    vspeed : numpy.ndarray
        (M,) speeds.
    vstart : numpy.ndarray
        (M,) join times (0: from the start).
    vfail : numpy.ndarray
        (M,) failure times (inf: never).
    y : numpy.ndarray
        (N, 2) target points.
    size : numpy.ndarray
        (N,) disk radii s_j.
    rmax : numpy.ndarray
        (N,) rewards R_max of (2).
    deadline : numpy.ndarray
        (N,) deadlines D of (2).
    alpha : numpy.ndarray
        (N,) linear discounts of (2).
    beta : numpy.ndarray
        (N,) decay rates of (2).
    appear : numpy.ndarray
        (N,) appearance times.
    vanish : numpy.ndarray
        (N,) disappearance times (inf: never).
    need : numpy.ndarray
        (N,) int64 team sizes b_j (lead included).
    dstar : numpy.ndarray
        (N, M, M) capture threshold d* per (target, lead, helper).
    pmax : numpy.ndarray
        (N, M, M) capture probability within d* per (target, lead, helper).
    team_of : numpy.ndarray
        (M,) int64 team label (all 0: free re-pairing).
    orphan : numpy.ndarray
        (M,) time from which a vehicle may capture with anyone (inf: never; fixed teams).
    mission_time : float
        T.
    margin : float
        Helper margin inside d*.
    gap : float
        Clearance outside target disks of waiting and entry points.
    """

    vpos: np.ndarray
    vspeed: np.ndarray
    vstart: np.ndarray
    vfail: np.ndarray
    y: np.ndarray
    size: np.ndarray
    rmax: np.ndarray
    deadline: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    appear: np.ndarray
    vanish: np.ndarray
    need: np.ndarray
    dstar: np.ndarray
    pmax: np.ndarray
    team_of: np.ndarray
    orphan: np.ndarray
    mission_time: float
    margin: float
    gap: float

    @property
    def vehicles(self) -> int:
        """M, the number of vehicles."""
        return int(self.vpos.shape[0])

    @property
    def targets(self) -> int:
        """N, the number of targets."""
        return int(self.y.shape[0])

    @property
    def width(self) -> int:
        """The largest team size B (at least 2)."""
        return max(int(self.need.max()) if self.need.size else 2, 2)


def _f(a: ArrayLike) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(a, dtype=np.float64))


def _team_labels(teams: Sequence[Sequence[int]], fail: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
    """``team_of`` and ``orphan`` of fixed ``teams`` (module docstring)."""
    m = fail.shape[0]
    team_of = np.full(m, -1, dtype=np.int64)
    orphan = np.full(m, np.inf)
    for k, members in enumerate(teams):
        for i in members:
            team_of[i] = k
    if (team_of < 0).any():
        raise ValueError("every vehicle must be in a team")
    for members in teams:
        for i in members:
            mates = [fail[q] for q in members if q != i]
            orphan[i] = max(mates) if mates else 0.0
    return team_of, orphan


def build(scenario: Scenario, teams: Sequence[Sequence[int]] | None = None) -> OfflineProblem:
    """The offline problem of ``scenario`` (free re-pairing, or fixed ``teams``).

    Parameters
    ----------
    scenario : Scenario
        The mission (fixed targets; emerging targets and failures are planned for as known).
    teams : sequence of sequence of int, optional
        Fixed teams (vehicle indices, every vehicle in one); a vehicle whose team mates have
        all failed becomes an orphan at the last such failure and may then capture with
        anyone. None: free re-pairing.

    Returns
    -------
    OfflineProblem
        The arrays.
    """
    m, n = len(scenario.vehicles), len(scenario.targets)
    table = scenario.capture_table
    fail = _f(scenario.fail_times)
    if teams is None:
        team_of, orphan = np.zeros(m, dtype=np.int64), np.full(m, np.inf)
    else:
        team_of, orphan = _team_labels(teams, fail)
    return OfflineProblem(
        vpos=_f(scenario.vehicle_positions).reshape(m, 2),
        vspeed=_f(scenario.speeds),
        vstart=_f(scenario.join_times),
        vfail=fail,
        y=_f(scenario.target_positions).reshape(n, 2),
        size=_f(scenario.target_array("size")),
        rmax=_f(scenario.target_array("reward")),
        deadline=_f(scenario.target_array("deadline")),
        alpha=_f(scenario.target_array("alpha")),
        beta=_f(scenario.target_array("beta")),
        appear=_f(scenario.target_array("appears_at")),
        vanish=_f(scenario.vanish_times),
        need=np.ascontiguousarray(scenario.team_sizes, dtype=np.int64),
        dstar=_f(table.d_star),
        pmax=_f(table.p_max),
        team_of=team_of,
        orphan=orphan,
        mission_time=float(scenario.mission_time),
        margin=HELPER_MARGIN,
        gap=DISK_GAP,
    )
