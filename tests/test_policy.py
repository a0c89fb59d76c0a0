"""The explicit-assignment baseline policy (``--policy assignment``)."""

from __future__ import annotations

import pytest
from conftest import make_scenario, target, vehicle

from crh_opt.api import simulate
from crh_opt.errors import OptionError


def test_flies_the_best_sequence_straight() -> None:
    """Two vehicles side by side, two targets ahead: visited in the planned order, p = p_max."""
    sc = make_scenario(vehicles=[vehicle("v1", 0, 0), vehicle("v2", 0, 1)],
                       targets=[target("a", 5, 0.5), target("b", 12, 0.5)])
    res = simulate(sc, policy="assignment")
    assert [c.target for c in res.captures] == ["a", "b"]
    assert all(c.probability == 1.0 for c in res.captures)
    assert res.captures[0].time == pytest.approx(5.0 - 0.1, abs=0.05)


def test_vehicle_near_target_waits_for_its_partner() -> None:
    """A vehicle starting next to the target loiters until the far one is within d*."""
    sc = make_scenario(vehicles=[vehicle("v1", 3.5, 0), vehicle("v2", -15, 0)],
                       targets=[target("a", 5, 0)])
    res = simulate(sc, policy="assignment")
    (c,) = res.captures
    assert c.probability == 1.0 and c.distance < 2.0
    assert c.time > 15.0  # it waited for the partner rather than capturing at t ~ 1.4


def test_replans_on_emerging_target_and_failure() -> None:
    """Appearances and failures trigger a new plan; one vehicle left flies to the nearest."""
    sc = make_scenario(
        vehicles=[vehicle("v1", 0, 0), vehicle("v2", 0, 2, fails_at=12.0)],
        targets=[target("a", 8, 1), target("b", 30, 1), target("c", 2, 10, appears_at=4.0)],
        capture={"d_star": 2.0, "p_max": 1.0, "p_min": 0.3, "decay": 2.0},
    )
    res = simulate(sc, policy="assignment")
    assert res.all_visited
    triggers = {s.trigger for s in res.steps}
    assert "appearance" in triggers and "failure" in triggers
    assert res.captures[-1].helper is None and res.captures[-1].probability == 0.3


def test_unknown_policy() -> None:
    """An unknown policy name is a one-line option error."""
    with pytest.raises(OptionError, match="unknown policy"):
        simulate(make_scenario(), policy="nope")
