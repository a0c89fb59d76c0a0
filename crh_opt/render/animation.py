"""Animated missions (GIF, headless): vehicles moving, targets appearing and being captured.

Features of the mission model are drawn only when a mission uses them (so animations of other
scenarios are as before): a moving target's marker follows its recorded track (linear between
trajectory times, exact since course changes are events) with a thin line of its path so far,
and stays where it was captured or vanished; a vanished target turns into a hollow grey marker
labelled "vanished at t"; a vehicle that joins appears at its join position at its join time;
a capture by a team of b > 2 says "team of b" in its label.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.animation import FuncAnimation, PillowWriter
from matplotlib.artist import Artist
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure

from crh_opt.errors import OptionError
from crh_opt.fileio import publish
from crh_opt.model import Scenario
from crh_opt.render.plotting import (
    LINK_COLOR,
    LINKS_GID,
    VANISHED_COLOR,
    link_segments,
    presence_end,
    target_track,
)
from crh_opt.sim.result import MissionResult


def positions_at(result: MissionResult, t: float, scenario: Scenario | None = None
                 ) -> np.ndarray:
    """Vehicle positions at time ``t`` (NaN for vehicles not in the mission then), shape (M, 2).

    Segments between trajectory rows are straight at constant speed, so linear interpolation
    between rows is exact. A vehicle that joined under way has no row at its join time (rows
    are recorded before the join is processed); given ``scenario``, it is placed at its
    ``position`` from the join time on and interpolated from there to its first row.

    Parameters
    ----------
    result : MissionResult
        The mission.
    t : float
        Time in [0, end_time].
    scenario : Scenario, optional
        The mission's scenario, for the join positions (without it a joining vehicle shows
        from its first recorded row on).

    Returns
    -------
    numpy.ndarray
        Positions.
    """
    times = np.asarray(result.times)
    k = int(np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 1))
    out = np.full((len(result.vehicles), 2), np.nan)
    for i, vid in enumerate(result.vehicles):
        a = result.positions[k][i]
        t_a = times[k]
        if a is None:
            joined = result.joins.get(vid)
            if scenario is None or joined is None or t < joined:
                continue
            a = next(v.position for v in scenario.vehicles if v.id == vid)
            t_a = joined
        b = result.positions[k + 1][i] if k + 1 < len(times) else None
        if b is None or times[k + 1] == t_a:
            out[i] = a
        else:
            w = (t - t_a) / (times[k + 1] - t_a)
            out[i] = np.asarray(a) * (1 - w) + np.asarray(b) * w
    return out


def target_positions_at(result: MissionResult, t: float) -> np.ndarray:
    """Every target's recorded position at time ``t``, shape (N, 2) (moving targets only).

    Linear between the rows of `MissionResult.target_tracks`, like `positions_at`; exact while
    a target is present, since its course changes are events then.

    Parameters
    ----------
    result : MissionResult
        The mission; it must have ``target_tracks`` (some target moves).
    t : float
        Time in [0, end_time].

    Returns
    -------
    numpy.ndarray
        Positions, in the scenario's target order.
    """
    times = np.asarray(result.times, dtype=float)
    tracks = np.asarray(result.target_tracks, dtype=float)  # (K, N, 2)
    k = int(np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 1))
    if k + 1 >= len(times) or times[k + 1] == times[k]:
        return tracks[k].copy()
    w = (t - times[k]) / (times[k + 1] - times[k])
    return np.asarray(tracks[k] * (1 - w) + tracks[k + 1] * w)


def animation_frames(scenario: Scenario, result: MissionResult, frames: int = 90
                     ) -> tuple[Figure, Callable[[int], list[Artist]], np.ndarray]:
    """The figure of an animated mission and the function that draws its frame ``k``.

    Frames must be drawn in order (the vehicles' trails accumulate). Markers of targets that
    move or vanish carry ``gid`` ``target:<id>``, moving targets' trail lines ``track:<id>``.

    Parameters
    ----------
    scenario : Scenario
        The mission (targets, join positions).
    result : MissionResult
        The simulated mission.
    frames : int
        Number of frames, evenly spaced over [0, end_time].

    Returns
    -------
    tuple
        The figure (on an Agg canvas), ``draw(k)`` returning the artists it changed, and the
        frame times (frames,).
    """
    fig = Figure(figsize=(6, 5.4))  # no constrained layout: it would re-solve every frame
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0.1, 0.08, 0.86, 0.86))
    # Moving targets present at some time of the mission: their recorded (times, points).
    tracks = {j: tr for j in range(len(scenario.targets))
              if (tr := target_track(scenario, result, j)) is not None}
    _set_limits(ax, scenario, result, [tuple(p) for tr in tracks.values() for p in tr[1]])
    ax.grid(True, alpha=0.3)
    captured = {c.target: c for c in result.captures}
    marks, labels = _target_artists(ax, scenario, result)
    colors = [f"C{i}" for i in range(len(result.vehicles))]
    trails = [ax.plot([], [], "-", color=c, lw=1.0, alpha=0.6)[0] for c in colors]
    dots = [ax.plot([], [], "o", color=c, ms=7, label=v)[0]
            for c, v in zip(colors, result.vehicles, strict=True)]
    paths = {j: ax.plot([], [], "-", color="k", lw=0.8, alpha=0.5,
                        gid=f"track:{scenario.targets[j].id}")[0]
             for j in tracks}
    links = _links_artist(ax, result)
    clock = ax.set_title("", fontsize=9)
    ax.legend(loc="lower right", fontsize=7)
    end = max(result.end_time, 1e-9)
    times = np.linspace(0.0, end, frames)
    history: list[np.ndarray] = []
    left = {j: presence_end(result, scenario.targets[j].id) for j in paths}

    def draw(k: int) -> list[Artist]:
        t = times[k]
        pos = positions_at(result, t, scenario)
        history.append(pos)
        trail = np.array(history)
        for i, (dot, line) in enumerate(zip(dots, trails, strict=True)):
            dot.set_data([pos[i, 0]], [pos[i, 1]])
            line.set_data(trail[:, i, 0], trail[:, i, 1])
        for j, path in paths.items():
            # Where the target is now, held where it was captured or vanished.
            target, (track_t, track_p) = scenario.targets[j], tracks[j]
            now = float(np.clip(t, target.appears_at, left[j]))
            here = target_positions_at(result, now)[j]
            marks[j].set_data([here[0]], [here[1]])
            labels[j].xy = (float(here[0]), float(here[1]))
            past = track_p[track_t <= now]
            path.set_data(np.append(past[:, 0], here[0]), np.append(past[:, 1], here[1]))
            path.set_visible(target.appears_at <= t)
        for target, mark, label in zip(scenario.targets, marks, labels, strict=True):
            _show_target(target, mark, label, t, captured.get(target.id),
                         result.vanished.get(target.id))
        clock.set_text(f"t = {t:6.2f}   reward so far "
                       f"{sum(c.reward for c in result.captures if c.time <= t):.2f}")
        if links is not None:
            links.set_segments(link_segments(result, float(t)))
        return [*dots, *trails, *marks, *labels, *paths.values(), clock,
                *([] if links is None else [links])]

    return fig, draw, times


def _target_artists(ax: Any, scenario: Scenario, result: MissionResult
                    ) -> tuple[list[Any], list[Any]]:
    """Each target's marker and label, at its start."""
    # Only targets that move or vanish get a gid: other figures stay exactly as they were.
    special = [t.motion is not None or t.id in result.vanished for t in scenario.targets]
    gids: list[dict[str, Any]] = [{"gid": f"target:{t.id}"} if sp else {}
                                  for t, sp in zip(scenario.targets, special, strict=True)]
    marks = [ax.plot(*t.position, "s", mfc="none", mec="k", ms=8, **gid)[0]
             for t, gid in zip(scenario.targets, gids, strict=True)]
    labels = [ax.annotate(f"{t.id} ({t.reward:g})", t.position, fontsize=7, xytext=(5, 4),
                          textcoords="offset points") for t in scenario.targets]
    return marks, labels


def _links_artist(ax: Any, result: MissionResult) -> LineCollection | None:
    """The radio links of the step under way, for a result whose policy records them.

    None otherwise, so that other animations stay exactly as they were.
    """
    if not any(s.record.get("links") for s in result.steps):
        return None
    links = LineCollection([], colors=LINK_COLOR, linewidths=0.8, alpha=0.5, gid=LINKS_GID)
    ax.add_collection(links)
    return links


def _set_limits(ax: Any, scenario: Scenario, result: MissionResult,
                track_points: list[tuple[float, float]]) -> None:
    """Fix the axes around everything the mission ever shows, with a margin of 1."""
    extra = track_points + [v.position for v in scenario.vehicles if v.id in result.joins]
    everything = np.array([p for row in result.positions for p in row if p is not None]
                          + [t.position for t in scenario.targets] + extra).reshape(-1, 2)
    lo, hi = everything.min(axis=0) - 1.0, everything.max(axis=0) + 1.0
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")


def _show_target(target: Any, mark: Any, label: Any, t: float, capture: Any,
                 vanished: float | None) -> None:
    """A target's marker and label at time ``t``: present, captured, vanished."""
    present = target.appears_at <= t
    done = capture is not None and capture.time <= t
    mark.set_visible(present)
    label.set_visible(present)
    mark.set_markerfacecolor("tab:green" if done else "none")
    if capture is not None and done:
        text = f"{target.id} captured t={capture.time:.1f} p={capture.probability:.2f}"
        if len(capture.team) > 2:
            text += f" team of {len(capture.team)}"
        label.set_text(text)
    if vanished is not None:
        gone = vanished <= t
        mark.set_markeredgecolor(VANISHED_COLOR if gone else "k")
        label.set_text(f"{target.id} vanished at t={vanished:g}" if gone
                       else f"{target.id} ({target.reward:g})")


def save_animation(scenario: Scenario, result: MissionResult, path: str | Path,
                   frames: int = 90, fps: int = 12) -> None:
    """Write the mission as an animated GIF (atomically).

    Parameters
    ----------
    scenario : Scenario
        The mission (targets).
    result : MissionResult
        The simulated mission.
    path : str or Path
        Destination ``.gif``.
    frames : int
        Number of frames, evenly spaced over [0, end_time] (`animation_frames`).
    fps : int
        Frames per second.
    """
    path = Path(path)
    if path.suffix.lower() != ".gif":
        raise OptionError(f"--animate {path}: use a .gif file name")
    fig, draw, _ = animation_frames(scenario, result, frames)
    anim = FuncAnimation(fig, draw, frames=frames, blit=False)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".gif", dir=path.parent or ".")
    os.close(fd)
    try:
        anim.save(tmp, writer=PillowWriter(fps=fps), dpi=80)
        publish(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
