"""Trajectory figures in the style of the paper's Figs. 3-4 (headless: no pyplot, no display).

The mission-model features are drawn only when a mission uses them, so figures of scenarios
without them are exactly as before:

- a moving target: a thin line of its recorded track (`MissionResult.target_tracks`) while it is
  present, from where it appears (its marker) to where it was captured, vanished or was at the
  end (a dot);
- a vanished target: a hollow grey marker, labelled "vanished at t";
- a vehicle that joins under way: its path from its join position at its join time (its
  trajectory rows are None before), labelled "joins t";
- a moving target captured: a star where it was captured (its track's end), its label there,
  and "(start)" where it appeared;
- a capture by a team of b > 2: dashed lines from the capture point to every team member where
  it was then, "team of b" in the legend and the team in the target's label;
- communication links (a policy that records them, the distributed one: ``links`` in its step
  records): at every step a thin line between each pair of vehicles in radio range, drawn
  between their positions at the step's start;
- time marks: a dot on every vehicle's path at each multiple of a round interval (about a
  tenth of the mission), the times written along the first vehicle's path.

New artists carry a ``gid`` (`TRACK_GID` and the others below), so tests and tools can find them.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure

from crh_opt.errors import OptionError
from crh_opt.fileio import atomic_write
from crh_opt.model import Scenario
from crh_opt.sim.result import Capture, MissionResult

FORMATS = {".png": "png", ".svg": "svg"}


# Above this many targets only capture times are written next to them.
LABEL_LIMIT = 12

VANISHED_COLOR = "0.55"
"""Edge colour of a vanished target's marker (grey)."""
TEAM_COLOR = "0.35"
"""Colour of the lines from a b > 2 capture to its team."""
TRACK_GID = "track:{target}"
"""``gid`` of a moving target's track line."""
TRACK_END_GID = "track-end:{target}"
"""``gid`` of the dot where a moving target's track ends."""
VANISHED_GID = "vanished:{target}"
"""``gid`` of a vanished target's marker."""
JOIN_GID = "join:{vehicle}"
"""``gid`` of the marker where a vehicle joins."""
TIME_GID = "time-marks"
"""``gid`` of the time marks along a vehicle's path."""
CAPTURE_GID = "captured-at:{target}"
"""``gid`` of the marker where a moving target was captured."""
TEAM_GID = "team:{target}:{vehicle}"
"""``gid`` of the line from a b > 2 capture to one team member."""
LINKS_GID = "comm-links"
"""``gid`` of the communication links (one line collection for the whole mission)."""
LINK_COLOR = "tab:purple"
"""Colour of the communication links."""


def link_segments(result: MissionResult, t: float | None = None) -> list[np.ndarray]:
    """Communication links as segments, at step starts (all steps, or the step at ``t``).

    Parameters
    ----------
    result : MissionResult
        The simulated mission; links come from its steps' ``record["links"]`` (vehicle ids).
    t : float, optional
        A mission time: only the links of the step under way at ``t``, drawn between where
        the vehicles are at ``t`` (linearly interpolated along their recorded segments).

    Returns
    -------
    list of numpy.ndarray
        Each (2, 2): the two ends of one link.
    """
    index = {v: i for i, v in enumerate(result.vehicles)}
    times = np.asarray(result.times, dtype=float)
    steps = [s for s in result.steps if s.record.get("links")]
    if t is not None:
        steps = [s for s in steps if s.time <= t][-1:]
    out: list[np.ndarray] = []
    for s in steps:
        when = s.time if t is None else t
        k = min(int(np.searchsorted(times, when, side="right")) - 1, len(times) - 1)
        for a, b in s.record["links"]:
            pa, pb = (_point_at(result, k, index[v], when) for v in (a, b))
            if pa is not None and pb is not None:
                out.append(np.array([pa, pb]))
    return out


def _point_at(result: MissionResult, k: int, i: int, t: float) -> np.ndarray | None:
    """Vehicle ``i`` at ``t`` on the segment starting at trajectory row ``k`` (None: absent)."""
    start = result.positions[k][i]
    if start is None:
        return None
    end = result.positions[k + 1][i] if k + 1 < len(result.times) else None
    if end is None or result.times[k + 1] <= result.times[k]:
        return np.array(start, dtype=float)
    w = (t - result.times[k]) / (result.times[k + 1] - result.times[k])
    return (1.0 - w) * np.array(start, dtype=float) + w * np.array(end, dtype=float)


def presence_end(result: MissionResult, target: str) -> float:
    """When ``target`` stopped being present: its capture, its disappearance, or the end.

    Parameters
    ----------
    result : MissionResult
        The simulated mission.
    target : str
        Target id.

    Returns
    -------
    float
        Mission time.
    """
    for c in result.captures:
        if c.target == target:
            return float(c.time)
    return float(result.vanished.get(target, result.end_time))


def target_track(scenario: Scenario, result: MissionResult, index: int
                 ) -> tuple[np.ndarray, np.ndarray] | None:
    """The recorded track of a moving target while it was present.

    The rows of `MissionResult.target_tracks` at the trajectory times in [``appears_at``,
    `presence_end`]; every appearance, course change, capture and disappearance is an event,
    so these rows include the instants the target appeared and left, and the target moves in a
    straight line between consecutive rows.

    Parameters
    ----------
    scenario : Scenario
        The mission.
    result : MissionResult
        The simulated mission.
    index : int
        Target index in ``scenario.targets``.

    Returns
    -------
    tuple of numpy.ndarray or None
        Times (K,) and points (K, 2); None for a target that does not move, or that was never
        present while the mission ran.
    """
    target = scenario.targets[index]
    if target.motion is None or not result.target_tracks:
        return None
    times = np.asarray(result.times, dtype=float)
    keep = np.flatnonzero((times >= target.appears_at)
                          & (times <= presence_end(result, target.id)))
    if keep.size == 0:
        return None
    points = np.array([result.target_tracks[k][index] for k in keep], dtype=float)
    return times[keep], points.reshape(-1, 2)


def vehicle_path(scenario: Scenario, result: MissionResult, index: int
                 ) -> tuple[np.ndarray, np.ndarray]:
    """A vehicle's recorded positions while it was in the mission, from where it joined.

    A vehicle that joined under way (``result.joins``) is in the row of its join instant; a
    result written before that row held it gets its ``position`` at the join time put first.

    Parameters
    ----------
    scenario : Scenario
        The mission (join positions).
    result : MissionResult
        The simulated mission.
    index : int
        Vehicle index in ``result.vehicles``.

    Returns
    -------
    tuple of numpy.ndarray
        Times (K,) and points (K, 2); empty if the vehicle was never in the mission.
    """
    times: list[float] = []
    points: list[tuple[float, float]] = []
    for t, row in zip(result.times, result.positions, strict=True):
        p = row[index]
        if p is not None:
            times.append(float(t))
            points.append((p[0], p[1]))
    vid = result.vehicles[index]
    joined = result.joins.get(vid)
    if joined is not None and (not times or times[0] > joined):
        start = next(v.position for v in scenario.vehicles if v.id == vid)
        times.insert(0, float(joined))
        points.insert(0, start)
    return np.array(times, dtype=float), np.array(points, dtype=float).reshape(-1, 2)


def team_positions(result: MissionResult, capture: Capture) -> dict[str, tuple[float, float]]:
    """Where each member of a capture's team was at the capture instant.

    Parameters
    ----------
    result : MissionResult
        The simulated mission.
    capture : Capture
        A capture (its ``team``: empty for a pair).

    Returns
    -------
    dict
        Vehicle id -> ``(x, y)`` (the trajectory row at the capture time, which is an event).
    """
    k = int(np.searchsorted(np.asarray(result.times, dtype=float), capture.time, side="right"))
    row = result.positions[max(k - 1, 0)]
    out = {}
    for vid in capture.team:
        p = row[result.vehicles.index(vid)]
        if p is not None:
            out[vid] = (float(p[0]), float(p[1]))
    return out


def capture_point(scenario: Scenario, result: MissionResult, capture: Capture
                  ) -> tuple[float, float]:
    """Where the captured target was at the capture (its position, or its track's end).

    Parameters
    ----------
    scenario : Scenario
        The mission.
    result : MissionResult
        The simulated mission.
    capture : Capture
        A capture.

    Returns
    -------
    tuple of float
        ``(x, y)``.
    """
    index = next(j for j, t in enumerate(scenario.targets) if t.id == capture.target)
    track = target_track(scenario, result, index)
    if track is None:
        x, y = scenario.targets[index].position
        return (float(x), float(y))
    return (float(track[1][-1, 0]), float(track[1][-1, 1]))


def trajectory_figure(scenario: Scenario, result: MissionResult) -> Figure:
    """Draw each vehicle's path, the targets (id and R_max), emerging targets' times and captures.

    Moving targets' tracks, vanished targets, vehicles that join and captures by teams of
    b > 2 are drawn as the module docstring says.

    Parameters
    ----------
    scenario : Scenario
        The mission (target data).
    result : MissionResult
        The simulated mission.

    Returns
    -------
    matplotlib.figure.Figure
        The figure (attached to an Agg canvas).
    """
    fig = Figure(figsize=(7.0, 6.0), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    _draw_vehicles(ax, scenario, result)
    _draw_targets(ax, scenario, result)
    links = link_segments(result)
    if links:
        ax.add_collection(LineCollection(links, colors=LINK_COLOR, linewidths=0.5, alpha=0.12,
                                         zorder=1, gid=LINKS_GID, label="radio links"))
    ax.margins(0.08)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    done = "-" if result.completion_time is None else f"{result.completion_time:.1f}"
    ax.set_title(
        f"{scenario.name}: expected reward {result.total_reward:.2f}, "
        f"{len(result.captures)}/{len(scenario.targets)} visited, "
        f"{math.fsum(c.probability for c in result.captures):.2f} expected captures, "
        f"completion {done}",
        fontsize=9,
    )
    return fig


def _draw_vehicles(ax: Axes, scenario: Scenario, result: MissionResult) -> None:
    """Each vehicle's path, its start (or join) and its failure."""
    step = time_step(result.end_time)
    for i, vid in enumerate(result.vehicles):
        times, pts = vehicle_path(scenario, result, i)
        if len(pts) == 0:
            continue
        (line,) = ax.plot(pts[:, 0], pts[:, 1], "-", lw=1.4, label=f"vehicle {vid}")
        _draw_time_marks(ax, np.asarray(times, dtype=float), pts, line.get_color(), step,
                         label=i == 0)
        if vid in result.joins:
            ax.plot(pts[0, 0], pts[0, 1], "o", color=line.get_color(), ms=6,
                    gid=JOIN_GID.format(vehicle=vid))
            ax.annotate(f"joins t={result.joins[vid]:g}", pts[0], fontsize=7, xytext=(4, 4),
                        textcoords="offset points")
        else:
            ax.plot(pts[0, 0], pts[0, 1], "o", color=line.get_color(), ms=6)
        if vid in result.failures:
            ax.plot(pts[-1, 0], pts[-1, 1], "x", color=line.get_color(), ms=9, mew=2)
            ax.annotate(
                f"fails t={result.failures[vid]:.1f}",
                pts[-1],
                fontsize=7,
                xytext=(4, -10),
                textcoords="offset points",
            )


def _draw_targets(ax: Axes, scenario: Scenario, result: MissionResult) -> None:
    """Each target: marker, track, label (reward, appearance, disappearance, capture), team."""
    captured = {c.target: c for c in result.captures}
    legend_done: set[str] = set()

    def legend_once(name: str) -> str:
        # The first artist of each new kind names it in the legend; the rest stay out.
        if name in legend_done:
            return "_nolegend_"
        legend_done.add(name)
        return name

    for j, t in enumerate(scenario.targets):
        emerging = t.appears_at > 0
        edge = "tab:red" if emerging else "k"
        marker: dict[str, Any] = {"marker": "D" if emerging else "s", "ms": 7, "mfc": "none",
                                  "mew": 1.5, "ls": "none"}
        vanished = result.vanished.get(t.id)
        if vanished is None:
            ax.plot(*t.position, mec=edge, **marker)
        else:
            edge = VANISHED_COLOR
            ax.plot(*t.position, mec=edge, color=edge, gid=VANISHED_GID.format(target=t.id),
                    label=legend_once("vanished target"), **marker)
        track = target_track(scenario, result, j)
        if track is not None:
            pts = track[1]
            ax.plot(pts[:, 0], pts[:, 1], "-", lw=0.8, color=edge, alpha=0.8,
                    gid=TRACK_GID.format(target=t.id), label=legend_once("target track"))
            ax.plot(pts[-1, 0], pts[-1, 1], ".", color=edge, ms=5,
                    gid=TRACK_END_GID.format(target=t.id))
        label = f"{t.id} (R={t.reward:g})"
        if emerging:
            label += f"\nappears t={t.appears_at:g}"
        if vanished is not None:
            label += f"\nvanished at t={vanished:g}"
        c = captured.get(t.id)
        # A moving target's capture happened where its track ends, not where it started.
        where = t.position
        if c is not None:
            label += f"\ncaptured t={c.time:.1f}, p={c.probability:.2f}"
            if track is not None:
                where = capture_point(scenario, result, c)
                ax.plot(*where, "*", ms=9, color=edge, gid=CAPTURE_GID.format(target=t.id),
                        label=legend_once("moving target captured"))
                ax.annotate(f"{t.id} (start)", t.position, fontsize=6, xytext=(6, -8),
                            textcoords="offset points")
            if len(c.team) > 2:
                label += f"\nteam of {len(c.team)}: {', '.join(c.team)}"
                _draw_team(ax, scenario, result, c, legend_once)
        if len(scenario.targets) <= LABEL_LIMIT:
            ax.annotate(label, where, fontsize=7, xytext=(6, 4), textcoords="offset points")
        elif c is not None:  # team scale: labels would cover the map; the time says enough
            ax.annotate(f"{c.time:.0f}", where, fontsize=6, xytext=(4, 3),
                        textcoords="offset points")



def _draw_team(ax: Axes, scenario: Scenario, result: MissionResult, capture: Capture,
               legend_once: Callable[[str], str]) -> None:
    """Dashed lines from a b > 2 capture point to each team member at that instant.

    They are drawn over the paths, so a member close to the target still shows.
    """
    cx, cy = capture_point(scenario, result, capture)
    name = f"team of {len(capture.team)}"
    for vid, (x, y) in team_positions(result, capture).items():
        ax.plot([cx, x], [cy, y], "--", lw=1.6, color=TEAM_COLOR, zorder=4,
                gid=TEAM_GID.format(target=capture.target, vehicle=vid), label=legend_once(name))
        ax.plot([x], [y], "o", ms=4, mfc="none", mec=TEAM_COLOR, zorder=4)


def time_step(end: float) -> float:
    """The interval between time marks on the paths: about a tenth of the mission.

    It is 1, 2 or 5 times a power of ten.

    Parameters
    ----------
    end : float
        The mission's end time.

    Returns
    -------
    float
        The interval (> 0).
    """
    rough = max(end, 1e-9) / 10.0
    power = 10.0 ** math.floor(math.log10(rough))
    return next(k * power for k in (1.0, 2.0, 5.0, 10.0) if k * power >= rough)


def _draw_time_marks(ax: Axes, times: np.ndarray, pts: np.ndarray, color: Any, step: float,
                     label: bool) -> None:
    """Small dots where the vehicle was at each multiple of ``step``.

    Interpolated on its straight legs; the times are written next to them on one path.
    """
    if len(times) < 2:
        return
    marks = np.arange(math.ceil(times[0] / step) * step, times[-1] + 1e-12, step)
    xs, ys = np.interp(marks, times, pts[:, 0]), np.interp(marks, times, pts[:, 1])
    ax.plot(xs, ys, ".", ms=4, color=color, gid=TIME_GID, label="_nolegend_")
    if label:
        for t, x, y in zip(marks, xs, ys, strict=True):
            ax.annotate(f"{t:g}", (x, y), fontsize=5, color=color, xytext=(2, -6),
                        textcoords="offset points")


def save_figure(fig: Figure, path: str | Path) -> None:
    """Save ``fig`` atomically as PNG or SVG, chosen by the file suffix.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    path : str or Path
        Destination ending in ``.png`` or ``.svg``.
    """
    fmt = plot_format(path)
    atomic_write(path, lambda fh: fig.savefig(fh, format=fmt, dpi=130))


def plot_format(path: str | Path) -> str:
    """The image format for ``path``, or a one-line error if the suffix is not supported.

    Parameters
    ----------
    path : str or Path
        The plot file.

    Returns
    -------
    str
        ``"png"`` or ``"svg"``.
    """
    suffix = Path(path).suffix.lower()
    if suffix not in FORMATS:
        raise OptionError(f"--plot {path}: use a .png or .svg file name")
    return FORMATS[suffix]
