"""Batch sources (``dh2_lite.rl.batch_sources``): what each sampling scheme hands the agent, and what
it does with the TD errors it gets back."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from dh2_lite.rl.batch_sources import AgentBatches, DDPGfDBatches, DemoMixBatches, PrioritizedDemoBatches
from dh2_lite.rl.demo_buffer import DemoBuffer, mix_batches
from dh2_lite.rl.her import HerSampler
from dh2_lite.rl.prioritized import PrioritizedFunctions, PrioritizedSampler
from dh2_lite.rl.replay_buffer import EpisodeReplayBuffer
from dh2_lite.tasks.toy_envs import BitFlippingEnv


def marked(marker: float, count: int) -> dict[str, np.ndarray]:
    """``count`` 3-bit episodes whose every entry is ``marker``: which buffer a row came from."""
    shapes = {"observation": 4, "achieved_goal": 4, "desired_goal": 4, "action": 3}
    return {key: np.full((count, steps, 3), marker, np.float32) for key, steps in shapes.items()}


def buffers():
    sampler = HerSampler(BitFlippingEnv(3).compute_reward, k=0)
    agent = EpisodeReplayBuffer(300, 3, 3, 3, 3, sampler)
    agent.add_episodes(marked(1.0, count=5))
    return agent, DemoBuffer(marked(9.0, count=2), sampler)


def test_agent_batches_hold_only_the_agents_rows():
    agent, _ = buffers()
    batch = AgentBatches(agent, 64).sample(np.random.default_rng(0), updates=0)
    assert batch.is_demo is None and batch.weights is None
    assert batch.rows["observation"].shape == (64, 3) and np.all(batch.rows["observation"] == 1.0)


def test_demo_mix_has_the_asked_share_of_demonstrations_unweighted():
    agent, demos = buffers()
    batch = DemoMixBatches(agent, demos, 96, 32, mix_batches).sample(np.random.default_rng(0), 0)
    assert batch.is_demo is not None and batch.is_demo.sum() == 32 and len(batch.is_demo) == 128
    assert np.all(batch.rows["observation"][batch.is_demo] == 9.0) and batch.weights is None


def test_prioritized_demos_weigh_the_demo_rows_only_and_take_their_td_errors_back():
    agent, demos = buffers()
    priorities = PrioritizedSampler(len(demos), alpha=1.0, eps=0.01)
    source = PrioritizedDemoBatches(agent, demos, 96, 32, mix_batches, priorities, beta0=0.4, beta_updates=10)
    priorities.priorities[:] = np.linspace(0.1, 5.0, len(demos))  # skewed: weights differ
    batch = source.sample(np.random.default_rng(0), updates=0)
    assert batch.weights is not None and batch.is_demo is not None and batch.demo_items is not None
    assert np.all(batch.weights[~batch.is_demo] == 1.0), "the agent's own rows are drawn uniformly: weight 1"
    assert (
        batch.weights[batch.is_demo].mean() == pytest.approx(1.0) and batch.weights[batch.is_demo].std() > 0
    )
    td_errors = np.full(128, 7.0, dtype=np.float32)
    td_errors[batch.is_demo] = -np.arange(32) / 10  # the demonstration rows' own errors, in row order
    source.after_update(batch, td_errors)
    last = {item: row for row, item in enumerate(batch.demo_items)}  # a repeated item keeps its last row
    for item, row in last.items():
        assert priorities.priorities[item] == pytest.approx(row / 10 + 0.01), "|δ| + ε of the item's own row"
    assert not np.any(priorities.priorities == 7.01), "an agent row's error never reaches a demo's priority"


def test_prioritized_state_round_trips_and_refuses_other_demonstrations():
    agent, demos = buffers()

    def source(size: int) -> PrioritizedDemoBatches:
        return PrioritizedDemoBatches(agent, demos, 8, 8, mix_batches, PrioritizedSampler(size), 0.4, 10)

    saved = source(len(demos))
    saved.priorities.priorities[:] = np.arange(1, len(demos) + 1)
    restored = source(len(demos))
    restored.load_state({"torch_rng": "ignored", **saved.state()})
    assert np.array_equal(restored.priorities.priorities, saved.priorities.priorities)
    with pytest.raises(ValueError, match="other demonstrations"):
        source(len(demos) + 1).load_state(saved.state())
    assert AgentBatches(agent, 8).state() == {}


def test_the_scheme_is_chosen_by_name_and_a_run_saved_with_the_old_flag_keeps_its_scheme():
    """``demo_sampling`` names a key of ``DEMO_SAMPLINGS``; a config saved with ``demo_priority``
    (before the schemes had names) loads as the scheme it ran; the old override says the new one."""
    from dh2_lite.errors import UserError
    from dh2_lite.rl.batch_sources import DEMO_SAMPLINGS
    from dh2_lite.run.overrides import apply_overrides, parse_overrides
    from dh2_lite.run.settings import TrainConfig, preset

    saved = preset("fast").to_dict()
    del saved["algorithm"]["demo_sampling"]
    for old, scheme in ((True, "prioritized"), (False, "uniform")):
        nested = {**saved, "algorithm": {**saved["algorithm"], "demo_priority": old}}
        flat = {**saved["algorithm"], **saved["loop"], "demo_priority": old}  # as saved before the split
        assert TrainConfig.from_dict(nested).algorithm.demo_sampling == scheme
        assert TrainConfig.from_dict(flat).algorithm.demo_sampling == scheme
    assert set(DEMO_SAMPLINGS) >= {"uniform", "prioritized"}
    with pytest.raises(UserError, match="demo_sampling=prioritized"):
        parse_overrides(["demo_priority=true"])
    with pytest.raises(UserError, match="demo_sampling=prioritized"):
        apply_overrides(preset("fast"), {"demo_priority": True})
    with pytest.raises(UserError, match="demonstration sampling .*uniform"):
        apply_overrides(preset("fast"), {"demo_sampling": "sorted"})


class QuadraticCritic(torch.nn.Module):
    """Q(x, a) = Σx − c Σa²: ∇ₐQ = −2ca, so |∇ₐQ|² = 4c² Σa², known by hand."""

    def __init__(self, c: float) -> None:
        super().__init__()
        self.c = torch.nn.Parameter(torch.tensor(c))

    def forward(self, x: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return x.sum(-1) - self.c * (action**2).sum(-1)


class Learner:
    def __init__(self, c: float = 0.5) -> None:
        self.critic = QuadraticCritic(c)

    def network_input(self, observation: np.ndarray, goal: np.ndarray) -> torch.Tensor:
        return torch.as_tensor(np.concatenate([observation, goal], -1))


def pool(agent, demos, batch_size: int = 256) -> DDPGfDBatches:
    return DDPGfDBatches(agent, demos, batch_size, mix_batches, PrioritizedFunctions(), Learner())


def test_ddpgfd_draws_agent_and_demonstration_rows_from_one_pool_and_weighs_every_row():
    agent, demos = buffers()  # 5 agent episodes and 2 demonstration episodes of 3 steps: 15 + 6 items
    source = pool(agent, demos)
    batch = source.sample(np.random.default_rng(0), updates=0)
    assert batch.is_demo is not None and batch.weights is not None and batch.items is not None
    assert np.all(batch.rows["observation"][batch.is_demo] == 9.0)
    assert np.all(batch.rows["observation"][~batch.is_demo] == 1.0), (
        "the agent's rows come first, then the demos'"
    )
    assert np.all(batch.items[~batch.is_demo] < 15) and np.all(batch.items[batch.is_demo] >= 15)
    share = batch.is_demo.mean()
    assert 6 / 21 - 0.1 < share < 6 / 21 + 0.1, f"equal priorities draw by count: {share:.2f} of the rows"
    assert batch.weights.mean() == pytest.approx(1.0), "the weights average 1 over the batch"
    source.demo_priorities[:] = 50.0  # the critic gets the demonstrations wrong: they are drawn more
    skewed = source.sample(np.random.default_rng(0), updates=0)
    assert skewed.is_demo is not None and skewed.weights is not None and skewed.is_demo.mean() > share + 0.2
    assert skewed.weights[skewed.is_demo].mean() < skewed.weights[~skewed.is_demo].mean(), (
        "drawn more: weigh less"
    )


def test_ddpgfd_priorities_are_the_squared_td_error_plus_the_action_gradient_plus_the_demo_bonus():
    agent, demos = buffers()
    source = pool(agent, demos, batch_size=64)
    batch = source.sample(np.random.default_rng(1), updates=0)
    assert batch.items is not None and batch.is_demo is not None
    td_errors = np.linspace(-1.0, 1.0, 64).astype(np.float32)
    source.after_update(batch, td_errors)
    gradient = 4 * 0.5**2 * (batch.rows["action"] ** 2).sum(-1)  # |∇ₐQ|² of the quadratic critic
    expected = td_errors.astype(np.float64) ** 2 + 1.0 * gradient + 1e-3 + 1.0 * batch.is_demo
    last = {item: row for row, item in enumerate(batch.items)}  # a repeated item keeps its last row
    for item, row in last.items():
        held = source.agent_priorities.reshape(-1)[item] if item < 15 else source.demo_priorities[item - 15]
        assert held == pytest.approx(expected[row]), f"item {item}: δ² + λ|∇ₐQ|² + ε (+ ε_D), of its own row"
    assert source.learner.critic.c.grad is None, "the gradient pass leaves the critic's own gradients alone"
    agent.add_episodes(marked(1.0, count=1))
    source.sample(np.random.default_rng(2), updates=1)
    assert source.max_priority == pytest.approx(expected.max())
    assert np.all(source.agent_priorities[5] == source.max_priority), "a new episode enters at the top"


def test_ddpgfd_state_round_trips_and_refuses_another_buffer():
    agent, demos = buffers()
    saved = pool(agent, demos)
    saved.agent_priorities[:5] = np.arange(15.0).reshape(5, 3)
    saved.demo_priorities[:] = 7.0
    state = saved.state()
    restored = pool(agent, demos)
    restored.load_state({"torch_rng": "ignored", **state})
    assert np.array_equal(restored.agent_priorities, saved.agent_priorities)
    assert np.array_equal(restored.demo_priorities, saved.demo_priorities)
    agent.add_episodes(marked(1.0, count=1))
    with pytest.raises(ValueError, match="another buffer"):
        pool(agent, demos).load_state(state)


@pytest.mark.slow
def test_a_ddpgfd_run_is_deterministic_resumes_where_it_stopped_and_differs_from_the_two_buffers(
    reach_demos, tmp_path
):
    from dh2_lite.run.request import TrainRequest
    from dh2_lite.run.training import train

    def run(sampling: str, steps: int, out=None, resume=False):
        settings = {"demo_sampling": sampling, "pipelined": False}
        request = TrainRequest(
            "FetchReach-v4",
            "dh2",
            "smoke",
            settings,
            steps=steps,
            seed=5,
            demos=reach_demos,
            out_dir=out,
            resume=resume,
        )
        return [
            {k: v for k, v in row.items() if k != "wall_seconds"}
            for row in train(request, progress=False).history
        ]

    whole = run("ddpgfd", 400)
    assert whole == run("ddpgfd", 400), "the same seed must give the same run"
    assert whole != run("uniform", 400), "one pool must train differently from the two buffers"
    run("ddpgfd", 200, tmp_path / "run")
    assert run("ddpgfd", 400, tmp_path / "run", resume=True) == whole, (
        "resumed with its priorities, as if never stopped"
    )
