"""The causal ceiling of emerging targets (`bounds.emerging`): tried against strategies that know
where the target is the moment it appears, against simulated missions, and on known answers."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from bounds.emerging import emerging_ceiling
from crh_opt.api import simulate
from crh_opt.errors import OptionError
from crh_opt.model import Motion, Scenario, capture_probability, reward
from crh_opt.workflow.families import get_family

AREA = 20.0


def _one_emerging(m: int, appears: float = 30.0, deadline: float = 40.0) -> Scenario:
    """m vehicles, one static target and one appearing at ``appears`` (family defaults)."""
    sc = get_family("m2n6-emerging").generate(0)
    vehicles = tuple(dataclasses.replace(sc.vehicles[0], id=f"v{i}") for i in range(m))
    static = dataclasses.replace(sc.targets[0], appears_at=0.0)
    late = dataclasses.replace(sc.targets[1], appears_at=appears, deadline=deadline)
    return dataclasses.replace(sc, vehicles=vehicles, targets=(static, late))


def _reactive_value(sc: Scenario, points: np.ndarray, config: np.ndarray) -> float:
    """Mean over target positions ``points`` of what the two vehicles nearest to the target
    get if they fly straight at it the moment it appears, the lead waiting at the disk for the
    best moment: an achievable value for a controller told the position at once."""
    t = sc.targets[1]
    tab = sc.capture_table
    v = sc.vehicles[0].speed
    dist = np.sort(np.hypot(points[:, None, 0] - config[None, :, 0],
                            points[:, None, 1] - config[None, :, 1]), axis=1)
    d1, d2 = dist[:, 0], dist[:, 1]
    w = np.linspace(0.0, 3.0 * AREA / v, 601)[None, :]
    ok = w >= np.maximum(d1 - t.size, 0.0)[:, None] / v
    helper = np.maximum(d2[:, None] - v * w, 0.0)
    p = capture_probability(helper, tab.d_star[1, 0, 1], tab.p_max[1, 0, 1], tab.p_min[1, 0, 1],
                            tab.decay[1, 0, 1])
    value = np.where(ok, reward(t.appears_at + w, t.reward, t.deadline, t.alpha, t.beta) * p,
                     0.0)
    return float(value.max(axis=1).mean())


def _configurations(rng: np.random.Generator, m: int) -> list[np.ndarray]:
    """Random, paired up at spread points, all at the centre, and partly outside the square."""
    grid = math.ceil(math.sqrt(m / 2))
    cells = (np.arange(grid) + 0.5) * AREA / grid
    spots = np.array([(x, y) for x in cells for y in cells])[: (m + 1) // 2]
    pairs = np.repeat(spots, 2, axis=0)[:m]
    return [rng.uniform(0.0, AREA, (m, 2)), pairs, np.full((m, 2), AREA / 2),
            rng.uniform(-AREA / 2, 1.5 * AREA, (m, 2))]


@pytest.mark.parametrize("m", [2, 4, 8])
def test_no_reactive_strategy_beats_the_ceiling(m: int) -> None:
    """For vehicle placements chosen to do well (pairs spread over the square) and others,
    improved by a random local search on the placement, the reactive strategy's expected value
    over a 60 x 60 grid of target positions never exceeds the ceiling; the best placement
    found gets within 15 % of it (the ceiling is close to what placement allows)."""
    sc = _one_emerging(m)
    ceiling = emerging_ceiling(sc, AREA).per_target[sc.targets[1].id]
    g = (np.arange(60) + 0.5) * AREA / 60
    points = np.array([(x, y) for x in g for y in g])
    rng = np.random.default_rng(m)
    best = 0.0
    for config in _configurations(rng, m):
        value = _reactive_value(sc, points, config)
        for _ in range(8):
            moved = config + rng.normal(0.0, 1.0, config.shape)
            trial = _reactive_value(sc, points, moved)
            if trial > value:
                config, value = moved, trial
        assert value <= ceiling, (value, ceiling)
        best = max(best, value)
    assert best >= 0.85 * ceiling


def _waiting_pair(position: tuple[float, float]) -> Scenario:
    """Two vehicles waiting at the centre of the square and one target appearing at
    ``position`` at t = 10: the pair owns the square, the placement the ceiling assumes."""
    sc = _one_emerging(2, appears=10.0)
    vehicles = tuple(dataclasses.replace(v, position=(AREA / 2, AREA / 2))
                     for v in sc.vehicles)
    late = dataclasses.replace(sc.targets[1], position=position)
    return dataclasses.replace(sc, vehicles=vehicles, targets=(late,))


@pytest.mark.parametrize("controller", [{"formulation": "recommended"}, {"policy": "routing"}])
def test_a_waiting_pair_gets_close_to_the_ceiling_in_the_simulator(controller: dict) -> None:
    """A pair waiting at the centre, the target appearing at each point of a 6 x 6 grid over
    the square (the uniform law of the derivation): the simulated mean reward stays below the
    ceiling and reaches 85 % of it (measured: 90 %), so the ceiling can be neither wrong nor
    loose by more than about 10 %."""
    ceiling = emerging_ceiling(_waiting_pair((0.0, 0.0)), AREA).value
    g = (np.arange(6) + 0.5) * AREA / 6
    got = [simulate(_waiting_pair((float(x), float(y))), seed=0, **controller).total_reward
           for x in g for y in g]
    assert 0.85 * ceiling <= float(np.mean(got)) <= ceiling, (np.mean(got), ceiling)


def _expected_phi(sc: Scenario, m: int) -> float:
    """``E[phi(rho sqrt(U))]`` of the emerging target written out from the derivation
    (docs/bounds.md), on finer grids than `emerging_ceiling`'s and without its rounding up:
    the nearest vehicle leads and the helper closes in, or another vehicle leads from at least
    as far."""
    t = sc.targets[1]
    tab = sc.capture_table
    v = sc.vehicles[0].speed
    rho = math.sqrt(2.0 * AREA * AREA / (math.pi * m))
    d = rho * np.sqrt((np.arange(4000) + 0.5) / 4000)
    w = np.linspace(0.0, 3.0 * rho / v, 3001)

    def worth(at: np.ndarray) -> np.ndarray:
        return np.where(at > sc.mission_time, 0.0,
                        reward(at, t.reward, t.deadline, t.alpha, t.beta))

    def p(h: np.ndarray) -> np.ndarray:
        return capture_probability(h, tab.d_star[1, 0, 1], tab.p_max[1, 0, 1],
                                   tab.p_min[1, 0, 1], tab.decay[1, 0, 1])

    near = (worth(t.appears_at + w)[None, :]
            * p(np.maximum(d[:, None] - v * w[None, :], 0.0))).max(axis=1)
    far = worth(t.appears_at + np.maximum(d - t.size, 0.0) / v) * p(np.zeros(1))
    return float(np.maximum(near, far).mean())


@pytest.mark.parametrize("m", [2, 3, 8])
@pytest.mark.parametrize("appears", [10.0, 30.0])
def test_the_ceiling_is_the_expectation_it_derives(m: int, appears: float) -> None:
    """Against the expectation computed here independently: never below it (it is a bound of
    that expectation) and within 0.2 % above it (its grids round up by about 0.05 %)."""
    sc = _one_emerging(m, appears=appears)
    want = _expected_phi(sc, m)
    got = emerging_ceiling(sc, AREA).per_target[sc.targets[1].id]
    assert want * (1 - 1e-3) <= got <= want * (1 + 2e-3), (got, want)


def test_known_answers() -> None:
    """No emerging target: 0, status ``none``. One vehicle left when it appears: the lone
    vehicle's p_min at R(a). With p_max = 1 the hindsight value is R(a), and the ceiling lies
    between 0 and it."""
    sc = _one_emerging(3)
    t = sc.targets[1]
    none = emerging_ceiling(dataclasses.replace(sc, targets=sc.targets[:1]), AREA)
    assert (none.value, none.status) == (0.0, "none")
    r_a = float(reward(t.appears_at, t.reward, t.deadline, t.alpha, t.beta))
    res = emerging_ceiling(sc, AREA)
    assert res.hindsight == pytest.approx(r_a * sc.capture_table.p_max[1, 0, 1], rel=1e-12)
    assert 0.0 < res.value < res.hindsight
    failed = tuple(dataclasses.replace(v, fails_at=t.appears_at - 1.0) if i else v
                   for i, v in enumerate(sc.vehicles))
    lone = emerging_ceiling(dataclasses.replace(sc, vehicles=failed), AREA)
    assert lone.value == pytest.approx(r_a * sc.capture_table.single_p_min[1], abs=1e-12)


def test_more_vehicles_raise_it_and_a_later_target_is_worth_less() -> None:
    """Monotone where the derivation says so: more vehicles (smaller rho) cannot lower the
    ceiling, and a target appearing later (R non-increasing) cannot raise it."""
    few, many = (emerging_ceiling(_one_emerging(m), AREA).value for m in (2, 12))
    assert many > few
    early, late = (emerging_ceiling(_one_emerging(4, appears=a), AREA).value for a in (10, 60))
    assert late < early


def test_refuses_moving_targets_and_bad_grids() -> None:
    """A moving emerging target and non-positive sizes are refused with one-line errors."""
    sc = _one_emerging(2)
    moving = dataclasses.replace(sc.targets[1], motion=Motion(velocity=(0.1, 0.0)))
    with pytest.raises(OptionError, match="moves"):
        emerging_ceiling(dataclasses.replace(sc, targets=(sc.targets[0], moving)), AREA)
    with pytest.raises(OptionError, match="must be > 0"):
        emerging_ceiling(sc, 0.0)
