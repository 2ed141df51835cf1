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
# # 02b · What makes DDPG work
#
# Lesson 02's DDPG learns Pendulum with your four functions. But the algorithm as lesson 02 writes
# it leaves details open, and they decide whether it trains at all: which action is played and
# which one is stored, what ends an episode and what the TD target does there, what keeps the
# critic's targets and the actor's outputs in range, and a bug that raises no error while the
# critic learns nothing. This lesson takes them one at a time, each with a cell to run, and ends
# where DDPG fails however carefully it is written: sparse rewards, which lesson 03's HER fixes.
#
# Your exercise 2 `td_target` runs in this lesson's cells, and exercise 5
# (`exercises/ex05_silent_bug.py`) is here.
#
# **Time:** about a minute in full mode on a 2-core laptop (measured: 53 s with
# `python bench/run_notebooks_full.py`, on the 2-core machine, idle (22 December 2026); this
# lesson's 45-second DDPG run on bit flipping is most of its time); under a minute in smoke mode
# (measured: 8 s and 9 s in two runs of `pytest tests/test_notebooks.py`, the other core busy with a
# training, 22 December 2026).

# %% tags=["parameters"]
import os

# Smoke mode shrinks every budget so the notebook runs in seconds (CI sets DH2_SMOKE=1).
SMOKE = os.environ.get("DH2_SMOKE", "0") == "1"

# %%
# %matplotlib inline
import matplotlib.pyplot as plt
import numpy as np
import torch

import dh2_lite  # first: picks MuJoCo's OpenGL backend before anything imports mujoco  # noqa: F401
from dh2_lite.course.implementation import implementation

print(
    "smoke mode" if SMOKE else "full mode", "| DH2_IMPL =", os.environ.get("DH2_IMPL", "exercises (default)")
)
impl = implementation()  # your exercise code (DH2_IMPL); the reference where unfinished
ex02 = impl.ex02  # exercise 2: its td_target makes this lesson's TD targets

# %% [markdown]
# ## Exploration: the action taken is not the policy's action
#
# The actor is deterministic: in state $s$ it always picks $\mu(s)$ and would never try
# anything else. So DDPG *acts* with a noisy behaviour policy,
# $a_t = \text{clip}(\mu(s_t) + \eta_t, -1, 1)$, here with Gaussian noise
# $\eta_t \sim \mathcal N(0, \sigma^2)$ (the paper's §3.2.2 writes it
# $\mu'(s) = \mu(s) + \mathcal N$; that prime is not the target actor's), and learns about
# the policy without noise. Gaussian noise is the HER paper's practice, and TD3's (Fujimoto
# et al. 2018); DDPG itself (Lillicrap et al. 2015) used Ornstein–Uhlenbeck noise, which
# is correlated in time. Three places keep the behaviour and the policy apart:
#
# * the buffer stores the action **taken**, $a_t$: the critic learns $Q(s_t, a_t)$ for
#   what really happened;
# * the TD target uses the target actor's $\mu'(s_{t+1})$ **without noise**: it is the value
#   of the policy being learnt, not of the noisy one (this is what "off-policy" means);
# * test episodes and videos use $\mu(s)$ alone (`evaluate`, `agent.act`).
#
# On Fetch, `dh2_lite.rl.exploration.explore` also replaces the whole action by a uniformly
# random one with probability $\varepsilon$, as the HER paper's experiments do. Their values
# (appendix A): a random action with probability 20 %, otherwise Gaussian noise with a standard
# deviation of 5 % of each coordinate's range, $\sigma = 0.1$ on $[-1, 1]$. The library's
# defaults (`preset("fast")`) and the draws below are OpenAI baselines' HER defaults instead,
# $\varepsilon = 0.3$ and $\sigma = 0.2$ (baselines' `random_eps` and `noise_eps`; the library's
# `random_eps_start`, `random_eps_end` and `noise_std`): more exploration than the paper states.
# The DH² paper (§5.3) starts $\varepsilon$ at 1, which "is decreased by a factor of 100000":
# `preset("paper")` reads that as a linear decay over $10^5$ steps. Five draws for one state
# whose policy action is $\mu(s) = (0.5, -0.2, 0, 0.9)$:

# %%
from dh2_lite.rl.exploration import explore

policy_action = np.tile([0.5, -0.2, 0.0, 0.9], (5, 1))
# baselines' values, the library's defaults; the HER paper's are noise_std=0.1, random_eps=0.2
print(explore(policy_action, noise_std=0.2, random_eps=0.3, rng=np.random.default_rng(0)).round(2))

# %% [markdown]
# ## `terminated` against `truncated`: what ends an episode, and what the target does
#
# Gymnasium's `step` returns two flags. **`terminated`**: $s_{t+1}$ is a terminal state
# of the task (the robot fell, the maze's goal absorbs). No reward follows it, so
# $y = r$: that is the $(1-\text{done})$ in exercise 2.1. **`truncated`**: a time limit
# stopped the episode. $s_{t+1}$ still has a future that the episode did not get to see,
# so $y = r + \gamma\, Q'(s_{t+1}, \mu'(s_{t+1}))$ as usual. Only `terminated` may set
# `done`. If a time-out counts as terminal, the critic learns that the last step of every
# episode is worth $r$ alone, and that value depends on a clock the observation does not show.
#
# Pendulum (200 steps) and the Fetch tasks (50 steps) are **truncated, never terminated**.
# Even reaching the goal does not end a Fetch episode. So `classic_ddpg.py` stores
# `terminated` only, and the Fetch agent calls `td_target` without `done` at all. Here is
# a Fetch episode's flags, and what the wrong `done` does to one target:

# %%
from dh2_lite.tasks.envs import make_env

fetch = make_env("FetchReach-v4")
fetch.reset(seed=0)
flags = [fetch.step(fetch.action_space.sample())[2:4] for _ in range(50)]
fetch.close()
print(
    f"50 steps of FetchReach: terminated {sum(t for t, _ in flags)} times, truncated "
    f"{sum(u for _, u in flags)} time (at step {1 + [u for _, u in flags].index(True)})"
)
r, next_q = torch.tensor([-1.0]), torch.tensor([-20.0])
for done in (0.0, 1.0):
    y = ex02.td_target(r, next_q, 0.98, torch.tensor([done]))
    print(f"last step with done = {done:.0f}: y = {y.item():.1f}")

# %% [markdown]
# ### What would you see if… the critic only ever saw −1?
#
# A Fetch policy that always fails is paid −1 at every step, and `done` is never set. Guess
# before you run the next cell: what value does the critic's $Q$ converge to, if every reward
# it ever sees is −1, with the agent's $\gamma$ (`AlgorithmConfig().gamma`)? Write it in
# `my_guess`. The cell feeds your `td_target` its own output, again and again, with no `done`:
# each backup is what one more round of TD targets does to a critic that fits them exactly.

# %%
from dh2_lite.rl.config import AlgorithmConfig

my_guess = None  # your prediction: the value Q converges to

gamma = AlgorithmConfig().gamma
q, after = torch.zeros(1), {}
for backup in range(1, 1_001):
    q = ex02.td_target(torch.tensor([-1.0]), q, gamma)  # y = −1 + γ Q′: never done, so Q′ always counts
    after[backup] = q.item()
failed_episode = sum(-(gamma**t) for t in range(50))  # the discounted return of 50 rewards of −1
print(f"your guess: {my_guess}")
print(f"γ = {gamma}: Q after 50 backups {after[50]:.2f}, 200: {after[200]:.2f}, 1,000: {after[1000]:.2f}")
print(f"−1/(1 − γ) = {-1 / (1 - gamma):.2f}; one failed 50-step episode returns {failed_episode:.2f}")
print("never done, the critic bootstraps past the 50-step limit: its Q counts an endless run of −1s")

# %% [markdown]
# ## Two guards the agent adds: return clipping and the action penalty
#
# Neither is in the DH² paper. Both come from the HER paper's experiments (Andrychowicz
# et al. 2017, appendix A) and its code, which the course's agent follows (`agent.py`):
#
# * **Return clipping** (`AlgorithmConfig.clip_return`). With rewards in $\{-1, 0\}$, no
#   discounted return lies outside $[-1/(1-\gamma), 0]$ ($-50$ for $\gamma = 0.98$), so the
#   agent clamps $y$ to that range. One line of reason: a young critic's errors cannot then
#   bootstrap into values that no episode can have.
# * **The action penalty** in the actor's loss (`AlgorithmConfig.action_l2`), for a batch of
#   $B$ rows and $A$ action dimensions ($A = 4$ on Fetch):
#   $\lambda_a \cdot \frac{1}{BA}\sum_{i=1}^{B}\sum_{j=1}^{A} \mu_j(s_i)^2$, the mean over the batch
#   *and* the action dimensions, as `agent.py` computes it (`(policy_action**2).mean()`).
#   One line of reason: the actor ends in tanh, whose gradient vanishes once it
#   saturates, and the penalty keeps its outputs where the critic's gradient can still
#   move them. It penalises the actions after the tanh, so it keeps them from saturating
#   but cannot undo saturation: its own gradient passes through the same vanishing
#   $\tanh'$. (The HER paper, appendix A, says it penalises the pre-activations instead;
#   the code it released, and this course, penalise the actions.)

# %%
gamma = 0.98
print(
    "targets", [-80.0, -30.0, 3.0], "clipped:", torch.tensor([-80.0, -30.0, 3.0]).clamp(-1 / (1 - gamma), 0)
)
x = torch.tensor([0.0, 1.0, 3.0, 6.0])
print(
    "tanh'(x):",
    ", ".join(f"x = {v:.0f}: {d:.5f}" for v, d in zip(x.tolist(), (1 - torch.tanh(x) ** 2).tolist())),
)

# %% [markdown]
# ## Exercise 5: the silent bug
#
# `exercises/ex05_silent_bug.py` holds a critic update that runs without any error
# and whose loss goes down, yet it learns nothing. The exercise is Spinning Up's (Achiam
# 2018, OpenAI, exercise 2.2, "Silent Bug in DDPG"), rewritten for this course's critic and a
# toy problem. Here it fits a critic to
# rewards $r = 3s - a$ with $\gamma = 0$: a working update puts the points on the
# diagonal. Find the bugs (the stub has more than one), fix them, rerun this cell. The cell shows
# only the one that flattens the points; `python -m dh2_lite grade ex05` checks the rest too
# (where the gradient goes).

# %%
import copy

from torch import nn

ex05 = impl.ex05


class TinyCritic(nn.Module):
    """Q(s, a) as a small MLP returning (B, 1), as most tutorial critics do."""

    def __init__(self):
        super().__init__()
        self.net = nn.Sequential(nn.Linear(2, 32), nn.ReLU(), nn.Linear(32, 1))

    def forward(self, observation, action):
        return self.net(torch.cat([observation, action], dim=-1))


torch.manual_seed(0)
s, a = torch.randn(128, 1), torch.randn(128, 1)
r = 3 * s.squeeze(-1) - a.squeeze(-1)
critic = TinyCritic()
target_critic = copy.deepcopy(critic)
optimizer = torch.optim.Adam(critic.parameters(), lr=0.01)
losses = [
    ex05.critic_update(critic, target_critic, optimizer, s, a, r, s, a, 0.0)
    for _ in range(100 if SMOKE else 400)
]
with torch.no_grad():
    prediction = critic(s, a).reshape(-1)
fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9, 3))
ax1.plot(losses)
ax1.set_xlabel("update")
ax1.set_ylabel("loss it reports")
ax1.set_yscale("log")
ax2.scatter(r, prediction, s=5)
ax2.plot([-8, 8], [-8, 8], "k--", lw=1)
ax2.set_xlabel("true Q = r")
ax2.set_ylabel("critic's Q")
error = (prediction - r).abs().mean().item()
print(
    f"mean |Q − r| = {error:.2f}:",
    "fixed!" if error < 0.3 else "the critic predicts (nearly) one value for everything: still buggy",
)

# %% [markdown]
# ## Where DDPG fails: sparse rewards
#
# The Fetch tasks pay $-1$ at every step where the goal is not met and $0$ where it is
# (lesson 00): until the goal is first reached, almost no signal. Here is the same kind of failure
# on a toy with that reward, **bit
# flipping** (`dh2_lite.tasks.toy_envs.BitFlippingEnv`): turn 8 random bits into 8 target
# bits, reward 0 only when all of them match. This is the course's continuous variant of the
# HER paper's toy, so that DDPG can play it: the action is 8 numbers in $[-1, 1]$, and every
# bit whose number is positive flips. (The HER paper's task, which lesson 03's DQN plays, flips
# one chosen bit per step.) DDPG's random exploration rarely hits the exact target, so
# successes (rewards of 0) are too rare for its critic to learn from, and it learns
# nothing useful. Lesson 03 fixes this.

# %%
from dh2_lite.plotting import plot_learning_curves
from dh2_lite.run.request import TrainRequest
from dh2_lite.run.training import train

bits_settings = {"hidden_sizes": (64, 64), "batch_size": 128, "torch_threads": 1}  # small nets for 8 bits
ddpg_bits = train(
    TrainRequest(
        "BitFlipping-8",
        "ddpg",
        seconds=None if SMOKE else 45,
        steps=64 if SMOKE else None,
        seed=0,
        preset="smoke" if SMOKE else "fast",
        overrides=bits_settings,
    ),
    progress=True,
)
plot_learning_curves({"DDPG, BitFlipping-8": ddpg_bits.history}, x="env_steps")
plt.show()
last = ddpg_bits.history[-1]["success_rate"]
best = max(r["success_rate"] for r in ddpg_bits.history)
print(f"last test {last:.2f} (best test over the run {best:.2f})")  # lesson 03 prints the same two

# %% [markdown]
# ## What happens if…
#
# Each question changes one parameter. Guess first, then try it. The answers are in
# `solutions/lesson_answers.md`.
#
# 1. …the five draws of the exploration cell get `random_eps=1.0`?
# 2. …the bit-flipping cell trains DDPG on `"BitFlipping-4"` instead of `"BitFlipping-8"`?


# %% [markdown]
# ## Check yourself
#
# Write your answers in `answers` below (a letter, or a number where asked) and run the cell:
# each is marked, with why and where to reread. The answers are in
# `dh2_lite/lessons/quiz_questions.json`; look only after trying.
#
# **1.** Which action does the replay buffer store for a step that DDPG took?
# - (a) the policy's action μ(s), without noise
# - (b) the action taken: clip(μ(s) + η, −1, 1), or the random action that replaced it
# - (c) the target actor's action μ′(s)
#
# **2.** A transition whose s′ is terminal (done = 1) has r = −1, Q′(s′, μ′(s′)) = −20 and γ = 0.98.
# What is its TD target y? *(a number)*
#
# **3.** A Fetch episode stops at its 50-step time limit. Which flag is that, and what does the TD
# target do at its last step?
# - (a) `terminated`: done = 1 and y = r
# - (b) `truncated`: done = 1 and y = r
# - (c) `truncated`: done stays 0 and y = r + γ Q′(s′, μ′(s′))
#
# **4.** With rewards in {−1, 0} and γ = 0.98, what is the lowest discounted return, where the agent
# clips its TD targets? *(a number)*

# %%
from dh2_lite.lessons.quiz import check

answers = {1: None, 2: None, 3: None, 4: None}  # your answers: a letter ("b") or a number
_ = check("02b", answers)
