"""Known-answer tests of the reward (2) and capture probability (5)/(12) models."""

from __future__ import annotations

import math

import numpy as np
import pytest

from crh_opt.model.capture import capture_probability, step_probability
from crh_opt.model.reward import reward


@pytest.mark.parametrize(
    ("t", "expected"),
    [
        (0.0, 50.0),  # R_max at t = 0
        (15.0, 50.0 * (1 - 0.5 * 15 / 30)),  # linear part: 37.5
        (30.0, 25.0),  # at the deadline: R_max (1 - alpha)
        (40.0, 25.0 * math.exp(-0.1 * 10)),  # exponential tail
    ],
)
def test_reward_known_values(t: float, expected: float) -> None:
    """R(t) of (2) for R_max = 50, D = 30, alpha = 0.5, beta = 0.1 at hand-computed points."""
    assert reward(t, 50.0, 30.0, 0.5, 0.1) == pytest.approx(expected, rel=1e-14)


def test_reward_continuous_and_non_increasing() -> None:
    """(2) is continuous at the deadline and never increases."""
    t = np.linspace(0, 100, 10001)
    r = reward(t, 80.0, 20.0, 0.3, 0.2)
    assert np.all(np.diff(r) <= 1e-12)
    assert reward(20.0, 80.0, 20.0, 0.3, 0.2) == pytest.approx(
        reward(20.0 + 1e-9, 80.0, 20.0, 0.3, 0.2), abs=1e-6
    )


def test_reward_alpha_one_is_zero_after_deadline() -> None:
    """With alpha = 1 the reward reaches 0 at D and stays there."""
    assert reward([30.0, 31.0, 100.0], 50.0, 30.0, 1.0, 0.1) == pytest.approx([0.0, 0.0, 0.0])


@pytest.mark.parametrize(
    ("d", "expected"),
    [
        (0.0, 1.0),
        (1.999, 1.0),
        (2.0, 1.0),  # g(d*) = p_max
        (2.5, math.exp(-2 * 0.5)),  # (12) with alpha = 2
        (4.0, math.exp(-4.0)),
    ],
)
def test_capture_probability_paper_12(d: float, expected: float) -> None:
    """(5) with g of (12): p_max = 1, d* = 2, decay 2, p_min = 0."""
    assert capture_probability(d, 2.0, 1.0, 0.0, 2.0) == pytest.approx(expected, rel=1e-14)


def test_capture_probability_general_g() -> None:
    """The generalised g: g(d*) = p_max, g(inf) = p_min, monotone in between."""
    d = np.array([0.0, 1.0, 1.0 + 1e-12, 2.0, 5.0, 1e6])
    p = capture_probability(d, 1.0, 0.9, 0.2, 1.5)
    assert p[0] == 0.9
    assert p[1] == pytest.approx(0.9, abs=1e-15)  # g(d*) = p_max
    assert p[2] == pytest.approx(0.9, abs=1e-9)
    assert p[3] == pytest.approx(0.2 + 0.7 * math.exp(-1.5))
    assert p[-1] == pytest.approx(0.2)
    assert np.all(np.diff(p) <= 0)


def test_step_probability() -> None:
    """The step model is p_max strictly inside d* and p_min from d* on."""
    assert list(step_probability([1.0, 2.0, 3.0], 2.0, 0.9, 0.1)) == [0.9, 0.1, 0.1]
