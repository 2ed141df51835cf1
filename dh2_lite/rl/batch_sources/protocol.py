"""What a batch source is: the protocol the training loop uses, the ``Batch`` it hands over, and the
``SourceParts`` every scheme is built from (``rl.batch_sources``'s table lists the schemes)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
import torch
from torch import nn

from dh2_lite.rl.demo_buffer import DemoBuffer
from dh2_lite.rl.prioritized import PrioritizedFunctions
from dh2_lite.rl.replay_buffer import EpisodeReplayBuffer


class MixBatches(Protocol):
    """``mix_batches(agent_batch, demo_batch) -> (mixed, is_demo)``: exercise 4.1's signature
    (``rl.demo_buffer.mix_batches``; positional-only, as ``DemoMixBatches`` calls it)."""

    def __call__(
        self, agent_batch: dict[str, np.ndarray], demo_batch: dict[str, np.ndarray], /
    ) -> tuple[dict[str, np.ndarray], np.ndarray]: ...


@dataclass(frozen=True)
class Batch:
    """One update's minibatch of B rows.

    Attributes:
        rows: (B, ...) arrays ``observation``, ``action``, ``next_observation``, ``goal``, ``reward``.
        is_demo: (B,) bool, True on demonstration rows; None when there are none.
        weights: (B,) float32 weights of each row's squared TD error; None for all ones.
        demo_items: (D,) int, the stored demonstration transitions of the ``is_demo`` rows, in order
            (a prioritised source updates their priorities); None otherwise.
    """

    rows: dict[str, np.ndarray]
    is_demo: np.ndarray | None = None
    weights: np.ndarray | None = None
    demo_items: np.ndarray | None = None


class BatchSource(Protocol):
    """What the training loop asks of a sampling scheme."""

    def sample(self, rng: np.random.Generator, updates: int) -> Batch:
        """The next minibatch, every random number drawn from ``rng``; ``updates`` made so far."""
        ...

    def after_update(self, batch: Batch, td_errors: np.ndarray) -> None:
        """Take the (B,) TD errors ``target − Q(s, a)`` of ``batch``'s rows, after the update."""
        ...

    def state(self) -> dict[str, np.ndarray]:
        """What a resumed run needs besides the buffers (``{}`` for none)."""
        ...

    def load_state(self, state: Mapping[str, Any]) -> None:
        """Restore ``state()``'s arrays, read from ``state`` (which may hold more: a checkpoint's
        agent state); ``ValueError`` if they are another run's."""
        ...


class SourceSettings(Protocol):
    """The settings a scheme reads (``rl.config.AlgorithmConfig`` has them all)."""

    @property
    def batch_size(self) -> int: ...

    @property
    def demo_batch_size(self) -> int: ...

    @property
    def demo_sampling(self) -> str: ...

    @property
    def priority_alpha(self) -> float: ...

    @property
    def priority_beta0(self) -> float: ...

    @property
    def priority_beta_updates(self) -> int: ...

    @property
    def priority_eps(self) -> float: ...


class LearnerView(Protocol):
    """What a scheme may read of the agent (``rl.agent.DDPGAgent``): its critic and its inputs."""

    @property
    def critic(self) -> nn.Module:
        """Q(s, a), (B, D) and (B, A) → (B,)."""
        ...

    def network_input(self, observation: np.ndarray, goal: np.ndarray) -> torch.Tensor:
        """(B, D): the normalised observations and goals, as the networks take them."""
        ...


@dataclass(frozen=True)
class SourceParts:
    """What a scheme may be built from (each scheme's ``from_parts``): made once per run, after the
    agent, so that a scheme may read the networks (DDPGfD's priorities use ∇ₐQ)."""

    buffer: EpisodeReplayBuffer
    """The agent's replay, HER-relabelled by its sampler."""
    demos: DemoBuffer | None
    """The demonstrations, or None for a run without them."""
    config: SourceSettings
    """The run's settings: batch sizes, and the priorities' α, β, ε."""
    mix: MixBatches
    """Exercise 4.1's ``mix_batches`` (the library's or a student's)."""
    priority: PrioritizedFunctions
    """Exercise 6's four functions (the library's or a student's)."""
    agent: LearnerView
    """The agent the batches train: its networks after each update."""

    def demos_required(self) -> DemoBuffer:
        """The demonstration buffer of a scheme that mixes them in (``make_batch_source`` only
        builds one when there are demonstrations)."""
        assert self.demos is not None, "a demonstration scheme is built only for a run with demonstrations"
        return self.demos
