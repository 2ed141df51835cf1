"""Behaviour cloning alone: fit the actor to the demonstrations, and nothing else.

The baseline of lesson 04. Supervised regression of the demonstrator's actions,

    min_θ 1/N Σ_i ||μ_θ(s_i, g_i) − a_i||²

(exercise 4.3's ``bc_loss`` with no mask), on minibatches of demonstration
transitions with their own goals. No critic, no reward, no exploration: the
policy only ever sees the states the demonstrator visited. Once its own small
errors take it somewhere the demonstrations never went, it has no data there,
and the errors compound (distribution shift; Ross, Gordon and Bagnell 2011,
the DAgger paper, and the first homework of Berkeley's CS285). Nair et al.
(2018) keep the same cloning term inside DDPG + HER, with the agent's own
experience and a critic that judges it (their Q-filter): the course's
``dh2_bc``. The DH² paper's own method (``dh2``) has no cloning term: its
demonstrations only sit in the replay batches.

The actor and its input normalisers are ``DDPGAgent``'s, fitted on the
demonstrations, so the cloned policy is evaluated exactly like a trained agent
(``evaluation.evaluate`` on the training loop's test episodes).
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
import torch

from dh2_lite.progress import progress_bar
from dh2_lite.rl import losses
from dh2_lite.rl.agent import DDPGAgent
from dh2_lite.rl.her import HerSampler
from dh2_lite.run.collection import EVAL_SEED
from dh2_lite.run.settings import TrainConfig
from dh2_lite.run.training import TrainResult
from dh2_lite.tasks.envs import env_dimensions, make_task_env
from dh2_lite.tasks.evaluation import evaluate
from dh2_lite.torch_scope import seeded_torch


def train_behaviour_cloning(
    env_id: str,
    demos,
    config: TrainConfig,
    *,
    updates: int,
    eval_every: int,
    seed: int = 0,
    bc_loss: Callable[..., torch.Tensor] = losses.bc_loss,
    progress: bool = False,
    label: str = "BC",
) -> TrainResult:
    """Clone ``demos`` (a ``Demonstrations`` of ``env_id``) into a fresh actor.

    Args:
        config: the algorithm's network (``hidden_sizes``, ``batch_norm``), ``actor_lr`` and
            ``batch_size``, and the loop's ``eval_episodes`` and ``torch_threads`` are read;
            nothing else.
        updates: gradient steps in all.
        eval_every: gradient steps between tests of the policy (and one before any).
        bc_loss: the cloning loss, exercise 4.3's signature (a student's, or the library's).
        progress: a bar over the updates (tqdm's notebook bar in Jupyter) with the test success.

    Returns:
        A ``TrainResult``: one row per test (``wall_seconds``, ``updates``, ``success_rate``,
        ``bc_loss``), the agent whose actor was cloned, and ``"update budget"``.
    """
    if updates < 1 or eval_every < 1:
        raise ValueError(f"updates and eval_every must be at least 1, got {updates} and {eval_every}")
    with seeded_torch(seed, config.loop.torch_threads):
        rng = np.random.default_rng(seed)
        env = make_task_env(env_id)
        agent = DDPGAgent(env_dimensions(env), config.algorithm)
        episodes = demos.episodes()
        agent.update_normalizers(episodes)
        sampler = HerSampler(
            env.unwrapped.compute_reward, "future", 0.0
        )  # k = 0: the demonstrator's own goals
        bar = progress_bar(progress, total=updates, unit="update", desc=label)
        history: list[dict] = []
        start, recent = time.perf_counter(), list[float]()

        def test(done: int) -> None:
            success = evaluate(agent.act, env, config.loop.eval_episodes, EVAL_SEED)["success_rate"]
            loss = float(np.mean(recent)) if recent else float("nan")
            history.append(
                {
                    "wall_seconds": round(time.perf_counter() - start, 2),
                    "updates": done,
                    "success_rate": success,
                    "bc_loss": loss,
                }
            )
            recent.clear()
            bar.update(done - bar.n)
            bar.set_postfix(success=f"{success:.2f}", bc_loss=f"{loss:.3f}")

        test(0)
        for done in range(1, updates + 1):
            batch = sampler.sample(episodes, demos.num_episodes, config.algorithm.batch_size, rng)
            agent.actor.train()
            x = agent.network_input(batch["observation"], batch["goal"])
            action = torch.as_tensor(batch["action"], dtype=torch.float32, device=agent.device)
            loss = bc_loss(agent.actor(x), action)
            agent.actor_optimizer.zero_grad(set_to_none=True)
            loss.backward()
            agent.actor_optimizer.step()
            recent.append(float(loss.detach()))
            if done % eval_every == 0 or done == updates:
                test(done)
        bar.close()
        env.close()
        return TrainResult(history, agent, "update budget")
