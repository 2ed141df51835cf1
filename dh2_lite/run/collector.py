"""A second process that plays the next cycle's episodes while the learner makes this cycle's updates.

On a 2-core laptop the serial loop leaves a core idle: it plays a cycle's
episodes, then makes the cycle's updates, one after the other. With
``LoopConfig.pipelined`` (the default) a collector process plays while the
learner learns. One cycle c, seen from both processes::

    learner    | wait for E_c | store E_c, send S_(c-1) | updates of cycle c ............ |
    collector  |  ...E_c      | play E_(c+1) with S_(c-1) ............ | test episodes |

``E_c`` are cycle c's episodes; ``S_(c-1)`` is the actor and the normalisers as
they were at the end of cycle c - 1, before ``E_c`` reached the normalisers.
So the policy that plays is always exactly one cycle older than the serial
loop's: ``updates_per_cycle`` updates (40 with the defaults) older. That lag is
harmless for an off-policy learner: a minibatch is drawn from a buffer of 10⁵
(``paper``) to 10⁶ (``fast``) transitions, almost all played by far older policies,
and 40 Adam steps barely move the actor. ``bench/bench_pipeline.py`` measures
it against the serial loop (``docs/results.md``).

**Always the same run.** What the collector plays depends on nothing that
timing could change: the policy of a fixed cycle, and random numbers (episode
seeds, exploration noise, random actions) drawn from
``numpy.random.default_rng([seed, rank, cycle, 1])``, a function of the cycle
alone. The same seed gives the same curve, and a resumed run needs no random
state of the collector's: only ``S_(c-1)``, which the checkpoint keeps.

**Tests off the learner's path.** At the end of an epoch the learner sends the
policy it ended with; the collector plays the ``EVAL_SEED`` test episodes one
at a time whenever it has no episodes to play, and the learner takes the
result at the end of the next epoch (or when the run stops). So each epoch's
row is logged one epoch late, and is the same row the serial loop would log
for that policy.

**No orphans.** The collector is forked on Linux (it inherits what is imported,
so it starts in milliseconds; spawned elsewhere), ignores SIGINT and SIGTERM (the learner decides when
the run stops, and saves first), dies with the learner (``PR_SET_PDEATHSIG``
on Linux, and end-of-file on its pipe everywhere), and is stopped by
``Collector.close``, which ``train`` always calls. A collector that dies
raises ``CollectorDied`` in the learner: one line, and the run saves. So does one that does not
answer within ``SILENCE_S`` (stopped, or stuck inside the simulator), and a stop signal while the
learner waits for it ends the run as a stop does (saved, exit 128 + the signal): the learner
waits in slices of ``POLL_S``, never in a ``recv`` that only the collector could end.

Transport: ``multiprocessing`` pipes of NumPy arrays (a cycle's episodes and an
actor are a few hundred kB; ``bench/bench_pipeline.py`` times the transfer).
"""

from __future__ import annotations

import contextlib
import multiprocessing
import signal
import sys
import time
import weakref
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import gymnasium
import numpy as np
import torch

from dh2_lite.errors import UserError, first_line
from dh2_lite.process_links import die_with_parent
from dh2_lite.rl.agent import DDPGAgent
from dh2_lite.rl.dimensions import EnvDimensions
from dh2_lite.rl.exploration import Exploration
from dh2_lite.rl.tensor_dicts import arrays_to_tensors
from dh2_lite.run.settings import TrainConfig
from dh2_lite.tasks.evaluation import evaluation_summary
from dh2_lite.tasks.rollouts import Episode, collect_episodes, run_episode

if TYPE_CHECKING:
    from multiprocessing.connection import Connection
    from multiprocessing.process import BaseProcess

COLLECTION_STREAM = 1
"""The last word of the collector's seed, ``[seed, rank, cycle, COLLECTION_STREAM]``: a stream of its own."""

START_METHOD = "fork" if sys.platform.startswith("linux") else "spawn"
"""Forked on Linux: the child inherits the imports and starts in milliseconds. Elsewhere (macOS,
Windows) fork is unsafe or missing, and a spawned child imports for a second or two."""


SILENCE_S = 600.0
"""Longest the learner waits for one answer (a cycle's episodes, or one test's): far longer than
either takes, so that ten minutes of silence is a collector that is gone, not a slow one."""

POLL_S = 0.25
"""How often the waiting learner looks at its stop flag and the collector's process."""


class CollectorDied(UserError):
    """The collector process ended before the run did (killed, or out of memory), or stopped answering."""


class CollectorAbandoned(CollectorDied):
    """A stop signal came while the learner waited for the collector: the run stops as a stop does."""


@dataclass(frozen=True)
class _CollectorTask:
    """What the collector process is started with: the task, its sizes, the settings, the run's
    exploration, and the seed and rank its random streams derive from (pickled to a spawned child)."""

    env_id: str
    dimensions: EnvDimensions
    config: TrainConfig
    exploration: Exploration
    seed: int
    rank: int


@dataclass
class _Evaluation:
    """Test episodes still to play for one policy, and those played."""

    policy: dict
    row: dict
    episodes: int
    seed: int
    played: list[Episode] = field(default_factory=list)


def play_cycle(
    envs: list[gymnasium.Env],
    policy_action: Callable[[np.ndarray, np.ndarray], np.ndarray],
    exploration: Exploration,
    epsilon: float,
    rng: np.random.Generator,
) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """One cycle's episodes, one per env, with exploration; the serial loop and the collector's.

    Args:
        envs: ``episodes_per_cycle`` environments of the task.
        policy_action: ``(observation (N, o), goal (N, g)) -> (N, A)`` deterministic actions.
        exploration: how the behaviour policy departs from them (``rl.exploration``).
        epsilon: the probability of a uniformly random action at each step.
        rng: draws the episodes' seeds first, then the noise and the random actions.

    Returns ``collect_episodes``'s (episodes, success).
    """
    seeds = [int(s) for s in rng.integers(0, 2**31 - 1, size=len(envs))]
    action_dim = int(np.prod(envs[0].action_space.shape or (1,)))  # (1 for a discrete action)
    noise = exploration.reset(len(envs), action_dim)  # the episodes start together

    def behaviour(observation: np.ndarray, goal: np.ndarray) -> np.ndarray:
        nonlocal noise
        actions, noise = exploration.act(policy_action(observation, goal), noise, epsilon, rng)
        return actions

    return collect_episodes(envs, behaviour, seeds)


def _transportable(policy: dict) -> dict:
    """A ``DDPGAgent.policy_state`` with its tensors as CPU NumPy arrays: pickled by value."""
    return {
        part: {
            key: value.detach().cpu().numpy() if isinstance(value, torch.Tensor) else value
            for key, value in values.items()
        }
        for part, values in policy.items()
    }


def _as_tensors(policy: dict) -> dict:
    """The inverse of ``_transportable``: each part's arrays as tensors again."""
    return {part: arrays_to_tensors(values) for part, values in policy.items()}


class Collector:
    """The learner's handle on its collector process: ask for episodes and tests, wait for them.

    Args:
        env_id: the task; the collector makes ``config.loop.episodes_per_cycle`` envs of it, and one
            more for the tests when the first test is asked for.
        dimensions, config: the run's sizes and settings (the agent the collector acts with).
        exploration: the run's (``rl.exploration``), a frozen value sent to the process as it is.
        seed, rank: the run's seed and this process's rank: the collector's random streams.
        stop_requested: asked while the learner waits; True ends the wait (``CollectorAbandoned``).
        silence_s: the longest wait for one answer before ``CollectorDied``.
    """

    def __init__(
        self,
        env_id: str,
        dimensions: EnvDimensions,
        config: TrainConfig,
        exploration: Exploration,
        seed: int,
        rank: int,
        stop_requested: Callable[[], bool] = lambda: False,
        silence_s: float = SILENCE_S,
    ) -> None:
        self._stop_requested, self._silence_s = stop_requested, silence_s
        context: Any = multiprocessing.get_context(START_METHOD)  # (typeshed's BaseContext lacks Process)
        self._connection, child_end = context.Pipe()
        self._process = context.Process(
            target=_serve,
            args=(child_end, _CollectorTask(env_id, dimensions, config, exploration, seed, rank)),
            name=f"dh2_lite collector (rank {rank})",
            daemon=True,
        )
        self._process.start()
        child_end.close()  # so that the learner reads end-of-file once the collector is gone
        self._waiting: dict[str, deque] = {"episodes": deque(), "evaluation": deque()}
        self._finalizer = weakref.finalize(self, _stop, self._process, self._connection)

    @property
    def pid(self) -> int | None:
        return self._process.pid

    def collect(self, cycle: int, epsilon: float, policy: dict) -> None:
        """Ask for cycle ``cycle``'s episodes, played by ``policy`` (``DDPGAgent.policy_state``)."""
        self._send(("collect", cycle, epsilon, _transportable(policy)))

    def evaluate(self, policy: dict, row: dict, episodes: int, seed: int) -> None:
        """Ask for a test of ``policy`` on episodes seeded ``seed``, ``seed + 1``, ...; ``row`` comes back
        with it."""
        self._send(("evaluate", _transportable(policy), row, episodes, seed))

    def episodes(self) -> tuple[int, dict[str, np.ndarray], np.ndarray]:
        """Wait for the oldest episodes asked for: (cycle, episodes, success), as ``play_cycle``."""
        return self._wait_for("episodes")

    def evaluation(self) -> tuple[dict, dict]:
        """Wait for the oldest test asked for: (its row, ``evaluate``'s summary)."""
        return self._wait_for("evaluation")

    def close(self) -> None:
        """Stop the collector and wait for it (killed after 5 s). Safe to call twice."""
        self._finalizer()

    def _send(self, message: tuple) -> None:
        try:
            self._connection.send(message)
        except (BrokenPipeError, ConnectionResetError, EOFError, OSError):
            raise self._died() from None

    def _wait_for(self, kind: str) -> Any:  # a message's payload, as unpickled: its kind's tuple
        while not self._waiting[kind]:
            self._wait_for_a_message()
            try:
                message = self._connection.recv()
            except (EOFError, ConnectionResetError, OSError):
                raise self._died() from None
            if message[0] == "error":
                self.close()
                raise UserError(f"the collector process failed: {message[1]}")
            self._waiting[message[0]].append(message[1:])
        return self._waiting[kind].popleft()

    def _wait_for_a_message(self) -> None:
        """Until the pipe holds a message: ``CollectorAbandoned`` on a stop, ``CollectorDied`` when the
        collector is gone or silent for ``silence_s`` (the end of file of a dead one is a message)."""
        deadline = time.monotonic() + self._silence_s
        while not self._connection.poll(POLL_S):
            if self._stop_requested():
                self.close()
                raise CollectorAbandoned("stopped while waiting for the collector")
            if time.monotonic() >= deadline:
                pid = self._process.pid
                self.close()
                raise CollectorDied(
                    f"the collector process (pid {pid}) did not answer for {self._silence_s:.0f} s "
                    "(stopped, or stuck in the simulator)"
                )

    def _died(self) -> CollectorDied:
        self._process.join(timeout=5)
        code = self._process.exitcode
        how = (
            f"was killed by signal {-code}"
            if code is not None and code < 0
            else f"exited with code {code}"
            if code is not None
            else "stopped answering"
        )
        self.close()
        return CollectorDied(f"the collector process (pid {self._process.pid}) {how}")


def _stop(process: BaseProcess, connection: Connection) -> None:
    with contextlib.suppress(OSError, ValueError):
        connection.send(("stop",))
    process.join(timeout=5)
    if process.is_alive():
        process.kill()
        process.join()
    connection.close()


def _serve(connection: Connection, task: _CollectorTask) -> None:
    """The collector's main loop: play what is asked for, test in the idle time, until told to stop."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the learner stops the run, after saving
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    die_with_parent()
    torch.set_num_threads(1)
    try:
        _serve_requests(connection, task)
    except (EOFError, BrokenPipeError, ConnectionResetError):
        pass  # the learner is gone
    except Exception as error:  # noqa: BLE001 - reported to the learner, which raises it
        with contextlib.suppress(OSError, ValueError):
            connection.send(("error", f"{type(error).__name__}: {first_line(error)}"))


def _serve_requests(connection: Connection, task: _CollectorTask) -> None:
    from dh2_lite.tasks.envs import make_task_env

    env_id, dimensions, config, exploration = task.env_id, task.dimensions, task.config, task.exploration
    seed, rank = task.seed, task.rank

    envs = [make_task_env(env_id) for _ in range(config.loop.episodes_per_cycle)]
    collecting = DDPGAgent(dimensions, config.algorithm, learns=False)
    testing = DDPGAgent(dimensions, config.algorithm, learns=False)
    test_env: gymnasium.Env | None = None
    tests: deque[_Evaluation] = deque()
    while True:
        if tests and not connection.poll():  # idle: play one test episode, then look again
            test = tests[0]
            if not test.played:
                testing.load_policy_state(_as_tensors(test.policy))
            if test_env is None:
                test_env = make_task_env(env_id)
            test.played.append(run_episode(test_env, testing.act, test.seed + len(test.played)))
            if len(test.played) == test.episodes:
                tests.popleft()
                summary = evaluation_summary(test.played, test.seed)
                connection.send(("evaluation", test.row, summary))
            continue
        message = connection.recv()
        if message[0] == "stop":
            return
        if message[0] == "collect":
            _, cycle, epsilon, policy = message
            collecting.load_policy_state(_as_tensors(policy))
            rng = np.random.default_rng([seed, rank, cycle, COLLECTION_STREAM])
            episodes, success = play_cycle(envs, collecting.policy_action, exploration, epsilon, rng)
            connection.send(("episodes", cycle, episodes, success))
        elif message[0] == "evaluate":
            _, policy, row, episodes, test_seed = message
            tests.append(_Evaluation(policy, row, episodes, test_seed))
