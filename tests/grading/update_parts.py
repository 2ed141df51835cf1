"""Exercise 7's tiny update, in parts that can travel to the process the student's code runs in.

``test_ex07_update.py`` hands the student's ``update_step`` an ``UpdateParts`` whose networks and
losses are these. The grader runs the student's code in a process of its own
(``dh2_lite.course.remote_module``), which imports this module by name (the grading tests' folder
is on its path), so everything here is a class or a module-level function, not a closure: the
callables run there, inside the student's update, with the student's tensors and their gradients.
What they note (``RecordingActorLoss.seen``, ``HalvingAverager.calls``) comes back as data.

Not a test module (no ``test_`` prefix).
"""

from __future__ import annotations

from typing import NamedTuple

import torch
from torch import nn

from dh2_lite.course.wire_format import allow_record
from dh2_lite.rl import losses

D, A = 3, 2
"""Input and action sizes."""


class TinyActor(nn.Module):
    def __init__(self):
        super().__init__()
        self.linear = nn.Linear(D, A)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.tanh(self.linear(x))


class TinyCritic(nn.Module):
    """Q(s, a): (B, D), (B, A) → (B,), like the library's critic."""

    def __init__(self):
        super().__init__()
        self.body = nn.Sequential(nn.Linear(D + A, 8), nn.Tanh(), nn.Linear(8, 1))

    def forward(self, x: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return self.body(torch.cat([x, action], dim=-1)).squeeze(-1)


@allow_record
class Seen(NamedTuple):
    """What ``parts.actor_loss`` was handed, noted as it was called."""

    q_of_policy: torch.Tensor
    q_of_policy_has_grad: bool
    q_of_action: torch.Tensor
    q_of_action_has_grad: bool
    critic_frozen: bool


class TargetsFrom:
    """``parts.critic_targets``: y = r + γ Q'(s', μ'(s')), without gradient."""

    def __init__(self, critic_target: nn.Module, actor_target: nn.Module, gamma: float):
        self.critic_target, self.actor_target, self.gamma = critic_target, actor_target, gamma

    def __call__(self, next_x: torch.Tensor, reward: torch.Tensor) -> torch.Tensor:
        with torch.no_grad():
            return losses.td_target(reward, self.critic_target(next_x, self.actor_target(next_x)), self.gamma)


class RecordingActorLoss:
    """``parts.actor_loss``: the library's DH² actor loss (λ = 1), noting what it was handed."""

    def __init__(self, critic: nn.Module):
        self.critic = critic
        self.seen: list[Seen] = []

    def __call__(self, q_of_policy, policy_action, action, q_of_action, is_demo) -> torch.Tensor:
        self.seen.append(
            Seen(
                q_of_policy.detach().clone(),
                bool(q_of_policy.requires_grad),
                q_of_action.detach().clone(),
                bool(q_of_action.requires_grad),
                not any(parameter.requires_grad for parameter in self.critic.parameters()),
            )
        )
        return losses.dh2_actor_loss(q_of_policy, policy_action, action, q_of_action, is_demo, 1.0)


class NoAveraging:
    """``parts.average_gradients`` of a run of one rank: nothing to average."""

    def __call__(self, network: nn.Module) -> None:
        return None


class HalvingAverager:
    """``parts.average_gradients`` as on two ranks whose other rank's gradients are zero: it halves
    them, and notes each call: ``(network name, whether it had gradients then)``."""

    def __init__(self):
        self.calls: list[tuple[str, bool]] = []

    def __call__(self, network: nn.Module) -> None:
        name = "critic" if isinstance(network, TinyCritic) else "actor"
        self.calls.append((name, any(parameter.grad is not None for parameter in network.parameters())))
        for parameter in network.parameters():
            if parameter.grad is not None:
                parameter.grad.mul_(0.5)
