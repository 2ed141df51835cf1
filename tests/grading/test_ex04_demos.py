"""Exercise 4: mixing demonstrations into a batch, behaviour cloning with the Q-filter."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from student_calls import backward, call, descend, must_raise_value_error, tensor

pytestmark = pytest.mark.ex04

MIX_HINT = "concatenate each key's rows, agent batch first, and mark the demonstration rows True"
FILTER_HINT = "compare the two (N,) tensors elementwise, Q(s, a_demo) > Q(s, μ(s)), and detach the result"
BC_HINT = "squared error summed over the action dimension, masked rows set to 0, averaged over all N rows"
DH2_HINT = (
    "−mean Q(s, μ(s)) over every row, plus λ times the (Q-filtered) BC loss of the demonstration rows "
    "(is_demo selects them)"
)


def batch(rows: int, start: float) -> dict[str, np.ndarray]:
    values = start + np.arange(rows, dtype=np.float32)
    return {
        "observation": np.stack([values, values], axis=1),
        "action": values[:, None],
        "reward": -np.ones(rows, dtype=np.float32),
    }


def test_mix_batches_layout_and_share(ex04):
    agent, demo = batch(6, 0.0), batch(2, 100.0)
    result = call(ex04, "mix_batches", MIX_HINT, agent, demo)
    assert isinstance(result, tuple) and len(result) == 2, "mix_batches returns two things: (mixed, is_demo)"
    mixed, is_demo = result
    assert set(mixed) == {"observation", "action", "reward"}, (
        f"expected the batch's own keys, got {sorted(mixed)}"
    )
    assert mixed["observation"].shape == (8, 2) and mixed["action"].shape == (8, 1), (
        "rows concatenate along axis 0: (B + N, ...)"
    )
    assert np.array_equal(mixed["action"][:, 0], [0, 1, 2, 3, 4, 5, 100, 101]), (
        "agent rows first, then demonstration rows, order kept"
    )
    is_demo = np.asarray(is_demo)
    assert is_demo.dtype == bool and is_demo.shape == (8,), "is_demo must be a (B + N,) bool array"
    assert np.array_equal(is_demo, [False] * 6 + [True] * 2), (
        "is_demo is True exactly on the N demonstration rows"
    )
    assert is_demo.mean() == pytest.approx(2 / 8), "the demo share of the batch must be N / (B + N)"


def test_mix_batches_refuses_mismatched_keys(ex04):
    demo = batch(2, 0.0)
    del demo["reward"]
    must_raise_value_error(
        ex04,
        "mix_batches",
        "mix_batches must raise ValueError when the two batches have different keys (here the demo batch "
        "has no 'reward'): a silently dropped or half-filled key trains on garbage",
        batch(3, 0.0),
        demo,
    )


def test_q_filter(ex04):
    q_demo = torch.tensor([1.0, 0.0, -2.0, 5.0], requires_grad=True)
    q_policy = torch.tensor([0.5, 0.0, -1.0, 4.0], requires_grad=True)
    mask = tensor(call(ex04, "q_filter", FILTER_HINT, q_demo, q_policy), "q_filter")
    assert mask.dtype == torch.bool, f"the Q-filter mask is boolean, got {mask.dtype}"
    assert mask.tolist() == [True, False, False, True], (
        f"got {mask.tolist()}: keep a demo row only where Q(s, a_demo) > Q(s, μ(s)) (strictly)"
    )
    assert not mask.requires_grad, "the mask is a decision, not a loss: detach it (no gradient through it)"


def test_bc_loss_hand_computed(ex04):
    policy = torch.tensor([[0.0, 0.0], [1.0, 1.0], [0.5, -0.5]], requires_grad=True)
    demo = torch.tensor([[1.0, 0.0], [1.0, -1.0], [0.5, 0.5]])
    full = tensor(call(ex04, "bc_loss", BC_HINT, policy, demo), "bc_loss")
    assert torch.isclose(full, torch.tensor(2.0)), (
        f"got {full.item()}: squared error summed over actions (1, 4, 1), averaged over N = 3 rows"
    )
    masked = tensor(
        call(ex04, "bc_loss", BC_HINT, policy, demo, torch.tensor([True, False, True])), "bc_loss"
    )
    assert torch.isclose(masked, torch.tensor(2.0 / 3.0)), (
        f"got {masked.item()}: masked rows count as 0 but still count in N: (1 + 0 + 1) / 3"
    )
    backward(masked, "bc_loss", "behaviour cloning trains the actor through μ(s): keep its gradient")
    assert torch.allclose(policy.grad[1], torch.zeros(2)), "a row the Q-filter rejects must get no gradient"


def test_dh2_actor_loss_hand_computed(ex04):
    q_of_policy = torch.tensor([1.0, 2.0, 0.0, 3.0])
    policy_action = torch.tensor([[0.0], [0.0], [0.0], [1.0]])
    action = torch.tensor([[9.0], [9.0], [2.0], [0.0]])  # agent rows' actions must never be cloned
    q_of_action = torch.tensor([0.0, 0.0, 1.0, 2.0])  # demo row 2 beats the policy, demo row 3 does not
    is_demo = torch.tensor([False, False, True, True])
    loss = tensor(
        call(
            ex04,
            "dh2_actor_loss",
            DH2_HINT,
            q_of_policy,
            policy_action,
            action,
            q_of_action,
            is_demo,
            bc_weight=0.5,
        ),
        "dh2_actor_loss",
    )
    # −mean Q = −1.5; BC on demo rows with the mask [True, False]: (4 + 0) / 2 = 2;
    # total −1.5 + 0.5 · 2 = −0.5
    assert torch.isclose(loss, torch.tensor(-0.5)), (
        f"got {loss.item()}, expected −0.5 = −mean Q(s, μ(s)) over all 4 rows + λ · BC over the 2 demo rows, "
        "Q-filtered (only the first demo row beats the policy)"
    )
    unfiltered = tensor(
        call(
            ex04,
            "dh2_actor_loss",
            DH2_HINT,
            q_of_policy,
            policy_action,
            action,
            q_of_action,
            is_demo,
            bc_weight=0.5,
            use_q_filter=False,
        ),
        "dh2_actor_loss",
    )
    assert torch.isclose(unfiltered, torch.tensor(-0.25)), (
        f"got {unfiltered.item()}: without the Q-filter BC is (4 + 1) / 2 = 2.5, total −0.25"
    )


def test_dh2_actor_loss_without_demos_is_ddpg(ex04):
    q_of_policy = torch.tensor([1.0, 3.0])
    is_demo = torch.tensor([False, False])
    loss = tensor(
        call(
            ex04,
            "dh2_actor_loss",
            DH2_HINT,
            q_of_policy,
            torch.zeros(2, 1),
            torch.ones(2, 1),
            torch.full((2,), 10.0),
            is_demo,
            bc_weight=1.0,
        ),
        "dh2_actor_loss",
    )
    assert torch.isclose(loss, torch.tensor(-2.0)), (
        "with no demonstration rows the loss is plain −mean Q(s, μ(s))"
    )


def test_dh2_actor_loss_pulls_actor_towards_better_demos(ex04):
    # A linear actor on one state; the demo action 0.8 is better than what the actor does (Q-filter keeps it).
    torch.manual_seed(0)
    actor = torch.nn.Linear(1, 1)
    state = torch.ones(1, 1)
    for _ in range(200):
        policy_action = actor(state)
        loss = call(
            ex04,
            "dh2_actor_loss",
            DH2_HINT,
            torch.zeros(1),
            policy_action,
            torch.tensor([[0.8]]),
            torch.ones(1),
            torch.tensor([True]),
            bc_weight=1.0,
        )
        backward(loss, "dh2_actor_loss", "the BC term trains the actor through μ(s): keep its gradient")
        descend(list(actor.parameters()), lr=0.1)
    assert abs(actor(state).item() - 0.8) < 1e-2, (
        "the BC term must pull μ(s) to the demonstrated action where the demo is better"
    )


def test_dh2_actor_loss_q_term_moves_the_actor(ex04):
    """With λ = 0 the loss is the DDPG actor loss, and its gradient must reach the actor through Q.

    Freezing the critic is the agent's job (``critic.requires_grad_(False)``), not a ``detach`` of
    Q(s, μ(s)): a detached Q term gives the actor no gradient at all, and training silently stops.
    """
    action = torch.tensor([[0.2], [-0.4]], requires_grad=True)
    q_of_policy = -((action.squeeze(-1) - 0.5) ** 2)  # a differentiable critic's value of μ(s)
    is_demo = torch.tensor([True, False])
    loss = tensor(
        call(
            ex04,
            "dh2_actor_loss",
            DH2_HINT,
            q_of_policy,
            action,
            torch.zeros(2, 1),
            torch.zeros(2),
            is_demo,
            bc_weight=0.0,
        ),
        "dh2_actor_loss",
    )
    assert loss.requires_grad, (
        "dh2_actor_loss returned a loss with no gradient: do not detach Q(s, μ(s)); the agent freezes the "
        "critic itself"
    )
    backward(loss, "dh2_actor_loss", "Q(s, μ(s)) must stay differentiable (no .detach())")
    assert action.grad is not None and action.grad.abs().sum() > 0, (
        "the Q term gave μ(s) no gradient: Q(s, μ(s)) must stay differentiable (no .detach())"
    )
    expected = torch.tensor([[-0.3], [-0.9]])  # d/da of −mean over 2 rows of −(a − 0.5)²: (a − 0.5)
    assert torch.allclose(action.grad, expected, atol=1e-6), (
        f"the gradient of −mean Q over both rows should be {expected.flatten().tolist()}, got "
        f"{action.grad.flatten().tolist()}: average over every row, agent and demonstration alike"
    )
