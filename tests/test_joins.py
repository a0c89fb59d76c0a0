"""A joining vehicle's trajectory starts at its join instant, where it joined."""

from __future__ import annotations

import pytest
from conftest import make_scenario, target, vehicle

import crh_opt
from crh_opt.workflow.metrics import path_lengths


def test_the_join_instant_holds_the_joining_vehicle() -> None:
    sc = make_scenario(vehicles=[vehicle("v1", 0, 0), vehicle("v2", 0, 4),
                                 vehicle("v3", 3, 8, appears_at=10.0)],
                       targets=[target("t1", 30, 0), target("t2", 25, 9)], mission_time=80.0)
    res = crh_opt.simulate(sc)
    assert res.joins == {"v3": 10.0}
    k = res.times.index(10.0)
    assert res.positions[k][2] == (3.0, 8.0)
    assert all(row[2] is None for row in res.positions[:k])
    # The first leg is flown from there: the distance counts it.
    nxt = res.positions[k + 1][2]
    assert nxt is not None
    leg = ((nxt[0] - 3.0) ** 2 + (nxt[1] - 8.0) ** 2) ** 0.5
    assert leg == pytest.approx(res.times[k + 1] - 10.0, rel=1e-9)  # speed 1
    assert path_lengths(res)[2] >= leg


def test_a_vehicle_failing_at_an_instant_keeps_its_position_in_that_row() -> None:
    sc = make_scenario(vehicles=[vehicle("v1", 0, 0), vehicle("v2", 0, 4, fails_at=5.0)],
                       targets=[target("t1", 30, 0)], mission_time=40.0)
    res = crh_opt.simulate(sc)
    k = res.times.index(5.0)
    assert res.positions[k][1] is not None and res.positions[k + 1][1] is None
