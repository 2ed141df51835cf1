"""A shipped policy's test episodes with torch's threads as they were, and with one thread.

``tasks.evaluation`` plays every test episode with one torch thread. A policy acts on one
observation at a time; a second thread has nothing to share out, and when the other core is
busy (a training run beside it) each small matrix product waits for it. Run it on an idle
machine, and beside a training run:

    python bench/bench_eval_threads.py --policy pretrained/FetchPush-v4-dh2.json --episodes 20
"""

from __future__ import annotations

import argparse
import os
import time

import torch

from dh2_lite.run.pretrained import load_policy
from dh2_lite.tasks.envs import make_task_env
from dh2_lite.tasks.rollouts import run_episode
from dh2_lite.torch_scope import torch_threads


def seconds(threads: int, policy, env, episodes: int) -> float:
    """Wall-clock seconds for ``episodes`` episodes played with ``threads`` torch threads."""
    started = time.perf_counter()
    with torch_threads(threads):
        for i in range(episodes):
            run_episode(env, policy, 6_000_000 + i)
    return time.perf_counter() - started


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policy", default="pretrained/FetchPush-v4-dh2.json")
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    agent, description = load_policy(args.policy)
    env = make_task_env(description["env_id"])
    default = torch.get_num_threads()
    print(
        f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; torch's default {default} threads"
    )
    for repeat in range(args.repeats):  # alternating, so that a change of load falls on both
        timings = {threads: seconds(threads, agent.act, env, args.episodes) for threads in (default, 1)}
        shown = ", ".join(f"{threads} thread(s) {s:.2f} s" for threads, s in timings.items())
        print(f"{args.episodes} episodes, repeat {repeat}: {shown}", flush=True)


if __name__ == "__main__":
    main()
