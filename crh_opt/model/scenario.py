"""The immutable mission: `Scenario` and the records it holds (vehicles, targets, motion, capture).

`crh_opt.model.parse` reads and validates scenario files (format ``crh-scenario/1``) into a
frozen `Scenario` whose arrays are read-only; this module holds the records and what the
rest of the toolkit asks of them (arrays, the resolved capture table, target motion).

Capture-parameter precedence (field by field, most specific first):

1. ``capture.pairs`` entry for the unordered vehicle pair,
2. the target's own ``capture`` object,
3. the global ``capture`` object,
4. the paper's values (``d_star=2, p_max=1, p_min=0, decay=2``).

So a pair's capability (Section II-A's heterogeneity) beats a target's override, which beats the
mission default; a field absent at one level falls through to the next.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

FORMAT = "crh-scenario/1"
CAPTURE_FIELDS = ("d_star", "p_max", "p_min", "decay")
PAPER_CAPTURE = {"d_star": 2.0, "p_max": 1.0, "p_min": 0.0, "decay": 2.0}
# r of (13): below this planning horizon the vehicles commit for the whole horizon.
DEFAULT_COMMIT_RANGE = 0.3
# The formulation of a mission that names none: the toolkit's best (`paper` is the seed's).
DEFAULT_FORMULATION = "recommended"


@dataclass(frozen=True)
class Vehicle:
    """A vehicle: constant speed ``speed`` along its heading, dynamics (1).

    ``heading`` (radians, default 0) is the initial heading: what the vehicle flies while no
    target is present, and the reference of a direction-change cost. The vehicle is in the
    mission on [``appears_at``, ``fails_at``): it joins at ``position`` at ``appears_at``.
    """

    id: str
    position: tuple[float, float]
    speed: float
    fails_at: float | None = None
    heading: float = 0.0
    appears_at: float = 0.0


@dataclass(frozen=True)
class CaptureOverride:
    """Capture parameters set at one level of the precedence; ``None`` falls through."""

    d_star: float | None = None
    p_max: float | None = None
    p_min: float | None = None
    decay: float | None = None

    def get(self, name: str) -> float | None:
        """Return one field's value, or None when this level does not set it.

        Parameters
        ----------
        name : str
            One of `CAPTURE_FIELDS`.

        Returns
        -------
        float or None
            The value set at this level.
        """
        value: float | None = getattr(self, name)
        return value


@dataclass(frozen=True)
class PairCapture:
    """A capture override for the unordered pair of vehicles ``vehicles``."""

    vehicles: tuple[str, str]
    params: CaptureOverride


@dataclass(frozen=True)
class Motion:
    """A target's motion: piecewise-linear segments from its appearance on.

    ``velocity`` is a constant velocity from ``position`` at ``appears_at``; ``path`` lists
    (time, point) waypoints after ``appears_at``, times increasing: the target moves in straight
    lines from ``position`` at ``appears_at`` through each waypoint at its time, and stays at the
    last one. Exactly one of the two is set.
    """

    velocity: tuple[float, float] | None = None
    path: tuple[tuple[float, tuple[float, float]], ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """The ``motion`` object of the file schema.

        Returns
        -------
        dict
            ``{"velocity": [vx, vy]}`` or ``{"path": [{"time": t, "position": [x, y]}, ...]}``.
        """
        if self.velocity is not None:
            return {"velocity": list(self.velocity)}
        return {"path": [{"time": t, "position": list(q)} for t, q in self.path]}


@dataclass(frozen=True)
class Target:
    """A target: reward (2) with ``reward``=R_max, ``deadline``=D, ``alpha``, ``beta``.

    It is present on [``appears_at``, ``disappears_at``) unless visited first; ``team_size``
    (b, default the scenario's) vehicles are needed for a capture; ``motion`` (default none)
    moves it.
    """

    id: str
    position: tuple[float, float]
    reward: float
    deadline: float
    alpha: float
    beta: float
    size: float
    appears_at: float = 0.0
    capture: CaptureOverride = field(default_factory=CaptureOverride)
    disappears_at: float | None = None
    team_size: int | None = None
    motion: Motion | None = None


@dataclass(frozen=True)
class ControllerConfig:
    """Controller settings carried by the scenario (``controller`` object).

    ``target_motion`` is what the controller knows of moving targets: ``"observed"`` (it plans
    on each target's current position, and replans when a target changes course) or
    ``"known"`` (it plans on the position predicted at the estimated interception).
    """

    commit_range: float = DEFAULT_COMMIT_RANGE
    formulation: str = DEFAULT_FORMULATION
    target_motion: str = "observed"


@dataclass(frozen=True)
class CaptureTable:
    """Capture parameters resolved for every (target, vehicle, vehicle) triple.

    Each array has shape (N, M, M) over all of the scenario's targets and vehicles; entry
    ``[j, a, b]`` applies when vehicles ``a`` and ``b`` capture target ``j`` (symmetric in a, b).
    ``single_p_min[j]`` is the probability used when fewer than two vehicles are alive.
    """

    d_star: np.ndarray
    p_max: np.ndarray
    p_min: np.ndarray
    decay: np.ndarray
    single_p_min: np.ndarray


@dataclass(frozen=True)
class Scenario:
    """A validated, immutable mission description. Build it with `load_scenario` or `parse`."""

    name: str
    mission_time: float
    vehicles: tuple[Vehicle, ...]
    targets: tuple[Target, ...]
    capture: CaptureOverride
    pairs: tuple[PairCapture, ...] = ()
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    description: str = ""
    source: str = ""
    team_size: int = 2

    # -- arrays for batch evaluation (read-only, computed once) --------------------------------
    @cached_property
    def vehicle_ids(self) -> tuple[str, ...]:
        """Vehicle ids in file order."""
        return tuple(v.id for v in self.vehicles)

    @cached_property
    def target_ids(self) -> tuple[str, ...]:
        """Target ids in file order."""
        return tuple(t.id for t in self.targets)

    @cached_property
    def vehicle_positions(self) -> np.ndarray:
        """Initial vehicle positions, shape (M, 2)."""
        return _frozen(np.array([v.position for v in self.vehicles], dtype=float).reshape(-1, 2))

    @cached_property
    def speeds(self) -> np.ndarray:
        """Vehicle speeds, shape (M,)."""
        return _frozen(np.array([v.speed for v in self.vehicles], dtype=float))

    @cached_property
    def fail_times(self) -> np.ndarray:
        """Failure time of each vehicle (``inf`` if it never fails), shape (M,)."""
        return _frozen(
            np.array(
                [math.inf if v.fails_at is None else v.fails_at for v in self.vehicles], dtype=float
            )
        )

    @cached_property
    def join_times(self) -> np.ndarray:
        """When each vehicle joins the mission (0 for those present from the start), (M,)."""
        return _frozen(np.array([v.appears_at for v in self.vehicles], dtype=float))

    @cached_property
    def target_positions(self) -> np.ndarray:
        """Target positions as given (where each appears), shape (N, 2)."""
        return _frozen(np.array([t.position for t in self.targets], dtype=float).reshape(-1, 2))

    @cached_property
    def vanish_times(self) -> np.ndarray:
        """When each target disappears unvisited (``inf`` if never), shape (N,)."""
        return _frozen(np.array([math.inf if t.disappears_at is None else t.disappears_at
                                 for t in self.targets], dtype=float))

    @cached_property
    def team_sizes(self) -> np.ndarray:
        """Vehicles each capture needs, b_j >= 2 (the target's, else the scenario's), (N,)."""
        return _frozen(np.array([self.team_size if t.team_size is None else t.team_size
                                 for t in self.targets], dtype=np.int64))

    @cached_property
    def moving(self) -> bool:
        """Whether any target moves."""
        return any(t.motion is not None for t in self.targets)

    @cached_property
    def _segments(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        # Per target, the start times, start points and velocities of its linear segments
        # (a static target has one segment of velocity 0); ragged, padded with +inf starts.
        starts: list[list[float]] = []
        points: list[list[tuple[float, float]]] = []
        vels: list[list[tuple[float, float]]] = []
        for t in self.targets:
            t0, q0 = t.appears_at, t.position
            if t.motion is None:
                starts.append([-math.inf])
                points.append([q0])
                vels.append([(0.0, 0.0)])
            elif t.motion.velocity is not None:
                starts.append([-math.inf])
                v = t.motion.velocity
                # Anchored at the appearance: position(t) = q0 + v (t - t0), also before it.
                points.append([(q0[0] - v[0] * t0, q0[1] - v[1] * t0)])
                vels.append([v])
            else:
                st, pt, ve = [-math.inf], [q0], [(0.0, 0.0)]
                prev_t, prev_q = t0, q0
                for tw, qw in t.motion.path:
                    dt = tw - prev_t
                    v = ((qw[0] - prev_q[0]) / dt, (qw[1] - prev_q[1]) / dt)
                    st.append(prev_t)
                    pt.append(prev_q)
                    ve.append(v)
                    prev_t, prev_q = tw, qw
                st.append(prev_t)
                pt.append(prev_q)
                ve.append((0.0, 0.0))
                starts.append(st)
                points.append(pt)
                vels.append(ve)
        width = max((len(x) for x in starts), default=1)
        n = len(self.targets)
        s_arr = np.full((n, width), math.inf)
        p_arr = np.zeros((n, width, 2))
        v_arr = np.zeros((n, width, 2))
        for j in range(n):
            k = len(starts[j])
            s_arr[j, :k] = starts[j]
            p_arr[j, :k] = points[j]
            v_arr[j, :k] = vels[j]
        anchor = s_arr.copy()
        anchor[:, 0] = np.where(np.isfinite(anchor[:, 0]), anchor[:, 0], 0.0)
        # A static target's or a constant-velocity target's one segment is anchored at time 0.
        return (_frozen(s_arr), _frozen(p_arr), _frozen(v_arr), _frozen(anchor))

    def _segment_index(self, t: float | np.ndarray) -> np.ndarray:
        starts = self._segments[0]
        return np.maximum((starts <= np.reshape(t, (-1, 1))).sum(axis=1) - 1, 0)

    def target_positions_at(self, t: float | np.ndarray) -> np.ndarray:
        """Every target's position at time ``t``, shape (N, 2) (moving targets: `Motion`).

        Parameters
        ----------
        t : float or numpy.ndarray
            Mission time, or one time per target, shape (N,).

        Returns
        -------
        numpy.ndarray
            Positions (target j at ``t`` or ``t[j]``); `target_positions` for static targets.
        """
        if not self.moving:
            return self.target_positions
        _starts, points, vels, anchor = self._segments
        k = self._segment_index(t)
        j = np.arange(len(self.targets))
        return points[j, k] + vels[j, k] * (np.asarray(t, dtype=float) - anchor[j, k])[:, None]

    def target_velocities_at(self, t: float) -> np.ndarray:
        """Every target's velocity on its segment at ``t`` (the segment starting at t), (N, 2).

        Parameters
        ----------
        t : float
            Mission time.

        Returns
        -------
        numpy.ndarray
            Velocities (zeros for static targets).
        """
        if not self.moving:
            return np.zeros((len(self.targets), 2))
        k = self._segment_index(t)
        return self._segments[2][np.arange(len(self.targets)), k].copy()

    def next_motion_change(self, t: float) -> np.ndarray:
        """Each target's next change of motion segment strictly after ``t`` (``inf``: none), (N,).

        Parameters
        ----------
        t : float
            Mission time.

        Returns
        -------
        numpy.ndarray
            Times.
        """
        if not self.moving:
            return np.full(len(self.targets), math.inf)
        starts = self._segments[0]
        later = np.where(starts > t, starts, math.inf)
        return later.min(axis=1)

    def target_array(self, name: str) -> np.ndarray:
        """One numeric target field as a read-only (N,) array.

        Parameters
        ----------
        name : str
            A numeric `Target` field: ``reward``, ``deadline``, ``alpha``, ``beta``, ``size``
            or ``appears_at``.

        Returns
        -------
        numpy.ndarray
            The field for every target, in file order.
        """
        return _frozen(np.array([getattr(t, name) for t in self.targets], dtype=float))

    @cached_property
    def capture_table(self) -> CaptureTable:
        """Capture parameters for every (target, vehicle pair), by the documented precedence."""
        n, m = len(self.targets), len(self.vehicles)
        index = {vid: i for i, vid in enumerate(self.vehicle_ids)}
        arrays = {}
        for name in CAPTURE_FIELDS:
            base = np.empty((n, m, m))
            for j, target in enumerate(self.targets):
                base[j] = resolve_capture(name, target.capture, self.capture)
            for pair in self.pairs:
                value = pair.params.get(name)
                if value is not None:
                    a, b = index[pair.vehicles[0]], index[pair.vehicles[1]]
                    base[:, a, b] = base[:, b, a] = value
            arrays[name] = _frozen(base)
        single = np.array([resolve_capture("p_min", t.capture, self.capture) for t in self.targets])
        return CaptureTable(single_p_min=_frozen(single), **arrays)

    def to_dict(self) -> dict[str, Any]:
        """Return the scenario as a plain dict in the file schema (round-trips through `parse`)."""
        out: dict[str, Any] = {"format": FORMAT, "name": self.name}
        if self.description:
            out["description"] = self.description
        out["mission_time"] = self.mission_time
        out["vehicles"] = []
        for v in self.vehicles:
            vd: dict[str, Any] = {
                "id": v.id,
                "position": list(v.position),
                "speed": v.speed,
                "heading": v.heading,
            }
            if v.fails_at is not None:
                vd["fails_at"] = v.fails_at
            if v.appears_at:
                vd["appears_at"] = v.appears_at
            out["vehicles"].append(vd)
        out["targets"] = []
        for t in self.targets:
            td: dict[str, Any] = {
                "id": t.id,
                "position": list(t.position),
                "reward": t.reward,
                "deadline": t.deadline,
                "alpha": t.alpha,
                "beta": t.beta,
                "size": t.size,
                "appears_at": t.appears_at,
            }
            if t.disappears_at is not None:
                td["disappears_at"] = t.disappears_at
            if t.team_size is not None:
                td["team_size"] = t.team_size
            if t.motion is not None:
                td["motion"] = t.motion.to_dict()
            cap = _override_dict(t.capture)
            if cap:
                td["capture"] = cap
            out["targets"].append(td)
        capture = _override_dict(self.capture)
        if self.pairs:
            capture["pairs"] = [
                {"vehicles": list(p.vehicles), **_override_dict(p.params)} for p in self.pairs
            ]
        out["capture"] = capture
        out["controller"] = {
            "commit_range": self.controller.commit_range,
            "formulation": self.controller.formulation,
        }
        if self.controller.target_motion != "observed":
            out["controller"]["target_motion"] = self.controller.target_motion
        if self.team_size != 2:
            out["team_size"] = self.team_size
        return out


def _frozen(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


def resolve_capture(name: str, *levels: CaptureOverride) -> float:
    """A capture parameter from the most specific level that sets it, else the paper's value.

    Parameters
    ----------
    name : str
        One of `CAPTURE_FIELDS`.
    *levels : CaptureOverride
        The levels, most specific first (a target's override, then the scenario's).

    Returns
    -------
    float
        The resolved value.
    """
    for level in levels:
        value = level.get(name)
        if value is not None:
            return value
    return PAPER_CAPTURE[name]


def _override_dict(override: CaptureOverride) -> dict[str, Any]:
    return {k: override.get(k) for k in CAPTURE_FIELDS if override.get(k) is not None}
