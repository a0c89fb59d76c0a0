"""Fly a plan of (R) in the toolkit's simulator: the incumbent as a real, feasible trajectory.

A plan gives, per event, the lead's and the helper's points and the event time. Turning it into
full-speed flights the simulator accepts (docs/bounds.md, *The exact search*, 6):

1. Lead points are put just inside their disk (radius ``s (1 - DOOR_IN)``) and approached from
   a point just outside in the same direction (the *door*), so the first entry happens there.
   Helper points inside a disk are pushed just outside it (p is unchanged: s (1 + 1e-4) < d*).
2. Each leg is routed around every disk of a target not yet captured (a shortest path over a
   visibility graph of points around the disks), so no unplanned visit happens.
3. Event times are recomputed from the routed lengths (each vehicle flies its legs at full
   speed and waits at the start of a leg when early), which keeps the plan feasible.
4. Waiting is flying back and forth along the first piece of the next leg (or of a safe
   direction), at full speed; after its last event a vehicle shuttles in place.

`FlightPolicy` replays the resulting piecewise-straight tracks; `simulate_plan` runs it in the
simulator and returns the simulated expected reward, the reported incumbent L.
"""

from __future__ import annotations

import heapq
import itertools
import math
from dataclasses import dataclass

import numpy as np

from bounds.exact.kernels.scalars import FREE
from bounds.exact.mission import Mission
from bounds.exact.socp import Plan
from crh_opt.model import MissionState, Scenario
from crh_opt.sim import Decision, MissionResult, run_mission

DOOR_IN = 1e-7   # lead points at radius s (1 - DOOR_IN)
DOOR_OUT = 1e-6  # the door just outside, radius s (1 + DOOR_OUT)
AVOID = 1e-5     # routed paths keep at least s (1 + AVOID) from other disks
RING = 1.0005    # visibility points around a disk: polygon tangent to radius s * RING
RING_POINTS = 96
Leg = tuple[float, list[np.ndarray], float]  # (depart time, path, arrive time)


@dataclass(frozen=True)
class Track:
    """One vehicle's timed, piecewise-straight flight at full speed.

    Attributes
    ----------
    times : numpy.ndarray
        Segment start times, shape (S + 1,) (the last entry ends the last segment).
    points : numpy.ndarray
        Positions at those times, shape (S + 1, 2).
    """

    times: np.ndarray
    points: np.ndarray


@dataclass(frozen=True)
class Flight:
    """Flights of all vehicles and the retimed events they realise.

    Attributes
    ----------
    tracks : list of Track
        One per vehicle.
    event_times : numpy.ndarray
        Planned capture instants (lead reaching its point), in time order.
    """

    tracks: list[Track]
    event_times: np.ndarray


def _seg_clear(a: np.ndarray, b: np.ndarray, centres: np.ndarray, radii: np.ndarray) -> bool:
    """True when segment a-b stays strictly outside every disk."""
    if len(centres) == 0:
        return True
    d = b - a
    ll = float(d @ d)
    rel = centres - a
    s = np.clip((rel @ d) / ll, 0.0, 1.0) if ll > 0 else np.zeros(len(centres))
    gap = rel - s[:, None] * d[None, :]
    return bool(np.all(np.hypot(gap[:, 0], gap[:, 1]) > radii))


def route(a: np.ndarray, b: np.ndarray, centres: np.ndarray, radii: np.ndarray
          ) -> list[np.ndarray]:
    """Shortest polyline from a to b avoiding the disks, over a visibility graph.

    Parameters
    ----------
    a, b : numpy.ndarray
        End points (outside every disk).
    centres, radii : numpy.ndarray
        Obstacles.

    Returns
    -------
    list of numpy.ndarray
        Points from a to b.
    """
    a, b = np.array(a, dtype=float), np.array(b, dtype=float)  # copies: callers reuse rows
    if _seg_clear(a, b, centres, radii):
        return [a, b]
    nodes = [a, b]
    for c, r in zip(centres, radii, strict=True):
        rr = r * RING / math.cos(math.pi / RING_POINTS)
        for k in range(RING_POINTS):
            th = 2 * math.pi * k / RING_POINTS
            p = c + rr * np.array([math.cos(th), math.sin(th)])
            if np.all(np.hypot(*(centres - p).T) > radii):
                nodes.append(p)
    n = len(nodes)
    dist = [math.inf] * n
    prev = [-1] * n
    dist[0] = 0.0
    heap = [(0.0, 0)]
    while heap:
        dk, k = heapq.heappop(heap)
        if dk > dist[k]:
            continue
        if k == 1:
            break
        for q in range(n):
            if q == k:
                continue
            w = float(np.hypot(*(nodes[q] - nodes[k])))
            if dk + w < dist[q] and _seg_clear(nodes[k], nodes[q], centres, radii):
                dist[q] = dk + w
                prev[q] = k
                heapq.heappush(heap, (dist[q], q))
    if prev[1] < 0:
        raise RuntimeError("no route around the disks")
    path = [1]
    while path[-1] != 0:
        path.append(prev[path[-1]])
    return [nodes[k] for k in reversed(path)]


def _length(path: list[np.ndarray]) -> float:
    return float(sum(np.hypot(*(q - p)) for p, q in itertools.pairwise(path)))


def _points(mission: Mission, plan: Plan) -> tuple[list[tuple[int, int, int]], np.ndarray,
                                                   np.ndarray, list[np.ndarray]]:
    """Step 1: events in time order, lead points inside with their doors, helpers outside."""
    order = np.argsort(plan.times, kind="stable")
    events = [plan.events[k] for k in order]
    lead = plan.lead_pos[order].copy()
    helper = plan.helper_pos[order].copy()
    doors = []
    for k, (j, _, h) in enumerate(events):
        y, s = mission.y[j], float(mission.size[j])
        u = lead[k] - y
        r = float(np.hypot(*u))
        if r < 1e-12:
            u, r = np.array([1.0, 0.0]), 1.0
        u = u / r
        lead[k] = y + u * s * (1.0 - DOOR_IN)
        doors.append(y + u * s * (1.0 + DOOR_OUT))
        if h != FREE:
            for jj in range(mission.num_targets):
                off = helper[k] - mission.y[jj]
                dd = float(np.hypot(*off))
                lim = float(mission.size[jj]) * (1.0 + 10 * AVOID)
                if dd < lim:
                    off = off / dd if dd > 1e-12 else np.array([1.0, 0.0])
                    helper[k] = mission.y[jj] + off * lim
    return events, lead, helper, doors


def build_flight(mission: Mission, plan: Plan) -> Flight:
    """Turn a plan of (R) into full-speed flights (module docstring, steps 1-4).

    Parameters
    ----------
    mission : Mission
        The mission.
    plan : Plan
        The plan.

    Returns
    -------
    Flight
        Tracks and event times.
    """
    m = mission.num_vehicles
    events, lead, helper, doors = _points(mission, plan)
    captured = np.zeros(mission.num_targets, dtype=bool)
    last_t = np.zeros(m)
    last_p = mission.x0.astype(float).copy()
    legs: list[list[Leg]] = [[] for _ in range(m)]
    times = np.zeros(len(events))
    for k, (j, a, h) in enumerate(events):
        active = ~captured
        centres = mission.y[active]
        radii = mission.size[active] * (1.0 + AVOID)
        # The lead enters its own disk through the door, just outside it.
        own = np.where(np.flatnonzero(active) == j,
                       mission.size[active] * (1.0 + 0.5 * DOOR_OUT), radii)
        paths = [(a, [*route(last_p[a], doors[k], centres, own), lead[k].copy()])]
        if h != FREE:
            paths.append((h, route(last_p[h], helper[k], centres, radii)))
        t = max(last_t[i] + _length(path) / mission.speed[i] for i, path in paths)
        times[k] = t
        for i, path in paths:
            legs[i].append((float(last_t[i]), path, t))
            last_t[i] = t
            last_p[i] = path[-1]
        captured[j] = True
    horizon = float(mission.mission_time) + 1.0
    return Flight(tracks=[_track(mission, i, legs[i], horizon) for i in range(m)],
                  event_times=times)


def _shuttle(p: np.ndarray, direction: np.ndarray, amp: float, wait: float, v: float,
             ts: list[float], ps: list[np.ndarray]) -> None:
    """Append back-and-forth trips from p (amplitude <= amp) that take exactly ``wait``."""
    if wait <= 0.0:
        return
    if amp <= 1e-12:
        amp = 1e-9
    trips = max(1, math.ceil(wait * v / (2.0 * amp)))
    a = wait * v / (2.0 * trips)
    q = p + direction * a
    dt = a / v
    t = ts[-1]
    for _ in range(trips):
        ts.append(t + dt)
        ps.append(q.copy())
        ts.append(t + 2 * dt)
        ps.append(p.copy())
        t += 2 * dt


def _track(mission: Mission, i: int, legs: list[Leg], horizon: float) -> Track:
    """Vehicle i's legs as a track: wait (shuttle), then fly each path at full speed."""
    v = float(mission.speed[i])
    p = mission.x0[i].astype(float).copy()
    ts, ps = [0.0], [p.copy()]
    for depart, path, arrive in legs:
        start = path[0]
        first = path[1] - path[0] if len(path) > 1 else np.zeros(2)
        flen = float(np.hypot(*first))
        wait = (arrive - depart) - _length(path) / v
        if flen >= 0.1:  # along the (obstacle-free) first piece of the leg
            _shuttle(start, first / flen, 0.5 * flen, wait, v, ts, ps)
        else:
            direction, amp = _safe_shuttle(mission, start)
            _shuttle(start, direction, amp, wait, v, ts, ps)
        for q in path[1:]:
            dt = float(np.hypot(*(q - ps[-1]))) / v
            if dt > 0.0:
                ts.append(ts[-1] + dt)
                ps.append(np.array(q, dtype=float))
        if abs(ts[-1] - arrive) < 1e-9:
            ts[-1] = arrive  # no drift from summing segment times
    # After the last event: shuttle in place (tiny amplitude, away from disks) until the end.
    end = ps[-1].copy()
    direction, amp = _safe_shuttle(mission, end)
    _shuttle(end, direction, amp, horizon - ts[-1], v, ts, ps)
    return Track(times=np.array(ts), points=np.array(ps))


def _safe_shuttle(mission: Mission, p: np.ndarray) -> tuple[np.ndarray, float]:
    """Direction and amplitude of a shuttle from p that enters no disk not containing p.

    The direction points away from the nearest target whose disk does not contain p (a disk
    containing p is already captured: p is a lead's point); the amplitude is 40 % of the
    clearance to the closest such disk (capped at 1), so the shuttle stays outside them all.
    """
    rel = p - mission.y
    dist = np.hypot(rel[:, 0], rel[:, 1])
    outside = dist > mission.size
    if not outside.any():
        return np.array([1.0, 0.0]), 1e-3
    clear = dist[outside] - mission.size[outside]
    k = int(np.flatnonzero(outside)[np.argmin(clear)])
    d = rel[k] / dist[k]
    return d, float(min(1.0, max(0.4 * clear.min(), 1e-6)))


class FlightPolicy:
    """A `crh_opt.sim.Policy` that replays a `Flight` (headings of the current segments).

    Parameters
    ----------
    flight : Flight
        The tracks.
    """

    name = "exact-plan"

    def __init__(self, flight: Flight) -> None:
        self.flight = flight

    def decide(self, state: MissionState) -> Decision:
        """Headings of every vehicle's segment at ``state.time``, held to the next breakpoint.

        Parameters
        ----------
        state : MissionState
            The mission state.

        Returns
        -------
        Decision
            The headings and how long they hold.
        """
        t = float(state.time)
        m = len(self.flight.tracks)
        headings = np.array(state.headings, dtype=float).copy()
        duration = math.inf
        for i, tr in enumerate(self.flight.tracks):
            k = int(np.searchsorted(tr.times, t, side="right")) - 1
            k = min(max(k, 0), len(tr.times) - 2)
            # Step over segments that end (numerically) now.
            while k < len(tr.times) - 2 and tr.times[k + 1] - t <= 1e-12:
                k += 1
            d = tr.points[k + 1] - tr.points[k]
            if float(np.hypot(*d)) > 0.0:
                headings[i] = math.atan2(d[1], d[0])
            duration = min(duration, tr.times[k + 1] - t)
        return Decision(headings=headings[:m], duration=max(duration, 1e-12))


def simulate_plan(scenario: Scenario, mission: Mission, plan: Plan
                  ) -> tuple[float, MissionResult, Flight]:
    """Fly ``plan`` in the toolkit's simulator.

    Parameters
    ----------
    scenario : Scenario
        The mission as the toolkit loads it.
    mission : Mission
        The same mission's arrays.
    plan : Plan
        The plan.

    Returns
    -------
    tuple
        (simulated expected reward, the MissionResult, the Flight).
    """
    flight = build_flight(mission, plan)
    result = run_mission(scenario, FlightPolicy(flight))
    return float(result.total_reward), result, flight
