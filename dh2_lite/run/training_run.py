"""The state of one training run: buffers, agent, counters, history; one cycle and one epoch.

One *cycle* collects ``episodes_per_cycle`` episodes (one per environment,
stepped side by side so the actor runs on a batch), stores them, and makes
``updates_per_cycle`` gradient updates (N times that on each of N workers:
``LoopConfig.updates_times_workers``). An *epoch* is ``cycles_per_epoch``
cycles and then a test of the deterministic policy on ``eval_episodes``
fixed episodes (seeds ``EVAL_SEED`` + i), which gives one logged row.
``run.training.train`` drives the epochs; a notebook can too.

Where the episodes are played is a part of its own (``run.collection``):
here, or, with ``LoopConfig.pipelined`` (the default), in a collector
process one cycle ahead while this one makes the updates. Which batches the
updates learn from is another (``rl.batch_sources``). The learning itself
(HER sampling, the demonstration mix, the losses, with a student's
functions) always runs here.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import torch

from dh2_lite.errors import UserError, first_line
from dh2_lite.rl.agent import AgentFunctions, DDPGAgent
from dh2_lite.rl.batch_sources import BatchSource, MixBatches, SourceParts, make_batch_source
from dh2_lite.rl.collectives import SINGLE, Collectives
from dh2_lite.rl.config import DEMONSTRATION_ALGORITHMS
from dh2_lite.rl.demo_buffer import DemoBuffer, mix_batches
from dh2_lite.rl.her import HerFunctions, HerSampler
from dh2_lite.rl.prioritized import PrioritizedFunctions
from dh2_lite.rl.replay_buffer import EpisodeReplayBuffer
from dh2_lite.run.collection import (
    Collection,
    InProcessCollection,
    PipelinedCollection,
    restored_in_flight,
)
from dh2_lite.run.interrupts import StopFlag
from dh2_lite.run.request import TrainRequest, check_confirmable, package_versions
from dh2_lite.run.run_folder import ResumePoint
from dh2_lite.run.run_record import RunRecord
from dh2_lite.tasks.envs import env_dimensions, make_task_env


@dataclass(frozen=True)
class TrainingFunctions:
    """Every graded function a training run calls: the agent's update (exercises 2 and 4),
    HER's four steps (exercise 3), the demonstration mix (exercise 4.1) and, with
    ``demo_sampling``'s prioritised draw of the demonstrations (exercise 6).

    The library's by default; ``dh2_lite.course.implementation.implementation(...).training_functions``
    is a student's, so a student's code is what trains the arm.
    """

    agent: AgentFunctions = field(default_factory=AgentFunctions)
    her: HerFunctions = field(default_factory=HerFunctions)
    mix_batches: MixBatches = mix_batches
    priority: PrioritizedFunctions = field(default_factory=PrioritizedFunctions)


class TrainingRun:
    """One run's state, built fresh from a checked ``TrainRequest`` or from a ``ResumePoint``.

    Args:
        request: what to train (``TrainRequest.check`` has read its demonstrations).
        saved: the moment to resume from (``RunFolder.resume_point``), or None for a fresh run.
        stop: set by a signal (``run.interrupts``): ends the current cycle after the update in progress.
        functions: the graded functions the run calls (default: the library's).
        workers: this process's ranks (``run.distributed``); ``SINGLE`` for one process.
    """

    def __init__(
        self,
        request: TrainRequest,
        saved: ResumePoint | None = None,
        stop: StopFlag | None = None,
        functions: TrainingFunctions | None = None,
        workers: Collectives = SINGLE,
    ) -> None:
        self.request, self.env_id, self.algo, self.seed = request, request.env_id, request.algo, request.seed
        self.workers = workers
        self.stop = stop or StopFlag()
        self.functions = functions = functions or TrainingFunctions()
        self.resume_note = saved.note if saved is not None else None
        self.saved_record = _record_of(saved, request) if saved is not None else None
        if self.saved_record is not None:  # a resumed run keeps its own settings
            self.config = config = self.saved_record.config
            self.overrides = self.saved_record.overrides
        else:
            self.config = config = request.config()
            self.overrides = dict(request.overrides)
        check_confirmable(request.confirm_episodes, config)
        algorithm = config.algorithm  # what the agent, its batches and its exploration read

        # Each rank its own stream of episodes; rank 0's is a single process's, so --workers 1 is unchanged.
        seed = request.seed
        self.rng = np.random.default_rng(seed if workers.rank == 0 else [seed, workers.rank])
        task_env = make_task_env(request.env_id)
        self.dimensions = dims = env_dimensions(task_env)
        reward_function = task_env.unwrapped.compute_reward
        self.exploration = algorithm.make_exploration()
        her_k = 0.0 if request.algo == "ddpg" else algorithm.her_k
        sampler = HerSampler(reward_function, algorithm.her_strategy, her_k, functions.her)
        self.buffer = EpisodeReplayBuffer(
            algorithm.buffer_size, dims.observation_dim, dims.goal_dim, dims.action_dim, dims.horizon, sampler
        )
        self.demo_buffer: DemoBuffer | None = None
        if request.algo in DEMONSTRATION_ALGORITHMS:
            from dh2_lite.demos.demo_file import Demonstrations, check_dimensions

            demos = request.demos
            if not isinstance(demos, Demonstrations):
                raise UserError(
                    f"[[algo {request.algo}]] needs demonstrations: "
                    "pass the request through TrainRequest.check"
                )
            check_dimensions(demos, dims, where=f"the demonstrations of {demos.env_id}")
            demo_k = algorithm.her_k if algorithm.demo_her else 0.0
            demo_sampler = HerSampler(reward_function, algorithm.her_strategy, demo_k, functions.her)
            self.demo_buffer = DemoBuffer(demos.episodes(), demo_sampler)
        self.agent = DDPGAgent(dims, algorithm, request.device_name, functions.agent, workers)
        parts = SourceParts(
            self.buffer, self.demo_buffer, algorithm, functions.mix_batches, functions.priority, self.agent
        )
        self.batches: BatchSource = make_batch_source(parts)  # rl.batch_sources, by demo_sampling

        self.history: list[dict] = []
        self.env_steps = self.episodes = 0
        self.epsilon = algorithm.random_eps_start
        self.wall_seconds_before = 0.0  # time spent before a resume
        in_flight: tuple[dict | None, tuple[dict, dict] | None] = (None, None)
        if saved is not None:
            in_flight = self._restore(saved)
        elif self.demo_buffer is not None:
            self.agent.update_normalizers(self.demo_buffer.storage)
        # Where the episodes are played: last, so that nothing above may fail with a process started.
        self.collection = self._collection(in_flight)
        self.started = time.perf_counter()

    def _collection(self, in_flight: tuple[dict | None, tuple[dict, dict] | None]) -> Collection:
        """Here (serial), or a collector process one cycle ahead (``LoopConfig.pipelined``)."""
        config, request, workers = self.config, self.request, self.workers
        if not config.loop.pipelined:
            # A signal during a long test stops a single process at once; ranks stop together.
            stopped = (lambda: self.stop.requested) if workers.world_size == 1 else None
            return InProcessCollection(request.env_id, config.loop, self.exploration, self.rng, stopped)
        return PipelinedCollection(
            request.env_id,
            self.dimensions,
            config,
            self.exploration,
            request.seed,
            workers.rank,
            self._steps_per_cycle,
            self.agent,
            self.env_steps,
            self._cycle,
            in_flight,
            # A stop while waiting for the collector ends the wait; ranks stop together, at an epoch's end.
            (lambda: self.stop.requested) if workers.world_size == 1 else (lambda: False),
        )

    @property
    def _steps_per_cycle(self) -> int:
        """Env steps one cycle adds to the run: every rank's."""
        return self.workers.world_size * self.config.loop.episodes_per_cycle * self.dimensions.horizon

    @property
    def _cycle(self) -> int:
        """The number of the next cycle (0 for the first)."""
        return self.episodes // (self.workers.world_size * self.config.loop.episodes_per_cycle)

    def close(self) -> None:
        """Stop the collector process, if there is one (``train`` always does). Safe to call twice."""
        self.collection.close()

    def __enter__(self) -> "TrainingRun":
        return self

    def __exit__(self, *exception: object) -> None:
        self.close()

    @property
    def wall_seconds(self) -> float:
        """Wall-clock seconds of the whole run, resumes included."""
        return self.wall_seconds_before + time.perf_counter() - self.started

    def stop_requested(self) -> bool:
        """Whether a signal asked this run to stop; in a data-parallel run, whether it asked any rank.

        Asked at the end of each cycle, on every rank at once, so all ranks stop at the same update.
        """
        if self.workers.world_size == 1:
            return self.stop.requested
        return bool(self.workers.sum_arrays(np.array([float(self.stop.requested)]))[0] > 0)

    def stop_reason(self) -> str | None:
        """Why the run should stop now, as rank 0 sees it (on every rank: the run stops once), or None."""
        request, reason = self.request, None
        if request.seconds is not None and self.wall_seconds >= request.seconds:
            reason = "time budget"
        elif request.steps is not None and self.env_steps >= request.steps:
            reason = "step budget"
        elif request.target_success is not None and self.history:
            if self.history[-1]["success_rate"] >= request.target_success and self._confirmed():
                reason = "target success"
        return self.workers.broadcast(reason)

    def _confirmed(self) -> bool:
        """Whether the policy whose test just reached the target reaches it on ``confirm_episodes``
        further episodes too (always, without ``confirm_episodes``); the test's success is logged in
        its row as ``confirm_success``. The serial loop only (``TrainRequest.check``): its last row
        tests the agent as it is now."""
        episodes, row = self.request.confirm_episodes, self.history[-1]
        if episodes is None:
            return True
        if "confirm_success" not in row:  # (a resumed run keeps the confirmation it logged)
            row["confirm_success"] = self.collection.confirm(self.agent, episodes)
        assert self.request.target_success is not None
        return row["confirm_success"] >= self.request.target_success

    def run_cycle(self, logs: list[dict]) -> np.ndarray:
        """Collect one episode per env, store them, make the cycle's updates. Returns (N,) successes.

        Once ``self.stop`` is set the remaining updates are skipped (the one in progress finishes).
        """
        loop = self.config.loop
        episodes, success, self.epsilon = self.collection.cycle(self.agent, self.env_steps, self._cycle)
        self.buffer.add_episodes(episodes)
        self.agent.update_normalizers(episodes)
        # env_steps and episodes count every rank's: the run's, not this process's.
        self.env_steps += self._steps_per_cycle
        self.episodes += self.workers.world_size * loop.episodes_per_cycle
        for _ in range(loop.updates_per_rank_cycle(self.workers.world_size)):
            if self.workers.world_size == 1 and self.stop.requested:
                break  # (ranks stop together, at the end of a cycle: see stop_requested)
            batch = self.batches.sample(self.rng, self.agent.updates)
            result = self.agent.update(batch.rows, batch.is_demo, batch.weights)
            self.batches.after_update(batch, result.pop("td_errors"))
            logs.append(result)
        return success

    def run_epoch(self) -> dict | None:
        """``cycles_per_epoch`` cycles, then a test of the greedy policy; appends and returns the log row.

        Returns None, with no row and no test, when ``self.stop`` was set during the cycles (or,
        in a serial run of one worker, during the test).
        """
        logs: list[dict] = []
        successes = []
        for _ in range(self.config.loop.cycles_per_epoch):
            successes.append(self.run_cycle(logs))
            if self.stop_requested():
                return None
        train_success = np.concatenate(successes)
        if not self.workers.is_main:  # rank 0 alone tests and logs; the others only learn
            return {}
        row = {
            "wall_seconds": round(self.wall_seconds, 2),
            "env_steps": self.env_steps,
            "episodes": self.episodes,
            "updates": self.agent.updates,
            "train_success_rate": float(train_success.mean()),
            "epsilon": round(self.epsilon, 4),
            "workers": self.workers.world_size,
        }
        averaged = ["mean_q", "critic_loss", "actor_loss", "bc_loss"]
        if self.demo_buffer is not None:  # the share of demonstration rows the critic rates above μ
            averaged.append("q_filter_share")
            if self.config.algorithm.bc_weight_half_life > 0:  # the falling cloning weight λ, averaged too
                averaged.append("bc_weight")
        for key in averaged:
            row[key] = float(np.mean([log[key] for log in logs])) if logs else math.nan
        tested = self.collection.test(self.agent, row)
        if tested is None:  # a stop signal during the test
            return None
        logged = [self._log(tested_row, success) for tested_row, success in tested]
        return logged[-1] if logged else {}  # ({}: pipelined, this epoch's test still being played)

    def log_pending_test(self) -> dict | None:
        """Pipelined: wait for the test asked for at the end of the last epoch, log and return its row.

        None when no test is pending (serial runs never have one). ``train`` calls it before the
        last save, so a finished run's last row tests the agent it saved.
        """
        logged = [self._log(row, success) for row, success in self.collection.finish()]
        return logged[-1] if logged else None

    def _log(self, row: dict, success_rate: float) -> dict:
        """``row`` with its test's success rate (after ``updates``, where the CSV has it), appended."""
        logged: dict = {}
        for key, value in row.items():
            logged[key] = value
            if key == "updates":
                logged["success_rate"] = success_rate
        self.history.append(logged)
        return logged

    def record(self) -> RunRecord:
        """Everything but tensors that a checkpoint keeps of this moment (``run.run_record``)."""
        return RunRecord(
            env_id=self.env_id,
            algo=self.algo,
            seed=self.seed,
            config=self.config,
            dimensions=self.dimensions,
            history=self.history,
            env_steps=self.env_steps,
            episodes=self.episodes,
            wall_seconds=self.wall_seconds,
            numpy_rng=dict(self.rng.bit_generator.state),
            overrides=self.overrides,
            request=self.request.to_dict(),
            versions=package_versions(),
            pending_test_row=self.collection.saved_row(),
        )

    def metadata(self) -> dict:
        """``record()`` as the JSON values a checkpoint stores."""
        return self.record().to_dict()

    def agent_state(self) -> dict:
        """The agent's state dict plus torch's random state (and the demonstrations' priorities):
        tensors and plain values."""
        state = {**self.agent.state_dict(), "torch_rng": torch.get_rng_state()}
        state.update(self.collection.saved_tensors())  # pipelined: what is in flight
        state.update({name: torch.from_numpy(array) for name, array in self.batches.state().items()})
        return state

    def _restore(self, saved: ResumePoint) -> tuple[dict | None, tuple[dict, dict] | None]:
        """Load the saved moment; return what its pipelined loop had in flight (``(None, None)`` when
        serial), for the collection to ask for again."""
        agent_state, record = saved.agent_state, self.saved_record
        assert record is not None, "a resumed run has read its record"
        in_flight: tuple[dict | None, tuple[dict, dict] | None] = (None, None)
        try:
            self.agent.load_state_dict(agent_state)
            torch.set_rng_state(agent_state["torch_rng"])
            self.rng.bit_generator.state = record.numpy_rng
            if self.config.loop.pipelined:  # rank 0 alone tests
                pending = record.pending_test_row
                in_flight = restored_in_flight(agent_state, pending, self.agent, self.workers.is_main)
            if saved.buffer_state is not None:
                self.buffer.load_state_dict(saved.buffer_state)
            self.batches.load_state(agent_state)  # (it reads the keys its state() wrote), after the buffer
        except (KeyError, RuntimeError, TypeError, ValueError) as error:
            raise _cannot_resume(self.request, error) from None
        self.history = list(record.history) if self.workers.is_main else []  # rank 0 keeps the run's curve
        self.env_steps, self.episodes = record.env_steps, record.episodes
        self.wall_seconds_before = record.wall_seconds
        return in_flight

    def refill_rank_buffer(self) -> None:
        """Rank k > 0 resumed without a buffer of its own moment: an empty buffer and a fresh stream."""
        fresh = np.random.default_rng([self.seed, self.workers.rank, self.env_steps])
        self.rng.bit_generator.state = fresh.bit_generator.state  # (in place: the collection holds it too)


def _record_of(saved: ResumePoint, request: TrainRequest) -> RunRecord:
    """The record of the moment resumed from, or one line saying this version cannot resume it."""
    try:
        return RunRecord.from_dict(saved.metadata)
    except (KeyError, TypeError, ValueError) as error:
        raise _cannot_resume(request, error) from None


def _cannot_resume(request: TrainRequest, error: Exception) -> UserError:
    """The one-line refusal of a saved run this version cannot resume, naming what failed."""
    return UserError(
        f"{request.out_dir} holds a run this version of dh2_lite cannot resume "
        f"({type(error).__name__}: {first_line(error)}); start a new run with another [[out_dir]]"
    )
