"""Lesson 07's diagnostics on a tiny agent: hand-computed returns, Q from the agent's own networks, shares."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from dh2_lite.lessons.diagnostics import (
    OBSERVATION_NAMES,
    clipped_share,
    demo_transitions,
    discounted_returns,
    normalizer_statistics,
    play_greedy,
    q_filter_share,
    q_values,
    saturation_share,
    value_check,
)
from dh2_lite.rl.agent import DDPGAgent
from dh2_lite.rl.normalizer import RunningNormalizer
from dh2_lite.run.settings import preset
from dh2_lite.tasks.envs import env_dimensions
from dh2_lite.tasks.toy_envs import BitFlippingEnv


@pytest.fixture
def env_and_agent():
    torch.manual_seed(0)
    env = BitFlippingEnv(4)
    return env, DDPGAgent(env_dimensions(env), preset("smoke").algorithm)


def test_discounted_returns_by_hand():
    reward = np.array([[-1.0, -1.0, 0.0], [0.0, -1.0, -1.0]])
    expected = np.array([[-1 + 0.5 * -1, -1.0, 0.0], [0 + 0.5 * (-1 + 0.5 * -1), -1 + 0.5 * -1, -1.0]])
    np.testing.assert_allclose(discounted_returns(reward, 0.5), expected)
    np.testing.assert_allclose(discounted_returns(reward, 0.0), reward)


def test_value_check_compares_the_critic_with_the_episodes_returns(env_and_agent):
    env, agent = env_and_agent
    check = value_check(agent, env, episodes=3, seed=10)
    T, A = env.max_episode_steps, env.action_space.shape[0]
    assert check.predicted.shape == check.returns.shape == (3, T) and check.action.shape == (3, T, A)
    played = play_greedy(agent, env, 3, 10)  # the same seeds: the same episodes
    np.testing.assert_array_equal(played["observation"][:, :-1], check.observation)
    goal = played["desired_goal"][:, :-1]
    reward = env.compute_reward(played["achieved_goal"][:, 1:], goal, None)  # the next achieved goal
    np.testing.assert_allclose(played["reward"], reward)
    np.testing.assert_allclose(check.returns, discounted_returns(reward, agent.config.gamma))
    with torch.no_grad():  # Q(s, g, μ(s, g)) straight from the agent's networks
        x = agent.network_input(check.observation.reshape(3 * T, -1), goal.reshape(3 * T, -1))
        expected = agent.critic(x, agent.actor(x)).numpy().reshape(3, T)
    np.testing.assert_allclose(check.predicted, expected, rtol=1e-5, atol=1e-6)
    assert check.bias == pytest.approx(float(np.mean(expected - check.returns)), abs=1e-5)
    np.testing.assert_allclose(check.action, played["action"])  # the greedy actor's own actions


def test_q_values_of_given_actions_and_the_networks_mode(env_and_agent):
    env, agent = env_and_agent
    observation, goal = np.zeros((5, 4)), np.ones((5, 4))
    action = np.linspace(-1, 1, 5 * 4).reshape(5, 4)
    agent.actor.train()
    agent.critic.train()
    q = q_values(agent, observation, goal, action)
    with torch.no_grad():
        x = agent.network_input(observation, goal)
        expected = agent.critic(x, torch.as_tensor(action, dtype=torch.float32)).numpy()
    assert q.shape == (5,)
    np.testing.assert_allclose(q, expected, rtol=1e-5, atol=1e-6)
    assert agent.actor.training and agent.critic.training, "the networks' mode is left as it was"


def test_saturation_share_counts_each_dimension():
    action = np.array([[1.0, 0.0], [-0.995, 0.5], [0.2, -0.99]])
    np.testing.assert_allclose(saturation_share(action), [2 / 3, 0.0])  # 0.99 itself is not saturated
    np.testing.assert_allclose(saturation_share(action[None], threshold=0.1), [1.0, 2 / 3])


def test_q_filter_share_is_the_share_the_critic_rates_above_the_actor(env_and_agent):
    env, agent = env_and_agent
    rng = np.random.default_rng(0)
    observation, goal = rng.integers(0, 2, (200, 4)).astype(float), rng.integers(0, 2, (200, 4)).astype(float)
    action = rng.uniform(-1, 1, (200, 4))
    with torch.no_grad():
        x = agent.network_input(observation, goal)
        demo_q = agent.critic(x, torch.as_tensor(action, dtype=torch.float32))
        policy_q = agent.critic(x, agent.actor(x))
    share = q_filter_share(agent, observation, goal, agent.policy_action(observation, goal))
    assert share == 0.0, "the actor's own action is never strictly above itself"
    assert q_filter_share(agent, observation, goal, action) == pytest.approx(
        float((demo_q > policy_q).float().mean()), abs=1e-6
    )


def test_demo_transitions_keep_each_episodes_goal():
    episodes = {
        "observation": np.arange(2 * 4 * 3, dtype=float).reshape(2, 4, 3),
        "desired_goal": np.repeat(np.array([[[1.0, 1.0]], [[2.0, 2.0]]]), 4, axis=1),
        "action": np.zeros((2, 3, 4)),
    }
    observation, goal, action = demo_transitions(episodes)
    assert observation.shape == (6, 3) and goal.shape == (6, 2) and action.shape == (6, 4)
    np.testing.assert_array_equal(observation[3], episodes["observation"][1, 0])  # the last state is left out
    np.testing.assert_array_equal(goal[:, 0], [1, 1, 1, 2, 2, 2])


def test_normalizer_statistics_and_clipping():
    normalizer = RunningNormalizer(3, eps=0.01, clip=5.0)
    rng = np.random.default_rng(0)
    data = np.stack([rng.normal(2.0, 1.0, 1000), np.full(1000, 0.7), rng.normal(0, 3.0, 1000)], axis=1)
    normalizer.update(data)
    stats = normalizer_statistics(normalizer)
    np.testing.assert_allclose(stats["mean"], data.mean(axis=0))
    assert stats["std"][1] == pytest.approx(0.01) and stats["at_floor"].tolist() == [False, True, False]
    shares = clipped_share(normalizer, np.array([[2.0, 0.7, 0.0], [2.0, 0.8, 0.0]]))
    np.testing.assert_allclose(shares, [0.0, 0.5, 0.0])  # 0.1 away from a constant: 10 stds, clipped


def test_observation_names_fit_the_fetch_observations():
    assert {size: len(names) for size, names in OBSERVATION_NAMES.items()} == {10: 10, 25: 25}
