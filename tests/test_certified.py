"""The certified bound (`bounds.certified`): it must hold for every controller, exactly simulated.

The full attempt to break it (thousands of missions) is `benchmarks/bench_certified.py`; here a
smaller rotation over the families and controllers, a known answer, and its refusals.
"""

from __future__ import annotations

import dataclasses
import math

import pytest

import crh_opt
from bounds.certified import certified
from bounds.options import CertifiedOptions
from crh_opt.errors import OptionError
from crh_opt.model import parse
from crh_opt.workflow.bounding import compute_bound
from crh_opt.workflow.families import FAMILIES

CONTROLLERS = [("crh", "paper", "grid"), ("crh", "recommended", None), ("crh", "team", None),
               ("crh", "lookahead", None), ("crh", "paper", "multistart"),
               ("routing", None, None)]
# Vanishing targets and joining vehicles at 3 vehicles and 6 targets (the m3n6 families'
# size), so that the default run meets every feature quickly; the m4n16 families run with
# ``-m slow``.
SMALL = {
    f"m3n6-{kind}": dataclasses.replace(FAMILIES[f"m4n16-{kind}"], name=f"m3n6-{kind}",
                                        vehicles=3, targets=6, area=FAMILIES["m3n6-failures"].area,
                                        mission_time=150.0, **extra)
    for kind, extra in (("vanishing", {}), ("joining", {"joining": 1}))}
FAMILIES_TRIED = ["m2n1", "m2n4", "m2n6-emerging", "m3n6-failures", "m3n6-emerging-failures",
                  *SMALL, *[pytest.param(f, marks=pytest.mark.slow)
                            for f in ("m4n16-vanishing", "m4n16-joining")]]


@pytest.mark.parametrize("family", FAMILIES_TRIED)
def test_no_controller_exceeds_the_certified_bound(family: str) -> None:
    """Three missions per family (emerging targets, failures, vanishing targets, joining
    vehicles among them), each controller on one of them (two a mission, in turn): no expected
    reward above the bound. Every controller meets every family; the rest of the combinations
    are `benchmarks.bench_certified`'s (thousands of missions)."""
    per_mission = len(CONTROLLERS) // 3
    for seed in range(3):
        sc = (SMALL.get(family) or FAMILIES[family]).generate(seed)
        b = compute_bound(sc, "certified")
        assert b.ok, b.status
        for policy, formulation, solver in CONTROLLERS[seed * per_mission:
                                                       (seed + 1) * per_mission]:
            got = crh_opt.simulate(sc, solver, None, formulation, seed, policy=policy)
            assert got.total_reward <= b.bound * (1 + 1e-9), (policy, formulation, seed)


def test_no_controller_exceeds_it_with_teams_of_three() -> None:
    """Targets needing 3 vehicles (m6n16-b3): the team formulation and routing stay below."""
    sc = FAMILIES["m6n16-b3"].generate(0)
    b = compute_bound(sc, "certified")
    for policy, formulation in (("crh", "team"), ("routing", None)):
        got = crh_opt.simulate(sc, None, None, formulation, 0, policy=policy)
        assert got.total_reward <= b.bound * (1 + 1e-9)


def one_target(distance: float, helper: float, deadline: float = 100.0) -> dict:
    """Two vehicles on a line and one target: the lead ``distance`` away, the helper farther."""
    return {
        "format": "crh-scenario/1", "name": "one", "mission_time": 200.0,
        "vehicles": [{"id": "a", "position": [0.0, 0.0], "speed": 1.0},
                     {"id": "b", "position": [-helper, 0.0], "speed": 1.0}],
        "targets": [{"id": "t", "position": [distance, 0.0], "reward": 50.0,
                     "deadline": deadline, "alpha": 0.5, "beta": 0.1, "size": 0.5}],
        "capture": {"d_star": 2.0, "p_max": 1.0, "p_min": 0.0, "decay": 2.0},
    }


def test_known_answer_one_target() -> None:
    """One target 10.5 from the lead (disk radius 0.5): no capture before t = 10, so nothing
    can collect more than R(10) = 50 (1 - 0.5 * 10 / 100) = 47.5; the bound is within the
    slot rounding of it, and the simulated pair reaches it to the same tolerance."""
    sc = parse(one_target(10.5, 0.0))
    b = certified(sc)
    want = 50.0 * (1 - 0.5 * 10.0 / 100.0)
    assert want <= b.bound <= want * 1.01
    got = crh_opt.simulate(sc, None, None, "paper", 0)
    assert got.total_reward <= b.bound
    assert got.total_reward == pytest.approx(want, rel=0.01)


def test_a_far_helper_lowers_the_bound() -> None:
    """With the helper 30 behind, p_max needs it within about 2 of the target, which it cannot
    be before t = 28: the bound falls well below the lone lead's R(10)."""
    near = certified(parse(one_target(10.5, 0.0))).bound
    far = certified(parse(one_target(10.5, 30.0, deadline=20.0))).bound
    assert far < 0.8 * near


def test_moving_targets_are_refused() -> None:
    """A moving target: status unsupported, no number."""
    sc = FAMILIES["m4n16-moving"].generate(0)
    b = compute_bound(sc, "certified")
    assert b.bound is None and b.status.startswith("unsupported: moving targets")


def test_every_iterate_is_a_bound() -> None:
    """Stopping column generation after one iteration gives a larger, still valid bound."""
    sc = FAMILIES["m3n6-failures"].generate(1)
    full = certified(sc)
    one = certified(sc, CertifiedOptions(max_iterations=1))
    assert one.bound >= full.bound - 1e-9
    # The history is rounded to 6 decimals for the report.
    assert all(h >= full.info["lagrangian"] - 1e-6 for h in full.info["lagrangian_history"])
    assert math.isfinite(one.bound)


@pytest.mark.parametrize("bad, field", [({"slots": 3}, "slots"),
                                        ({"helper_levels": "0.2/0.5"}, "helper_levels"),
                                        ({"tail_tolerance": 0.0}, "tail_tolerance"),
                                        ({"smoothing": 1.0}, "smoothing"),
                                        ({"ng_size": 9}, "ng_size")])
def test_options_are_validated(bad: dict, field: str) -> None:
    """An impossible option: one OptionError naming it."""
    with pytest.raises(OptionError, match=field):
        CertifiedOptions(**bad)


def test_a_pair_bound_is_close_on_table_one() -> None:
    """Two vehicles: one path for the pair (Step 5). On the shipped Table I cases the bound is
    within 15 % of the recommended controller's reward, and above it."""
    from pathlib import Path

    from crh_opt.model import load_scenario

    for k in range(1, 6):
        sc = load_scenario(Path(__file__).parent.parent / "scenarios" / f"table1_case{k}.json")
        b = certified(sc)
        got = crh_opt.simulate(sc, None, None, "recommended", 0).total_reward
        assert got <= b.bound <= 1.15 * got, (k, got, b.bound)


def test_one_vehicle_alive_bounds_the_lone_capture_exactly() -> None:
    """The second vehicle fails at t = 0: no team ever forms, so the capture is the lead alone
    at single p_min 0.2, R(9.5) = 50 (1 - 0.5 * 9.5 / 50) = 45.25: the bound is 0.2 of it (raised
    by its 1e-9 relative margin against rounding)."""
    doc = one_target(10.0, 1.0, deadline=50.0)
    doc["vehicles"][1]["fails_at"] = 0.0
    doc["capture"]["p_min"] = 0.2
    sc = parse(doc)
    want = 0.2 * 50.0 * (1 - 0.5 * 9.5 / 50.0)
    assert want <= certified(sc).bound <= want * (1 + 2e-9)
    assert crh_opt.simulate(sc, None, None, "paper", 0).total_reward == pytest.approx(want)
