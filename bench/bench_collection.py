"""Environment steps per second while collecting, against the bare environment.

* bare: ``env.step`` with random actions through gymnasium, nothing else;
* collecting: ``rollouts.collect_episodes`` (actor forward pass on the batch
  of environments, exploration noise, storing arrays).

Run: ``python bench/bench_collection.py [--env FetchPush-v4] [--episodes 40]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from dh2_lite.rl.agent import DDPGAgent
from dh2_lite.rl.exploration import explore
from dh2_lite.run.settings import preset
from dh2_lite.tasks.envs import env_dimensions, make_env
from dh2_lite.tasks.rollouts import collect_episodes


def bare_steps_per_second(env_id: str, steps: int) -> float:
    env = make_env(env_id)
    env.reset(seed=0)
    start = time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - start)


def collecting_steps_per_second(env_id: str, episodes: int) -> float:
    config = preset("fast")
    envs = [make_env(env_id) for _ in range(config.loop.episodes_per_cycle)]
    agent = DDPGAgent(env_dimensions(envs[0]), config.algorithm)
    rng = np.random.default_rng(0)
    steps, start = 0, time.perf_counter()
    for cycle in range(episodes // len(envs)):

        def behaviour(observation, goal):
            return explore(agent.policy_action(observation, goal), 0.2, 0.3, rng)

        episodes_, _ = collect_episodes(envs, behaviour, [cycle * 10 + i for i in range(len(envs))])
        steps += episodes_["action"].shape[0] * episodes_["action"].shape[1]
    return steps / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="FetchPush-v4")
    parser.add_argument("--episodes", type=int, default=40)
    args = parser.parse_args()
    torch.set_num_threads(preset("fast").loop.torch_threads)
    bare = bare_steps_per_second(args.env, args.episodes * 50)
    collecting = collecting_steps_per_second(args.env, args.episodes)
    print(
        f"{args.env}: bare env {bare:.0f} steps/s, collecting with the agent {collecting:.0f} steps/s "
        f"({collecting / bare:.0%} of bare)"
    )


if __name__ == "__main__":
    main()
