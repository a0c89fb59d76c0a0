"""Scenario families with the rest of the mission model: moving, vanishing, teams of b, joining.

The families' new parameters default to "none of it", so every family registered before them
draws byte-identical scenarios (checked against digests recorded from the code before the
change); the new registered families draw the promised features; a family is a function of its
seed alone; and a bad parameter is one line naming it, however the family is given.
"""

from __future__ import annotations

import hashlib
import json
import math
import random
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import CliRun

from crh_opt.api import simulate
from crh_opt.errors import OptionError
from crh_opt.workflow.families import (
    FAMILIES,
    family_digest,
    family_from_spec,
    family_spec,
    get_family,
    resolve_family,
)
from crh_opt.workflow.family import Family
from crh_opt.workflow.sweep import read_rows, run_sweep
from crh_opt.workflow.tasks import expand

SEEDS = (0, 1, 7)

# family -> (SHA-256 of the canonical JSON of {seed: generate(seed).to_dict()} over SEEDS, first
# 16 hex digits; family_digest), recorded from the committed code before the mission-model
# parameters existed. Two derived families stand for the TOML/override path: their digests are
# part of their sweep rows' keys, so a change would rerun resumed sweeps.
RECORDED: dict[str, tuple[str, str]] = {
    "m10n50": ("06fb5a5621245ec4", "72069413f26e"),
    "m10n50-emerging": ("ba5e3b009aa8f915", "afc49e3f8072"),
    "m10n50-emerging-failures": ("2d4e5cf1291e1210", "a677aea177ac"),
    "m10n50-failures": ("be59e17e080260f1", "703cae87b61b"),
    "m2n1": ("e85fdaad6faabb42", "4d39bcf876c5"),
    "m2n12": ("220350ea2bb16ad9", "20e70f4437a5"),
    "m2n4": ("d9deea18740204bc", "9f696ec806a1"),
    "m2n4:reward=10..20": ("99be22c20386b2d9", "1338e5faf951"),
    "m2n6-emerging": ("13b6643f8c75072c", "7e53d098bdfc"),
    "m2n6-emerging-failures": ("92f5ef2c42898dca", "da6bc647642c"),
    "m2n8": ("7c799e2c4bab6a1d", "1e70b00fc664"),
    "m3n6-emerging-failures": ("d6831016388edd5f", "73044960769f"),
    "m3n6-failures": ("5244227cfb52ae2d", "6f888d482098"),
    "m4n16": ("de6e9e14f7e3cfc2", "7fb8f2ff7174"),
    "m4n16-emerging": ("268c4d8f73e107a9", "a1de0e463731"),
    "m4n16-emerging-failures": ("faeddcbf113090ad", "b98c45e47556"),
    "m4n16-failures": ("4ba0e6a818f4303f", "c8fcfacde488"),
    "m4n16:targets=20,mission_time=300": ("82c9b54648d4c94d", "ac66fd145945"),
    "m50n200": ("6e29cf473e9b3737", "96ac9ab258b3"),
    "m50n200-emerging": ("03b28831736c9989", "a66e64a28cf8"),
    "m50n200-emerging-failures": ("7ebd307a12e19124", "0997d0f1eb1a"),
    "m50n200-failures": ("92439ed42d59f64a", "ac6231337a8d"),
}

NEW = ("m4n16-moving", "m4n16-moving-known", "m6n16-b3", "m4n16-vanishing", "m4n16-joining")


def _old_default(doc: dict[str, Any]) -> dict[str, Any]:
    assert doc["controller"]["formulation"] == "recommended"
    doc["controller"]["formulation"] = "paper"
    return doc


def docs_digest(family: Family) -> str:
    """The recorded digest's recipe: every SEEDS member's ``to_dict``, canonical JSON.

    The digests were recorded when a mission that named no formulation got ``paper``; the
    default is ``recommended`` now, on purpose, so the recipe puts the old default back and
    checks that nothing else of the missions changed.
    """
    docs = {str(s): _old_default(family.generate(s).to_dict()) for s in SEEDS}
    return hashlib.sha256(json.dumps(docs, sort_keys=True).encode()).hexdigest()[:16]


def speed(v: list[float]) -> float:
    """Length of a velocity."""
    return math.hypot(v[0], v[1])


# -- earlier families are unchanged -----------------------------------------------------------


@pytest.mark.parametrize("name", sorted(RECORDED))
def test_earlier_families_draw_byte_identical_scenarios(name: str) -> None:
    """Every family registered before the new parameters (and two derived ones) draws the same
    scenarios, and has the same spec digest, as the code before the change."""
    family = resolve_family(name)
    want_docs, want_digest = RECORDED[name]
    assert docs_digest(family) == want_docs
    assert family_digest(family) == want_digest
    # Nothing of the new model leaks into their scenario files.
    doc = family.document(0)
    assert "team_size" not in doc and "target_motion" not in doc["controller"]
    assert not any({"motion", "disappears_at", "team_size"} & set(t) for t in doc["targets"])
    assert not any("appears_at" in v for v in doc["vehicles"])


def test_every_earlier_family_is_still_registered() -> None:
    """The recorded families are all still registered under the same names, and the new
    ones come after them (``crh-opt list`` keeps its order)."""
    names = list(FAMILIES)
    recorded = {n for n in RECORDED if ":" not in n and n != "m2n6-emerging-failures"}
    assert recorded <= set(names)
    assert set(NEW) <= set(names)
    assert max(names.index(n) for n in recorded) < min(names.index(n) for n in NEW)


# -- the new registered families -----------------------------------------------------------------


@pytest.mark.parametrize("name", NEW)
def test_new_families_have_team_scale_geometry(name: str) -> None:
    """Each new family is m4n16-sized: N = 16, area 20 sqrt(N/4) = 40, T = 400 (M = 6 for b3)."""
    family = get_family(name)
    sc = family.generate(3)
    assert (len(sc.targets), family.area, sc.mission_time) == (16, 40.0, 400.0)
    assert len(sc.vehicles) == (6 if name == "m6n16-b3" else 4)
    assert sc.name == f"{name}-s3"


@pytest.mark.parametrize("seed", range(5))
def test_moving_family_moves_half_the_targets_in_the_speed_range(seed: int) -> None:
    """m4n16-moving: 8 of 16 targets have a constant velocity of speed in [0.2, 0.5] x the
    vehicle speed (up to the 1e-6 rounding of the file), the controller observes them; the
    -known family draws the same mission and only changes what the controller knows."""
    sc = get_family("m4n16-moving").generate(seed)
    movers = [t for t in sc.targets if t.motion is not None]
    assert len(movers) == 8
    vehicle_speed = sc.vehicles[0].speed
    for t in movers:
        assert t.motion.velocity is not None and not t.motion.path
        assert 0.2 * vehicle_speed - 1e-5 <= speed(list(t.motion.velocity)) <= (
            0.5 * vehicle_speed + 1e-5)
    angles = {round(math.atan2(t.motion.velocity[1], t.motion.velocity[0]), 3) for t in movers}
    assert len(angles) == 8  # directions drawn, not fixed
    assert sc.controller.target_motion == "observed"
    known = get_family("m4n16-moving-known").generate(seed)
    assert known.controller.target_motion == "known"
    assert known.targets == sc.targets and known.vehicles == sc.vehicles


def test_team_family_needs_three_for_every_target() -> None:
    """m6n16-b3: 6 vehicles, the scenario's team size 3, so b_j = 3 for every target."""
    for seed in range(3):
        sc = get_family("m6n16-b3").generate(seed)
        assert sc.team_size == 3 and list(sc.team_sizes) == [3] * 16
        assert all(t.team_size is None for t in sc.targets)


def test_vanishing_family_loses_a_quarter_after_they_appear() -> None:
    """m4n16-vanishing: 4 of 16 targets disappear, within ``vanish_after`` of appearing."""
    family = get_family("m4n16-vanishing")
    low, high = family.vanish_after
    for seed in range(5):
        sc = family.generate(seed)
        gone = [t for t in sc.targets if t.disappears_at is not None]
        assert len(gone) == 4
        for t in gone:
            assert low - 1e-6 <= t.disappears_at - t.appears_at <= high + 1e-6


def test_joining_family_has_two_vehicles_join_in_the_window() -> None:
    """m4n16-joining: 2 of 4 vehicles join at times in [10, 60]; the other two start at 0."""
    for seed in range(5):
        sc = get_family("m4n16-joining").generate(seed)
        joins = sorted(v.appears_at for v in sc.vehicles)
        assert joins[:2] == [0.0, 0.0]
        assert all(10.0 <= t <= 60.0 for t in joins[2:])


def test_path_variant_has_two_or_three_waypoints_at_the_drawn_speeds() -> None:
    """``move_path`` = 1: every moving target follows a path of 2-3 waypoints, times after its
    appearance and increasing, each leg lasting ``path_leg`` at a speed of ``move_speed``."""
    family = Family("paths", vehicles=2, targets=12, moving=0.5, move_path=1.0, emerging=4,
                    move_speed=(0.1, 0.3), path_leg=(5.0, 15.0))
    counts = set()
    for seed in range(6):
        sc = family.generate(seed)
        movers = [t for t in sc.targets if t.motion is not None]
        assert len(movers) == 6
        for t in movers:
            assert t.motion.velocity is None and len(t.motion.path) in (2, 3)
            counts.add(len(t.motion.path))
            prev_t, prev_q = t.appears_at, t.position
            for time, q in t.motion.path:
                assert 5.0 - 1e-5 <= time - prev_t <= 15.0 + 1e-5
                leg_speed = math.dist(q, prev_q) / (time - prev_t)
                assert 0.1 - 1e-5 <= leg_speed <= 0.3 + 1e-5
                prev_t, prev_q = time, q
    assert counts == {2, 3}


def test_mixed_motion_and_a_fraction_of_teams() -> None:
    """``move_path`` = 0.5 gives half the movers a path, half a velocity; ``team_fraction``
    = 0.25 marks a quarter of the targets with their own team size, the rest need 2."""
    sc = Family("mix", vehicles=4, targets=8, moving=0.5, move_path=0.5, team_size=3,
                team_fraction=0.25).generate(2)
    motions = [t.motion for t in sc.targets if t.motion is not None]
    assert sum(m.velocity is not None for m in motions) == 2
    assert sum(bool(m.path) for m in motions) == 2
    assert sc.team_size == 2 and sorted(sc.team_sizes) == [2] * 6 + [3] * 2


def test_joiners_are_never_failing_vehicles() -> None:
    """A vehicle joins or fails, not both: joiners are drawn among those that do not fail."""
    family = Family("jf", vehicles=4, failures=2, joining=2, join_window=(1.0, 5.0))
    for seed in range(10):
        sc = family.generate(seed)
        for v in sc.vehicles:
            assert (v.fails_at is None) or (v.appears_at == 0.0)
        assert sum(v.appears_at > 0 for v in sc.vehicles) == 2


def test_fractions_round_half_up() -> None:
    """A fraction of N targets is round(fraction * N), halves up: 0.5 of 5 is 3, 0.25 of 6 is
    2 (1.5 up), and 0.1 of 4 is 0."""
    def movers(frac: float, n: int) -> int:
        doc = Family("r", targets=n, moving=frac).document(0)
        return sum("motion" in t for t in doc["targets"])

    assert (movers(0.5, 5), movers(0.25, 6), movers(0.1, 4)) == (3, 2, 0)


# -- determinism ---------------------------------------------------------------------------------


@pytest.mark.parametrize("name", NEW)
def test_same_seed_same_scenario_whatever_the_global_random_state(name: str) -> None:
    """A family member depends on its seed only: the same dict twice, from a family rebuilt from
    its spec too, with the global generators reseeded in between, and drawing it leaves the
    global generators untouched; another seed gives another mission."""
    family = get_family(name)
    np.random.seed(1)  # noqa: NPY002 - the legacy global state is what must not matter
    random.seed(1)
    np_state, py_state = np.random.get_state()[1].copy(), random.getstate()  # noqa: NPY002
    first = family.generate(5).to_dict()
    assert (np.random.get_state()[1] == np_state).all()  # noqa: NPY002
    assert random.getstate() == py_state
    np.random.seed(99)  # noqa: NPY002
    random.seed(99)
    again = family_from_spec(family_spec(family)).generate(5).to_dict()
    assert json.dumps(first, sort_keys=True) == json.dumps(again, sort_keys=True)
    assert family.generate(6).to_dict()["targets"] != first["targets"]


# -- the TOML / override path ------------------------------------------------------------------


def test_new_parameters_through_overrides_and_toml(tmp_path: Path) -> None:
    """Overrides take the new parameters (ranges as low..high, target_motion as a word), a TOML
    file too, and both name their family by what was given."""
    over = resolve_family("m4n16:moving=0.25,move_speed=0.1..0.2,target_motion=known")
    assert (over.moving, over.move_speed, over.target_motion) == (0.25, (0.1, 0.2), "known")
    assert sum(t.motion is not None for t in over.generate(0).targets) == 4
    toml = tmp_path / "field.toml"
    toml.write_text('vehicles = 3\ntargets = 6\nteam_size = 3\nvanishing = 0.5\njoining = 1\n'
                    'join_window = [2, 4]\ntarget_motion = "known"\nmoving = 0.5\n'
                    'move_path = 1.0\n')
    family = resolve_family(str(toml))
    assert family == Family("field", vehicles=3, targets=6, team_size=3, vanishing=0.5,
                            joining=1, join_window=(2.0, 4.0), target_motion="known",
                            moving=0.5, move_path=1.0)
    assert family_from_spec(family_spec(family)) == family
    sc = family.generate(1)
    assert sc.team_size == 3 and sum(t.disappears_at is not None for t in sc.targets) == 3
    assert [2.0 <= v.appears_at <= 4.0 for v in sc.vehicles].count(True) == 1


def test_sweep_runs_a_family_with_every_feature(tmp_path: Path) -> None:
    """A small family with all the new features goes through expand/run_sweep (in process)
    and its rows are the missions the family draws: vanishings and joins happen."""
    family = Family("all", vehicles=3, targets=5, mission_time=60.0, moving=0.4, move_path=0.5,
                    vanishing=0.4, vanish_after=(1.0, 3.0), team_size=3, team_fraction=0.4,
                    joining=1, join_window=(1.0, 2.0))
    out = tmp_path / "s.jsonl"
    tasks = expand([family], [0, 1], formulations=["team"])
    run_sweep(tasks, out, workers=0, progress=False)
    rows = sorted(read_rows(out), key=lambda r: r["seed"])
    assert [r["scenario"] for r in rows] == ["all-s0", "all-s1"]
    assert all(r["family_params"]["team_size"] == 3 for r in rows)
    direct = simulate(family.generate(0), formulation="team", seed=0)
    assert rows[0]["reward"] == direct.total_reward
    assert direct.vanished and direct.joins
    assert rows[0]["visited"] == 5 - len(direct.vanished)


def test_crh_opt_list_shows_the_new_families(cli: Any) -> None:
    """``crh-opt list`` lists every registered family, the new ones included."""
    run: CliRun = cli("list")
    assert run.returncode == 0
    listed = [line.split()[0] for line in run.stdout.split("families (sweep --family NAME):")[1]
              .strip().splitlines()]
    assert listed == list(FAMILIES)


# -- bad parameters ------------------------------------------------------------------------------

BAD: list[tuple[dict[str, Any], str, str]] = [
    ({"moving": 1.5}, "moving", "[0, 1], got 1.5"),
    ({"moving": -0.1}, "moving", "[0, 1]"),
    ({"move_path": 2.0}, "move_path", "[0, 1]"),
    ({"vanishing": 1.01}, "vanishing", "[0, 1]"),
    ({"team_fraction": -1.0}, "team_fraction", "[0, 1]"),
    ({"move_speed": (0.5, 0.2)}, "move_speed", "0 < low <= high"),
    ({"move_speed": (0.0, 0.2)}, "move_speed", "0 < low <= high"),
    ({"path_leg": (0.0, 5.0)}, "path_leg", "0 < low <= high"),
    ({"vanish_after": (0.0, 5.0)}, "vanish_after", "0 < low <= high"),
    ({"team_size": 1}, "team_size", "[2, vehicles = 4], got 1"),
    ({"team_size": 5}, "team_size", "got 5"),
    ({"joining": 5}, "joining", "[0, vehicles - failures = 4]"),
    ({"joining": 2, "failures": 3}, "joining", "joins or fails, not both"),
    ({"join_window": (-1.0, 5.0)}, "join_window", "0 <= low <= high"),
    ({"target_motion": "psychic"}, "target_motion", "'observed' or 'known'"),
]


@pytest.mark.parametrize(("params", "field", "words"), BAD,
                         ids=[f"{next(iter(p))}={next(iter(p.values()))}" for p, _, _ in BAD])
def test_bad_parameter_is_one_line_naming_it(params: dict[str, Any], field: str,
                                             words: str) -> None:
    """A bad parameter of `Family` is refused on construction with one line naming it."""
    with pytest.raises(OptionError) as err:
        Family("bad", vehicles=4, **params)
    message = str(err.value)
    assert "\n" not in message and message.startswith(f"family bad: {field} ")
    assert words in message


def test_bad_parameters_through_overrides_and_toml(tmp_path: Path) -> None:
    """The same errors by override and by TOML file: where, the field, the problem; a wrong
    type or a misspelt new parameter too."""
    cases = {
        "m4n16:moving=1.5": "family 'm4n16:moving=1.5': moving must be a fraction in [0, 1]",
        "m4n16:team_size=3.5": "team_size: expected an integer, got '3.5'",
        "m4n16:join_window=5..1": "join_window range must be 0 <= low <= high",
    }
    for text, words in cases.items():
        with pytest.raises(OptionError) as err:
            resolve_family(text)
        assert words in str(err.value) and "\n" not in str(err.value)
    for body, words in (('moving = "half"', "moving: must be a finite number"),
                        ("team_size = 2.5", "team_size: must be an integer"),
                        ("target_motion = 1", "target_motion: must be a string"),
                        ("vanish_after = [0, 3]", "vanish_after range must be 0 < low"),
                        ("movng = 0.5", "did you mean 'moving'?")):
        path = tmp_path / "f.toml"
        path.write_text(body + "\n")
        with pytest.raises(OptionError) as err:
            resolve_family(str(path))
        message = str(err.value)
        assert message.startswith(str(path)) and words in message and "\n" not in message
