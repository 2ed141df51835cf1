"""The small training loops the lessons call: budgets, progress bars, goal strategies, behaviour cloning."""

from __future__ import annotations

import numpy as np
import pytest

from dh2_lite.lessons.behaviour_cloning import train_behaviour_cloning
from dh2_lite.lessons.classic_ddpg import ClassicDDPGConfig, train_classic_ddpg
from dh2_lite.lessons.dqn import DQNConfig, train_bit_flipping
from dh2_lite.run.settings import preset


def test_bit_flipping_stops_at_its_episode_budget():
    history = train_bit_flipping(
        6, seconds=60, episodes=48, target_success=2.0, config=DQNConfig(updates_per_cycle=2)
    )
    assert history[-1]["episodes"] == 48 and len(history) == 3


@pytest.mark.slow
def test_bit_flipping_trains_with_every_goal_strategy_and_each_changes_the_learning():
    curves = {}
    for strategy in ("future", "final", "episode", "random"):
        config = DQNConfig(updates_per_cycle=8, her_strategy=strategy)
        history = train_bit_flipping(6, seconds=600, episodes=160, target_success=2.0, seed=0, config=config)
        assert [row["episodes"] for row in history] == [16 * (i + 1) for i in range(10)], strategy
        curves[strategy] = [row["success_rate"] for row in history]
    assert len({tuple(curve) for curve in curves.values()}) == 4, f"a strategy was ignored: {curves}"


def test_bit_flipping_shows_a_bar_with_the_success_rate(capsys):
    train_bit_flipping(
        6, seconds=60, episodes=32, target_success=2.0, config=DQNConfig(updates_per_cycle=2), progress=True
    )
    shown = capsys.readouterr().err
    assert "DQN + HER" in shown and "success=" in shown and "32/32" in shown


@pytest.mark.slow
def test_classic_ddpg_shows_a_bar_with_the_episode_return(capsys):
    config = ClassicDDPGConfig(learning_starts=100, batch_size=16, hidden_sizes=(16,))
    history = train_classic_ddpg("Pendulum-v1", steps=400, config=config, progress=True, label="no replay")
    shown = capsys.readouterr().err
    assert len(history) == 2 and "no replay" in shown and "episode_return=" in shown and "400/400" in shown


def test_behaviour_cloning_fits_the_demonstrations_and_tests_the_policy(reach_demos):
    config = preset("smoke")
    result = train_behaviour_cloning("FetchReach-v4", reach_demos, config, updates=300, eval_every=100)
    assert [row["updates"] for row in result.history] == [0, 100, 200, 300]
    assert np.isnan(result.history[0]["bc_loss"])
    assert result.history[-1]["bc_loss"] < result.history[1]["bc_loss"]  # the regression learns
    assert result.stopped_because == "update budget"


def test_behaviour_cloning_calls_the_given_loss(reach_demos):
    calls = []

    def counting_bc_loss(policy_action, demo_action, mask=None):
        calls.append(policy_action.shape)
        return ((policy_action - demo_action) ** 2).sum(dim=-1).mean()

    config = preset("smoke")
    train_behaviour_cloning(
        "FetchReach-v4", reach_demos, config, updates=5, eval_every=5, bc_loss=counting_bc_loss
    )
    assert len(calls) == 5 and calls[0] == (config.algorithm.batch_size, 4)


def test_behaviour_cloning_refuses_an_empty_budget(reach_demos):
    with pytest.raises(ValueError, match="at least 1"):
        train_behaviour_cloning("FetchReach-v4", reach_demos, preset("smoke"), updates=0, eval_every=1)
