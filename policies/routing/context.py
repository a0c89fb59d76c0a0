"""What the routing policy's pieces read: the mission's arrays, and one event's planning data."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from crh_opt.model import CaptureTable, Scenario
from crh_opt.model.reward import reward

Route = tuple[int, ...]
Team = tuple[int, ...]


@dataclass(frozen=True)
class MissionArrays:
    """The scenario's target and vehicle arrays, read once per policy.

    Attributes
    ----------
    size, r_max, deadline, alpha, beta : numpy.ndarray
        Target sizes s_j and reward parameters of (2), (N,) each.
    need : numpy.ndarray
        Vehicles each capture needs, b_j, (N,).
    vanish : numpy.ndarray
        When each target disappears (``inf``: never), (N,).
    speeds : numpy.ndarray
        Vehicle speeds, (M,).
    table : CaptureTable
        Capture parameters of every (target, vehicle pair).
    """

    size: np.ndarray
    r_max: np.ndarray
    deadline: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    need: np.ndarray
    vanish: np.ndarray
    speeds: np.ndarray
    table: CaptureTable

    @classmethod
    def of(cls, scenario: Scenario) -> MissionArrays:
        """The arrays of ``scenario``.

        Parameters
        ----------
        scenario : Scenario
            The mission.

        Returns
        -------
        MissionArrays
            Its arrays (read-only views of the scenario's).
        """
        return cls(size=scenario.target_array("size"), r_max=scenario.target_array("reward"),
                   deadline=scenario.target_array("deadline"),
                   alpha=scenario.target_array("alpha"), beta=scenario.target_array("beta"),
                   need=scenario.team_sizes, vanish=scenario.vanish_times,
                   speeds=scenario.speeds, table=scenario.capture_table)

    def reward(self, targets: np.ndarray, t: np.ndarray) -> np.ndarray:
        """R_j(t) of ``targets`` at times ``t``, zero once a target has disappeared.

        Parameters
        ----------
        targets : numpy.ndarray
            Target indices.
        t : numpy.ndarray
            Times, one per target.

        Returns
        -------
        numpy.ndarray
            The rewards.
        """
        r = np.asarray(reward(t, self.r_max[targets], self.deadline[targets],
                              self.alpha[targets], self.beta[targets]), dtype=float)
        gone = self.vanish[targets]
        if np.isfinite(gone).any():  # a target is worth nothing once it has disappeared
            r = np.where(np.asarray(t) < gone, r, 0.0)
        return r


@dataclass(frozen=True)
class PlanContext:
    """The planning data shared by the solves and the exact scoring of one event.

    Attributes
    ----------
    t0 : float
        The event's time.
    horizon : float
        The mission time: no capture counts after it.
    cand : numpy.ndarray
        The candidate targets (scenario indices), (C,).
    conv : numpy.ndarray
        Each team's convergence time on each candidate, (T, C).
    p : numpy.ndarray
        Each team's capture probability on each candidate, (T, C).
    speeds : numpy.ndarray
        Each team's speed between targets (its slowest member's), (T,).
    y : numpy.ndarray
        The candidates' planning positions, (C, 2).
    size : numpy.ndarray
        The candidates' sizes, (C,).
    index : dict
        Scenario target index -> position in ``cand``.
    """

    t0: float
    horizon: float
    cand: np.ndarray
    conv: np.ndarray
    p: np.ndarray
    speeds: np.ndarray
    y: np.ndarray
    size: np.ndarray
    index: dict[int, int] = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "index", {int(j): n for n, j in enumerate(self.cand)})
