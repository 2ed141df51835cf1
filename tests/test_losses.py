"""The math of dh2_lite.rl.losses and the agent's additions around it, against values computed by hand.

The graded behaviour of each function is checked by ``tests/grading`` (which
runs on ``solutions/``, that is, on these very functions); here are the
library's own promises: its error messages, the DH² loss on a batch without
demonstrations, and the agent's return clipping.
"""

import dataclasses

import numpy as np
import pytest
import torch

from dh2_lite.rl import losses
from dh2_lite.rl.agent import DDPGAgent
from dh2_lite.rl.dimensions import EnvDimensions
from dh2_lite.run.settings import preset


def test_td_target_refuses_the_silent_broadcast_and_says_why():
    with pytest.raises(ValueError, match=r"must both be \(B,\)"):
        losses.td_target(torch.zeros(4), torch.zeros(4, 1), 0.98)


def test_q_filter_is_strict_and_bc_loss_by_hand():
    mask = losses.q_filter(torch.tensor([-1.0, -5.0, -2.0]), torch.tensor([-2.0, -1.0, -2.0]))
    assert mask.tolist() == [True, False, False]  # strict: a tie does not clone
    policy = torch.tensor([[0.0, 0.0], [1.0, 1.0], [0.5, 0.5]])
    demo = torch.tensor([[1.0, 1.0], [0.0, 0.0], [0.5, -0.5]])
    # squared errors per sample: 2, 2, 1 → mean 5/3 ; with the mask only the first counts: 2/3
    assert losses.bc_loss(policy, demo).item() == pytest.approx(5 / 3)
    assert losses.bc_loss(policy, demo, mask).item() == pytest.approx(2 / 3)


def test_dh2_actor_loss_by_hand_and_without_demonstrations():
    q_of_policy = torch.tensor([-1.0, -3.0, -2.0])
    policy_action = torch.tensor([[0.0], [1.0], [0.5]])
    action = torch.tensor([[9.0], [0.0], [0.0]])
    q_of_action = torch.tensor([-9.0, -1.0, -5.0])  # row 1 beats the policy, row 2 does not
    no_demo = torch.tensor([False, False, False])
    loss = losses.dh2_actor_loss(q_of_policy, policy_action, action, q_of_action, no_demo, 100.0)
    assert loss.item() == pytest.approx(2.0), "without demonstration rows it is the DDPG actor loss"
    demo = torch.tensor([False, True, True])
    # −mean Q = 2 ; demo rows 1, 2: Q-filter keeps row 1 only: (1 − 0)² / 2 = 0.5 ; λ = 10
    loss = losses.dh2_actor_loss(q_of_policy, policy_action, action, q_of_action, demo, 10.0)
    assert loss.item() == pytest.approx(2.0 + 10.0 * 0.5)
    unfiltered = losses.dh2_actor_loss(q_of_policy, policy_action, action, q_of_action, demo, 10.0, False)
    assert unfiltered.item() == pytest.approx(2.0 + 10.0 * (1.0 + 0.25) / 2)


@pytest.mark.parametrize("bias, expected", [(50.0, 0.0), (-500.0, -1.0 / (1.0 - 0.98))])
def test_agent_clips_td_targets_to_the_reachable_returns(bias, expected):
    config = dataclasses.replace(preset("smoke").algorithm, gamma=0.98)
    agent = DDPGAgent(EnvDimensions(observation_dim=3, goal_dim=2, action_dim=2, horizon=5), config)
    with torch.no_grad():
        last = [module for module in agent.critic_target.modules() if isinstance(module, torch.nn.Linear)][-1]
        last.weight.zero_()
        last.bias.fill_(bias)  # Q' = bias everywhere: far outside [−1/(1 − γ), 0]
    next_x = agent.network_input(np.zeros((4, 3), np.float32), np.zeros((4, 2), np.float32))
    target = agent.critic_targets(next_x, torch.tensor([0.0, -1.0, 0.0, -1.0]))
    assert torch.allclose(target, torch.full((4,), expected)), target


def test_the_cloning_weight_halves_every_half_life_and_is_the_one_the_actor_loss_gets():
    """``bc_weight_half_life`` (DAPG's falling demonstration weight): λ_n = λ · 0.5^(n / H) at
    update n, handed to ``dh2_actor_loss`` and logged; 0 keeps Nair et al.'s constant λ."""
    from dh2_lite.rl.agent import AgentFunctions

    weights_seen = []

    def recording_loss(*arguments):
        weights_seen.append(arguments[5])  # (q_of_policy, policy_action, action, q_of_action, is_demo, λ, …)
        return losses.dh2_actor_loss(*arguments)

    dimensions = EnvDimensions(observation_dim=3, goal_dim=2, action_dim=2, horizon=5)
    rng = np.random.default_rng(0)
    batch = {
        "observation": rng.normal(size=(6, 3)).astype(np.float32),
        "next_observation": rng.normal(size=(6, 3)).astype(np.float32),
        "goal": rng.normal(size=(6, 2)).astype(np.float32),
        "action": rng.uniform(-1, 1, size=(6, 2)).astype(np.float32),
        "reward": -np.ones(6, np.float32),
    }
    is_demo = np.array([False, False, False, True, True, True])
    for half_life, expected in [(2, [8.0, 8.0 * 0.5**0.5, 4.0, 8.0 * 0.5**1.5]), (0, [8.0] * 4)]:
        weights_seen.clear()
        config = dataclasses.replace(preset("smoke").algorithm, bc_weight=8.0, bc_weight_half_life=half_life)
        agent = DDPGAgent(dimensions, config, functions=AgentFunctions(dh2_actor_loss=recording_loss))
        logged = [agent.update(batch, is_demo)["bc_weight"] for _ in range(4)]
        assert weights_seen == pytest.approx(expected), f"half-life {half_life}: λ per update"
        assert logged == pytest.approx(expected), "the log gives the λ the update used"
