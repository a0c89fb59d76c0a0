"""Progress bars of `simulate`, `table` and `bound`, and what each writes when Ctrl-C stops it.

The bar goes to stderr only when stderr is a terminal (forced here by patching
``sys.stderr.isatty``) and never with ``--no-progress``. Ctrl-C is simulated by a policy, an
``on_step`` hook or a bound method raising KeyboardInterrupt part-way through.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import SCENARIOS, CliRun, make_doc, make_scenario, target, vehicle

import crh_opt
from crh_opt.cli.common import is_interrupt
from crh_opt.crh.controller import CRHController
from crh_opt.sim import RunControl
from crh_opt.sim.result import MissionResult, result_from_dict

Cli = Callable[..., CliRun]
FIG3 = str(SCENARIOS / "paper_fig3.json")
FIG4 = str(SCENARIOS / "paper_fig4.json")
FAST = ("--solver-opt", "resolution=12")


@pytest.fixture
def tiny(tmp_path: Path) -> list[str]:
    """Two small scenario files, ``tiny_a`` and ``tiny_b`` (2 vehicles, 3 targets)."""
    paths = []
    for name, y in (("tiny_a", 4.0), ("tiny_b", 6.0)):
        doc = make_doc(vehicles=[vehicle("v1", 0, 0), vehicle("v2", 0, y)],
                       targets=[target("t1", 10, 0), target("t2", 5, 8), target("t3", 12, 9)],
                       name=name, mission_time=40.0)
        path = tmp_path / f"{name}.json"
        path.write_text(json.dumps(doc))
        paths.append(str(path))
    return paths


def force_terminal(monkeypatch: pytest.MonkeyPatch) -> None:
    """Make the captured stderr claim to be a terminal (call it in the test body: capsys only
    puts its stream in place for the test's call phase)."""
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)


def interrupt_decide(monkeypatch: pytest.MonkeyPatch, after: int,
                     scenario: str | None = None) -> list[int]:
    """Make `CRHController.decide` raise KeyboardInterrupt on its call number ``after + 1``.

    Only calls for the scenario named ``scenario`` count (all when None). Returns the list the
    wrapper appends to on each counted call.
    """
    calls: list[int] = []
    original = CRHController.decide

    def decide(self: CRHController, state: Any) -> Any:
        if scenario is None or self.scenario.name == scenario:
            calls.append(1)
            if len(calls) > after:
                raise KeyboardInterrupt
        return original(self, state)

    monkeypatch.setattr(CRHController, "decide", decide)
    return calls


def commands(tiny: list[str], tmp_path: Path) -> dict[str, list[str]]:
    """A short run of each command with a progress bar."""
    return {
        "simulate": ["simulate", tiny[0], *FAST, "--json", "--no-timing"],
        "table": ["table", *tiny, *FAST, "--out", str(tmp_path / "rep")],
        "bound": ["bound", FIG3, "--method", "all", "--no-timing"],
    }


# -- the bar ---------------------------------------------------------------------------------


@pytest.mark.parametrize("command", ["simulate", "table", "bound"])
def test_no_bar_when_stderr_is_not_a_terminal(command: str, cli: Cli, tiny: list[str],
                                              tmp_path: Path) -> None:
    """With stderr captured (not a terminal) the command writes nothing at all to stderr."""
    run = cli(*commands(tiny, tmp_path)[command])
    assert run.returncode == 0, run.stderr
    assert run.stderr == ""


@pytest.mark.parametrize("command", ["simulate", "table", "bound"])
def test_bar_on_a_terminal_and_off_with_no_progress(command: str, cli: Cli, tiny: list[str],
                                                    tmp_path: Path,
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    """On a terminal a tqdm bar goes to stderr (stdout unchanged); --no-progress turns it off."""
    force_terminal(monkeypatch)
    argv = commands(tiny, tmp_path)[command]
    shown = cli(*argv)
    assert shown.returncode == 0, shown.stderr
    assert "100%" in shown.stderr or "%|" in shown.stderr, shown.stderr
    quiet = cli(*argv, "--no-progress")
    assert quiet.returncode == 0 and quiet.stderr == ""
    if command != "table":  # table's stdout names its own command line, which differs
        assert shown.stdout.replace("\r", "") == quiet.stdout


def test_simulate_bar_counts_mission_time_and_steps(cli: Cli, tiny: list[str],
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    """The simulate bar runs over mission time (t=.../40), shows the steps taken, and its last
    line the end reason; the step count matches the result."""
    force_terminal(monkeypatch)
    run = cli("simulate", tiny[0], *FAST, "--json", "--no-timing")
    assert run.returncode == 0, run.stderr
    doc = json.loads(run.stdout)
    last = run.stderr.replace("\r", "\n").strip().splitlines()[-1]
    assert "/40 " in last and f"{doc['stats']['steps']} steps, {doc['end_reason']}" in last


def test_bound_single_method_has_no_bar(cli: Cli, monkeypatch: pytest.MonkeyPatch) -> None:
    """One bound method is one unit of work: no bar even on a terminal."""
    force_terminal(monkeypatch)
    run = cli("bound", FIG3, "--method", "assignment")
    assert run.returncode == 0 and run.stderr == ""


# -- Ctrl-C: simulate ------------------------------------------------------------------------


def test_simulate_ctrl_c_writes_the_steps_done(cli: Cli, tiny: list[str], tmp_path: Path,
                                               monkeypatch: pytest.MonkeyPatch) -> None:
    """Ctrl-C after 3 steps: the JSON and the plot are written as for a finished run, with
    end_reason interrupted and the 3 steps; the file loads back; exit 130 and one line on
    stderr saying what was written where."""
    interrupt_decide(monkeypatch, after=3)
    out, plot = tmp_path / "run.json", tmp_path / "run.png"
    run = cli("simulate", tiny[0], *FAST, "--json", "--out", str(out), "--plot", str(plot))
    assert run.returncode == 130
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("crh-opt: interrupted; wrote the 3 steps")
    assert str(out) in lines[0] and str(plot) in lines[0]
    doc = json.loads(out.read_text())
    assert doc["end_reason"] == "interrupted" and doc["stats"]["steps"] == len(doc["steps"]) == 3
    assert plot.stat().st_size > 0
    back = crh_opt.load_result(out)
    assert back.end_reason == "interrupted" and len(back.steps) == 3
    assert len(back.times) == len(back.positions) and back.times[-1] == back.end_time
    assert back.to_json() == out.read_text()


def test_simulate_ctrl_c_summary_says_interrupted(cli: Cli, tiny: list[str],
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    """The text summary of an interrupted run names the end reason; stdout is the output."""
    interrupt_decide(monkeypatch, after=2)
    run = cli("simulate", tiny[0], *FAST)
    assert run.returncode == 130
    assert "(interrupted)" in run.stdout.splitlines()[2]
    assert run.stderr.strip().endswith("to stdout")


def test_simulate_ctrl_c_inside_a_compiled_kernel(cli: Cli, tiny: list[str], tmp_path: Path,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    """Ctrl-C that a numba kernel turns into SystemError is still an interrupt (exit 130, one
    line, the mission so far written), not a traceback; a SystemError of any other cause is
    not."""

    def decide(self: CRHController, state: Any) -> Any:
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as exc:
            raise SystemError("CPUDispatcher returned a result with an exception set") from exc

    monkeypatch.setattr(CRHController, "decide", decide)
    run = cli("simulate", tiny[0], *FAST, "--out", str(tmp_path / "s.txt"))
    assert run.returncode == 130 and run.stderr.startswith("crh-opt: interrupted")
    assert len(run.stderr.splitlines()) == 1 and (tmp_path / "s.txt").exists()
    assert not is_interrupt(SystemError("other")) and is_interrupt(KeyboardInterrupt())


def test_api_on_step_reports_progress_and_can_interrupt(tiny: list[str]) -> None:
    """`crh_opt.simulate(control=RunControl(on_step=...))` calls the hook after every step with
    the mission time reached and the step count; a hook raising KeyboardInterrupt ends the
    mission there."""
    seen: list[tuple[float, int]] = []
    full = crh_opt.simulate(tiny[0], control=RunControl(on_step=lambda t, k: seen.append((t, k))))
    assert [k for _, k in seen] == list(range(1, len(full.steps) + 1))
    assert [t for t, _ in seen] == sorted(t for t, _ in seen) and seen[-1][0] == full.end_time

    def hook(t: float, k: int) -> None:
        if k == 2:
            raise KeyboardInterrupt

    part = crh_opt.simulate(tiny[0], control=RunControl(on_step=hook))
    assert part.end_reason == "interrupted"
    assert [s.headings for s in part.steps] == [s.headings for s in full.steps[:2]]
    assert part.end_time == seen[1][0] and len(part.times) == len(part.positions) == 3


# -- Ctrl-C: run_mission ---------------------------------------------------------------------


class _Stop:
    """A policy wrapper that raises KeyboardInterrupt at its call number ``at + 1``."""

    name = "crh"

    def __init__(self, inner: Any, at: int) -> None:
        self.inner, self.at, self.calls = inner, at, 0

    def decide(self, state: Any) -> Any:
        self.calls += 1
        if self.calls > self.at:
            raise KeyboardInterrupt
        return self.inner.decide(state)


def _crh(sc: Any) -> CRHController:
    from crh_opt.crh.solving import make_solver

    return CRHController(sc, make_solver("grid", {"resolution": 12}))


def _assert_consistent(res: MissionResult) -> None:
    assert res.end_reason == "interrupted"
    assert len(res.times) == len(res.positions) >= 1
    assert all(len(row) == len(res.vehicles) for row in res.positions)
    # end_time is the instant reached: after a trimmed row it is later than the last row.
    assert list(res.times) == sorted(res.times) and res.times[-1] <= res.end_time
    assert all(s.time <= res.end_time for s in res.steps)
    assert all(c.time <= res.end_time for c in res.captures)
    back = result_from_dict(json.loads(res.to_json()))  # the reader's own checks pass
    assert back.to_json() == res.to_json()


def test_run_mission_interrupted_between_steps_is_consistent() -> None:
    """Interrupted by the policy at step 4: 3 steps, one trajectory row per step plus the
    start, times and positions of equal length, ending at end_time, and it round-trips."""
    from crh_opt.sim.simulator import run_mission

    sc = make_scenario(targets=[target("t1", 10, 0), target("t2", 5, 8), target("t3", 12, 9)])
    res = run_mission(sc, _Stop(_crh(sc), 3), control=RunControl(max_steps=100))
    _assert_consistent(res)
    assert len(res.steps) == 3 and len(res.times) == 4 and res.times[-1] == res.end_time


def test_run_mission_interrupted_mid_row_is_trimmed(monkeypatch: pytest.MonkeyPatch) -> None:
    """Interrupted inside a step, after the row's time is appended and before its positions:
    the half-written row is dropped, so times and positions still have equal length."""
    from crh_opt.sim import simulator

    original = simulator._Mission._record_row
    calls: list[int] = []

    def record_row(self: Any) -> None:
        calls.append(1)
        if len(calls) == 3:
            self.times.append(self.t)
            raise KeyboardInterrupt
        original(self)

    monkeypatch.setattr(simulator._Mission, "_record_row", record_row)
    sc = make_scenario(targets=[target("t1", 10, 0), target("t2", 5, 8), target("t3", 12, 9)])
    control = RunControl(max_steps=100)
    res = simulator.run_mission(sc, _crh(sc), rng=np.random.default_rng(0), control=control)
    _assert_consistent(res)
    assert len(res.times) == 2 and len(res.steps) == 1


# -- Ctrl-C: table ---------------------------------------------------------------------------


@pytest.mark.parametrize("formulations", [[], ["--formulation", "paper,consistent"]])
def test_table_ctrl_c_writes_the_rows_done(formulations: list[str], cli: Cli, tiny: list[str],
                                           tmp_path: Path,
                                           monkeypatch: pytest.MonkeyPatch) -> None:
    """Ctrl-C in the second scenario's mission (which the simulator catches and returns as an
    interrupted mission): the first row only is written, each file marked interrupted (note in
    Markdown and LaTeX, a comment line in CSV, "interrupted": true in JSON); exit 130."""
    interrupt_decide(monkeypatch, after=2, scenario="tiny_b")
    rep = tmp_path / "rep"
    run = cli("table", *tiny, *FAST, *formulations, "--out", str(rep))
    assert run.returncode == 130
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("crh-opt: interrupted; wrote the 1 of 2")
    note = "Interrupted (Ctrl-C): 1 of 2 scenarios done"
    doc = json.loads((rep / "table1.json").read_text())
    assert doc["interrupted"] is True and doc["scenarios_planned"] == 2
    assert [r["scenario"] for r in doc["rows"]] == ["tiny_a"]
    assert doc["format"] == ("crh-table-multi/1" if formulations else "crh-table/1")
    md = (rep / "table1.md").read_text()
    assert note in md and "tiny_a" in md and "tiny_b" not in md and note in run.stdout
    tex = (rep / "table1.tex").read_text().splitlines()
    assert tex[1].startswith(f"% {note}")
    csv_lines = (rep / "table1.csv").read_text().splitlines()
    assert csv_lines[0].startswith(f"# {note}") and len(csv_lines) == 3
    assert (rep / "table1.png").stat().st_size > 0


def test_table_ctrl_c_before_any_row_writes_nothing(cli: Cli, tiny: list[str], tmp_path: Path,
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    """Ctrl-C in the first mission: no table files (an earlier table is not overwritten by an
    empty one), exit 130 and one line saying so."""
    interrupt_decide(monkeypatch, after=1)
    rep = tmp_path / "rep"
    run = cli("table", *tiny, *FAST, "--out", str(rep))
    assert run.returncode == 130 and "nothing written" in run.stderr
    assert list(rep.iterdir()) == []


def test_finished_table_is_not_marked(cli: Cli, tiny: list[str], tmp_path: Path) -> None:
    """A table that ran to the end carries no interrupted marks (its files are unchanged)."""
    rep = tmp_path / "rep"
    assert cli("table", *tiny, *FAST, "--out", str(rep)).returncode == 0
    assert "interrupted" not in json.loads((rep / "table1.json").read_text())
    assert not (rep / "table1.csv").read_text().startswith("#")
    assert "Interrupted" not in (rep / "table1.md").read_text()


# -- Ctrl-C: bound ---------------------------------------------------------------------------


def interrupt_method(monkeypatch: pytest.MonkeyPatch, method: str, compiled: bool) -> None:
    """Make `crh-opt bound` see Ctrl-C when it starts ``method`` (as a numba kernel would
    report it when ``compiled``)."""
    from crh_opt.workflow import bounding

    original = bounding.compute_bound

    def compute(sc: Any, name: str, *args: Any) -> Any:
        if name == method:
            if not compiled:
                raise KeyboardInterrupt
            try:
                raise KeyboardInterrupt
            except KeyboardInterrupt as exc:
                raise SystemError("returned a result with an exception set") from exc
        return original(sc, name, *args)

    monkeypatch.setattr(bounding, "compute_bound", compute)


@pytest.mark.parametrize("compiled", [False, True])
def test_bound_ctrl_c_prints_the_bounds_done(compiled: bool, cli: Cli,
                                             monkeypatch: pytest.MonkeyPatch) -> None:
    """Ctrl-C while lp runs: the JSON holds exhaustive and assignment, the tightest of them,
    "interrupted": true and the methods not run; the text says so too; exit 130."""
    interrupt_method(monkeypatch, "lp", compiled)
    run = cli("bound", FIG4, "--json", "--no-timing")
    assert run.returncode == 130
    assert run.stderr.strip().splitlines() == [
        "crh-opt: interrupted; printed the 2 of 4 bounds finished so far (not run: lp, route)"]
    doc = json.loads(run.stdout)
    assert doc["interrupted"] is True and doc["methods_not_run"] == ["lp", "route"]
    assert [r["method"] for r in doc["results"]] == ["exhaustive", "assignment"]
    assert doc["bound"] == min(r["bound"] for r in doc["results"])
    text = cli("bound", FIG4)
    assert text.returncode == 130
    assert "interrupted (Ctrl-C): not run: lp, route" in text.stdout


def test_bound_ctrl_c_before_any_method_prints_nothing(cli: Cli,
                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    """Ctrl-C in the first method: nothing on stdout, exit 130, one line on stderr."""
    interrupt_method(monkeypatch, "exhaustive", compiled=False)
    run = cli("bound", FIG4, "--json")
    assert run.returncode == 130 and run.stdout == ""
    assert run.stderr.startswith("crh-opt: interrupted; no bound method finished")
