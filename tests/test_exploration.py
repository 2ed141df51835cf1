"""Explorations (``dh2_lite.rl.exploration``): what each kind's noise looks like, and that a run
trains with the one its settings name."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from dh2_lite.errors import UserError
from dh2_lite.rl.exploration import (
    EXPLORATIONS,
    EpsilonSchedule,
    GaussianExploration,
    OrnsteinUhlenbeckExploration,
    make_exploration,
)
from dh2_lite.run.overrides import apply_overrides
from dh2_lite.run.settings import preset


def noise_of(exploration, steps: int, rows: int = 256, action_dim: int = 4) -> np.ndarray:
    """(steps, rows, A) the noise alone: behaviour actions of the zero policy, ε = 0."""
    rng = np.random.default_rng(0)
    state = exploration.reset(rows, action_dim)
    played = []
    for _ in range(steps):
        actions, state = exploration.act(np.zeros((rows, action_dim)), state, 0.0, rng)
        played.append(actions)
    return np.stack(played)


def lag_one_correlation(noise: np.ndarray) -> float:
    return float(np.corrcoef(noise[:-1].ravel(), noise[1:].ravel())[0, 1])


def test_gaussian_noise_is_independent_from_step_to_step():
    noise = noise_of(GaussianExploration(0.05), steps=50)
    assert abs(lag_one_correlation(noise)) < 0.05
    assert noise.std() == pytest.approx(0.05, rel=0.05)


def test_ornstein_uhlenbeck_noise_is_correlated_and_starts_at_zero():
    theta, sigma = 0.15, 0.05  # small σ: the clip to [-1, 1] never bites
    exploration = OrnsteinUhlenbeckExploration(sigma, theta)
    assert not exploration.reset(3, 4).any(), "every episode's noise starts at the process's mean, 0"
    noise = noise_of(exploration, steps=400)
    assert lag_one_correlation(noise[100:]) == pytest.approx(1 - theta, abs=0.03)
    stationary = sigma / np.sqrt(2 * theta - theta**2)
    assert noise[100:].std() == pytest.approx(stationary, rel=0.08)
    assert noise[0].std() == pytest.approx(sigma, rel=0.1), "one step from 0: the std of one draw"


@pytest.mark.parametrize("name", sorted(EXPLORATIONS))
def test_each_exploration_keeps_actions_in_range_and_replays_from_its_seed(name):
    exploration = make_exploration(name, 0.5, EpsilonSchedule(1.0, 0.0, 10))
    assert exploration.epsilon(0) == 1.0 and exploration.epsilon(5) == 0.5 and exploration.epsilon(99) == 0.0
    assert pickle.loads(pickle.dumps(exploration)) == exploration, "it travels to the collector as a value"
    twice = [noise_of(exploration, steps=20, rows=8) for _ in range(2)]
    assert np.array_equal(*twice), "every random number comes from the rng it is given"
    assert twice[0].dtype == np.float32 and np.abs(twice[0]).max() <= 1.0
    rng = np.random.default_rng(1)
    policy = np.full((1000, 4), 0.5)
    actions, _ = exploration.act(policy, exploration.reset(1000, 4), 1.0, rng)
    assert actions.min() < -0.9, "with ε = 1 every row is a uniform random action"


def test_settings_name_the_exploration_and_a_misspelt_one_is_refused():
    config = apply_overrides(preset("smoke"), {"exploration": "ornstein_uhlenbeck", "noise_std": 0.3})
    made = config.algorithm.make_exploration()
    assert isinstance(made, OrnsteinUhlenbeckExploration) and made.sigma == 0.3
    assert isinstance(preset("fast").algorithm.make_exploration(), GaussianExploration)
    with pytest.raises(
        UserError, match="unknown exploration 'ou'; choose one of: gaussian, ornstein_uhlenbeck"
    ):
        apply_overrides(preset("smoke"), {"exploration": "ou"})


@pytest.mark.slow
def test_a_cycle_of_fetch_episodes_is_played_with_the_runs_exploration():
    """``play_cycle``, as both loops call it: the noise state threads through an episode's steps
    (OU's actions are correlated in time, Gaussian's are not) and starts again at each cycle."""
    from dh2_lite.run.collector import play_cycle
    from dh2_lite.run.request import TrainRequest
    from dh2_lite.run.training_run import TrainingRun
    from dh2_lite.tasks.envs import make_task_env

    envs = [make_task_env("FetchReach-v4") for _ in range(2)]
    still = lambda observation, goal: np.zeros((len(observation), 4), dtype=np.float32)  # noqa: E731
    correlation = {}
    for name in EXPLORATIONS:
        exploration = make_exploration(name, 0.05, EpsilonSchedule())
        episodes, _ = play_cycle(envs, still, exploration, 0.0, np.random.default_rng(0))
        actions = episodes["action"]  # (2, T, 4)
        correlation[name] = lag_one_correlation(actions.transpose(1, 0, 2))
        if name == "ornstein_uhlenbeck":
            assert np.abs(actions[:, 0]).max() < 0.25, "the first step's noise is one draw from 0"
    assert correlation["ornstein_uhlenbeck"] > 0.7 and abs(correlation["gaussian"]) < 0.15, correlation
    request = TrainRequest(
        "FetchReach-v4", "ddpg_her", "smoke", {"exploration": "ornstein_uhlenbeck"}, steps=1
    )
    with TrainingRun(request.check()) as run:
        assert isinstance(run.exploration, OrnsteinUhlenbeckExploration), (
            "the run builds what its settings name"
        )
