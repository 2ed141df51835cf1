"""Exercise 7: the order of one update. The tests measure what each order does to six networks.

Every test builds the same tiny update (a linear actor, a one-hidden-layer critic, target copies
that differ from them, plain SGD so a step is exactly ``θ − lr ∇L``, a batch of 6 rows, the last 2
from demonstrations), runs the student's ``update_step`` on it, and compares the networks, their
gradients and what the losses were handed with the same update done here by hand in the right
order. Each property is judged against what the student's own update did elsewhere (the actor's
step against the critic their update left, the targets against the networks it left), so one slip
fails the tests of its own property. The losses are the library's: only the order is graded.
"""

from __future__ import annotations

import copy
from collections.abc import Callable

import pytest
import torch
from student_calls import call
from torch import nn
from update_parts import (
    A,
    D,
    HalvingAverager,
    NoAveraging,
    RecordingActorLoss,
    Seen,
    TargetsFrom,
    TinyActor,
    TinyCritic,
)

from dh2_lite.rl import losses
from dh2_lite.rl.update_step import UpdateBatch, UpdateParts, UpdateTensors

pytestmark = pytest.mark.ex07

B, DEMO_ROWS = 6, 2
"""Batch rows, and how many of them (the last) are demonstrations."""
GAMMA, TAU, LR = 0.9, 0.25, 0.1

UPDATE_HINT = (
    "the critic's step (zero_grad, backward, average_gradients, step), then the actor's on the frozen "
    "updated critic, then the soft update"
)


def make_update(
    average_gradients: Callable[[nn.Module], None] | None = None, lr: float = LR
) -> tuple[UpdateParts, UpdateBatch, list[Seen]]:
    """The same update every time (seeded): parts, batch, and the list ``actor_loss`` notes its inputs in."""
    generator = torch.Generator().manual_seed(0)
    with torch.random.fork_rng():
        torch.manual_seed(0)
        actor, critic = TinyActor(), TinyCritic()
    actor_target, critic_target = copy.deepcopy(actor), copy.deepcopy(critic)
    with torch.no_grad():  # targets that lag behind: a soft update visibly moves them
        for parameter in [*actor_target.parameters(), *critic_target.parameters()]:
            parameter.add_(0.3 * torch.randn(parameter.shape, generator=generator))
    batch = UpdateBatch(
        x=torch.randn(B, D, generator=generator),
        action=torch.tanh(torch.randn(B, A, generator=generator)),
        next_x=torch.randn(B, D, generator=generator),
        reward=-(torch.rand(B, generator=generator) > 0.5).float(),
        is_demo=torch.arange(B) >= B - DEMO_ROWS,
    )
    actor_loss = RecordingActorLoss(critic)
    parts = UpdateParts(
        actor=actor,
        critic=critic,
        actor_target=actor_target,
        critic_target=critic_target,
        actor_optimizer=torch.optim.SGD(actor.parameters(), lr=lr),
        critic_optimizer=torch.optim.SGD(critic.parameters(), lr=lr),
        critic_targets=TargetsFrom(critic_target, actor_target, GAMMA),
        critic_loss=losses.critic_loss,
        actor_loss=actor_loss,
        soft_update_=losses.soft_update_,
        tau=TAU,
        average_gradients=average_gradients or NoAveraging(),
    )
    return parts, batch, actor_loss.seen


def critic_step(parts: UpdateParts, batch: UpdateBatch) -> None:
    """The critic's step, by hand: one SGD step on its own loss."""
    loss = parts.critic_loss(
        parts.critic(batch.x, batch.action), parts.critic_targets(batch.next_x, batch.reward)
    )
    parts.critic_optimizer.zero_grad(set_to_none=True)
    loss.backward()
    parts.critic_optimizer.step()


def actor_step(parts: UpdateParts, batch: UpdateBatch) -> None:
    """The actor's step, by hand, against ``parts.critic`` as it is now, frozen."""
    parts.critic.requires_grad_(False)
    policy_action = parts.actor(batch.x)
    with torch.no_grad():
        q_of_action = parts.critic(batch.x, batch.action)
    q_of_policy = parts.critic(batch.x, policy_action)
    loss = parts.actor_loss(q_of_policy, policy_action, batch.action, q_of_action, batch.is_demo)
    parts.actor_optimizer.zero_grad(set_to_none=True)
    loss.backward()
    parts.actor_optimizer.step()
    parts.critic.requires_grad_(True)


def flat(network: nn.Module) -> torch.Tensor:
    """The network's parameters in one vector."""
    return torch.cat([parameter.detach().reshape(-1).clone() for parameter in network.parameters()])


def flat_grad(network: nn.Module) -> torch.Tensor:
    """The network's gradients in one vector, zeros where ``.grad`` is None."""
    return torch.cat(
        [
            torch.zeros(parameter.numel()) if parameter.grad is None else parameter.grad.detach().reshape(-1)
            for parameter in network.parameters()
        ]
    )


def start() -> UpdateParts:
    """The networks before any update."""
    return make_update()[0]


def after_critic_step() -> UpdateParts:
    """The networks after the right critic's step alone: what the critic must be after the update."""
    parts, batch, _ = make_update()
    critic_step(parts, batch)
    return parts


def actor_step_against(critic: nn.Module) -> torch.Tensor:
    """The actor, as a vector, after one right step from its start against ``critic`` (frozen)."""
    parts, batch, _ = make_update()
    parts.critic.load_state_dict(critic.state_dict())
    actor_step(parts, batch)
    return flat(parts.actor)


def run_student(
    ex07, update_targets: bool = True, **options
) -> tuple[UpdateParts, UpdateBatch, list[Seen], object]:
    """The student's update on a fresh ``make_update(**options)``: parts, batch, what actor_loss saw."""
    parts, batch, seen = make_update(**options)
    result = call(ex07, "update_step", UPDATE_HINT, parts, batch, update_targets)
    return parts, batch, seen, result


def close(a: torch.Tensor, b: torch.Tensor) -> bool:
    return torch.allclose(a, b, atol=1e-6, rtol=1e-5)


ACTOR_LOSS_IN_THE_CRITIC = (
    "the critic was not frozen for the actor's loss, whose backward through Q(s, μ(s)) reaches the critic's "
    "gradients (−∂Q/∂θ in critic.grad): call parts.critic.requires_grad_(False) before computing Q(s, μ(s)), "
    "and parts.critic.requires_grad_(True) after the actor's step"
)


def test_the_critic_takes_one_step_on_its_own_loss(ex07):
    parts, _, seen, _ = run_student(ex07)
    right = flat(after_critic_step().critic)
    if close(flat(parts.critic), right):
        return
    moved = (flat(parts.critic) - right).abs().max().item()
    assert not close(flat(parts.critic), flat(start().critic)), (
        "the critic did not move: parts.critic_optimizer.zero_grad(), critic_loss.backward(), "
        "parts.critic_optimizer.step(), with critic_loss = parts.critic_loss(Q(x, action), "
        "parts.critic_targets(next_x, reward))"
    )
    assert not seen or seen[-1].critic_frozen, (
        f"the critic is {moved:.4f} away from one step on its own loss: {ACTOR_LOSS_IN_THE_CRITIC}; and step "
        "the critic before the actor's backward"
    )
    pytest.fail(
        f"the critic is {moved:.4f} away from one SGD step on its own loss L = mean((y − Q(s, a))²) from "
        "where it started, with y from the target networks as they were before the update: one zero_grad, "
        "backward, step, and the soft update only after both steps"
    )


def test_the_actor_steps_against_the_updated_critic(ex07):
    """Judged against the critic the student's update left, whatever its own step did."""
    parts, _, _, _ = run_student(ex07)
    before = start()
    if close(flat(parts.actor), actor_step_against(parts.critic)):
        return
    critic_moved = not close(flat(parts.critic), flat(before.critic))
    assert not (critic_moved and close(flat(parts.actor), actor_step_against(before.critic))), (
        "the actor's step followed the critic as it was BEFORE its step: take the critic's step first, "
        "then compute Q(s, μ(s)) afresh from the updated critic, so the actor climbs the critic it will be "
        "judged by"
    )
    assert not close(flat(parts.actor), flat(before.actor)), (
        "the actor did not move: parts.actor_optimizer.zero_grad(), actor_loss.backward(), "
        "parts.actor_optimizer.step(), with actor_loss = parts.actor_loss(q_of_policy, policy_action, "
        "action, q_of_action, is_demo)"
    )
    pytest.fail(
        "the actor is not one SGD step on parts.actor_loss from where it started, against the critic after "
        "its step (frozen): zero the actor's gradients before the backward, and step once"
    )


def test_the_q_filter_reads_the_updated_critic(ex07):
    parts, batch, seen, _ = run_student(ex07)
    assert seen, "parts.actor_loss was never called: the actor's loss is parts.actor_loss(...)"
    demo, before = batch.is_demo, start()
    with torch.no_grad():
        new_q = parts.critic(batch.x[demo], batch.action[demo])
        old_q = before.critic(batch.x[demo], batch.action[demo])
    handed = seen[-1].q_of_action[demo]
    assert close(handed, new_q) or not close(handed, old_q), (
        "the Q-filter compared Q(s, a) of the critic BEFORE its step with Q(s, μ(s)) of the critic after it, "
        "two judges: recompute q_of_action on the demonstration rows with the updated critic (under "
        "torch.no_grad()), as q_of_policy is"
    )
    assert close(handed, new_q), (
        f"q_of_action on the demonstration rows is {handed.tolist()}, not Q(s_i, a_i) of the critic after "
        f"its step {new_q.tolist()}: recompute it there with the updated critic"
    )
    assert not seen[-1].q_of_action_has_grad, (
        "q_of_action carries a gradient: the Q-filter's values are a decision, not a loss; compute them "
        "under torch.no_grad()"
    )
    assert seen[-1].q_of_policy_has_grad, (
        "q_of_policy has no gradient: Q(s, μ(s)) must stay differentiable through μ (no .detach(), no "
        "torch.no_grad()), or the actor learns nothing from the critic"
    )


def test_the_actor_loss_does_not_reach_the_critic(ex07):
    parts, _, seen, _ = run_student(ex07)
    assert seen, "parts.actor_loss was never called: the actor's loss is parts.actor_loss(...)"
    assert seen[-1].critic_frozen, ACTOR_LOSS_IN_THE_CRITIC
    grad, right = flat_grad(parts.critic), after_critic_step().critic
    assert (
        close(grad, flat_grad(right))
        or close(grad, torch.zeros_like(grad))
        or not close(flat(parts.critic), flat(right))
    ), f"the critic's .grad holds more than its own loss's gradient: {ACTOR_LOSS_IN_THE_CRITIC}"


def test_the_critic_is_unfrozen_after_the_update(ex07):
    parts, batch, _, _ = run_student(ex07)
    frozen = [name for name, parameter in parts.critic.named_parameters() if not parameter.requires_grad]
    assert not frozen, (
        f"the critic is still frozen after the update ({frozen} have requires_grad False): unfreeze it "
        "(parts.critic.requires_grad_(True)) after the actor's step, or the next critic step has no gradient"
    )
    frozen = [name for name, parameter in parts.actor.named_parameters() if not parameter.requires_grad]
    assert not frozen, (
        f"the actor is left frozen after the update ({frozen}): only the critic is frozen, and only for "
        "the actor's step"
    )
    before = flat(parts.critic)
    call(ex07, "update_step", UPDATE_HINT, parts, batch, True)
    assert not close(flat(parts.critic), before), (
        "a second update did not move the critic: is it still frozen?"
    )


def test_the_targets_move_once_after_both_steps(ex07):
    """θ' ← τ θ + (1 − τ) θ', with θ the network after this update's steps (whatever they did)."""
    parts, _, _, _ = run_student(ex07, update_targets=True)
    before = start()
    for target, source in (("actor_target", "actor"), ("critic_target", "critic")):
        got, after = flat(getattr(parts, target)), flat(getattr(parts, source))
        old_target, old_source = flat(getattr(before, target)), flat(getattr(before, source))
        if close(got, TAU * after + (1 - TAU) * old_target):
            continue
        assert not close(got, old_target), (
            f"{target} did not move although update_targets is True: parts.soft_update_({target}, {source}, "
            "parts.tau) for both targets"
        )
        assert not close(got, TAU * old_source + (1 - TAU) * old_target), (
            f"{target} moved towards {source} as it was BEFORE this update's steps: the soft update comes "
            "after both steps"
        )
        assert not close(got, after), (
            f"{target} was copied from {source} (τ = 1): θ' ← τ θ + (1 − τ) θ' with parts.tau, so the "
            "targets lag behind and the labels stay stable"
        )
        pytest.fail(
            f"{target} is not τ {source} + (1 − τ) {target} with τ = parts.tau and {source} after both "
            "steps: soft-update each target once, after the two steps"
        )


def test_the_targets_stay_put_on_other_updates(ex07):
    """Neither step moves a target network: with update_targets False, μ' and Q' are as they were."""
    parts, _, _, _ = run_student(ex07, update_targets=False)
    before = start()
    for target in ("actor_target", "critic_target"):
        assert torch.equal(flat(getattr(parts, target)), flat(getattr(before, target))), (
            f"{target} changed on an update with update_targets False: the two steps train the actor and the "
            "critic only, and the soft update runs only when update_targets is True"
        )
        grads = [name for name, p in getattr(parts, target).named_parameters() if p.grad is not None]
        assert not grads, f"a gradient reached {target} ({grads}): the labels y are computed without gradient"


def test_stale_gradients_do_not_change_the_update(ex07):
    """Gradients left in ``.grad`` (a previous update's) must not enter this one: zero_grad first."""
    clean, _, _, _ = run_student(ex07)
    parts, batch, _ = make_update()
    (10.0 * parts.critic(batch.x, parts.actor(batch.x)).sum()).backward()  # stale gradients in both
    call(ex07, "update_step", UPDATE_HINT, parts, batch, True)
    for name, words in (("critic", "critic_optimizer"), ("actor", "actor_optimizer")):
        assert close(flat(getattr(parts, name)), flat(getattr(clean, name))), (
            f"gradients already in the {name}'s .grad changed its step: gradients accumulate, so call "
            f"parts.{words}.zero_grad() before each backward (the {name}'s step began from stale ones)"
        )


def test_gradients_are_averaged_between_backward_and_step(ex07):
    """As on two ranks whose other rank's gradients are zero: the mean is half, an SGD step of lr / 2."""
    halve = HalvingAverager()
    parts, _, _, _ = run_student(ex07, average_gradients=halve)
    calls = halve.calls
    averaged = [name for name, _ in calls]
    for name in ("critic", "actor"):
        assert name in averaged, (
            f"parts.average_gradients({name}) was never called: in a data-parallel run each rank's step must "
            "use the mean gradient of all ranks; call it after backward() and before step()"
        )
    assert all(had_grad for _, had_grad in calls), (
        "parts.average_gradients was called before backward(), on no gradients: call it after backward() and "
        "before step()"
    )
    half_steps, _, _, _ = run_student(ex07, lr=LR / 2)
    for name in ("critic", "actor"):
        assert close(flat(getattr(parts, name)), flat(getattr(half_steps, name))), (
            f"the {name}'s step did not use the averaged gradient: call parts.average_gradients({name}) "
            "once, after backward() and before step()"
        )


def test_the_result_reports_what_the_update_computed(ex07):
    parts, batch, seen, result = run_student(ex07)
    assert isinstance(result, UpdateTensors), (
        f"update_step must return UpdateTensors(target, q, critic_loss, policy_action, q_of_policy, "
        f"q_of_action, actor_loss), got {type(result).__name__}"
    )
    before = start()
    with torch.no_grad():
        next_q = before.critic_target(batch.next_x, before.actor_target(batch.next_x))
        target = losses.td_target(batch.reward, next_q, GAMMA)
        q = before.critic(batch.x, batch.action)
        policy_action = before.actor(batch.x)
    checks = {
        "target": (result.target, target, "y from the target networks before the update"),
        "q": (result.q, q, "Q(s, a) of the critic before its step"),
        "critic_loss": (
            result.critic_loss,
            losses.critic_loss(q, target),
            "the critic's loss before its step",
        ),
        "policy_action": (result.policy_action, policy_action, "μ(s) of the actor before its step"),
    }
    for name, (got, want, words) in checks.items():
        assert isinstance(got, torch.Tensor) and got.shape == want.shape and close(got.detach(), want), (
            f"UpdateTensors.{name} must be {words} (shape {tuple(want.shape)})"
        )
    assert seen and close(result.q_of_policy.detach(), seen[-1].q_of_policy), (
        "UpdateTensors.q_of_policy must be the Q(s, μ(s)) handed to parts.actor_loss"
    )
    demo = batch.is_demo
    assert close(result.q_of_action[demo].detach(), seen[-1].q_of_action[demo]), (
        "UpdateTensors.q_of_action must be the q_of_action handed to parts.actor_loss"
    )
