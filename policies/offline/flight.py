"""Flying a plan: timed trajectories at full speed, detoured around disks, re-timed.

From a plan and its evaluation (every capture's time, every lead's entry point, every helper's
waiting point q; `policies.offline.kernels.timing`) `flight` builds, per vehicle, a
piecewise-linear trajectory at full speed:

- each leg goes from where the vehicle was at its previous capture to its next point (a lead:
  the hold point ``gap`` outside the disk on its line of approach; a helper: q), detoured
  around the disks of the targets still present when the leg starts (`policies.offline.geometry`);
- a vehicle early at its point waits by shuttling back and forth along the last piece of the
  path it came in on (clear of disks, since it just flew it) and is back at the point exactly
  when the capture is due: the lead then flies the last ``gap`` straight in and enters at the
  capture time, the helpers are within d* - margin;
- after its last appointment (or with none) a vehicle shuttles where it is until T.

The detours lengthen legs slightly, so the plan is *re-timed* over the same precedence order
with the flown path lengths (`Flight.value`; the obstacles depend on the times, so paths and
times are iterated to a fixed point). That is the value the simulator should report.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from crh_opt.model import reward
from policies.offline.geometry import clear_path, path_length
from policies.offline.kernels.timing import APPEAR_EPS
from policies.offline.plan import Plan, Schedule
from policies.offline.problem import OfflineProblem

#: Clearance of the circles legs keep away from (beyond s_k).
OBSTACLE_GAP = 0.01
#: Longest shuttle amplitude while waiting.
SHUTTLE = 0.5
#: Rounds of (detours given times, times given detours) at most.
RETIME_ROUNDS = 4


@dataclass
class Trajectory:
    """Timed waypoints of one vehicle: at ``times[k]`` it is at ``points[k]``.

    Attributes
    ----------
    times : list of float
        Non-decreasing times.
    points : list of numpy.ndarray
        Positions (2,).
    entries : dict of int to int
        Waypoint index -> the target the vehicle enters there (a lead's capture points).
    """

    times: list[float] = field(default_factory=list)
    points: list[np.ndarray] = field(default_factory=list)
    entries: dict[int, int] = field(default_factory=dict)

    def add(self, t: float, p: np.ndarray) -> None:
        """Append waypoint ``p`` at time ``t``.

        Parameters
        ----------
        t : float
            Time.
        p : numpy.ndarray
            Position (2,).
        """
        self.times.append(float(t))
        self.points.append(np.asarray(p, dtype=float))


@dataclass
class Flight:
    """The re-timed plan and every vehicle's trajectory.

    Attributes
    ----------
    value : float
        Expected reward of the re-timed plan (what the simulator should report).
    tau : numpy.ndarray
        (N,) re-timed capture times (inf: not planned).
    val : numpy.ndarray
        (N,) re-timed capture values.
    trajectories : list of Trajectory
        One per vehicle.
    detour : float
        Total extra path length of the detours.
    """

    value: float
    tau: np.ndarray
    val: np.ndarray
    trajectories: list[Trajectory]
    detour: float


@dataclass(frozen=True)
class Appointment:
    """One vehicle's part in one capture, as flown.

    Attributes
    ----------
    target : int
        The target.
    lead : bool
        Whether the vehicle leads (enters the disk).
    point : numpy.ndarray
        Where it flies to: a lead's hold point, a helper's waiting point.
    entry : numpy.ndarray
        Where it is after the capture: a lead's entry point, a helper's waiting point.
    """

    target: int
    lead: bool
    point: np.ndarray
    entry: np.ndarray


def _unit(v: np.ndarray, fallback: np.ndarray | None = None) -> np.ndarray:
    n = float(np.hypot(*v))
    if n < 1e-12:
        return np.array([1.0, 0.0]) if fallback is None else _unit(fallback)
    return v / n


def _inflated(problem: OfflineProblem, ks: np.ndarray) -> np.ndarray:
    return problem.size[ks] + OBSTACLE_GAP + 1e-6


def _clear_direction(problem: OfflineProblem, j: int, u: np.ndarray, ks: np.ndarray
                     ) -> np.ndarray:
    """The direction nearest ``u`` whose entry and hold points on j's disk are clear of ks."""
    if ks.size == 0:
        return u
    y, s = problem.y[j], problem.size[j]
    centers, rad = problem.y[ks], _inflated(problem, ks)
    base = math.atan2(u[1], u[0])
    for step in range(181):
        for sign in ((1.0,) if step == 0 else (1.0, -1.0)):
            a = base + sign * math.radians(step)
            w = np.array([math.cos(a), math.sin(a)])
            e, h = y + s * w, y + (s + problem.gap) * w
            if ((np.hypot(*(centers - e).T) >= rad).all()
                    and (np.hypot(*(centers - h).T) >= rad).all()):
                return w
    return u


def _push_clear(p: np.ndarray, ks: np.ndarray, problem: OfflineProblem) -> np.ndarray:
    """Move a waiting point out of the inflated disks of targets ``ks``."""
    q = np.array(p, dtype=float)
    if ks.size == 0:
        return q
    centers, rad = problem.y[ks], _inflated(problem, ks)
    for _ in range(3):
        bad = np.flatnonzero(np.hypot(*(centers - q).T) < rad)
        if bad.size == 0:
            break
        k = int(bad[0])
        q = centers[k] + rad[k] * _unit(q - centers[k])
    return q


def appointments(problem: OfflineProblem, plan: Plan, sched: Schedule) -> list[list[Appointment]]:
    """Every vehicle's appointments as flown.

    A lead's entry point is moved round its disk, if need be, so that it is not inside the
    disk of another target still present (two disks that overlap: entering one at the planned
    point would capture both at once); a helper's waiting point is moved out of the disks of
    the targets present when it flies there and kept within d* - margin.

    Parameters
    ----------
    problem : OfflineProblem
        The mission.
    plan : Plan
        The plan.
    sched : Schedule
        Its evaluation.

    Returns
    -------
    list of list of Appointment
        Per vehicle, in sequence order.
    """
    out = []
    tau = sched.tau
    for i in range(plan.seq.shape[0]):
        rows = []
        prev, t_prev = problem.vpos[i], float(problem.vstart[i])
        for p in range(plan.slen[i]):
            j = int(plan.seq[i, p])
            post = np.array([sched.postx[i, p], sched.posty[i, p]])
            y = problem.y[j]
            if int(plan.mem[j, 0]) == i:
                present = tau > tau[j] - 1e-9
                present[j] = False
                u = _clear_direction(problem, j, _unit(post - y, prev - y),
                                     np.flatnonzero(present))
                entry = y + problem.size[j] * u
                rows.append(Appointment(j, True, y + (problem.size[j] + problem.gap) * u, entry))
                prev = entry
            else:
                present = tau > t_prev + 1e-9
                present[j] = False
                q = _push_clear(post, np.flatnonzero(present), problem)
                r = float(problem.dstar[j, plan.mem[j, 0], i]) - problem.margin
                if float(np.hypot(*(q - y))) > r:
                    q = y + r * _unit(q - y)
                rows.append(Appointment(j, False, q, q))
                prev = q
            t_prev = float(tau[j])
        out.append(rows)
    return out


def retime(problem: OfflineProblem, plan: Plan, legs: dict[tuple[int, int], float]
           ) -> tuple[float, np.ndarray, np.ndarray]:
    """Capture times and values over the plan's precedence order with leg lengths ``legs``.

    Parameters
    ----------
    problem : OfflineProblem
        The mission.
    plan : Plan
        The plan (deadlock-free).
    legs : dict of (int, int) to float
        Flown length of (vehicle, appointment)'s leg (a lead's: to its hold point).

    Returns
    -------
    tuple of (float, numpy.ndarray, numpy.ndarray)
        Total value, capture times (N,) (inf: not planned) and values (N,).
    """
    m, n = plan.seq.shape[0], plan.mem.shape[0]
    ptr = [0] * m
    curt = problem.vstart.astype(float).copy()
    tau, val = np.full(n, np.inf), np.zeros(n)
    count = np.zeros(n, dtype=np.int64)
    stack: list[int] = []

    def ready(i: int) -> None:
        if ptr[i] < plan.slen[i]:
            j2 = int(plan.seq[i, ptr[i]])
            count[j2] += 1
            if count[j2] == plan.nmem[j2]:
                stack.append(j2)

    for i in range(m):
        ready(i)
    total = 0.0
    while stack:
        j = stack.pop()
        members = [int(x) for x in plan.mem[j, : plan.nmem[j]]]
        t = problem.appear[j] + APPEAR_EPS
        for k, i in enumerate(members):
            length = legs[(i, ptr[i])] + (problem.gap if k == 0 else 0.0)  # hold -> entry
            t = max(t, curt[i] + length / problem.vspeed[i])
        tau[j] = t
        ok = (len(members) >= problem.need[j] and t <= problem.mission_time
              and t < problem.vanish[j] and all(t < problem.vfail[i] for i in members))
        p = min((problem.pmax[j, members[0], h] for h in members[1:]), default=1.0)
        if ok:
            val[j] = float(reward(t, problem.rmax[j], problem.deadline[j], problem.alpha[j],
                                  problem.beta[j])) * p
            total += val[j]
        for i in members:
            curt[i] = t
            ptr[i] += 1
            ready(i)
    return total, tau, val


def _legs(problem: OfflineProblem, apps: list[list[Appointment]], tau: np.ndarray
          ) -> tuple[dict[tuple[int, int], list[np.ndarray]], dict[tuple[int, int], float]]:
    """Every leg's detoured path and its length, the obstacles present by ``tau``."""
    radii = problem.size + OBSTACLE_GAP
    paths, legs = {}, {}
    for i, rows in enumerate(apps):
        prev, t_prev = problem.vpos[i], problem.vstart[i]
        for p, a in enumerate(rows):
            present = tau > t_prev + 1e-9  # captured at the leg's start: gone
            present[a.target] = present[a.target] and not a.lead
            ks = np.flatnonzero(present)
            pts = clear_path(prev, a.point, problem.y[ks], radii[ks])
            paths[(i, p)] = pts
            legs[(i, p)] = path_length(prev, pts)
            prev, t_prev = a.entry, tau[a.target]
    return paths, legs


def _trajectory(problem: OfflineProblem, i: int, rows: list[Appointment],
                paths: dict[tuple[int, int], list[np.ndarray]], tau: np.ndarray
                ) -> tuple[Trajectory, float]:
    """Vehicle i's timed trajectory flying ``paths`` for captures at ``tau``; its detour."""
    traj = Trajectory()
    prev = np.array(problem.vpos[i], dtype=float)
    t = float(problem.vstart[i])
    traj.add(t, prev)
    v = float(problem.vspeed[i])
    last_dir, last_room = None, SHUTTLE
    detour = 0.0
    for p, a in enumerate(rows):
        pts = paths[(i, p)]
        detour += path_length(prev, pts) - float(np.hypot(*(a.point - prev)))
        seg_start = prev
        for w in pts:
            step = float(np.hypot(*(w - traj.points[-1])))
            t += step / v
            if step > 1e-12:
                seg_start = traj.points[-1]
            traj.add(t, w)
        due = tau[a.target] - (problem.gap / v if a.lead else 0.0)
        back = _unit(seg_start - a.point, a.point - problem.y[a.target])
        room = float(np.hypot(*(seg_start - a.point)))
        t = _shuttle(traj, t, due, a.point, back, room, v)
        if a.lead:
            t = float(tau[a.target])
            traj.add(t, a.entry)
            traj.entries[len(traj.points) - 1] = a.target
        last_dir, last_room = back, room + (problem.gap if a.lead else 0.0)
        prev = a.entry
    if last_dir is None:
        last_dir, last_room = _idle_direction(prev, problem), SHUTTLE
    _shuttle(traj, t, problem.mission_time + 1.0, prev, last_dir, last_room, v)
    return traj, detour


def flight(problem: OfflineProblem, plan: Plan, sched: Schedule) -> Flight:
    """Trajectories that fly ``plan`` and its re-timed value (module docstring).

    Parameters
    ----------
    problem : OfflineProblem
        The mission.
    plan : Plan
        The plan.
    sched : Schedule
        Its evaluation (waiting points and capture times).

    Returns
    -------
    Flight
        Re-timed value and trajectories.
    """
    apps = appointments(problem, plan, sched)
    tau = sched.tau.copy()
    value, val = sched.value, sched.val.copy()
    paths: dict[tuple[int, int], list[np.ndarray]] = {}
    for _ in range(RETIME_ROUNDS):
        paths, legs = _legs(problem, apps, tau)
        value, new_tau, val = retime(problem, plan, legs)
        stable = np.allclose(np.nan_to_num(new_tau, posinf=1e18),
                             np.nan_to_num(tau, posinf=1e18), rtol=0, atol=1e-12)
        tau = new_tau
        if stable:
            break
    trajectories, detour = [], 0.0
    for i, rows in enumerate(apps):
        traj, extra = _trajectory(problem, i, rows, paths, tau)
        trajectories.append(traj)
        detour += extra
    return Flight(value=value, tau=tau, val=val, trajectories=trajectories, detour=detour)


def _idle_direction(p: np.ndarray, problem: OfflineProblem) -> np.ndarray:
    """A direction from p whose first SHUTTLE units are clear of every target disk."""
    ab_len = SHUTTLE * SHUTTLE
    for k in range(16):
        u = np.array([math.cos(k * math.pi / 8), math.sin(k * math.pi / 8)])
        ab = u * SHUTTLE
        s = np.clip((problem.y - p) @ ab / ab_len, 0.0, 1.0)
        d = np.hypot(*(p + s[:, None] * ab - problem.y).T)
        if (d >= problem.size + OBSTACLE_GAP).all():
            return u
    return np.array([1.0, 0.0])


def _shuttle(traj: Trajectory, t: float, due: float, point: np.ndarray, back: np.ndarray,
             room: float, v: float) -> float:
    """Wait at ``point`` until ``due`` by going back and forth along ``back``; ``due``."""
    wait = due - t
    if wait <= 1e-12:
        return t
    room = max(min(room, SHUTTLE), 1e-3)
    half = wait * v / 2.0
    k = max(1, math.ceil(half / room))
    amp = half / k
    for _ in range(k):
        t += amp / v
        traj.add(t, point + amp * back)
        t += amp / v
        traj.add(t, point)
    traj.times[-1] = due
    return due
