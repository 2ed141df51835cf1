"""How long a fresh process takes to load a shipped policy and play its first episode.

A policy loaded to play (``learns=False``: ``eval``, ``show``, ``render``, lesson 05's videos)
has no optimizers; making one imports ``torch._dynamo``. This prints, for each way of building
the agent, the median wall-clock seconds over fresh processes from the interpreter's start to the
end of one FetchPush episode, and whether ``torch._dynamo`` was imported. Run it on an idle machine:

    python bench/bench_startup.py --policy pretrained/FetchPush-v4-dh2.json --repeats 5
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time

PLAY = """
import json, sys
from dh2_lite.rl.agent import DDPGAgent
from dh2_lite.run.pretrained import load_policy
from dh2_lite.tasks.envs import make_task_env
from dh2_lite.tasks.rollouts import run_episode
agent, description = load_policy({policy!r})
if {learns}:  # the same policy in an agent that could learn: it makes its two Adam optimizers
    learner = DDPGAgent(agent.dimensions, agent.config)
    learner.actor.load_state_dict(agent.actor.state_dict())
    learner.observation_normalizer = agent.observation_normalizer
    learner.goal_normalizer = agent.goal_normalizer
    agent = learner
run_episode(make_task_env(description["env_id"]), agent.act, 0)
print(json.dumps({{"dynamo": "torch._dynamo" in sys.modules}}))
"""


def play_once(policy: str, learns: bool) -> tuple[float, bool]:
    """(seconds from the process's start to its episode's end, whether torch._dynamo was imported)."""
    started = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-c", PLAY.format(policy=policy, learns=learns)],
        capture_output=True,
        text=True,
        check=True,
    )
    return time.perf_counter() - started, json.loads(done.stdout.strip().splitlines()[-1])["dynamo"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policy", default="pretrained/FetchPush-v4-dh2.json")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    play_once(args.policy, False)  # the first start reads the files from disk: not timed
    for learns in (True, False):
        runs = [play_once(args.policy, learns) for _ in range(args.repeats)]
        times = sorted(seconds for seconds, _ in runs)
        print(
            f"learns={learns!s:5}: median {statistics.median(times):.2f} s "
            f"(min {times[0]:.2f}, max {times[-1]:.2f}) over {args.repeats} fresh processes; "
            f"torch._dynamo imported: {runs[0][1]}",
            flush=True,
        )


if __name__ == "__main__":
    main()
