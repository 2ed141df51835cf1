"""Exercise 7: the order of one DDPG / DH² update, the function ``DDPGAgent.update`` calls.

The losses of exercises 2 and 4 say *what* each network minimises; this one says *when*:

1. the critic's step, on labels ``y_i = r_i + γ Q'(s_{i+1}, μ'(s_{i+1}))`` from the target networks;
2. the actor's step, on ``−1/B Σ_i Q(s_i, μ(s_i))`` (+ the cloning term) against the critic
   *just updated*, frozen so the actor's loss does not train it; the Q-filter reads the same
   updated critic;
3. the soft update of μ' and Q', after both steps, on the updates ``update_targets`` marks
   (every ``AlgorithmConfig.target_update_interval``-th).

``parts`` (``UpdateParts``) holds the four networks, the two optimizers and the losses (yours,
with what the agent adds around them); ``batch`` (``UpdateBatch``) the minibatch as tensors.
Read both in ``dh2_lite/rl/update_step.py``, whose module docstring has the shapes. You write
only the order, the freezing and the bookkeeping of gradients: every loss is already written.

============================  =========  ==================================
name                          shape      meaning
============================  =========  ==================================
``batch.x``                   (B, D)     s_i and g_i, normalised
``batch.action``              (B, A)     a_i (the demonstrator's on demo rows)
``batch.next_x``              (B, D)     s_{i+1} and g_i
``batch.reward``              (B,)       r_i
``batch.is_demo``             (B,)       bool, True on demonstration rows
``parts.critic(x, a)``        (B,)       Q(s, a)
``parts.actor(x)``            (B, A)     μ(s)
============================  =========  ==================================
"""

from __future__ import annotations

import torch  # noqa: F401  (you will need it: torch.no_grad())

from dh2_lite.rl.update_step import UpdateBatch, UpdateParts, UpdateTensors


def update_step(parts: UpdateParts, batch: UpdateBatch, update_targets: bool) -> UpdateTensors:
    """Exercise 7.1: one update in its order: the critic's step, the actor's step, the soft update.

    1. ``y = parts.critic_targets(next_x, reward)``, ``q = Q(x, action)``, ``L = parts.critic_loss(q, y)``;
       zero the critic's gradients, backward, ``parts.average_gradients(critic)``, step.
    2. Freeze the critic (``requires_grad_(False)``), then ``policy_action = μ(x)`` and
       ``q_of_policy = Q(x, policy_action)`` from the critic *after* its step;
       ``q_of_action``: ``q`` detached, with its demonstration rows recomputed by the updated
       critic without gradient (the Q-filter reads only those rows; skip it with none);
       ``L = parts.actor_loss(q_of_policy, policy_action, action, q_of_action, is_demo)``;
       zero the actor's gradients, backward, ``parts.average_gradients(actor)``, step; unfreeze.
    3. If ``update_targets``: ``parts.soft_update_`` μ' towards μ and Q' towards Q, with ``parts.tau``.

    Returns:
        ``UpdateTensors(target, q, critic_loss, policy_action, q_of_policy, q_of_action, actor_loss)``.

    The trap: the actor's loss flows backward through the critic. Unfrozen, it leaves −∂Q(s, μ(s))/∂θ
    in the critic's ``.grad``, where a critic step taken after it learns to rate the actor's own
    actions higher; taken before the critic's step, the actor climbs a critic about to change.
    """
    raise NotImplementedError("Exercise 7.1: update_step is not written yet; see its docstring")
