"""Where a run's episodes and tests are played: here, or in a collector process, behind one protocol.

``TrainingRun`` keeps the buffers, the agent and the counters; a *collection*
plays what it needs and hands it over. Two kinds, chosen once when a run is
built (``TrainingRun._collection``, by ``LoopConfig.pipelined``):

==========================  ============================================================
``InProcessCollection``     the serial loop: each cycle's episodes are played here, by the
                            agent as it is, then learnt from; each epoch's test runs here
``PipelinedCollection``     the collector process (``run.collector``) plays the next cycle
                            while this process makes the updates, with the policy of one
                            cycle before; each epoch's test is played there too, and its
                            row comes back at the end of the next epoch (or the run's)
==========================  ============================================================

The pipelined kind owns its one-cycle lag and its pending test, and what a
checkpoint must keep of them (``saved_tensors``, ``saved_row``), so a resumed
run asks again for what was in flight when it was saved.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import numpy as np

from dh2_lite.rl.agent import DDPGAgent
from dh2_lite.rl.dimensions import EnvDimensions
from dh2_lite.rl.exploration import Exploration
from dh2_lite.run.collector import Collector, play_cycle
from dh2_lite.run.loop_config import LoopConfig
from dh2_lite.run.settings import TrainConfig
from dh2_lite.tasks.envs import make_task_env
from dh2_lite.tasks.evaluation import evaluate, evaluate_unless_stopped

EVAL_SEED = 1_000_000
"""Test episodes use seeds EVAL_SEED, EVAL_SEED + 1, ...: the same start states at every evaluation."""

CONFIRM_SEED = 1_500_000
"""A confirmation test (``TrainRequest.confirm_episodes``) plays seeds CONFIRM_SEED + i: within the
selection range, apart from every epoch's tests (at most 10,000 episodes) and the held-out reports'
(3,000,000 and up)."""

Cycle = tuple[dict[str, np.ndarray], np.ndarray, float]
"""One cycle's (episodes, (E,) successes, the ε they were played with), as ``play_cycle`` gives."""

Tested = list[tuple[dict, float]]
"""The epoch rows whose tests finished, each with its test's success rate."""


class Collection(Protocol):
    """What the training loop asks of the place its episodes are played."""

    def cycle(self, agent: DDPGAgent, env_steps: int, cycle: int) -> Cycle:
        """The episodes of cycle number ``cycle``, the run having made ``env_steps`` steps before it."""
        ...

    def test(self, agent: DDPGAgent, row: dict) -> Tested | None:
        """Test ``agent``'s greedy policy at the end of an epoch whose log row is ``row``: the rows
        whose tests finished (``[]`` while one is still being played), or None if a stop signal
        came during the test (no row)."""
        ...

    def finish(self) -> Tested:
        """The rows of the tests still being played (before the last save: its last row is the
        saved agent's)."""
        ...

    def confirm(self, agent: DDPGAgent, episodes: int) -> float:
        """A confirmation test of the policy of the last row logged (``TrainRequest.confirm_episodes``)."""
        ...

    def saved_tensors(self) -> dict:
        """What a checkpoint's agent state keeps of the work in flight (``{}`` for none)."""
        ...

    def saved_row(self) -> dict | None:
        """The row of the test in flight, for the checkpoint's metadata (None for none)."""
        ...

    def close(self) -> None:
        """Stop what it started; safe to call twice."""
        ...


class InProcessCollection:
    """The serial loop's: episodes and tests played in this process, by the agent as it is now.

    Args:
        env_id, config: the task and the loop's settings (``episodes_per_cycle`` envs, ``eval_episodes``).
        exploration: the behaviour policy's noise (``rl.exploration``).
        rng: the run's generator (the episodes' seeds, the noise).
        stopped: whether a stop signal came; a test then ends at once, without its row. None: the
            test always finishes (data-parallel ranks stop together, at the end of a cycle).
    """

    def __init__(
        self,
        env_id: str,
        config: LoopConfig,
        exploration: Exploration,
        rng: np.random.Generator,
        stopped: Callable[[], bool] | None,
    ) -> None:
        self.envs = [make_task_env(env_id) for _ in range(config.episodes_per_cycle)]
        self.eval_env = make_task_env(env_id)
        self.exploration, self.rng, self.stopped = exploration, rng, stopped
        self.eval_episodes = config.eval_episodes

    def cycle(self, agent: DDPGAgent, env_steps: int, cycle: int) -> Cycle:
        epsilon = self.exploration.epsilon(env_steps)
        return (*play_cycle(self.envs, agent.policy_action, self.exploration, epsilon, self.rng), epsilon)

    def test(self, agent: DDPGAgent, row: dict) -> Tested | None:
        if self.stopped is None:
            result = evaluate(agent.act, self.eval_env, self.eval_episodes, EVAL_SEED)
            return [(row, float(result["success_rate"]))]
        stoppable = evaluate_unless_stopped(
            agent.act, self.eval_env, self.eval_episodes, EVAL_SEED, self.stopped
        )
        return None if stoppable is None else [(row, float(stoppable["success_rate"]))]

    def finish(self) -> Tested:
        return []

    def confirm(self, agent: DDPGAgent, episodes: int) -> float:
        """The greedy policy's success on ``episodes`` further episodes (seeds ``CONFIRM_SEED`` + i)."""
        return float(evaluate(agent.act, self.eval_env, episodes, CONFIRM_SEED)["success_rate"])

    def saved_tensors(self) -> dict:
        return {}

    def saved_row(self) -> dict | None:
        return None

    def close(self) -> None:
        pass


class PipelinedCollection:
    """The pipelined loop's: a collector process plays one cycle ahead and runs the tests.

    Args:
        env_id, dimensions, config, exploration: the task, its sizes, the settings (the loop's and the
            algorithm's the collector's agent acts with), the noise.
        seed, rank: the collector's random streams (``[seed, rank, cycle, ...]``).
        steps_per_cycle: env steps one cycle adds to the run (every rank's).
        agent: the agent whose policy plays the first cycle asked for, unless ``in_flight`` says
            what a resumed run had asked for.
        env_steps, cycle: the run's counts before the first cycle asked for.
        in_flight: ``(policy of the next episodes or None, (policy, row) of the pending test or
            None)``, what a saved run had in flight (``restored_in_flight``).
        stop_requested: asked while waiting for the collector (``Collector``).
    """

    def __init__(
        self,
        env_id: str,
        dimensions: EnvDimensions,
        config: TrainConfig,
        exploration: Exploration,
        seed: int,
        rank: int,
        steps_per_cycle: int,
        agent: DDPGAgent,
        env_steps: int,
        cycle: int,
        in_flight: tuple[dict | None, tuple[dict, dict] | None] = (None, None),
        stop_requested: Callable[[], bool] = lambda: False,
    ) -> None:
        self.exploration, self.steps_per_cycle = exploration, steps_per_cycle
        self.eval_episodes = config.loop.eval_episodes
        self.collector = Collector(env_id, dimensions, config, exploration, seed, rank, stop_requested)
        policy, self.pending = in_flight
        self.asked_policy: dict = {}
        self.asked_epsilon = 0.0
        self._ask(policy or agent.policy_state(), env_steps, cycle)
        if self.pending is not None:
            self.collector.evaluate(*self.pending, self.eval_episodes, EVAL_SEED)

    def _ask(self, policy: dict, env_steps: int, cycle: int) -> None:
        """Have the collector play cycle ``cycle`` with ``policy``, at the ε of ``env_steps``."""
        self.asked_policy, self.asked_epsilon = policy, self.exploration.epsilon(env_steps)
        self.collector.collect(cycle, self.asked_epsilon, policy)

    def cycle(self, agent: DDPGAgent, env_steps: int, cycle: int) -> Cycle:
        _, episodes, success = self.collector.episodes()
        epsilon = self.asked_epsilon
        # The next cycle is played by the policy of now (before these episodes are learnt from),
        # while this process makes the updates.
        self._ask(agent.policy_state(), env_steps + self.steps_per_cycle, cycle + 1)
        return episodes, success, epsilon

    def test(self, agent: DDPGAgent, row: dict) -> Tested | None:
        done = self.finish()  # the last epoch's
        self.pending = (agent.policy_state(), row)
        self.collector.evaluate(*self.pending, self.eval_episodes, EVAL_SEED)
        return done

    def finish(self) -> Tested:
        if self.pending is None:
            return []
        row, result = self.collector.evaluation()
        self.pending = None
        return [(row, float(result["success_rate"]))]

    def confirm(self, agent: DDPGAgent, episodes: int) -> float:
        raise RuntimeError("the pipelined loop cannot confirm a test (TrainRequest.check refuses it)")

    def saved_tensors(self) -> dict:
        tensors = {"collector_policy": self.asked_policy}
        if self.pending is not None:
            tensors["pending_test_policy"] = self.pending[0]
        return tensors

    def saved_row(self) -> dict | None:
        return None if self.pending is None else self.pending[1]

    def close(self) -> None:
        self.collector.close()


def restored_in_flight(
    agent_state: dict, row: dict | None, agent: DDPGAgent, tests: bool
) -> tuple[dict | None, tuple[dict, dict] | None]:
    """What a saved pipelined run had in flight: the policy of the episodes it had asked for, and
    its pending test, whose log row is ``row`` (``tests``: on the rank that tests). ``ValueError`` for
    policies of other networks."""
    shapes = _shapes(agent.policy_state())
    for policy in (agent_state.get("collector_policy"), agent_state.get("pending_test_policy")):
        if policy is not None and _shapes(policy) != shapes:
            raise ValueError("a saved policy of the collector does not fit this run's networks")
    pending = None
    if row is not None and "pending_test_policy" in agent_state and tests:
        pending = (agent_state["pending_test_policy"], dict(row))
    return agent_state.get("collector_policy"), pending


def _shapes(policy: dict) -> dict:
    """A policy state's parts, names and tensor shapes (None for plain values): what must match."""
    return {
        part: {name: getattr(value, "shape", None) for name, value in values.items()}
        for part, values in policy.items()
    }
