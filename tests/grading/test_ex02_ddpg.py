"""Exercise 2: TD target, critic loss, actor loss, soft update."""

from __future__ import annotations

import copy

import pytest
import torch
from student_calls import backward, call, descend, must_raise_value_error, tensor
from torch import nn

pytestmark = pytest.mark.ex02

TARGET_HINT = "y = r + γ (1 − done) Q'(s', μ'(s')), every tensor of shape (B,), detached"
CRITIC_HINT = "L = mean((y − Q)²) over the batch, a scalar tensor"
ACTOR_HINT = "the actor loss is −mean Q(s, μ(s)), a scalar tensor that keeps Q's gradient"
SOFT_HINT = "for each parameter (and buffer) pair, θ' ← τ θ + (1 − τ) θ', in place under torch.no_grad()"


def test_td_target_hand_computed(ex02):
    reward = torch.tensor([-1.0, 0.0, 2.0])
    next_q = torch.tensor([10.0, -5.0, 1.0])
    y = tensor(call(ex02, "td_target", TARGET_HINT, reward, next_q, 0.9), "td_target")
    assert tuple(y.shape) == (3,), f"td_target must return shape (B,) = (3,), got {tuple(y.shape)}"
    assert torch.allclose(y, torch.tensor([8.0, -4.5, 2.9])), f"got {y.tolist()}: y = r + γ Q'(s', μ'(s'))"


def test_td_target_done_stops_bootstrap(ex02):
    reward = torch.tensor([1.0, 1.0])
    next_q = torch.tensor([50.0, 50.0])
    y = tensor(
        call(ex02, "td_target", TARGET_HINT, reward, next_q, 0.5, done=torch.tensor([0.0, 1.0])), "td_target"
    )
    assert tuple(y.shape) == (2,), f"td_target must return shape (B,) = (2,), got {tuple(y.shape)}"
    assert torch.allclose(y, torch.tensor([26.0, 1.0])), (
        f"got {y.tolist()}: where done = 1 the target is only r"
    )


def test_td_target_is_detached(ex02):
    next_q = torch.tensor([1.0, 2.0], requires_grad=True)
    y = tensor(call(ex02, "td_target", TARGET_HINT, torch.zeros(2), next_q, 0.99), "td_target")
    assert not y.requires_grad, (
        "the TD target is a label: detach it (or compute it under torch.no_grad()) "
        "so no gradient flows into the target networks"
    )


def test_td_target_refuses_broadcasting_shapes(ex02):
    must_raise_value_error(
        ex02,
        "td_target",
        "td_target(reward (4,), next_q (4, 1)) must raise ValueError: silently, (4,) + (4, 1) broadcasts "
        "to (4, 4) and the critic learns nothing; compare the shapes first",
        torch.zeros(4),
        torch.zeros(4, 1),
        0.99,
    )


def test_critic_loss_value_and_gradient(ex02):
    q = torch.tensor([1.0, 2.0, 3.0, 4.0], requires_grad=True)
    target = torch.tensor([0.0, 2.0, 5.0, 4.0])
    loss = tensor(call(ex02, "critic_loss", CRITIC_HINT, q, target), "critic_loss")
    assert loss.dim() == 0, "critic_loss must return a scalar (mean over the batch)"
    assert torch.isclose(loss, torch.tensor(1.25)), (
        f"got {loss.item()}: L = mean((y − Q)²) = (1 + 0 + 4 + 0) / 4"
    )
    backward(loss, "critic_loss", "the loss must stay differentiable in Q")
    assert torch.allclose(q.grad, torch.tensor([0.5, 0.0, -1.0, 0.0])), "dL/dQ_i must be 2 (Q_i − y_i) / B"


def test_actor_loss_sign(ex02):
    q_of_policy = torch.tensor([1.0, 3.0], requires_grad=True)
    loss = tensor(call(ex02, "actor_loss", ACTOR_HINT, q_of_policy), "actor_loss")
    assert torch.isclose(loss, torch.tensor(-2.0)), f"got {loss.item()}: the actor loss is −mean Q(s, μ(s))"
    backward(loss, "actor_loss", "the actor learns through Q(s, μ(s)): keep its gradient (no .detach())")
    assert torch.all(q_of_policy.grad < 0), (
        "minimising the actor loss must increase Q: its gradient with respect to Q must be negative"
    )


def test_actor_loss_gradient_moves_action_uphill(ex02):
    # Q(a) = −(a − 0.5)², maximised at a = 0.5; gradient descent on the actor loss must head there.
    action = torch.zeros(8, 1, requires_grad=True)
    for _ in range(50):
        loss = call(ex02, "actor_loss", ACTOR_HINT, -((action - 0.5) ** 2).squeeze(-1))
        backward(loss, "actor_loss", "the actor learns through Q(s, μ(s)): keep its gradient (no .detach())")
        descend([action], lr=0.5)
    assert torch.allclose(action, torch.full_like(action, 0.5), atol=1e-3), (
        "descending the actor loss should move actions to the critic's maximum 0.5; got "
        f"{action[0].item():.3f}"
    )


def linear(weight: float, bias: float) -> nn.Linear:
    layer = nn.Linear(1, 1)
    with torch.no_grad():
        layer.weight.fill_(weight)
        layer.bias.fill_(bias)
    return layer


def test_soft_update_hand_computed(ex02):
    target, source = linear(0.0, 10.0), linear(1.0, 20.0)
    call(ex02, "soft_update_", SOFT_HINT, target, source, 0.25)
    assert source.weight.item() == 1.0 and source.bias.item() == 20.0, (
        f"soft_update_ changed the source network (weight 1 → {source.weight.item()}, bias 20 → "
        f"{source.bias.item()}): only the target moves, θ' ← τ θ + (1 − τ) θ'; the source θ is only read"
    )
    assert (
        torch.isclose(target.weight, torch.tensor(0.25)).all()
        and torch.isclose(target.bias, torch.tensor(12.5)).all()
    ), (
        f"got weight {target.weight.item()}, bias {target.bias.item()}: θ' ← τ θ + (1 − τ) θ' with τ = 0.25 "
        "gives weight 0.25 and bias 12.5"
    )


def test_soft_update_extremes(ex02):
    target, source = linear(3.0, 4.0), linear(-1.0, 2.0)
    call(ex02, "soft_update_", SOFT_HINT, target, source, 0.0)
    assert target.weight.item() == 3.0 and target.bias.item() == 4.0, "τ = 0 must leave the target unchanged"
    call(ex02, "soft_update_", SOFT_HINT, target, source, 1.0)
    assert target.weight.item() == -1.0 and target.bias.item() == 2.0, "τ = 1 must copy the source exactly"


def test_soft_update_converges_geometrically_without_grad(ex02):
    torch.manual_seed(0)
    source = nn.Sequential(nn.Linear(3, 4), nn.ReLU(), nn.Linear(4, 2))
    target = copy.deepcopy(source)
    for parameter in target.parameters():
        parameter.data.add_(1.0)  # start every parameter exactly 1 away from the source
    before = [id(parameter) for parameter in target.parameters()]
    for _ in range(10):
        call(ex02, "soft_update_", SOFT_HINT, target, source, 0.1)
    assert [id(parameter) for parameter in target.parameters()] == before, (
        "update the target's parameters in place (e.g. .mul_().add_() under torch.no_grad()); "
        "don't replace them with new tensors"
    )
    for t_param, s_param in zip(target.parameters(), source.parameters()):
        assert torch.allclose(t_param - s_param, torch.full_like(t_param, 0.9**10), atol=1e-5), (
            "after n updates with a fixed source, θ' − θ must be (1 − τ)^n times the initial gap"
        )
        assert t_param.grad is None, (
            "the soft update recorded a gradient: run it under torch.no_grad(), it is not part of any loss"
        )


def test_soft_update_averages_batch_norm_statistics(ex02):
    source, target = nn.BatchNorm1d(2), nn.BatchNorm1d(2)
    with torch.no_grad():
        source.running_mean.fill_(4.0)
        source.running_var.fill_(9.0)
        source.num_batches_tracked.fill_(7)
    call(ex02, "soft_update_", SOFT_HINT, target, source, 0.25)
    assert torch.allclose(target.running_mean, torch.full((2,), 1.0)), (
        f"got running_mean {target.running_mean.tolist()}: batch norm's running statistics are buffers, "
        "not parameters; average them too (τ · 4 + (1 − τ) · 0 = 1 with τ = 0.25), or a target network "
        "with batch norm keeps its initial statistics forever"
    )
    assert torch.allclose(target.running_var, torch.full((2,), 0.25 * 9.0 + 0.75 * 1.0)), (
        f"got running_var {target.running_var.tolist()}: average every floating-point buffer"
    )
    assert int(target.num_batches_tracked) == 7, (
        "num_batches_tracked is an integer buffer: copy it from the source instead of averaging"
    )
