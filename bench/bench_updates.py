"""Gradient updates per second: dh2_lite's agent vs a bare torch update of the same networks.

The bare update is the least any DDPG implementation must do per minibatch
(two forward/backward passes of two MLPs, two Adam steps); the difference to
``DDPGAgent.update`` is our overhead (normalising inputs, HER sampling,
logging). Run: ``python bench/bench_updates.py [--threads 1 2] [--batch 256 1024]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from collections.abc import Callable

import numpy as np
import torch

from dh2_lite.rl.agent import DDPGAgent
from dh2_lite.rl.dimensions import EnvDimensions
from dh2_lite.rl.her import HerSampler
from dh2_lite.rl.networks import Actor, Critic
from dh2_lite.rl.replay_buffer import EpisodeReplayBuffer
from dh2_lite.run.settings import preset

PUSH = EnvDimensions(observation_dim=25, goal_dim=3, action_dim=4, horizon=50)


def bare_update_step(batch: int, hidden: tuple[int, ...]) -> Callable[[], None]:
    """One bare update of Push-sized networks per call: the least any DDPG implementation does."""
    input_dim = PUSH.observation_dim + PUSH.goal_dim
    actor, critic = Actor(input_dim, 4, hidden), Critic(input_dim, 4, hidden)
    actor_target, critic_target = Actor(input_dim, 4, hidden), Critic(input_dim, 4, hidden)
    actor_opt, critic_opt = (
        torch.optim.Adam(actor.parameters(), fused=True),
        torch.optim.Adam(critic.parameters(), fused=True),
    )
    x, next_x = torch.randn(batch, input_dim), torch.randn(batch, input_dim)
    a, r = torch.rand(batch, 4) * 2 - 1, -torch.ones(batch)

    def step() -> None:
        with torch.no_grad():
            y = r + 0.98 * critic_target(next_x, actor_target(next_x))
        loss = ((critic(x, a) - y) ** 2).mean()
        critic_opt.zero_grad()
        loss.backward()
        critic_opt.step()
        loss = -critic(x, actor(x)).mean()
        actor_opt.zero_grad()
        loss.backward()
        actor_opt.step()

    return step


def agent_update_step(batch: int, hidden: tuple[int, ...]) -> tuple[DDPGAgent, Callable[[], object]]:
    """The fast preset's agent (with ``hidden``) and one ``DDPGAgent.update`` of a HER-sampled batch
    per call, from a buffer of 200 random Push-sized episodes."""
    config = dataclasses.replace(preset("fast").algorithm, batch_size=batch, hidden_sizes=hidden)
    rng = np.random.default_rng(0)
    sampler = HerSampler(lambda ag, g, info: -(np.linalg.norm(ag - g, axis=-1) > 0.05).astype(np.float32))
    buffer = EpisodeReplayBuffer(100_000, 25, 3, 4, 50, sampler)
    episodes = {
        k: rng.standard_normal((200, *s)).astype(np.float32)
        for k, s in {
            "observation": (51, 25),
            "achieved_goal": (51, 3),
            "desired_goal": (51, 3),
            "action": (50, 4),
        }.items()
    }
    buffer.add_episodes(episodes)
    agent = DDPGAgent(PUSH, config)
    agent.update_normalizers(episodes)
    return agent, lambda: agent.update(buffer.sample(batch, rng))


def per_second(step: Callable[[], object], seconds: float) -> float:
    """Calls of ``step`` per second, over ``seconds``."""
    count, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        step()
        count += 1
    return count / (time.perf_counter() - start)


def bare_updates_per_second(batch: int, hidden: tuple[int, ...], seconds: float) -> float:
    return per_second(bare_update_step(batch, hidden), seconds)


def agent_updates_per_second(batch: int, hidden: tuple[int, ...], seconds: float) -> float:
    return per_second(agent_update_step(batch, hidden)[1], seconds)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    parser.add_argument(
        "--batch", type=int, nargs="+", default=[256, 512, 1024], help="batch sizes (the fast preset: 512)"
    )
    parser.add_argument(
        "--hidden",
        type=int,
        nargs="+",
        default=[128, 128, 128],
        help="hidden layer widths (the fast preset: 128 128 128)",
    )
    parser.add_argument("--seconds", type=float, default=3.0)
    args = parser.parse_args()
    hidden = tuple(args.hidden)
    print(f"networks {hidden}, Push-sized inputs (28 → 4)")
    print(f"{'threads':>7} {'batch':>6} {'bare upd/s':>11} {'agent upd/s':>12} {'agent samples/s':>16}")
    for threads in args.threads:
        torch.set_num_threads(threads)
        for batch in args.batch:
            bare = bare_updates_per_second(batch, hidden, args.seconds)
            ours = agent_updates_per_second(batch, hidden, args.seconds)
            print(f"{threads:>7} {batch:>6} {bare:>11.1f} {ours:>12.1f} {ours * batch:>16.0f}")


if __name__ == "__main__":
    main()
