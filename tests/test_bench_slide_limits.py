"""``bench/bench_slide_limits.py``'s measures, on hand-made paths whose answers are known.

``docs/results.md`` quotes them ("What limits FetchSlide"), so each is checked here on arrays small
enough to work out by hand.
"""

from __future__ import annotations

import numpy as np
import pytest


@pytest.fixture(scope="module")
def bench(bench_script):
    return bench_script("bench_slide_limits")


def path(*points_xy) -> np.ndarray:
    """(T+1, 3) positions on the table (z = 0.4) through the given (x, y) points."""
    return np.array([[x, y, 0.4] for x, y in points_xy])


def test_each_failure_kind_is_told_by_where_the_puck_stopped(bench):
    goal = np.array([1.0, 0.0, 0.4])
    assert bench.failure_kind(path((0, 0), (0.5, 0), (0.98, 0.01)), goal) == "success"
    assert bench.failure_kind(path((0, 0), (0.005, 0)), goal) == "untouched"
    assert bench.failure_kind(path((0, 0), (0.6, 0)), goal) == "short"
    assert bench.failure_kind(path((0, 0), (1.2, 0)), goal) == "long"
    assert bench.failure_kind(path((0, 0), (1.0, 0.2)), goal) == "aside"


def test_full_strength_counts_the_steps_of_a_planar_action_over_the_bar(bench):
    actions = np.zeros((2, 4, 4))
    actions[0, :3, 0] = 1.0  # three steps straight along x
    actions[1, 0, :2] = [0.7, 0.7]  # |a_xy| = 0.99: counts, though neither component is over 0.9
    actions[1, 1, :2] = [0.6, 0.6]  # 0.85: does not
    actions[1, 2, 2:] = 1.0  # height and fingers only: not planar
    assert bench.full_strength_steps(actions).tolist() == [3, 1]


def test_launch_speed_is_the_pucks_fastest_planar_move_in_one_step(bench):
    pucks = np.stack(
        [path((0, 0), (0.01, 0), (0.05, 0.03), (0.06, 0.03)), path((0, 0), (0, 0), (0, 0), (0, 0))]
    )
    np.testing.assert_allclose(bench.launch_speed(pucks), [0.05, 0.0])


def test_the_gripper_is_timed_in_the_step_that_first_moves_the_puck(bench):
    grippers = np.stack(
        [path((0, 0), (0.02, 0), (0.05, 0), (0.07, 0)), path((0, 0), (0.03, 0), (0.06, 0), (0.09, 0))]
    )
    pucks = np.stack(
        [path((0.1, 0), (0.1, 0), (0.12, 0), (0.2, 0)), path((0.5, 0), (0.5, 0), (0.5, 0), (0.5, 0))]
    )
    speed = bench.gripper_speed_at_contact(grippers, pucks)
    assert speed[0] == pytest.approx(0.03), "the puck first moves in step 2, when the gripper moved 0.03"
    assert np.isnan(speed[1]), "a puck that never moves has no contact"
