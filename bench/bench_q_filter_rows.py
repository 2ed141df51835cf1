"""Which demonstration rows does the Q-filter keep: own-goal rows or relabelled ones?

One explanation of a low Q-filter share would be HER on the demonstrations (``demo_her``): a
demonstration's action is an expert's only for the goal the demonstrator pursued, and a row
relabelled with a goal the episode reached later may rightly be rated below the actor. If so,
the filter should keep rows with their own goal far more often than relabelled ones. This script
draws demonstration rows the way training does (``HerSampler``, the run's strategy and k) and
prints, for each saved run, the share kept on each kind:

    python bench/bench_q_filter_rows.py --demos DEMOS.npz RUN/checkpoint.pt [RUN2/checkpoint.pt ...]

Prints one line per checkpoint: env steps, and the share kept on rows with their own goal, on
relabelled rows, and on relabelled rows whose goal is already reached (reward 0).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from dh2_lite.demos.demo_file import load_demonstrations
from dh2_lite.lessons.diagnostics import q_filter_share
from dh2_lite.rl.her import GoalStrategy, HerSampler
from dh2_lite.run.trained_policy import load_agent
from dh2_lite.tasks.envs import make_task_env

ROWS = 20_000
"""Demonstration rows drawn per checkpoint: the shares' standard errors are below 0.01."""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--demos", type=Path, required=True, help="the demonstrations the runs trained with")
    parser.add_argument("checkpoints", type=Path, nargs="+")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    runs = [(path, *load_agent(path)) for path in args.checkpoints]  # each read once
    env_id, config = runs[0][2]["env_id"], runs[0][1].config  # the algorithm's settings
    episodes = load_demonstrations(args.demos, env_id=env_id).episodes()
    storage = {key: np.asarray(value, dtype=np.float32) for key, value in episodes.items()}
    env = make_task_env(env_id)
    sampler = HerSampler(env.unwrapped.compute_reward, GoalStrategy(config.her_strategy), config.her_k)
    rows = sampler.sample(storage, len(storage["action"]), ROWS, np.random.default_rng(args.seed))
    relabelled, reached = rows["relabelled"], rows["reward"] == 0
    kinds = {"own goal": ~relabelled, "relabelled": relabelled, "relabelled, reached": relabelled & reached}
    print(f"{env_id}: {ROWS} demonstration rows, HER {config.her_strategy} k={config.her_k:g}")
    for path, agent, metadata in runs:
        shares = [
            f"{kind} {q_filter_share(agent, rows['observation'][m], rows['goal'][m], rows['action'][m]):.2f}"
            f" ({m.sum()} rows)"
            for kind, m in kinds.items()
        ]
        print(f"{path.parent.name} at {metadata['env_steps']:,} steps: kept on " + ", ".join(shares))


if __name__ == "__main__":
    main()
