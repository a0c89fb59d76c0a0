"""The mission as the exact search sees it: plain arrays, and what it refuses.

`Mission` holds float arrays taken from a `crh_opt.model.Scenario` (or built directly in tests):
vehicle starts and speeds, target points, rewards (2), disk radii and the capture parameters of
(5) per target and ordered (lead, helper) pair. `unsupported_features` names what the search does
not model; it reads the scenario only (nothing is compiled), so a refusal is immediate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from crh_opt.model import Scenario

# Relative weight of the "helper farther than d_far" events the search leaves out (docs/bounds.md,
# *The exact search*, 3): d_far is the smallest distance with p(d_far) <= FAR_P_REL * p_max.
FAR_P_REL = 2e-5
# The future table's time resolution (mission time units; `bounds.exact.tables`). Finer slots
# tighten it at memory 2^N N T / SLOT values.
SLOT = 0.05


@dataclass(frozen=True, eq=False)
class Mission:
    """Arrays of one static mission (indices follow the scenario's order).

    Attributes
    ----------
    x0 : numpy.ndarray
        Vehicle start points, shape (M, 2).
    speed : numpy.ndarray
        Vehicle speeds, shape (M,).
    y : numpy.ndarray
        Target points, shape (N, 2).
    r_max, deadline, alpha, beta, size : numpy.ndarray
        Target parameters, shape (N,).
    d_star, p_max, p_min, decay : numpy.ndarray
        Capture parameters, shape (N, M, M), indexed [target, lead, helper].
    mission_time : float
        T; a visit at exactly T counts.
    name : str
        Scenario name.
    d_far : float
        Helper distance beyond which an event is left out (`far_distance`), derived.
    """

    x0: np.ndarray
    speed: np.ndarray
    y: np.ndarray
    r_max: np.ndarray
    deadline: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    size: np.ndarray
    d_star: np.ndarray
    p_max: np.ndarray
    p_min: np.ndarray
    decay: np.ndarray
    mission_time: float
    name: str = "mission"
    d_far: float = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "d_far", far_distance(self))

    @property
    def num_vehicles(self) -> int:
        """M."""
        return int(self.x0.shape[0])

    @property
    def num_targets(self) -> int:
        """N."""
        return int(self.y.shape[0])

    def reward_at(self, j: int, t: float) -> float:
        """R_j(t) of equation (2).

        Parameters
        ----------
        j : int
            Target index.
        t : float
            Time.

        Returns
        -------
        float
            The reward.
        """
        from bounds.exact.kernels.scalars import reward

        return float(reward(t, self.r_max[j], self.deadline[j], self.alpha[j], self.beta[j]))

    def prob(self, j: int, lead: int, helper: int, d: float) -> float:
        """p(d) for target ``j`` led by ``lead`` with ``helper``.

        Parameters
        ----------
        j, lead, helper : int
            Target and vehicle indices.
        d : float
            Helper distance.

        Returns
        -------
        float
            The probability.
        """
        from bounds.exact.kernels.scalars import probability

        return float(probability(d, self.d_star[j, lead, helper], self.p_max[j, lead, helper],
                                 self.p_min[j, lead, helper], self.decay[j, lead, helper]))

    def earliest_visit(self) -> np.ndarray:
        """Earliest time any vehicle can be within s_j of y_j: min_i (|x_i - y_j| - s_j)^+ / V_i.

        Returns
        -------
        numpy.ndarray
            Shape (N,).
        """
        dist = np.hypot(*(self.x0[:, None, :] - self.y[None, :, :]).transpose(2, 0, 1))
        return np.min(np.maximum(dist - self.size[None, :], 0.0) / self.speed[:, None], axis=0)

    def far_slack(self) -> float:
        """Upper bound on what events with the helper beyond ``d_far`` can be worth in total.

        Returns
        -------
        float
            ``sum_j R_j(earliest visit) * max_pairs p(d_far)``.
        """
        m = self.num_vehicles
        t0 = self.earliest_visit()
        total = 0.0
        for j in range(self.num_targets):
            pj = 0.0
            for a in range(m):
                for h in range(m):
                    if a != h:
                        pj = max(pj, self.prob(j, a, h, self.d_far))
            total += self.reward_at(j, float(t0[j])) * pj
        return total

    def helper_radius(self) -> np.ndarray:
        """D*_j: the largest d* over the target's (lead, helper) pairs.

        Returns
        -------
        numpy.ndarray
            Shape (N,).
        """
        off = ~np.eye(self.num_vehicles, dtype=bool)
        return np.array([self.d_star[j][off].max() for j in range(self.num_targets)])

    def prob_bound(self, j: int, d: float) -> float:
        """The max over pairs of p_{j,a,h}(d): bounds p of any helper at distance >= d.

        Parameters
        ----------
        j : int
            Target.
        d : float
            Distance.

        Returns
        -------
        float
            The bound.
        """
        m = self.num_vehicles
        return max(self.prob(j, a, h, d) for a in range(m) for h in range(m) if a != h)


def far_distance(mission: Mission) -> float:
    """The helper distance beyond which the search counts an event as worthless (plus slack).

    The smallest d >= max d* with p(d) <= FAR_P_REL * p_max for every (target, pair); with
    ``p_min > FAR_P_REL * p_max`` no such d exists and ``inf`` is returned (unsupported).

    Parameters
    ----------
    mission : Mission
        The mission.

    Returns
    -------
    float
        d_far.
    """
    m = mission.num_vehicles
    off = ~np.eye(m, dtype=bool)[None, :, :].repeat(mission.num_targets, axis=0)
    pmax, pmin = mission.p_max[off], mission.p_min[off]
    dstar, decay = mission.d_star[off], mission.decay[off]
    if pmax.size == 0:
        return 0.0
    if np.any(pmin > FAR_P_REL * pmax):
        return math.inf
    with np.errstate(divide="ignore"):
        need = dstar + np.log((pmax - pmin) / np.maximum(FAR_P_REL * pmax - pmin, 1e-300)) / decay
    return float(np.max(np.maximum(need, dstar)))


def table_bytes(num_vehicles: int, num_targets: int, mission_time: float) -> float:
    """Upper estimate of W's size in bytes (0 for M >= 4, which builds no W).

    Parameters
    ----------
    num_vehicles, num_targets : int
        M and N.
    mission_time : float
        T (W has at most T / SLOT + 1 slots).

    Returns
    -------
    float
        Bytes.
    """
    if num_vehicles > 3:
        return 0.0
    return 8.0 * (2.0 ** num_targets) * num_targets * (mission_time / SLOT + 2)


def mission_of(scenario: Scenario) -> Mission:
    """The arrays of a supported scenario (call `unsupported_features` first).

    Parameters
    ----------
    scenario : Scenario
        The mission.

    Returns
    -------
    Mission
        Its arrays.
    """
    sc = scenario
    table = sc.capture_table
    arr = sc.target_array
    return Mission(
        x0=np.array(sc.vehicle_positions, dtype=float), speed=np.array(sc.speeds, dtype=float),
        y=np.array(sc.target_positions_at(0.0), dtype=float),
        r_max=np.array(arr("reward"), dtype=float), deadline=np.array(arr("deadline"), dtype=float),
        alpha=np.array(arr("alpha"), dtype=float), beta=np.array(arr("beta"), dtype=float),
        size=np.array(arr("size"), dtype=float), d_star=np.array(table.d_star, dtype=float),
        p_max=np.array(table.p_max, dtype=float), p_min=np.array(table.p_min, dtype=float),
        decay=np.array(table.decay, dtype=float), mission_time=float(sc.mission_time),
        name=str(sc.name))


def _named(ids: tuple[str, ...] | list[str], mask: np.ndarray) -> str:
    return ", ".join(str(ids[k]) for k in np.flatnonzero(mask))


def unsupported_features(scenario: Scenario) -> list[str]:
    """What of ``scenario`` the exact search cannot model, each naming its targets or vehicles.

    Parameters
    ----------
    scenario : Scenario
        The mission.

    Returns
    -------
    list of str
        Empty when the search can solve it.
    """
    sc = scenario
    tids, vids = list(sc.target_ids), list(sc.vehicle_ids)
    out = []
    if sc.moving:
        out.append(f"moving targets {', '.join(t.id for t in sc.targets if t.motion is not None)}")
    appear = np.asarray(sc.target_array("appears_at"), dtype=float)
    if np.any(appear > 0.0):
        out.append(f"emerging targets {_named(tids, appear > 0.0)}")
    vanish = np.isfinite(np.asarray(sc.vanish_times, dtype=float))
    if np.any(vanish):
        out.append(f"vanishing targets {_named(tids, vanish)}")
    teams = np.asarray(sc.team_sizes)
    if np.any(teams != 2):
        out.append(f"targets needing teams of b != 2 {_named(tids, teams != 2)}")
    fails = np.isfinite(np.asarray(sc.fail_times, dtype=float))
    if np.any(fails):
        out.append(f"vehicle failures {_named(vids, fails)}")
    joins = np.asarray(sc.join_times, dtype=float) > 0.0
    if np.any(joins):
        out.append(f"vehicles joining later {_named(vids, joins)}")
    if len(vids) < 2:
        out.append("fewer than two vehicles")
    table = sc.capture_table
    pmin, pmax = np.asarray(table.p_min), np.asarray(table.p_max)
    if len(vids) >= 2 and np.any(pmin > FAR_P_REL * pmax):
        out.append(f"p_min > {FAR_P_REL:g} p_max (a far helper keeps a value the search "
                   f"would have to bound)")
    return out
