"""The DDPG agent: an actor, a critic, their target copies, and one update step.

This is where the pieces meet: inputs are clipped and normalised
(``normalizer``), the critic regresses the TD target of the target networks
(``td_target``, ``critic_loss``), and the actor follows the critic's gradient
and, for DH², also clones the demonstrations the critic rates above its own
actions (``dh2_actor_loss``, which reduces to ``actor_loss`` on a batch without
demonstrations). Those four are the graded functions of exercises 2 and 4, and
the order they run in, one update, is exercise 7's (``rl.update_step``)
(``AgentFunctions``): the library's by default, or a student's.

Two details are the agent's own, added around the graded functions:

* **return clipping**: with rewards in {−1, 0}, no discounted return lies
  outside ``[−1/(1 − γ), 0]``; clipping the TD target there stops a young
  critic from bootstrapping itself into impossible values (Andrychowicz et
  al. 2017, HER's implementation);
* **the action penalty** ``λ_a · 1/(B·A) Σ_i Σ_j μ_j(s_i)²`` (the mean over the
  batch and the A action dimensions) in the actor's loss keeps the tanh outputs
  away from saturation, where their gradient vanishes; it penalises the actions
  after the tanh, as HER's released code does (the HER paper's appendix speaks of
  the pre-activations).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np
import torch

from dh2_lite.rl import losses
from dh2_lite.rl.collectives import SINGLE, Collectives
from dh2_lite.rl.config import AlgorithmConfig
from dh2_lite.rl.dimensions import EnvDimensions
from dh2_lite.rl.function_types import (
    BcLoss,
    CriticLoss,
    DH2ActorLoss,
    QFilter,
    SoftUpdate,
    TdTarget,
    UpdateStep,
)
from dh2_lite.rl.networks import Actor, Critic
from dh2_lite.rl.normalizer import RunningNormalizer
from dh2_lite.rl.tensor_dicts import arrays_to_tensors, tensors_to_arrays
from dh2_lite.rl.update_step import UpdateBatch, UpdateParts
from dh2_lite.rl.update_step import update_step as ordered_update_step


@dataclass(frozen=True)
class AgentFunctions:
    """The graded functions one update is made of, with exercises 2, 4 and 7's signatures
    (one ``Protocol`` each, ``rl.function_types``).

    The library's (``dh2_lite.rl.losses``) by default; ``dh2_lite.course.implementation``
    builds one from a student's exercise files, so their functions train the arm.
    """

    td_target: TdTarget = losses.td_target
    critic_loss: CriticLoss = losses.critic_loss
    dh2_actor_loss: DH2ActorLoss = losses.dh2_actor_loss
    soft_update_: SoftUpdate = losses.soft_update_
    q_filter: QFilter = losses.q_filter
    """Read for the log (the share of demonstration rows cloned), as ``dh2_actor_loss`` reads it."""
    bc_loss: BcLoss = losses.bc_loss
    """Read for the log (what the cloning term weighed), as ``dh2_actor_loss`` reads it."""
    update_step: UpdateStep = ordered_update_step
    """Exercise 7: the order of one update (the critic's step, the actor's, the soft update)."""


class DDPGAgent:
    """Goal-conditioned DDPG with optional behaviour cloning.

    Args:
        dimensions: sizes of observations, goals and actions.
        config: the algorithm's hyperparameters (``dh2_lite.rl.config``); the loop's are not the
            agent's (``run.loop_config``).
        device: ``"cpu"`` or ``"cuda"``.
        functions: the graded functions the update calls (``AgentFunctions``);
            a notebook passes a student's implementation here.
        workers: this process's ranks in a data-parallel run (``dh2_lite.rl.collectives``):
            gradients are averaged and normaliser statistics summed over them.
        learns: False for an agent that only plays (evaluation, videos, a shipped policy):
            it has no optimizers, since making one imports ``torch._dynamo``, a slow import
            that a process which only plays never needs (``bench/bench_startup.py`` times
            it); ``update`` and ``state_dict`` then refuse.
    """

    def __init__(
        self,
        dimensions: EnvDimensions,
        config: AlgorithmConfig,
        device: str = "cpu",
        functions: AgentFunctions | None = None,
        workers: Collectives = SINGLE,
        learns: bool = True,
    ) -> None:
        self.dimensions = dimensions
        self.config = config
        self.device = torch.device(device)
        self.functions = functions or AgentFunctions()
        self.workers = workers
        input_dim = dimensions.observation_dim + dimensions.goal_dim
        hidden, batch_norm = config.hidden_sizes, config.batch_norm
        self.actor = Actor(input_dim, dimensions.action_dim, hidden, batch_norm).to(self.device)
        self.critic = Critic(input_dim, dimensions.action_dim, hidden, batch_norm).to(self.device)
        workers.broadcast_parameters(self.actor)  # every rank starts from rank 0's networks
        workers.broadcast_parameters(self.critic)
        # Target networks μ', Q': slow copies that make the TD target a stable label.
        self.actor_target = copy.deepcopy(self.actor).eval()
        self.critic_target = copy.deepcopy(self.critic).eval()
        self.learns = learns
        if learns:
            # fused=True: one kernel for all of Adam's per-parameter arithmetic (faster on one CPU
            # thread: bench/bench_updates.py, docs/results.md).
            self.actor_optimizer = torch.optim.Adam(self.actor.parameters(), lr=config.actor_lr, fused=True)
            self.critic_optimizer = torch.optim.Adam(
                self.critic.parameters(), lr=config.critic_lr, fused=True
            )
        self.observation_normalizer = RunningNormalizer(
            dimensions.observation_dim, clip=config.normalizer_clip
        )
        self.goal_normalizer = RunningNormalizer(dimensions.goal_dim, clip=config.normalizer_clip)
        # With rewards in {-1, 0}, no discounted return is below -1/(1 - γ).
        self.clip_return = 1.0 / (1.0 - config.gamma) if config.clip_return else None
        self.updates = 0

    # ----- inputs -----
    def update_normalizers(self, episodes: dict[str, np.ndarray]) -> None:
        """Feed a batch of episodes' observations and goals to the running statistics.

        Goals come from both the desired goals and the achieved goals, since
        HER relabels with the latter. In a data-parallel run every rank adds
        the statistics of all ranks' episodes, so the normalisers stay equal.
        """
        clip, reduce = self.config.clip_observation, self.workers.sum_arrays
        self.observation_normalizer.update(np.clip(episodes["observation"], -clip, clip), reduce)
        goals = np.concatenate(
            [
                episodes["desired_goal"].reshape(-1, self.dimensions.goal_dim),
                episodes["achieved_goal"][:, 1:].reshape(-1, self.dimensions.goal_dim),
            ]
        )
        self.goal_normalizer.update(np.clip(goals, -clip, clip), reduce)

    def network_input(self, observation: np.ndarray, goal: np.ndarray) -> torch.Tensor:
        """(B, o), (B, g) raw arrays → (B, o + g) normalised float tensor on the device."""
        clip = self.config.clip_observation
        x = np.concatenate(
            [
                self.observation_normalizer.normalize(np.clip(observation, -clip, clip)),
                self.goal_normalizer.normalize(np.clip(goal, -clip, clip)),
            ],
            axis=-1,
        )
        return torch.as_tensor(x, device=self.device)

    # ----- acting -----
    @torch.no_grad()
    def policy_action(self, observation: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """Deterministic actions μ(s, g): (B, o), (B, g) → (B, A) numpy in [-1, 1]."""
        if self.actor.training:  # batch norm, if any, uses its running statistics
            self.actor.eval()
        return self.actor(self.network_input(observation, goal)).cpu().numpy()

    def act(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        """The greedy action for one env observation dict; shape (A,). For evaluation and videos."""
        return self.policy_action(observation["observation"][None], observation["desired_goal"][None])[0]

    def policy_state(self) -> dict:
        """A copy of what acting needs, and no more: the actor's weights and both normalisers.

        What a second process that plays episodes receives (``run.collector``): it never changes
        as this agent goes on learning. Tensors and plain values, like ``state_dict``.
        """
        return {
            "actor": {name: value.detach().clone() for name, value in self.actor.state_dict().items()},
            "observation_normalizer": arrays_to_tensors(self.observation_normalizer.state_dict()),
            "goal_normalizer": arrays_to_tensors(self.goal_normalizer.state_dict()),
        }

    def load_policy_state(self, state: dict) -> None:
        """Act as the agent ``policy_state`` was taken from (the critic is left as it is)."""
        self.actor.load_state_dict(state["actor"])
        self.observation_normalizer.load_state_dict(tensors_to_arrays(state["observation_normalizer"]))
        self.goal_normalizer.load_state_dict(tensors_to_arrays(state["goal_normalizer"]))

    # ----- learning -----
    @torch.no_grad()
    def critic_targets(self, next_x: torch.Tensor, reward: torch.Tensor) -> torch.Tensor:
        """The critic's labels ``y = r + γ Q'(s', μ'(s'))`` from the target networks, clipped.

        Args:
            next_x: (B, o + g) normalised next observations and goals (``network_input``).
            reward: (B,) rewards.

        Returns:
            (B,) targets in ``[−1/(1 − γ), 0]`` when ``config.clip_return`` (see the module docstring).
        """
        next_q = self.critic_target(next_x, self.actor_target(next_x))
        target = self.functions.td_target(reward, next_q, self.config.gamma)
        if self.clip_return is not None:
            target = target.clamp(-self.clip_return, 0.0)
        return target

    def update(
        self,
        batch: dict[str, np.ndarray],
        is_demo: np.ndarray | None = None,
        weights: np.ndarray | None = None,
    ) -> dict:
        """One gradient step of the critic and the actor on a minibatch.

        Args:
            batch: (B, ...) arrays ``observation``, ``action``, ``next_observation``,
                ``goal``, ``reward`` (B,), as ``HerSampler.sample`` returns.
            is_demo: optional (B,) bool marking demonstration rows; where given,
                the actor also clones those rows' actions (Q-filtered if configured).
            weights: optional (B,) importance weights of the critic's loss (prioritised
                demonstrations, ``rl.prioritized``).

        Returns:
            ``td_errors``, the (B,) float32 TD errors ``target − Q(s, a)`` of the critic before its
            step (a prioritised batch source sets its priorities from them), and scalars for the
            log: critic_loss, actor_loss, bc_loss, mean_q, q_filter_share, and with demonstration
            rows the cloning weight λ this update used (``bc_weight``).
        """
        if not self.learns:
            raise RuntimeError("this agent was made with learns=False, to play only: it cannot update")
        functions, config = self.functions, self.config
        self.actor.train()
        self.critic.train()
        x = self.network_input(batch["observation"], batch["goal"])
        next_x = self.network_input(batch["next_observation"], batch["goal"])
        action = torch.as_tensor(batch["action"], device=self.device, dtype=torch.float32)
        reward = torch.as_tensor(batch["reward"], device=self.device, dtype=torch.float32)
        demo = torch.zeros(len(reward), dtype=torch.bool, device=self.device)
        if is_demo is not None:
            demo = torch.as_tensor(is_demo, dtype=torch.bool, device=self.device)

        root = None
        if weights is not None:
            root = torch.as_tensor(np.sqrt(weights), device=self.device, dtype=torch.float32)

        def critic_loss(q: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
            if root is None:
                return functions.critic_loss(q, target)
            # (√w y − √w Q)² = w (y − Q)²: the mean squared critic_loss weighs row i by w_i.
            return functions.critic_loss(root * q, root * target)

        bc_weight = self.cloning_weight()

        def actor_loss(
            q_of_policy: torch.Tensor,
            policy_action: torch.Tensor,
            action: torch.Tensor,
            q_of_action: torch.Tensor,
            is_demo: torch.Tensor,
        ) -> torch.Tensor:
            # The graded DH² loss with this update's λ, and the action penalty (module docstring).
            loss = functions.dh2_actor_loss(
                q_of_policy, policy_action, action, q_of_action, is_demo, bc_weight, config.q_filter
            )
            return loss + config.action_l2 * (policy_action**2).mean()

        parts = UpdateParts(
            actor=self.actor,
            critic=self.critic,
            actor_target=self.actor_target,
            critic_target=self.critic_target,
            actor_optimizer=self.actor_optimizer,
            critic_optimizer=self.critic_optimizer,
            critic_targets=self.critic_targets,
            critic_loss=critic_loss,
            actor_loss=actor_loss,
            soft_update_=functions.soft_update_,
            tau=config.tau,
            average_gradients=self.workers.average_gradients,
        )
        # The order of the two steps and the soft update is exercise 7's (rl.update_step).
        update_targets = (self.updates + 1) % config.target_update_interval == 0
        step = functions.update_step(parts, UpdateBatch(x, action, next_x, reward, demo), update_targets)
        self.updates += 1
        q, q_of_policy, q_of_action = step.q.detach(), step.q_of_policy.detach(), step.q_of_action
        policy_action = step.policy_action.detach()
        td_errors = (step.target.detach() - q).reshape(-1).cpu().numpy()
        log: dict = {
            "td_errors": td_errors,
            "critic_loss": step.critic_loss.item(),
            "actor_loss": step.actor_loss.item(),
            "bc_loss": 0.0,
            "mean_q": float(q.mean()),
            "q_filter_share": float("nan"),
        }
        if demo.any():  # for the log only: what the cloning term weighed this step
            with torch.no_grad():
                mask = functions.q_filter(q_of_action[demo], q_of_policy[demo])
                cloned = mask if config.q_filter else None
                log["bc_loss"] = functions.bc_loss(policy_action[demo], action[demo], cloned).item()
                log["q_filter_share"] = float(mask.float().mean())
                log["bc_weight"] = bc_weight
        return log

    def cloning_weight(self) -> float:
        """λ for this update: ``bc_weight``, halved every ``bc_weight_half_life`` updates if set."""
        half_life = self.config.bc_weight_half_life
        if half_life == 0:
            return self.config.bc_weight
        return self.config.bc_weight * 0.5 ** (self.updates / half_life)

    # ----- saving -----
    def state_dict(self) -> dict:
        """Everything needed to resume learning, as tensors and plain Python values."""
        if not self.learns:
            raise RuntimeError("this agent was made with learns=False: it has no optimizers to save")
        return {
            "actor": self.actor.state_dict(),
            "critic": self.critic.state_dict(),
            "actor_target": self.actor_target.state_dict(),
            "critic_target": self.critic_target.state_dict(),
            "actor_optimizer": self.actor_optimizer.state_dict(),
            "critic_optimizer": self.critic_optimizer.state_dict(),
            "observation_normalizer": arrays_to_tensors(self.observation_normalizer.state_dict()),
            "goal_normalizer": arrays_to_tensors(self.goal_normalizer.state_dict()),
            "updates": self.updates,
        }

    def load_state_dict(self, state: dict) -> None:
        """Load what ``state_dict`` saved; an agent that only plays skips the optimizers' part."""
        names = ["actor", "critic", "actor_target", "critic_target"]
        if self.learns:
            names += ["actor_optimizer", "critic_optimizer"]
        for name in names:
            getattr(self, name).load_state_dict(state[name])
        self.observation_normalizer.load_state_dict(tensors_to_arrays(state["observation_normalizer"]))
        self.goal_normalizer.load_state_dict(tensors_to_arrays(state["goal_normalizer"]))
        self.updates = int(state["updates"])
