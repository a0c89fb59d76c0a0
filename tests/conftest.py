"""Shared fixtures: small scenarios built in code, and the shipped scenario directory."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import pytest

from crh_opt.scenario import Scenario, parse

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
    }
    doc.update(top)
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
