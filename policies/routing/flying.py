"""Flying a routing plan: every member of a team heads for the team's next target.

The member that would enter the target's disk first while its partner is still too far loiters
on the hold circle (`policies.tracking.hold_radius`), flying chords of it and re-deciding at
most every ``loiter_step``, and goes in exactly when its partner will be within
``(1 - margin) d*`` at the capture, so captures get p_max. For a target needing b_j > 2
vehicles, every member but the one that will be ready last holds on the circle until that one
will be within ``(1 - margin) d*`` at the capture. A lone vehicle with nothing worth planning
heads for the nearest target; a team with nothing to do circles where it ran out of work.
"""

from __future__ import annotations

import math

import numpy as np

from crh_opt.model import Scenario
from crh_opt.model.state import MissionState
from policies.routing.context import MissionArrays, Team
from policies.tracking import aim_point, helpers_of, hold_radius, plan_positions

# Distances and waits this small are reached: no hold, no chord.
REACHED = 1e-9
# A circling team re-decides at least this often (a zero step would stall the simulation).
MIN_CIRCLE_STEP = 1e-6
# Radius of the idle circle when the mission has no d* at all (no vehicle pairs).
IDLE_RADIUS = 2.0


class Pilot:
    """Sets headings that fly a plan's next moves (module docstring).

    Parameters
    ----------
    scenario : Scenario
        The mission.
    arrays : MissionArrays
        Its arrays.
    margin : float
        A capture is aimed at a partner distance of ``(1 - margin) d*``.
    loiter_step : float
        Longest time between heading updates while a vehicle loiters for its partner.
    """

    def __init__(self, scenario: Scenario, arrays: MissionArrays, margin: float,
                 loiter_step: float) -> None:
        self.scenario = scenario
        self.arrays = arrays
        self.margin = margin
        self.loiter_step = loiter_step

    def visit(self, state: MissionState, team: Team, j: int, headings: np.ndarray) -> float:
        """Head the team for target ``j``; the first to arrive waits for its partner.

        Parameters
        ----------
        state : MissionState
            The state at t_k.
        team : Team
            The team's vehicles.
        j : int
            The target of its next visit.
        headings : numpy.ndarray
            All vehicles' headings, set in place.

        Returns
        -------
        float
            How long the headings hold (``inf``: until the next event).
        """
        table, speeds = self.arrays.table, self.arrays.speeds
        y, s = aim_point(self.scenario, state, j, team), float(self.arrays.size[j])
        pos = state.positions[list(team)]
        d = np.hypot(*(pos - y).T)
        for i, dist in zip(team, d, strict=True):
            if dist > 0.0:
                headings[i] = bearing(state.positions[i], y)
        if len(team) == 1:
            return math.inf
        v = speeds[list(team)]
        if self.arrays.need[j] > 2:
            return self._converge(state, team, j, y, d, v, headings)
        arrive = np.maximum(d - s, 0.0) / v
        a = int(np.argmin(arrive))
        others = [b for b in range(len(team)) if b != a]
        b = min(others, key=lambda q: (d[q] / v[q], q))
        near, partner = team[a], team[b]
        ready = (1.0 - self.margin) * float(table.d_star[j, near, partner])
        # The partner's distance when the near one would enter the disk flying straight in:
        # constant while both fly in, so the near one waits only if it is too large.
        at_entry = d[b] - v[b] * (d[a] - s) / v[a]
        if at_entry < ready:
            return math.inf
        hold = hold_radius(s, float(table.d_star[j, near, partner]))
        if d[a] > hold + REACHED:
            return float((d[a] - hold) / v[a])
        # On the hold circle: wait until going in lands the capture with the partner ready.
        go = (d[b] - v[b] * (hold - s) / v[a] - ready) / v[b]
        step = min(self.loiter_step, max(go, 0.0), hold / v[a])
        if step <= REACHED:
            return math.inf
        headings[near] = chord(state.positions[near], y, hold, float(v[a] * step))
        return float(step)

    def _converge(self, state: MissionState, team: Team, j: int, y: np.ndarray,
                  d: np.ndarray, v: np.ndarray, headings: np.ndarray) -> float:
        """`visit` for a target needing b_j > 2: all but the last one ready hold for it."""
        b, s = int(self.arrays.need[j]), float(self.arrays.size[j])
        if len(team) < b:
            return math.inf  # single p_min whoever comes: no point waiting
        table = self.arrays.table
        arrive = np.maximum(d - s, 0.0) / v
        a = int(np.argmin(arrive))
        near = team[a]
        helpers, _far = helpers_of([q for q in range(len(team)) if q != a], d, v, b)
        d_star = np.array([float(table.d_star[j, near, team[h]]) for h in helpers])
        ready = (1.0 - self.margin) * d_star
        # Each helper's distance when the near one would enter the disk flying straight in.
        at_entry = np.array([d[h] - v[h] * (d[a] - s) / v[a] for h in helpers])
        if np.all(at_entry < ready):
            return math.inf
        k = int(np.argmax((at_entry - ready) / v[helpers]))
        last, ready_last = helpers[k], float(ready[k])
        hold = hold_radius(s, float(d_star[k]))
        step = math.inf
        for q in range(len(team)):
            if q == last:
                continue
            i = team[q]
            if d[q] > hold + REACHED:
                step = min(step, float((d[q] - hold) / v[q]))
                continue
            # On the hold circle: wait until going in lands the capture with the last ready.
            go = (d[last] - v[last] * (hold - s) / v[q] - ready_last) / v[last]
            wait = min(self.loiter_step, max(go, 0.0), hold / v[q])
            if wait <= REACHED:
                continue
            headings[i] = chord(state.positions[i], y, hold, float(v[q] * wait))
            step = min(step, float(wait))
        return step

    def alone(self, state: MissionState, i: int, active: np.ndarray,
              headings: np.ndarray) -> float:
        """A lone vehicle with nothing worth planning heads for the nearest target.

        Parameters
        ----------
        state : MissionState
            The state at t_k.
        i : int
            The vehicle.
        active : numpy.ndarray
            Indices of the targets present.
        headings : numpy.ndarray
            All vehicles' headings, set in place.

        Returns
        -------
        float
            ``inf``: the heading holds until the next event.
        """
        y = plan_positions(self.scenario, state, active, np.array([i]))
        d = np.hypot(*(y[active] - state.positions[i]).T)
        j = int(active[int(np.argmin(d))])
        if d.min() > 0.0:
            headings[i] = bearing(state.positions[i], y[j])
        return math.inf

    def circle(self, state: MissionState, team: Team, center: np.ndarray,
               headings: np.ndarray) -> float:
        """A team with no visit left circles around ``center``.

        Parameters
        ----------
        state : MissionState
            The state at t_k.
        team : Team
            The team's vehicles.
        center : numpy.ndarray
            Where it circles (where it was when it ran out of work).
        headings : numpy.ndarray
            All vehicles' headings, set in place.

        Returns
        -------
        float
            How long the headings hold.
        """
        d_star = self.arrays.table.d_star
        radius = float(np.max(d_star)) if d_star.size else IDLE_RADIUS
        step = math.inf
        for i in team:
            v = float(self.arrays.speeds[i])
            dist = float(np.hypot(*(state.positions[i] - center)))
            if dist > radius + REACHED:
                headings[i] = bearing(state.positions[i], center)
                step = min(step, (dist - radius) / v)
            else:
                wait = radius / v
                headings[i] = chord(state.positions[i], center, radius, v * wait)
                step = min(step, wait)
        return max(step, MIN_CIRCLE_STEP)


def bearing(src: np.ndarray, dst: np.ndarray) -> float:
    """The heading from ``src`` to ``dst``.

    Parameters
    ----------
    src, dst : numpy.ndarray
        Points, (2,).

    Returns
    -------
    float
        ``atan2`` of the difference, radians.
    """
    return math.atan2(float(dst[1] - src[1]), float(dst[0] - src[0]))


def chord(pos: np.ndarray, center: np.ndarray, radius: float, length: float) -> float:
    """Heading along which a flight of ``length`` from ``pos`` ends on the circle again.

    Parameters
    ----------
    pos : numpy.ndarray
        Where the vehicle is, (2,) (on or near the circle).
    center : numpy.ndarray
        The circle's centre, (2,).
    radius : float
        Its radius.
    length : float
        The flight's length.

    Returns
    -------
    float
        The heading (straight at or away from the centre when no chord of that length
        exists; 0 at the centre).
    """
    w = center - pos
    r = float(np.hypot(*w))
    if r <= 0.0:
        return 0.0
    to_center = math.atan2(float(w[1]), float(w[0]))
    cos = (length**2 + r**2 - radius**2) / (2.0 * length * r)
    if cos >= 1.0:
        return to_center
    if cos <= -1.0:
        return to_center + math.pi
    return to_center + math.acos(cos)
