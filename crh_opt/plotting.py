"""Trajectory figures in the style of the paper's Figs. 3-4 (headless: no pyplot, no display)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from crh_opt.errors import OptionError
from crh_opt.fileio import atomic_write
from crh_opt.result import MissionResult
from crh_opt.scenario import Scenario

FORMATS = {".png": "png", ".svg": "svg"}


# Above this many targets only capture times are written next to them.
LABEL_LIMIT = 12


def trajectory_figure(scenario: Scenario, result: MissionResult) -> Figure:
    """Draw each vehicle's path, the targets (id and R_max), emerging targets' times and captures.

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
    rows = result.positions
    for i, vid in enumerate(result.vehicles):
        pts = np.array([r[i] for r in rows if r[i] is not None], dtype=float).reshape(-1, 2)
        if len(pts) == 0:
            continue
        (line,) = ax.plot(pts[:, 0], pts[:, 1], "-", lw=1.4, label=f"vehicle {vid}")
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
    captured = {c.target: c for c in result.captures}
    for t in scenario.targets:
        emerging = t.appears_at > 0
        ax.plot(
            *t.position,
            marker="D" if emerging else "s",
            ms=7,
            mfc="none",
            mec="tab:red" if emerging else "k",
            mew=1.5,
            ls="none",
        )
        label = f"{t.id} (R={t.reward:g})"
        if emerging:
            label += f"\nappears t={t.appears_at:g}"
        c = captured.get(t.id)
        if c is not None:
            label += f"\ncaptured t={c.time:.1f}, p={c.probability:.2f}"
        if len(scenario.targets) <= LABEL_LIMIT:
            ax.annotate(label, t.position, fontsize=7, xytext=(6, 4), textcoords="offset points")
        elif c is not None:  # team scale: labels would cover the map; the time says enough
            ax.annotate(f"{c.time:.0f}", t.position, fontsize=6, xytext=(4, 3),
                        textcoords="offset points")
    ax.margins(0.08)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    done = "-" if result.completion_time is None else f"{result.completion_time:.1f}"
    ax.set_title(
        f"{scenario.name}: expected reward {result.total_reward:.2f}, "
        f"{len(result.captures)}/{len(scenario.targets)} captured, completion {done}",
        fontsize=9,
    )
    return fig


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
