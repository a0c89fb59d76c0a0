"""Plots and animations of the mission-model features.

The modules: `crh_opt.render.plotting`, `crh_opt.render.animation`.

Moving targets are drawn with their recorded tracks, vanished targets in grey, vehicles that
join from where and when they join, captures by teams of b > 2 with lines to the team; a
scenario without these features gets none of the new artists. The missions are flown by a
fixed-heading policy, so every number checked is known in advance.
"""

from __future__ import annotations

import math
from typing import Any

import matplotlib
import numpy as np
import pytest
from conftest import make_doc, target, vehicle
from helpers.fixed import FixedHeadings
from matplotlib.colors import to_rgba
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from PIL import Image

from crh_opt.model import Scenario, parse
from crh_opt.render.animation import animation_frames, positions_at, save_animation
from crh_opt.render.plotting import TIME_GID, VANISHED_COLOR, time_step, trajectory_figure
from crh_opt.sim.result import MissionResult
from crh_opt.sim.simulator import run_mission

matplotlib.use("Agg")


def fly(doc: dict[str, Any], headings: list[float]) -> tuple[Scenario, MissionResult]:
    """Parse ``doc`` and fly it with fixed headings."""
    sc = parse(doc)
    return sc, run_mission(sc, FixedHeadings(headings))


def by_gid(fig: Figure, gid: str) -> Line2D:
    """The one line of the figure's first axes with this gid."""
    (line,) = [ln for ln in fig.axes[0].get_lines() if ln.get_gid() == gid]
    return line


def line_xy(line: Line2D) -> np.ndarray:
    """A line's data as (K, 2)."""
    return np.column_stack([np.asarray(line.get_xdata(), dtype=float),
                            np.asarray(line.get_ydata(), dtype=float)])


def legend_texts(fig: Figure) -> list[str]:
    """The entries of the first axes' legend."""
    legend = fig.axes[0].get_legend()
    return [t.get_text() for t in legend.get_texts()]


def annotations(fig: Figure) -> list[str]:
    """The texts of every annotation on the first axes."""
    return [c.get_text() for c in fig.axes[0].texts]


def head_on() -> dict[str, Any]:
    """A target flying at the pair at 0.5 (met at 9.9 / 1.5) beside a still one."""
    return make_doc(vehicles=[vehicle("v1", 0, 0), vehicle("v2", 0, 1)],
                    targets=[target("t1", 10, 0, motion={"velocity": [-0.5, 0.0]}),
                             target("t2", 3, 40)], mission_time=20.0)


# -- static figures ----------------------------------------------------------------------------


def test_track_line_is_the_recorded_track_of_a_target_never_caught() -> None:
    """A moving target nobody reaches: its track line is its whole recorded track, bend included,
    and the dot at its end is where it was when the mission ended."""
    path = [{"time": 3.0, "position": [20.0, 10.0]}, {"time": 7.0, "position": [25.0, 10.0]}]
    sc, res = fly(make_doc(targets=[target("t1", 20, 20, motion={"path": path})],
                           mission_time=12.0), [math.pi, math.pi])
    assert res.captures == () and res.end_time == 12.0
    fig = trajectory_figure(sc, res)
    recorded = np.array([row[0] for row in res.target_tracks])
    assert np.array_equal(line_xy(by_gid(fig, "track:t1")), recorded)
    assert [20.0, 10.0] in recorded.tolist() and [25.0, 10.0] in recorded.tolist()
    assert line_xy(by_gid(fig, "track-end:t1")).tolist() == [[25.0, 10.0]]
    assert "target track" in legend_texts(fig)


def test_track_of_an_emerging_target_runs_from_its_appearance_to_its_capture() -> None:
    """A target that appears at t = 2 and is then met head-on: the track is the recorded rows
    from t = 2 to the capture, starting at its given position, ending where it was caught."""
    doc = head_on()
    doc["targets"][0]["appears_at"] = 2.0
    sc, res = fly(doc, [0.0, 0.0])
    (c,) = [c for c in res.captures if c.target == "t1"]
    assert c.time == pytest.approx(2.0 + (10.0 - 0.1 - 2.0) / 1.5, abs=1e-12)
    line = line_xy(by_gid(trajectory_figure(sc, res), "track:t1"))
    times = np.asarray(res.times)
    keep = (times >= 2.0) & (times <= c.time)
    assert np.array_equal(line, np.array([row[0] for row in res.target_tracks])[keep])
    assert line[0].tolist() == [10.0, 0.0]
    assert line[-1] == pytest.approx([10.0 - 0.5 * (c.time - 2.0), 0.0], abs=1e-12)
    assert len(line) < len(res.times)  # the rows before it appeared are left out


def test_vanished_target_uses_the_vanished_style() -> None:
    """A target that disappears unvisited is a hollow grey marker, labelled with the time it
    vanished and named in the legend; a moving one's track stops where it vanished."""
    sc, res = fly(make_doc(targets=[target("t1", 10, 0, disappears_at=5.0,
                                           motion={"velocity": [0.0, 0.5]}),
                                    target("t2", 3, 0)]), [0.0, 0.0])
    assert res.vanished == {"t1": 5.0}
    fig = trajectory_figure(sc, res)
    mark = by_gid(fig, "vanished:t1")
    assert to_rgba(mark.get_markeredgecolor()) == to_rgba(VANISHED_COLOR)
    assert mark.get_markerfacecolor() == "none"
    assert line_xy(mark).tolist() == [[10.0, 0.0]]
    assert any("vanished at t=5" in text for text in annotations(fig))
    assert "vanished target" in legend_texts(fig)
    assert line_xy(by_gid(fig, "track:t1"))[-1].tolist() == [10.0, 2.5]
    # The captured target is drawn as before: no vanished style.
    assert not [ln for ln in fig.axes[0].get_lines() if ln.get_gid() == "vanished:t2"]


def test_joining_vehicle_line_starts_at_its_join_position() -> None:
    """A vehicle joining at t = 4 is first recorded at its join instant, where it joined; its
    line is its recorded rows from there, with a "joins" note."""
    sc, res = fly(make_doc(vehicles=[vehicle("v1", 0, 0), vehicle("v2", 0, 1, appears_at=4.0)],
                           targets=[target("t1", 10, 0)]), [0.0, 0.0])
    assert res.joins == {"v2": 4.0}
    fig = trajectory_figure(sc, res)
    (line,) = [ln for ln in fig.axes[0].get_lines() if ln.get_label() == "vehicle v2"]
    xy = line_xy(line)
    recorded = [row[1] for row in res.positions if row[1] is not None]
    assert xy.tolist() == [list(p) for p in recorded]
    assert list(recorded[0]) == [0.0, 1.0]  # the join instant's row
    assert res.times[[row[1] for row in res.positions].index(recorded[0])] == 4.0
    assert line_xy(by_gid(fig, "join:v2")).tolist() == [[0.0, 1.0]]
    assert "joins t=4" in annotations(fig)


def test_team_of_three_capture_is_marked() -> None:
    """A b = 3 capture draws a line from the target to each member where it was at the capture,
    and says "team of 3" in the legend and the target's label."""
    doc = make_doc(vehicles=[vehicle("v1", 0, 0), vehicle("v2", 0, 1.5), vehicle("v3", 0, -4)],
                   targets=[target("t1", 10, 0, team_size=3)])
    sc, res = fly(doc, [0.0, 0.0, 0.0])
    (c,) = res.captures
    assert c.team == ("v1", "v2", "v3") and c.time == pytest.approx(9.9)
    fig = trajectory_figure(sc, res)
    for vid, y in (("v1", 0.0), ("v2", 1.5), ("v3", -4.0)):
        xy = line_xy(by_gid(fig, f"team:t1:{vid}"))
        assert xy[0].tolist() == [10.0, 0.0]
        assert xy[1] == pytest.approx([9.9, y], abs=1e-12)
    assert legend_texts(fig).count("team of 3") == 1
    assert any("team of 3: v1, v2, v3" in text for text in annotations(fig))


def test_a_moving_target_is_labelled_where_it_was_captured() -> None:
    """A moving target caught head-on: a star where it was (its track's end), its label with
    the capture there, and "(start)" where it appeared; not the capture caption at its start."""
    sc, res = fly(head_on(), [0.0, 0.0])
    assert [c.target for c in res.captures].count("t1") == 1
    fig = trajectory_figure(sc, res)
    star = line_xy(by_gid(fig, "captured-at:t1"))
    assert star[0] == pytest.approx(line_xy(by_gid(fig, "track:t1"))[-1], abs=1e-12)
    texts = {t.get_text(): t.xy for t in fig.axes[0].texts}
    (label,) = [k for k in texts if k.startswith("t1 (R=") and "captured" in k]
    assert np.asarray(texts[label]) == pytest.approx(star[0], abs=1e-12)
    assert np.asarray(texts["t1 (start)"]).tolist() == [10.0, 0.0]
    assert "moving target captured" in legend_texts(fig)


def test_time_marks_are_where_the_vehicles_were_at_round_times() -> None:
    """Each path carries dots at the multiples of a round interval (1, 2 or 5 times a power
    of ten, about a tenth of the mission), each where the vehicle was then."""
    assert [time_step(t) for t in (9.9, 42.0, 0.7, 130.0)] == [1.0, 5.0, 0.1, 20.0]
    sc, res = fly(make_doc(targets=[target("t1", 10, 0)]), [0.0, math.pi / 2])
    fig = trajectory_figure(sc, res)
    marks = [line_xy(ln) for ln in fig.axes[0].get_lines() if ln.get_gid() == TIME_GID]
    step = time_step(res.end_time)
    times = np.arange(0.0, res.end_time + 1e-12, step)
    for mark, (x0, y0), (dx, dy) in zip(marks, sc.vehicle_positions, ((1, 0), (0, 1)),
                                         strict=True):
        assert mark == pytest.approx(np.column_stack([x0 + dx * times, y0 + dy * times]))
    assert {t.get_text() for t in fig.axes[0].texts} >= {f"{t:g}" for t in times}


def test_plain_scenario_gets_none_of_the_new_artists() -> None:
    """Without moving, vanishing or b > 2 targets and joining vehicles nothing new is drawn:
    no artist with a gid, only the vehicles in the legend, the same line count as before
    (a path and a start marker per vehicle, a marker per target)."""
    sc, res = fly(make_doc(targets=[target("t1", 10, 0), target("t2", 4, 6, appears_at=1.0)]),
                  [0.0, 0.0])
    fig = trajectory_figure(sc, res)
    lines = fig.axes[0].get_lines()
    assert all(ln.get_gid() in (None, TIME_GID) for ln in lines)
    assert legend_texts(fig) == ["vehicle v1", "vehicle v2"]
    # A path, a start marker and the time marks per vehicle, a marker per target.
    assert len(lines) == 3 * 2 + 2
    anim, _, _ = animation_frames(sc, res, frames=3)
    assert all(ln.get_gid() is None for ln in anim.axes[0].get_lines())


# -- animations --------------------------------------------------------------------------------


def test_positions_at_places_a_joining_vehicle_at_its_join_point() -> None:
    """A joining vehicle is absent before its join time, at its join position then, and moves
    on linearly to its next recorded row; the result's own join row gives the same without
    the scenario."""
    sc, res = fly(make_doc(vehicles=[vehicle("v1", 0, 0), vehicle("v2", 0, 1, appears_at=4.0)],
                           targets=[target("t1", 10, 0)]), [0.0, 0.0])
    assert np.isnan(positions_at(res, 3.9, sc)[1]).all()
    assert positions_at(res, 4.0, sc)[1].tolist() == [0.0, 1.0]
    t1 = res.times[res.times.index(4.0) + 1]
    mid = 0.5 * (4.0 + t1)
    assert positions_at(res, mid, sc)[1] == pytest.approx([mid - 4.0, 1.0], abs=1e-12)
    assert positions_at(res, mid)[1] == pytest.approx([mid - 4.0, 1.0], abs=1e-12)
    assert np.isnan(positions_at(res, 3.9)[1]).all()
    assert positions_at(res, mid)[0] == pytest.approx(positions_at(res, mid, sc)[0])


def test_animation_moves_the_target_marker_along_its_track() -> None:
    """Each frame puts a moving target's marker where the scenario says it is at that time
    (linear between recorded rows is exact), and holds it at the capture point afterwards."""
    sc, res = fly(head_on(), [0.0, 0.0])
    (c,) = [c for c in res.captures if c.target == "t1"]
    fig, draw, times = animation_frames(sc, res, frames=9)
    mark = by_gid(fig, "target:t1")
    for k, t in enumerate(times):
        draw(k)
        want = sc.target_positions_at(min(float(t), c.time))[0]
        assert line_xy(mark)[0] == pytest.approx(want, abs=1e-12), t
        trail = line_xy(by_gid(fig, "track:t1"))
        assert trail[0].tolist() == [10.0, 0.0] and trail[-1] == pytest.approx(want, abs=1e-12)
    assert times[-1] > c.time and mark.get_markerfacecolor() == "tab:green"


def test_animation_greys_a_target_when_it_vanishes() -> None:
    """A vanished target's marker turns grey from its disappearance on, with a label saying so."""
    sc, res = fly(make_doc(targets=[target("t1", 10, 0, disappears_at=5.0),
                                    target("t2", 3, 0)]), [0.0, 0.0])
    fig, draw, times = animation_frames(sc, res, frames=6)
    mark = by_gid(fig, "target:t1")
    label = next(a for a in fig.axes[0].texts if a.get_text().startswith("t1"))
    for k, t in enumerate(times):
        draw(k)
        gone = t >= 5.0
        want = VANISHED_COLOR if gone else "k"
        assert to_rgba(mark.get_markeredgecolor()) == to_rgba(want), t
        assert ("vanished at t=5" in label.get_text()) == gone


def test_gif_of_a_moving_target_mission(tmp_path: Any) -> None:
    """A small mission with a moving target, a vanishing one and a joining vehicle renders
    to a non-empty GIF with one frame per requested frame."""
    doc = head_on()
    doc["vehicles"].append(vehicle("v3", 0, -2, appears_at=1.5))
    doc["targets"].append(target("t3", 30, 30, disappears_at=3.0))
    sc, res = fly(doc, [0.0, 0.0, 0.0])
    assert res.target_tracks and res.joins and res.vanished
    out = tmp_path / "mission.gif"
    save_animation(sc, res, out, frames=7, fps=5)
    assert out.stat().st_size > 0
    with Image.open(out) as gif:
        assert gif.format == "GIF" and gif.n_frames == 7
