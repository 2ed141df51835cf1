"""Telling a curve that falls from the sampling noise of its tests (``lessons.curve_noise``)."""

from __future__ import annotations

import numpy as np
import pytest

from dh2_lite.lessons.curve_noise import (
    _chi_square_upper_tail,
    spread_after_target,
    spread_over_test_noise,
    successes_after_target,
)


@pytest.mark.parametrize(
    ("statistic", "degrees", "tail"),
    [(37.566, 20, 0.01), (23.209, 10, 0.01), (31.410, 20, 0.05), (66.339, 49, 0.05)],
)
def test_the_chi_square_tail_matches_the_printed_tables(statistic, degrees, tail):
    assert _chi_square_upper_tail(statistic, degrees) == pytest.approx(tail, abs=0.002)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_tests_of_an_unchanging_policy_spread_as_their_noise(seed):
    rng = np.random.default_rng(seed)
    print("seed", seed)
    successes = list(rng.binomial(20, 0.9, size=60) / 20)  # a policy at 0.9, tested 60 times
    spread = spread_over_test_noise(successes, 20)
    assert spread is not None and 0.6 < spread.ratio < 1.5, (seed, spread)
    assert not spread.beyond_noise(), (seed, spread)
    assert min(successes) <= 0.75, "its lowest test looks like a dip, and is none"


def test_a_curve_that_falls_and_recovers_is_beyond_noise():
    successes = [0.95, 0.9, 0.95, 0.4, 0.35, 0.5, 0.9, 0.95, 1.0, 0.9]
    spread = spread_over_test_noise(successes, 20)
    assert spread is not None and spread.ratio > 4 and spread.beyond_noise(), spread
    assert not spread_over_test_noise(successes, 1).beyond_noise(), "one-episode tests are that noisy"


def test_after_the_target_leaves_out_the_test_that_reached_it_and_all_before():
    climbing = [0.0, 0.1, 0.5, 0.95]
    steady = [0.9, 0.85, 0.9, 0.95, 0.9]
    spread = spread_after_target(climbing + steady, 0.9, 20)
    assert spread is not None and spread.tests == len(steady) and spread.mean == pytest.approx(0.9)
    assert successes_after_target(climbing + steady, 0.9) == steady
    assert successes_after_target(climbing, 0.99) is None and spread_after_target(climbing, 0.99, 20) is None
    assert spread_after_target([0.95, 1.0, 1.0], 0.9, 20) is None, "fewer than 3 tests after it"
    assert spread_over_test_noise([1.0, 1.0, 1.0], 20) is None, "no noise at a mean of 1"
    with pytest.raises(ValueError, match="episodes"):
        spread_over_test_noise(steady, 0)
