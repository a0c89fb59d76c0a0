"""Animated missions (GIF, headless): vehicles moving, targets appearing and being captured."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np
from matplotlib.animation import FuncAnimation, PillowWriter
from matplotlib.artist import Artist
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from crh_opt.errors import OptionError
from crh_opt.fileio import publish
from crh_opt.result import MissionResult
from crh_opt.scenario import Scenario


def positions_at(result: MissionResult, t: float) -> np.ndarray:
    """Vehicle positions at time ``t`` (NaN for vehicles gone by then), shape (M, 2).

    Segments between trajectory rows are straight at constant speed, so linear interpolation
    between rows is exact.

    Parameters
    ----------
    result : MissionResult
        The mission.
    t : float
        Time in [0, end_time].

    Returns
    -------
    numpy.ndarray
        Positions.
    """
    times = np.asarray(result.times)
    k = int(np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 1))
    out = np.full((len(result.vehicles), 2), np.nan)
    for i in range(len(result.vehicles)):
        a = result.positions[k][i]
        if a is None:
            continue
        b = result.positions[k + 1][i] if k + 1 < len(times) else None
        if b is None or times[k + 1] == times[k]:
            out[i] = a
        else:
            w = (t - times[k]) / (times[k + 1] - times[k])
            out[i] = np.asarray(a) * (1 - w) + np.asarray(b) * w
    return out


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
        Number of frames, evenly spaced over [0, end_time].
    fps : int
        Frames per second.
    """
    path = Path(path)
    if path.suffix.lower() != ".gif":
        raise OptionError(f"--animate {path}: use a .gif file name")
    fig = Figure(figsize=(6, 5.4))  # no constrained layout: it would re-solve every frame
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0.1, 0.08, 0.86, 0.86))
    everything = np.array([p for row in result.positions for p in row if p is not None]
                          + [t.position for t in scenario.targets]).reshape(-1, 2)
    lo, hi = everything.min(axis=0) - 1.0, everything.max(axis=0) + 1.0
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.grid(True, alpha=0.3)
    captured = {c.target: c for c in result.captures}
    marks = [ax.plot(*t.position, "s", mfc="none", mec="k", ms=8)[0] for t in scenario.targets]
    labels = [ax.annotate(f"{t.id} ({t.reward:g})", t.position, fontsize=7, xytext=(5, 4),
                          textcoords="offset points") for t in scenario.targets]
    colors = [f"C{i}" for i in range(len(result.vehicles))]
    trails = [ax.plot([], [], "-", color=c, lw=1.0, alpha=0.6)[0] for c in colors]
    dots = [ax.plot([], [], "o", color=c, ms=7, label=v)[0]
            for c, v in zip(colors, result.vehicles, strict=True)]
    clock = ax.set_title("", fontsize=9)
    ax.legend(loc="lower right", fontsize=7)
    end = max(result.end_time, 1e-9)
    times = np.linspace(0.0, end, frames)
    history: list[np.ndarray] = []

    def draw(k: int) -> list[Artist]:
        t = times[k]
        pos = positions_at(result, t)
        history.append(pos)
        trail = np.array(history)
        for i, (dot, line) in enumerate(zip(dots, trails, strict=True)):
            dot.set_data([pos[i, 0]], [pos[i, 1]])
            line.set_data(trail[:, i, 0], trail[:, i, 1])
        for target, mark, label in zip(scenario.targets, marks, labels, strict=True):
            present = target.appears_at <= t
            c = captured.get(target.id)
            done = c is not None and c.time <= t
            mark.set_visible(present)
            label.set_visible(present)
            mark.set_markerfacecolor("tab:green" if done else "none")
            if c is not None and done:
                label.set_text(f"{target.id} captured t={c.time:.1f} p={c.probability:.2f}")
        clock.set_text(f"t = {t:6.2f}   reward so far "
                       f"{sum(c.reward for c in result.captures if c.time <= t):.2f}")
        return [*dots, *trails, *marks, *labels, clock]

    anim = FuncAnimation(fig, draw, frames=frames, blit=False)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".gif", dir=path.parent or ".")
    os.close(fd)
    try:
        anim.save(tmp, writer=PillowWriter(fps=fps), dpi=80)
        publish(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
