"""Does a learning curve fall, or only its tests' sampling noise?

A test of ``n`` episodes of a policy that succeeds with probability ``p`` reads a success rate
with variance ``p(1 − p)/n``: at p = 0.9 and n = 20, about one test in 23 reads 0.75 or less,
so the lowest of twenty such tests is at or below 0.75 more often than not (59 %) although the
policy never changed. "The lowest test after the curve reached 0.9" therefore overstates how far
a curve falls. This module
compares the spread of a run of tests with the spread its mean alone would give: a ratio near 1
says the curve stays where it is, up to test noise; a ratio well above 1, real rises and falls.

Under a policy that does not change, ``(K − 1) · ratio`` over K tests is about chi-square with
K − 1 degrees of freedom; its upper tail, by Wilson and Hilferty's (1931) cube-root
approximation, is the p-value.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Sequence
from dataclasses import dataclass


@dataclass(frozen=True)
class CurveSpread:
    """How a run of tests spreads against the noise of its own mean.

    Attributes:
        tests: K, how many tests were compared.
        mean: their mean success rate.
        ratio: their sample variance over ``mean (1 − mean) / episodes``.
        p_value: the chance that tests of an unchanging policy with that mean spread at least as
            much (small: the curve really moved).
    """

    tests: int
    mean: float
    ratio: float
    p_value: float

    def beyond_noise(self, level: float = 0.01) -> bool:
        """Whether the tests moved more than test noise explains, at significance ``level``."""
        return self.p_value < level


def spread_over_test_noise(successes: Sequence[float], episodes: int) -> CurveSpread | None:
    """The spread of ``successes`` (K test success rates, each over ``episodes`` episodes) against
    the binomial noise of their mean; None for fewer than 3 tests, or a mean of 0 or 1 (every
    test alike: no noise to compare with, and none seen)."""
    if episodes < 1:
        raise ValueError(f"episodes must be at least 1, got {episodes}")
    tests = len(successes)
    if tests < 3:
        return None
    mean = statistics.fmean(successes)
    noise = mean * (1.0 - mean) / episodes
    if noise <= 0.0:
        return None
    ratio = statistics.variance(successes) / noise
    return CurveSpread(tests, mean, ratio, _chi_square_upper_tail(ratio * (tests - 1), tests - 1))


def successes_after_target(successes: Sequence[float], target: float) -> list[float] | None:
    """The tests after the first that reached ``target`` (that one left out: it was chosen by being
    high); None if no test reached it."""
    reached = next((index for index, success in enumerate(successes) if success >= target), None)
    return None if reached is None else list(successes[reached + 1 :])


def spread_after_target(successes: Sequence[float], target: float, episodes: int) -> CurveSpread | None:
    """``spread_over_test_noise`` of ``successes_after_target``; None if no test reached ``target``."""
    after = successes_after_target(successes, target)
    return None if after is None else spread_over_test_noise(after, episodes)


def _chi_square_upper_tail(statistic: float, degrees: int) -> float:
    """P(X ≥ statistic) for X ~ chi-square(degrees), by the Wilson–Hilferty approximation."""
    ninth = 2.0 / (9.0 * degrees)
    z = ((statistic / degrees) ** (1.0 / 3.0) - (1.0 - ninth)) / math.sqrt(ninth)
    return 0.5 * math.erfc(z / math.sqrt(2.0))
