"""Replay buffer ring, demonstration buffer and batch mixing, normalizer."""

import numpy as np
import pytest

from dh2_lite.rl.demo_buffer import DemoBuffer, mix_batches
from dh2_lite.rl.her import HerSampler
from dh2_lite.rl.normalizer import RunningNormalizer
from dh2_lite.rl.replay_buffer import EpisodeReplayBuffer
from dh2_lite.tasks.toy_envs import BitFlippingEnv


def episodes_with_marker(marker: float, count: int = 1, n: int = 3):
    """Episodes whose every entry equals ``marker``: shows which episode a sample came from."""
    return {
        "observation": np.full((count, n + 1, n), marker, np.float32),
        "achieved_goal": np.full((count, n + 1, n), marker, np.float32),
        "desired_goal": np.full((count, n + 1, n), marker, np.float32),
        "action": np.full((count, n, n), marker, np.float32),
    }


def test_ring_buffer_overwrites_the_oldest_episode():
    env = BitFlippingEnv(3)
    buffer = EpisodeReplayBuffer(
        capacity=6,
        observation_dim=3,
        goal_dim=3,
        action_dim=3,
        horizon=3,
        sampler=HerSampler(env.compute_reward, k=0),
    )
    for marker in (1.0, 2.0, 3.0):
        buffer.add_episodes(episodes_with_marker(marker))
    assert buffer.capacity_episodes == 2 and len(buffer) == 6
    seen = set(buffer.sample(500, np.random.default_rng(0))["observation"][:, 0])
    assert seen == {2.0, 3.0}, "episode 1 was the oldest and must be gone"


def test_buffer_state_round_trip():
    env = BitFlippingEnv(3)

    def make() -> EpisodeReplayBuffer:
        return EpisodeReplayBuffer(30, 3, 3, 3, 3, HerSampler(env.compute_reward))

    buffer = make()
    buffer.add_episodes(episodes_with_marker(5.0, count=4))
    restored = make()
    restored.load_state_dict(buffer.state_dict())
    assert restored.num_episodes == 4 and restored.next_slot == buffer.next_slot
    assert np.array_equal(restored.storage["action"], buffer.storage["action"])
    older = make()  # a buffer saved by an older version also held an all-time episode count
    older.load_state_dict({**buffer.state_dict(), "episodes_added": 4})
    assert older.num_episodes == 4 and np.array_equal(older.storage["action"], buffer.storage["action"])


def test_wrong_episode_shape_is_refused():
    env = BitFlippingEnv(3)
    buffer = EpisodeReplayBuffer(30, 3, 3, 3, 3, HerSampler(env.compute_reward))
    with pytest.raises(ValueError, match="observation"):
        buffer.add_episodes(episodes_with_marker(1.0, n=4))


def test_demo_share_of_a_batch_is_what_was_asked():
    env = BitFlippingEnv(3)
    sampler = HerSampler(env.compute_reward, k=0)
    agent_buffer = EpisodeReplayBuffer(300, 3, 3, 3, 3, sampler)
    agent_buffer.add_episodes(episodes_with_marker(1.0, count=5))
    demo_buffer = DemoBuffer(episodes_with_marker(9.0, count=2), sampler)
    rng = np.random.default_rng(0)
    batch, is_demo = mix_batches(agent_buffer.sample(96, rng), demo_buffer.sample(32, rng))
    assert len(is_demo) == 128 and is_demo.sum() == 32
    assert np.all(batch["observation"][is_demo] == 9.0) and np.all(batch["observation"][~is_demo] == 1.0)
    assert batch["reward"].shape == (128,)


def test_normalizer_standardises_and_clips():
    rng = np.random.default_rng(0)
    data = rng.normal(loc=[3.0, -2.0], scale=[2.0, 0.001], size=(10_000, 2))
    normalizer = RunningNormalizer(2, eps=0.01, clip=5.0)
    normalizer.update(data[:5000])
    normalizer.update(data[5000:])
    out = normalizer.normalize(data)
    assert abs(out[:, 0].mean()) < 0.02 and abs(out[:, 0].std() - 1) < 0.02
    assert normalizer.std[1] == pytest.approx(0.01), (
        "the std floor keeps a near-constant input from exploding"
    )
    assert np.abs(normalizer.normalize(np.array([[1e6, 0.0]]))).max() == 5.0
    copy = RunningNormalizer(2)
    copy.load_state_dict(normalizer.state_dict())
    assert np.allclose(copy.normalize(data[:10]), out[:10])


def test_paper_epsilon_decays_linearly_then_stays():
    from dh2_lite.rl.exploration import linear_epsilon
    from dh2_lite.run.settings import preset

    paper = preset("paper").algorithm

    def at(step: int) -> float:
        return linear_epsilon(
            step, paper.random_eps_start, paper.random_eps_end, paper.random_eps_decay_steps
        )

    assert (at(0), at(50_000), at(100_000), at(300_000)) == (1.0, 0.5, 0.0, 0.0)


def test_exploration_noise_and_random_actions():
    from dh2_lite.rl.exploration import explore

    rng = np.random.default_rng(0)
    policy = np.full((10_000, 4), 0.9, dtype=np.float32)
    assert np.array_equal(explore(policy, 0.0, 0.0, rng), policy)
    assert explore(policy, 0.2, 0.0, rng).max() == 1.0, "noisy actions are clipped to the action range"
    centred = explore(np.zeros_like(policy), 0.2, 0.0, rng)
    assert abs(float(centred.std()) - 0.2) < 0.01
    mixed = explore(policy, 0.0, 0.3, rng)
    random_rows = np.any(mixed != 0.9, axis=1)
    assert abs(random_rows.mean() - 0.3) < 0.02 and mixed.min() >= -1.0
