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
# # 01 · The Bellman equation, by table
#
# Everything in this course is an approximation of a Bellman equation. First, the words it is
# written in, in this lesson's notation:
#
# * **MDP** (Markov decision process): states $s$, actions $a$ and a model: taking $a$ in $s$
#   gives a reward $r(s,a)$, a next state $s'$ and $\text{done} = 1$ if $s'$ ends the episode,
#   all depending on $s$ and $a$ alone. The maze below is one, and deterministic.
# * **policy**: the rule that picks the action in each state; here deterministic, $a = \mu(s)$.
# * **discount** $\gamma \in [0, 1]$: the weight $\gamma^k$ of a reward $k$ steps ahead.
# * **return**: the discounted sum of the rewards from step $t$ to the episode's end,
#   $r_t + \gamma\, r_{t+1} + \gamma^2 r_{t+2} + \dots$
# * **action value** $Q^\mu(s,a)$: the return of taking $a$ in $s$ and following $\mu$ after;
#   $Q^*(s,a)$ the same with the best policy after, and $V(s) = \max_a Q(s,a)$ a state's value.
#
# **Time:** a few seconds in full mode on a 2-core laptop (measured: 5 s with
# `python bench/run_notebooks_full.py`, on the 2-core machine, idle (22 December 2026));
# the same in smoke mode.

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

# %% [markdown]
# ## Two Bellman equations
#
# This lesson solves the **optimality** equation. For the action value $Q^*(s,a)$, the return
# of taking $a$ in $s$ and acting well afterwards, in this deterministic maze,
#
# $$Q^*(s,a) = r(s,a) + \gamma\,(1-\text{done})\,\max_{a'} Q^*(s',a').$$
#
# DDPG's critic solves another one, the **expectation** equation of one deterministic
# policy $\mu$, as DDPG's paper (Lillicrap et al. 2015) writes it, with our $(1-\text{done})$:
#
# $$Q^\mu(s,a) = \mathbb{E}_{s'}\big[\,r(s,a) + \gamma\,(1-\text{done})\,Q^\mu(s', \mu(s'))\,\big],$$
#
# the expectation over the next state $s'$. No max: the policy picks the action in $s'$.
# Lesson 02's critic regresses this equation, with the actor as $\mu$.
#
# With few states and actions we can keep $Q$ (or $V(s)=\max_a Q(s,a)$) in a table
# and solve the equation directly. We do it twice: **value iteration**, which knows
# the model, and **Q-learning**, which only samples transitions by acting.
# You write the three small functions of exercise 1 (`exercises/ex01_bellman.py`).

# %%
from dh2_lite.lessons.tabular import MAZE, greedy_policy, q_learning, value_iteration
from dh2_lite.tasks.toy_envs import GridWorld

env = GridWorld(MAZE)
next_state, reward, done = env.model()
print("\n".join(MAZE))
print(f"{env.n_states} states, {env.n_actions} actions; model arrays {next_state.shape}")
ex01 = impl.ex01

# %% [markdown]
# ## Exercise 1.1–1.2: one backup, one sweep
#
# `bellman_backup(V, ...)` turns state values into action values; `value_iteration_sweep`
# takes the max over actions. Starting from $V=0$ with reward $-1$ per step, one sweep
# makes every non-goal state worth $-1$: information travels one step per sweep.

# %%
V0 = np.zeros(env.n_states)
Q1 = ex01.bellman_backup(V0, next_state, reward, done, 1.0)
V1 = ex01.value_iteration_sweep(V0, next_state, reward, done, 1.0)
print("Q after one backup, start state:", Q1[env.start], "| V after one sweep, start:", V1[env.start])


def show_values(V, ax, title, policy=None):
    grid = np.where(env.walls, np.nan, V).reshape(env.height, env.width)
    image = ax.imshow(grid, cmap="viridis")
    if policy is not None:
        arrows = "↑→↓←"
        for s in range(env.n_states):
            if not env.walls[s] and s != env.goal:
                ax.text(s % env.width, s // env.width, arrows[policy[s]], ha="center", va="center", color="w")
    ax.set_title(title, fontsize=9)
    ax.set_xticks([])
    ax.set_yticks([])
    return image


fig, axes = plt.subplots(1, 4, figsize=(14, 2.5))
V = V0
for ax, sweeps in zip(axes, (1, 4, 8, 16)):
    V = V0
    for _ in range(sweeps):
        V = ex01.value_iteration_sweep(V, next_state, reward, done, 1.0)
    show_values(V, ax, f"V after {sweeps} sweeps")

# %% [markdown]
# Value iteration repeats the sweep until nothing changes. The library's loop
# (`dh2_lite.lessons.tabular.value_iteration`) drives *your* sweep and backup functions. The
# arrows are the **greedy** policy of $Q$: in each state, the action of highest value,
# $\arg\max_a Q(s,a)$.

# %%
V_star, Q_star, sweeps = value_iteration(
    next_state, reward, done, gamma=1.0, sweep=ex01.value_iteration_sweep, backup=ex01.bellman_backup
)
print(f"converged in {sweeps} sweeps; V*(start) = {V_star[env.start]:.0f} (the shortest path is 15 steps)")
fig, ax = plt.subplots(figsize=(5, 3))
plt.colorbar(show_values(V_star, ax, "V* and the greedy policy", greedy_policy(Q_star)), ax=ax)

# %% [markdown]
# ### What does γ do?
#
# Move the slider: with $\gamma<1$ far-away costs count less, so values flatten with
# distance. (With $\gamma = 1$ values here are exactly minus the steps to the goal.)

# %%
import ipywidgets as widgets


def values_for(gamma=0.9):
    V, Q, n = value_iteration(
        next_state, reward, done, gamma=gamma, sweep=ex01.value_iteration_sweep, backup=ex01.bellman_backup
    )
    fig, ax = plt.subplots(figsize=(5, 3))
    plt.colorbar(
        show_values(V, ax, f"γ = {gamma:.2f}: {n} sweeps, V(start) = {V[env.start]:.2f}", greedy_policy(Q)),
        ax=ax,
    )
    plt.show()


_ = widgets.interact(values_for, gamma=widgets.FloatSlider(value=0.9, min=0.5, max=1.0, step=0.05))

# %% [markdown]
# ### What would you see if… γ = 0?
#
# The slider stops at 0.5. Guess before you run the next cell: with $\gamma = 0$ only the
# reward of the very next step counts. From S, how many steps does the greedy policy of
# value iteration's $Q^*$ take to reach G? (The walk below stops at 100: 100 means never.)

# %%
V_zero, Q_zero, sweeps_zero = value_iteration(
    next_state, reward, done, gamma=0.0, sweep=ex01.value_iteration_sweep, backup=ex01.bellman_backup
)
policy_zero = greedy_policy(Q_zero)
state, steps = env.reset(), 0
while state != env.goal and steps < 100:
    state, _, _ = env.step(int(policy_zero[state]))
    steps += 1
open_states = ~env.walls & (np.arange(env.n_states) != env.goal)
print(f"γ = 0: {sweeps_zero} sweeps; Q*(s, a) has {np.unique(Q_zero[open_states]).size} value(s) off G,")
print(f"the greedy policy takes {np.unique(policy_zero[open_states]).size} action(s) there,", end=" ")
print(f"and walks from S for {steps} steps: {'it reaches G' if state == env.goal else 'it never reaches G'}")

# %% [markdown]
# ## Exercise 1.3: Q-learning, without the model
#
# Real robots do not hand us `next_state` for every (s, a). Q-learning samples one
# transition at a time and moves one table entry towards the sampled target:
#
# $$Q(s,a) \leftarrow Q(s,a) + \alpha\,\big[r + \gamma\,(1-\text{done})\max_{a'} Q(s',a') - Q(s,a)\big].$$
#
# The **step size** $\alpha \in (0, 1]$ is how far the entry moves towards its target. To act,
# it is **ε-greedy**: with probability $\varepsilon$ (`epsilon`) a random action, otherwise the
# greedy one.
#
# The $(1-\text{done})$ is the Bellman equation's, as above: when $s'$ is the goal, the
# episode ends there, and no future value may be added to the reward.

# %%
episodes = 30 if SMOKE else 400
rng = np.random.default_rng(0)
Q, returns = q_learning(
    env, episodes, alpha=0.5, gamma=1.0, epsilon=0.2, rng=rng, update=ex01.q_learning_update
)
fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 3))
ax1.plot(returns)
ax1.axhline(-15, ls="--", c="gray", label="optimal: −15")
ax1.set_xlabel("episode")
ax1.set_ylabel("return (ε-greedy)")
ax1.legend()
show_values(Q.max(axis=1), ax2, "max_a Q after Q-learning", greedy_policy(Q))
state, steps = env.reset(), 0
while state != env.goal and steps < 100:
    state, _, _ = env.step(int(greedy_policy(Q)[state]))
    steps += 1
print(
    f"the greedy policy of the learned Q goes from S to G in {steps} steps "
    "(optimal: 15; 100 means it never arrives)"
)

# %% [markdown]
# ## Why we cannot stop here
#
# The table has one column per action and the update needs $\max_{a'}$ over all of
# them. A Fetch action is four real numbers (gripper dx, dy, dz, fingers). Even a
# coarse grid of 11 values per dimension gives $11^4 = 14\,641$ columns, every
# $\max$ becomes a search, and states are continuous too. The next lesson replaces
# the table by networks, and the $\max$ by an **actor** $\mu(s)$ trained to output
# $\arg\max_a Q(s,a)$: DDPG.

# %%
for levels in (3, 5, 11, 21):
    print(f"{levels:>3} levels per action dimension -> {levels**4:>9,} discrete Fetch actions")

# %% [markdown]
# ## What happens if…
#
# Each question changes one parameter. Guess first, then try it. The answers are in
# `solutions/lesson_answers.md`.
#
# 1. …Q-learning runs with `epsilon=0.0`, so it never explores on purpose?
# 2. …Q-learning runs with `alpha=1.0`?
# 3. …Q-learning gets `episodes = 30` instead of 400?
# 4. …you set γ = 0.5 with the slider? What is V(start), and does the greedy policy change?


# %% [markdown]
# ## Check yourself
#
# Write your answers in `answers` below (a letter, or a number where asked) and run the cell:
# each is marked, with why and where to reread. The answers are in
# `dh2_lite/lessons/quiz_questions.json`; look only after trying.
#
# **1.** Value iteration on the maze starts from V = 0, with reward −1 per step and γ = 1. What is
# V(start) after one sweep? *(a number)*
#
# **2.** With γ = 1, what is V*(start), once value iteration has converged? *(a number)*
#
# **3.** Which Bellman equation does DDPG's critic solve?
# - (a) the optimality equation, with max over a′ of Q(s′, a′)
# - (b) the expectation equation of the policy μ, with Q(s′, μ(s′))
# - (c) neither: it regresses the Monte-Carlo return of each episode
#
# **4.** A Fetch action has 4 dimensions. With 11 levels per dimension, how many discrete actions
# would a table need? *(a number)*

# %%
from dh2_lite.lessons.quiz import check

answers = {1: None, 2: None, 3: None, 4: None}  # your answers: a letter ("b") or a number
_ = check("01", answers)
