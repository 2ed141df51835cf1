# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#       jupytext_version: 1.19.7
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 02 · DDPG: an actor for continuous actions
#
# Lesson 01's Q-table has a row for every state and takes a max over a short list of actions. A
# Fetch arm offers neither: its state is a vector of real numbers and its action four more
# (lesson 00), so there is no row to look up and no list to take the max over.
#
# DDPG (the base of DH², paper §4) keeps the Bellman equation and replaces the
# table: a **critic** $Q(s,a\,|\,\theta^Q)$ and an **actor** $\mu(s\,|\,\theta^\mu)$ that
# outputs the action the critic likes best. The paper's equations:
#
# $$y_i = r_i + \gamma\, Q'\!\big(s_{i+1}, \mu'(s_{i+1}\,|\,\theta^{\mu'})\,\big|\,\theta^{Q'}\big)
#   \qquad (1)$$
# $$L = \tfrac{1}{N}\textstyle\sum_i \big(y_i - Q(s_i,a_i\,|\,\theta^Q)\big)^2 \qquad (2)$$
#
# (Eq. 2 with its square where it belongs: the paper prints it on $Q$, one of the slips lesson
# 06 reads critically.) The primes are **target networks**, slow copies updated by
# $\theta' \leftarrow \tau\theta + (1-\tau)\theta'$ (the paper's §3.2.2 prints it without the
# primes), and minibatches come from a **replay buffer**. In exercise 2 (`exercises/ex02_ddpg.py`)
# you write four functions: `td_target` (eq. 1, with lesson 01's $(1-\text{done})$; lesson 02b
# says when `done` is set), `critic_loss` (eq. 2), `actor_loss` and `soft_update_`; then the same
# functions train a pendulum to swing up.
#
# This lesson is DDPG itself: the actor's gradient, the two networks, one update, the target
# networks and the replay buffer, and what breaks without those two. Lesson 02b takes the details
# that decide whether DDPG, as written here, trains at all, and where it fails.
#
# **Time:** about 3 minutes in full mode on a 2-core laptop (measured: 188 s with
# `python bench/run_notebooks_full.py`, on the 2-core machine, idle (22 December 2026));
# under a minute in smoke mode (measured: 20 s and 32 s in two runs of `pytest tests/test_notebooks.py`,
# the other core busy with a training, 22 December 2026).

# %% tags=["parameters"]
import os

# Smoke mode shrinks every budget so the notebook runs in seconds (CI sets DH2_SMOKE=1).
SMOKE = os.environ.get("DH2_SMOKE", "0") == "1"

# %%
# %matplotlib inline
import matplotlib.pyplot as plt
import numpy as np

import dh2_lite  # first: picks MuJoCo's OpenGL backend before anything imports mujoco  # noqa: F401
from dh2_lite.course.implementation import implementation

print(
    "smoke mode" if SMOKE else "full mode", "| DH2_IMPL =", os.environ.get("DH2_IMPL", "exercises (default)")
)
impl = implementation()  # your exercise code (DH2_IMPL); the reference where unfinished

# %%
import torch

from dh2_lite.lessons.classic_ddpg import ClassicDDPGConfig, train_classic_ddpg

ex02 = impl.ex02
reward, next_q = torch.tensor([-1.0, 0.0]), torch.tensor([-10.0, -2.0])
print(
    "td_target:",
    [round(v, 4) for v in ex02.td_target(reward, next_q, 0.9).tolist()],
    " (by hand: [-10.0, -1.8])",
)
print(
    "critic_loss:",
    float(ex02.critic_loss(torch.tensor([0.0, 0.0]), torch.tensor([1.0, 3.0]))),
    " (by hand: 5.0)",
)
print("actor_loss:", float(ex02.actor_loss(torch.tensor([2.0, 4.0]))), " (by hand: -3.0)")

# %% [markdown]
# ## The deterministic policy gradient
#
# The actor should output $\arg\max_a Q(s,a)$. With continuous actions we cannot search
# for the max, so we climb towards it. Let $\rho$ be a distribution over states: the states
# the actor is trained on. The actor's objective is the critic's value of the actor's own
# actions, averaged over $\rho$:
#
# $$J_\rho(\theta^\mu) = \mathbb{E}_{s\sim\rho}\big[\,Q(s, \mu(s\,|\,\theta^\mu))\,\big].$$
#
# This is a surrogate objective: the critic $Q$ and the distribution $\rho$ are held fixed.
# Then $\theta^\mu$ enters it only through the action $a = \mu(s\,|\,\theta^\mu)$, so the chain
# rule gives
#
# $$\nabla_{\theta^\mu} J_\rho = \mathbb{E}_{s\sim\rho}\Big[\,\nabla_a Q(s,a)\big|_{a=\mu(s)}\;
#   \nabla_{\theta^\mu}\mu(s\,|\,\theta^\mu)\Big].$$
#
# Read it right to left: $\nabla_{\theta^\mu}\mu$ says how the weights move the action, and
# $\nabla_a Q$ says which way the critic wants the action to move.
#
# In code the chain rule is autograd's job. The loss of exercise 2.3,
# $-\tfrac1B\sum_i Q(s_i, \mu(s_i))$, has gradient $-\nabla_{\theta^\mu} J_\rho$, with $\rho$ the
# batch's states. The next cell checks this against the two factors, computed one at a time.

# %%
from dh2_lite.rl.networks import Actor, Critic

torch.manual_seed(0)
actor, critic = Actor(3, 1, (16,)), Critic(3, 1, (16,))
states = torch.randn(64, 3)
actor.zero_grad()
ex02.actor_loss(critic(states, actor(states))).backward()  # autograd through the loss
through_the_loss = [parameter.grad.clone() for parameter in actor.parameters()]

a = actor(states).detach().requires_grad_(True)
(dq_da,) = torch.autograd.grad(critic(states, a).sum(), a)  # ∇_a Q at a = μ(s): (B, A)
by_the_formula = torch.autograd.grad(  # −1/B Σ_i ∇_a Q · ∇_θ μ, a vector-Jacobian product
    actor(states), list(actor.parameters()), grad_outputs=-dq_da / len(states)
)
gap = max((g1 - g2).abs().max().item() for g1, g2 in zip(through_the_loss, by_the_formula))
print(f"largest difference between autograd and the DPG formula: {gap:.1e}")


# %% [markdown]
# The real objective is the return $J(\theta^\mu)$, and there a change of $\theta^\mu$ also
# changes which states the policy visits and what its actions are worth. Silver et al.
# (2014, "Deterministic Policy Gradient Algorithms") proved the **deterministic policy
# gradient theorem**: with $\rho^\mu$ the discounted distribution of the states that the
# policy $\mu$ itself visits, and $Q^\mu$ its true action value,
#
# $$\nabla_{\theta^\mu} J = \mathbb{E}_{s\sim\rho^\mu}\Big[\,\nabla_{\theta^\mu}\mu(s\,|\,\theta^\mu)\;
#   \nabla_a Q^\mu(s,a)\big|_{a=\mu(s)}\Big],$$
#
# the product above, written in their order, with $\rho^\mu$ and $Q^\mu$ in place of $\rho$ and
# $Q$: no term for how $\theta^\mu$ moves $\rho^\mu$ appears. DDPG (Lillicrap et al. 2015)
# puts the learnt critic in place of $Q^\mu$, and takes the states $s$ from the replay
# buffer, which older and noisier policies filled, not from $\rho^\mu$. That second step is
# Silver et al.'s off-policy deterministic actor-critic (their §4.2): states from a
# behaviour policy's distribution, and a gradient that is then an approximation (it drops
# a term that depends on $\nabla_{\theta^\mu} Q^\mu$).
#
# What the deterministic gradient buys is not continuous actions as such: a stochastic
# policy $\pi_\theta(a\,|\,s)$, as in the paper's §3.2.1, handles those too, by sampling
# actions. Its gain, as Silver et al. put it, is that it integrates over states only,
# where the stochastic policy gradient integrates over states and actions, so it may need
# fewer samples to estimate (less variance), most of all when actions have many dimensions.
#
# The next cell measures it on a toy of ours: a state $s \sim \mathcal{N}(0, I_d)$, a critic
# $Q(s, a) = -\lVert a - 2s\rVert^2$ held fixed, and one weight $\theta$ in $\mu(s) = \theta s$. It
# estimates $\nabla_\theta J$ from batches of 64 states, deterministically (the formula above) and
# stochastically, with $a \sim \mathcal{N}(\theta s, 0.3^2 I)$ and the score-function estimate
# $\nabla_\theta \log\pi(a\,|\,s)\,Q(s, a)$ (no baseline, which would lower its spread), and plots
# how far the estimates scatter around the true gradient as the action gets more dimensions $d$.

# %%
rng = np.random.default_rng(0)
theta, sigma, batch, dims = 1.0, 0.3, 64, (1, 4, 16)
spread = {"deterministic": [], "stochastic (score function)": []}
for d in dims:
    estimates = {name: [] for name in spread}
    for _ in range(300 if SMOKE else 2000):
        s = rng.standard_normal((batch, d))
        grad_q = -2 * (theta * s - 2 * s)  # ∇_a Q at a = μ(s); ∇_θ μ = s
        estimates["deterministic"].append(np.mean(np.sum(s * grad_q, axis=1)))
        a = theta * s + sigma * rng.standard_normal((batch, d))
        score = np.sum((a - theta * s) * s, axis=1) / sigma**2  # ∇_θ log π(a | s)
        estimates["stochastic (score function)"].append(np.mean(score * -np.sum((a - 2 * s) ** 2, axis=1)))
    for name, values in estimates.items():  # the true gradient is −2(θ − 2)d = 2d
        spread[name].append(np.std(values) / (2 * d))
figure, axis = plt.subplots(figsize=(5, 3))
for name, values in spread.items():
    axis.plot(dims, values, "o-", label=name)
axis.set(xscale="log", yscale="log", xticks=dims, xticklabels=dims, xlabel="action dimensions d")
axis.set(ylabel="std of the estimate / true gradient")
axis.legend()
plt.show()

# %% [markdown]
# At each $d$ the deterministic estimate scatters less than the stochastic one, and the gap widens as
# $d$ grows: the stochastic estimate averages over the noise in every action dimension as well.
#
# ## Why the critic is frozen during the actor step
#
# The actor's loss $-Q(s,\mu(s))$ is computed *through* the critic, so its gradient
# reaches the critic's weights too. A step on those weights lowers the loss the easy
# way: by raising $Q$ everywhere. The critic then flatters the actor instead of
# predicting returns, and every TD target built from it inflates. So the actor step
# must change $\theta^\mu$ only. `dh2_lite/rl/update_step.py` (exercise 7's `update_step`, which
# `DDPGAgent.update` calls) sets `critic.requires_grad_(False)` for it and steps only the actor's
# optimiser. `classic_ddpg.py` steps only the actor's
# optimiser, and clears the critic's stray gradients before the critic's next step.
#
# The two lines marked below make the mistake: one optimiser over both networks. After 20
# actor steps, compare the critic's values of *random* actions, which the actor never takes:

# %%
import copy


def actor_steps(freeze_critic, steps=20):
    """20 actor steps on copies of the networks; returns how much mean Q(s, random a) moved."""
    a_net, c_net = copy.deepcopy(actor), copy.deepcopy(critic)
    random_actions = torch.rand(len(states), 1) * 2 - 1
    before = c_net(states, random_actions).mean().item()
    if freeze_critic:
        c_net.requires_grad_(False)
        optimizer = torch.optim.SGD(a_net.parameters(), lr=0.05)
    else:  # the mistake, in two lines: one optimiser for both networks ...
        optimizer = torch.optim.SGD([*a_net.parameters(), *c_net.parameters()], lr=0.05)
    for _ in range(steps):
        optimizer.zero_grad()
        ex02.actor_loss(c_net(states, a_net(states))).backward()  # ... and this step moves the critic
        optimizer.step()
    return c_net(states, random_actions).mean().item() - before


print(f"critic frozen:     mean Q(s, random a) moved by {actor_steps(True):+.3f}")
print(f"critic not frozen: mean Q(s, random a) moved by {actor_steps(False):+.3f}  <- the critic inflated")

# %% [markdown]
# ## Exercise 7: the order of one update
#
# The cell above is one of the ways one update can go wrong. `exercises/ex07_update.py`
# asks you to write the whole order, `update_step(parts, batch, update_targets)`, the function
# `DDPGAgent.update` calls for every Fetch run of lessons 03–05: the critic's step on labels
# from the target networks; the critic frozen; the actor's step on the critic *just updated*,
# with, for DH² with cloning (lesson 04), its Q-filter's $Q(s, a)$ from that same critic; the
# critic unfrozen; then, on the updates `update_targets` marks (every
# `AlgorithmConfig.target_update_interval`-th), the soft update of both targets. Each step is
# `zero_grad`, `backward`, `average_gradients` (the mean over the processes of a data-parallel
# run; nothing in one process), `step`. The losses are exercise 2's (and, from lesson 04,
# exercise 4's): you write only the order. The cell runs its grader, whose messages name what a
# wrong order does (the actor climbing the critic before its step,
# the actor's loss in the critic's gradients, targets that moved first).

# %%
import subprocess
import sys

from dh2_lite.course.implementation import repo_root

if SMOKE:
    print(f"smoke mode: grading skipped; run  python -m dh2_lite grade ex07 --impl {impl.folder}")
else:
    grading = subprocess.run(
        [sys.executable, "-m", "dh2_lite", "grade", "ex07", "--impl", str(impl.folder)],
        capture_output=True,
        text=True,
        cwd=repo_root(),
    )
    print(grading.stdout or grading.stderr)

# %% [markdown]
# ## DDPG on Pendulum-v1, driven by your functions
#
# Pendulum's reward is dense (minus the angle and effort at every step): a random
# policy scores about −1,100 to −1,200 per episode (the cell below prints the mean of its first
# episodes, played at random); swinging up and balancing scores above −300.
# `train_classic_ddpg(functions=ex02)` uses *your* `td_target`, `critic_loss`,
# `actor_loss` and `soft_update_`.
# It explores by adding Gaussian noise to the actor's action (`noise_std` in the config, after
# `learning_starts` uniformly random steps); lesson 02b says why the action taken is not the
# policy's action.

# %%
STEPS = 600 if SMOKE else 6_000
config = ClassicDDPGConfig(learning_starts=200 if SMOKE else 1_000, batch_size=32 if SMOKE else 128)
history = train_classic_ddpg(
    "Pendulum-v1", steps=STEPS, seed=0, config=config, functions=ex02, progress=True, label="DDPG, seed 0"
)
last = np.mean([row["episode_return"] for row in history[-5:]])
at_random = [row["episode_return"] for row in history if row["env_steps"] <= config.learning_starts]
print(f"mean return of the first {len(at_random)} episodes, played at random: {np.mean(at_random):.0f}")
print(
    f"{len(history)} episodes in {history[-1]['wall_seconds']:.0f} s; mean return of the last 5: {last:.0f}"
)

# %% [markdown]
# ## What the stabilisers are for
#
# Take DDPG's two stabilisers away, one at a time, with everything else the same:
#
# * **no target networks**: the target $y$ is computed by the very networks being
#   trained, so each step moves the label it is chasing;
# * **no replay**: the buffer holds just one minibatch, the latest steps of one
#   trajectory, so updates see strongly correlated data and forget the rest.
#
# One seed is an anecdote, so each variant runs with three seeds. The line is their mean;
# the band runs from the lowest to the highest seed (`dh2_lite.plotting.plot_mean_with_band`).

# %%
import dataclasses

from dh2_lite.plotting import plot_mean_with_band

SEEDS = (0, 1, 2)
variants = {
    "DDPG": {},
    "no target networks": dict(use_target_networks=False),
    "no replay": dict(use_replay=False),
}
runs = {label: [] for label in variants}
for label, change in variants.items():
    for seed in SEEDS:
        if label == "DDPG" and seed == 0:
            runs[label].append(history)  # trained above
            continue
        runs[label].append(
            train_classic_ddpg(
                "Pendulum-v1",
                steps=STEPS,
                seed=seed,
                config=dataclasses.replace(config, **change),
                functions=ex02,
                progress=True,
                label=f"{label}, seed {seed}",
            )
        )

fig, ax = plt.subplots(figsize=(7, 3.5))
plot_mean_with_band(runs, x="env_steps", y="episode_return", ax=ax, title="Pendulum-v1")
ax.set_ylim(-1900, 50)
ax.axhline(-300, ls="--", c="gray", lw=1)
plt.show()
for label, seeds in runs.items():
    finals = [np.mean([r["episode_return"] for r in rows[-5:]]) for rows in seeds]
    print(f"{label:>20}: last-5 mean return per seed {', '.join(f'{v:6.0f}' for v in finals)}")

# %% [markdown]
# What is measured and shipped: DDPG with these settings swung up on seeds 0 and 2 (last-5 mean
# returns −122 and −153) and ended on the −300 line on seed 1 (−300.1), and swung up on seeds 3
# and 4 too (−101 and −195) (`python
# bench/bench_lesson02_answers.py`, `results/lesson02_answers.json`). The two variants have no
# shipped measurement: read them in the cell above, seed by seed, and do not take three seeds
# for a rate. The nearest shipped one is `tau=1.0` (question 2 below), target networks that copy
# the online ones after every update, so the target moves with every step that chases it: it
# ended below −1000, about a random policy's score, on all five seeds.

# %% [markdown]
# ### What would you see if… the target chased a network that stood still?
#
# After every update the target networks move by $\theta' \leftarrow \tau\theta + (1-\tau)\theta'$,
# with `config.tau` = 0.005 in the runs above. Guess before you run the next cell: if the online
# network stopped changing, after how many soft updates would the target have covered half the way
# to it? Write it in `my_guess`. The cell runs your `soft_update_` (exercise 2.4) on a network of
# one weight, the target at 0 and the online network at 1, and counts.

# %%
from torch import nn

my_guess = None  # your prediction: soft updates until the target is halfway

online, target = nn.Linear(1, 1, bias=False), nn.Linear(1, 1, bias=False)
nn.init.ones_(online.weight)
nn.init.zeros_(target.weight)
gaps = []
for _ in range(2_000):
    ex02.soft_update_(target, online, config.tau)  # θ′ ← τθ + (1 − τ)θ′, θ = 1 held still
    gaps.append(1.0 - target.weight.item())
halfway = next((n for n, gap in enumerate(gaps, 1) if gap <= 0.5), None)
print(f"your guess: {my_guess}")
print(
    f"τ = {config.tau}: the gap is halved after {halfway} updates (ln 2 / −ln(1 − τ) = "
    f"{np.log(2) / -np.log(1 - config.tau):.1f}); after 1,000 it is {gaps[999]:.3f}"
)
print("the target networks, which make the critic's label, close only a share τ of the gap an update")

# %% [markdown]
# ## What happens if…
#
# Each question changes one parameter. Guess first, then try it. The answers are in
# `solutions/lesson_answers.md`.
#
# 1. …the Pendulum `config` gets `noise_std=0.0`, so DDPG acts with its own action only?
# 2. …it gets `tau=1.0`, so the targets are a full copy after every update?


# %% [markdown]
# ## Check yourself
#
# Write your answers in `answers` below (a letter, or a number where asked) and run the cell:
# each is marked, with why and where to reread. The answers are in
# `dh2_lite/lessons/quiz_questions.json`; look only after trying.
#
# **1.** What does the deterministic policy gradient gain over the stochastic one, as Silver et al.
# (2014) put it?
# - (a) it is the only policy gradient that works for continuous actions
# - (b) it integrates over states only, not over states and actions: less variance
# - (c) it needs no critic
#
# **2.** Why is the critic frozen during the actor step?
# - (a) the actor's loss flows through the critic, and a step on the critic's weights would lower it
#   by raising Q everywhere
# - (b) to save the time of one backward pass
# - (c) the critic's loss has no gradient during the actor step
#
# **3.** What does the replay buffer give DDPG's updates, which "no replay" takes away?
# - (a) minibatches drawn from many past steps, not only the latest, strongly correlated steps of one
#   trajectory
# - (b) a TD target that does not move with every step that chases it
# - (c) exploration: actions the actor would not take
#
# **4.** A target weight θ′ = 0 follows an online weight θ = 1 that stays still, with τ = 0.5. What is
# θ′ after two soft updates? *(a number)*

# %%
from dh2_lite.lessons.quiz import check

answers = {1: None, 2: None, 3: None, 4: None}  # your answers: a letter ("b") or a number
_ = check("02", answers)
