"""Shared fixtures: small scenarios built in code, and the shipped scenario directory."""

from __future__ import annotations

import copy
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from crh_opt.model import Scenario, parse

os.environ.setdefault("MPLBACKEND", "Agg")  # plots are written in-process, headless

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"
DATA = Path(__file__).resolve().parent / "data"


def make_doc(
    vehicles: list[dict[str, Any]] | None = None,
    targets: list[dict[str, Any]] | None = None,
    **top: Any,
) -> dict[str, Any]:
    """A valid scenario document with overridable parts (2 vehicles, 1 target by default)."""
    doc: dict[str, Any] = {
        "format": "crh-scenario/1",
        "name": "test",
        "mission_time": 100.0,
        "vehicles": vehicles
        if vehicles is not None
        else [
            {"id": "v1", "position": [0.0, 0.0], "speed": 1.0},
            {"id": "v2", "position": [0.0, 4.0], "speed": 1.0},
        ],
        "targets": targets
        if targets is not None
        else [
            {
                "id": "t1",
                "position": [10.0, 0.0],
                "reward": 50.0,
                "deadline": 30.0,
                "alpha": 0.5,
                "beta": 0.1,
                "size": 0.1,
            },
        ],
        "capture": {"d_star": 2.0, "p_max": 1.0, "p_min": 0.0, "decay": 2.0},
        # The tests' missions are posed under the seed's rules unless they say otherwise (the
        # toolkit's default is `recommended`; test_scenario checks that).
        "controller": {"formulation": "paper"},
    }
    controller = {**doc["controller"], **top.pop("controller", {})}
    doc.update(top, controller=controller)
    return copy.deepcopy(doc)


def make_scenario(**kwargs: Any) -> Scenario:
    """`make_doc` parsed into a `Scenario`."""
    return parse(make_doc(**kwargs))


def target(tid: str, x: float, y: float, **kw: Any) -> dict[str, Any]:
    """A target dict with the paper's usual parameters."""
    d: dict[str, Any] = {
        "id": tid,
        "position": [x, y],
        "reward": 50.0,
        "deadline": 30.0,
        "alpha": 0.5,
        "beta": 0.1,
        "size": 0.1,
    }
    d.update(kw)
    return d


def vehicle(vid: str, x: float, y: float, **kw: Any) -> dict[str, Any]:
    """A vehicle dict with speed 1."""
    d: dict[str, Any] = {"id": vid, "position": [x, y], "speed": 1.0}
    d.update(kw)
    return d


@pytest.fixture
def shipped() -> list[Path]:
    """Every shipped scenario file."""
    return sorted(SCENARIOS.glob("*.json"))


@dataclass(frozen=True)
class CliRun:
    """Outcome of one in-process ``crh-opt`` call (the fields of a finished subprocess)."""

    returncode: int
    stdout: str
    stderr: str


@pytest.fixture
def cli(capsys: pytest.CaptureFixture[str]) -> Callable[..., CliRun]:
    """``cli(*args)`` runs ``crh_opt.cli.main(args)`` in this process and captures its output.

    A subprocess per call adds only interpreter start-up and numba cache loading; the few tests
    of the installed ``crh-opt`` command itself (exit status, no traceback) use a real one. An
    exception escaping ``main`` fails the test with its traceback, which is stricter than a
    subprocess test's "no Traceback on stderr".
    """
    from crh_opt.cli import main

    def run(*args: str) -> CliRun:
        capsys.readouterr()
        try:
            code = main(list(args))
        except SystemExit as exc:  # argparse: usage errors and --help
            code = exc.code if isinstance(exc.code, int) else int(exc.code is not None)
        out, err = capsys.readouterr()
        return CliRun(code, out, err)

    return run


def assert_clean_error(run: CliRun, *words: str) -> None:
    """Exit 2, one line on stderr naming the problem (every one of ``words``), no traceback."""
    assert run.returncode == 2, run.stderr
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in run.stderr, run.stderr
    for w in words:
        assert w in lines[0], lines[0]


def pytest_configure(config: pytest.Config) -> None:
    """Before the xdist workers of a whole-suite run start, compile the kernels once
    (`helpers.warm`: two processes, one kernel group each), so that the workers load them
    instead of both compiling the same ones; targeted and single-process runs skip this."""
    import subprocess
    import sys
    import time

    numprocesses = getattr(config.option, "numprocesses", None)
    if hasattr(config, "workerinput") or not numprocesses:
        return
    if config.args_source is not pytest.Config.ArgsSource.TESTPATHS and not all(
            Path(a).resolve() == ROOT / "tests" for a in config.args):
        return
    started = time.perf_counter()
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(ROOT), str(ROOT / "tests"), *filter(None, [os.environ.get("PYTHONPATH")])])}
    procs = [subprocess.Popen([sys.executable, "-m", "helpers.warm", group], cwd=ROOT, env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
             for group in ("team", "rest")]
    failed = [err for p in procs for err in [p.communicate()[1]] if p.returncode]
    took = time.perf_counter() - started
    if took > 2.0 or failed:
        note = " (a warm-up task failed; the tests will say why)" if failed else ""
        sys.stderr.write(f"tests/conftest.py: kernels compiled or loaded in {took:.0f} s{note}\n")
