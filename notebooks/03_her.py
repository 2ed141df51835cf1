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
# # 03 · Hindsight Experience Replay
#
# A failed episode still shows how to reach *somewhere*: the states it did reach.
# Hindsight Experience Replay (HER; Andrychowicz et al. 2017) rests on universal value
# function approximators (Schaul et al. 2015): the actor and the critic take the goal $g$ as an
# input, $\mu(s, g)$ and $Q(s, g, a)$, so the same networks can learn about any goal, including
# one the agent happened to reach.
#
# The course's replay buffer (`EpisodeReplayBuffer`) stores each episode as it happened; its HER
# sampler (`HerSampler`), when a minibatch is drawn, replaces the goal of a share $k/(k+1)$ of the
# transitions by a goal that was
# achieved in the same episode, and recomputes the reward with the environment's
# `compute_reward`. Relabelling at sampling time is how the OpenAI baselines implementation
# does it; the HER paper's Algorithm 1 stores relabelled copies beside the original instead.
#
# The DH² paper's §3.3 describes the simplest version: an episode that ended in $S'$ is
# stored a second time, as if $S'$ had been the goal all along (the **final** strategy):
#
# $$\{(S_0, G, a_0, r_0, S_1), \dots\} \;\longrightarrow\; \{(S_0, S', a_0, r_0', S_1), \dots\},$$
#
# with each reward recomputed for the new goal, $r_t'$ (the paper prints the old $r_t$ again;
# "Why HER is allowed" below says why that cannot be, and lesson 06 lists it among the
# paper's slips).
#
# The course uses the **future** strategy instead: the new goal is one achieved at a
# *later* step of the same episode. Future, the ratio $k$, and the other strategies
# (**episode**, **random**) come from Andrychowicz et al. (their §4.5 compares them;
# future did best), not from the DH² paper. This lesson compares them too, on one plot.
#
# Two off-by-ones matter (see `dh2_lite/rl/her.py`): the future index is drawn from
# $t+1 \dots T$ **inclusive**, and the reward of transition $t$ judges the **next**
# achieved goal, `achieved_goal[t + 1]`. You write them in exercise 3.
#
# **Time:** under 3 minutes in full mode on a 2-core laptop (measured: 160 s with
# `python bench/run_notebooks_full.py`, on the 2-core machine, idle (22 December 2026));
# under a minute in smoke mode.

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
# ## Why HER is allowed
#
# Relabelling keeps a stored transition $(s_t, a_t, s_{t+1})$ and changes only its goal,
# $g \to g'$, and with it the reward. The result is a transition the agent could just as well
# have met while pursuing $g'$. Three facts make it so, and each is needed:
#
# 1. **The dynamics do not depend on the goal.** $p(s_{t+1} \mid s_t, a_t)$ is the same
#    whatever $g$ is: the goal is a marked point (Fetch) or a pattern (bit flipping), no part
#    of the physics. So $(s_t, a_t, s_{t+1})$ is as likely under $g'$ as
#    under $g$.
# 2. **The reward depends only on the achieved goal and the goal.**
#    $r_t = $ `compute_reward(achieved_goal[t + 1], g)`, and nothing else, so the reward for $g'$
#    can be computed afterwards, exactly: `recompute_rewards` does it. Keeping the old reward, as
#    the DH² paper's §3.3 writes it ($r_0$ in both trajectories), would tell the critic that
#    reaching $g'$ still costs −1, and HER would add no success to learn from (lesson 06).
# 3. **The learner is off-policy.** The action $a_t$ was chosen for $g$, by the noisy behaviour
#    policy, not by $\mu(\cdot, g')$. DDPG's critic learns from transitions whatever chose
#    their actions: its target $y = r'_t + \gamma\, Q'(s_{t+1}, g', \mu'(s_{t+1}, g'))$ asks
#    the target actor what it would do next *for $g'$*, not what the episode did. An on-policy
#    method (REINFORCE, PPO), whose update assumes the actions came from the current policy for
#    that goal, could not use the relabelled transition as it is.
#
# Andrychowicz et al. put it in one sentence (their §3.3): the goal being pursued influences the
# agent's actions but not the environment dynamics, so with an off-policy algorithm each
# trajectory can be replayed with an arbitrary goal. One more condition hides in the
# environments: nothing else may depend on the goal, the end of an episode included. Fetch and
# bit-flipping episodes end only at their time limit (`truncated`, lesson 02b), never on
# success. If reaching the goal ended an episode, a relabelled transition that reaches $g'$
# would need `done = 1`, which the stored episode does not record.

# %%
import dataclasses

from dh2_lite.tasks.toy_envs import BitFlippingEnv

ex03 = impl.ex03
env = BitFlippingEnv(8)
rng = np.random.default_rng(0)


def random_episodes(count, flip_probability=0.2):
    """Episodes of random bit flips, in the buffer's layout: (E, T + 1, n)."""
    achieved, desired = [], []
    for seed in range(count):
        obs, _ = env.reset(seed=seed)
        ag, dg = [obs["achieved_goal"]], [obs["desired_goal"]]
        for _ in range(env.max_episode_steps):
            obs, *_ = env.step(np.where(rng.random(env.n_bits) < flip_probability, 1.0, -1.0))
            ag.append(obs["achieved_goal"])
            dg.append(obs["desired_goal"])
        achieved.append(ag)
        desired.append(dg)
    return {"achieved_goal": np.array(achieved), "desired_goal": np.array(desired)}


episodes = random_episodes(50)
T = env.max_episode_steps
final_reward = env.compute_reward(episodes["achieved_goal"][:, -1], episodes["desired_goal"][:, -1])
print(f"{len(final_reward)} random episodes; reached their real goal: {np.mean(final_reward == 0):.0%}")


# %% [markdown]
# ## One relabelled batch
#
# Each row: transition index `t`, the future index it drew, whether it was relabelled,
# and the reward for its (new) goal.


# %%
def her_batch(k, batch_size=256):
    episode, t = rng.integers(0, len(episodes["achieved_goal"]), batch_size), rng.integers(0, T, batch_size)
    relabel = ex03.relabel_mask(batch_size, k, rng)
    future = ex03.sample_future_indices(t, T, rng)
    goal = ex03.relabel_goals(episodes, episode, t, future, relabel)
    reward = ex03.recompute_rewards(episodes, episode, t, goal, env.compute_reward)
    return t, future, relabel, reward


t, future, relabel, reward = her_batch(4)
print(" t  future  relabelled  reward")
for i in range(8):
    print(f"{t[i]:2d}  {future[i]:6d}  {str(bool(relabel[i])):>10}  {float(reward[i]) or 0.0:6.1f}")

# %% [markdown]
# ### What would you see if… HER relabelled one failed Fetch episode?
#
# One FetchPush episode of random actions, seed 0: the gripper never touches the block, so all
# 50 rewards are −1. Guess before you run the next cell: `HerSampler` with $k = 4$, built on your
# four functions, draws 4,096 rows from this one episode. What share of them has reward 0? Write
# it in `my_guess`. The cell then draws the same from seed 1's episode, where the gripper knocks
# the block: compare the two.

# %%
from dh2_lite.rl.her import HerSampler
from dh2_lite.tasks.envs import make_env
from dh2_lite.tasks.rollouts import run_episode

my_guess = None  # your prediction for seed 0: a share between 0 and 1

push = make_env("FetchPush-v4")
push_sampler = HerSampler(push.unwrapped.compute_reward, "future", 4.0, impl.her_functions)
for push_seed in (0, 1):
    played = run_episode(push, None, seed=push_seed)  # None: uniformly random actions
    one_episode = {
        key: getattr(played, key)[None] for key in ("observation", "achieved_goal", "desired_goal", "action")
    }
    drawn = push_sampler.sample(one_episode, 1, 4096, np.random.default_rng(0))
    moved = np.linalg.norm(played.achieved_goal[-1] - played.achieved_goal[0])  # the block, start to end
    relabelled, successes = drawn["relabelled"].mean(), np.mean(drawn["reward"] == 0)
    own = int(np.sum(played.reward == 0))  # the episode's own rewards of 0
    print(
        f"seed {push_seed}: the block moved {moved:.3f} m, own rewards of 0: {own}; "
        f"rows relabelled {relabelled:.3f}, rows with reward 0 {successes:.3f}"
    )
push.close()
print(f"your guess: {my_guess} (for seed 0)")

# %% [markdown]
# ## The whole algorithm: DDPG + HER on one page
#
# Lesson 02's DDPG, with HER's lines added, as the library runs them (names under `dh2_lite`;
# the exercise in brackets). Lines marked **+** are new in this lesson; lesson 04 grows the same
# box by the demonstration lines.
#
# | line | DDPG + HER | done by |
# |---|---|---|
# | 1 | actor μ and critic Q; target copies μ′ ← μ, Q′ ← Q | `rl.agent.DDPGAgent` |
# | 2 | repeat, one cycle at a time: | `run.training_run.TrainingRun.run_cycle` |
# | 3 | play E episodes: a = μ(s, g) + noise, or random with chance ε | `run.collection`, `rl.exploration` |
# | 4 | store them in the replay buffer D; update the normalisers | `rl.replay_buffer`, `update_normalizers` |
# | 5 | U times: draw B transitions (e, t) uniformly from D | `rl.batch_sources`, `rl.her.HerSampler.sample` |
# | 6 **+** | pick a share k/(k+1) of the rows to relabel | `rl.her.relabel_mask` (3.1) |
# | 7 **+** | for each, a step t′ uniform in t+1 … T | `rl.her.sample_future_indices` (3.2) |
# | 8 **+** | g ← achieved_goal[e, t′] on those rows | `rl.her.relabel_goals` (3.3) |
# | 9 **+** | r ← compute_reward(achieved_goal[e, t+1], g) | `rl.her.recompute_rewards` (3.4) |
# | 10 | y ← r + γ Q′(s′, g, μ′(s′, g)), clipped to [−1/(1 − γ), 0] | `rl.losses.td_target` (2.1) |
# | 11 | critic step on the mean of (y − Q(s, g, a))² | `rl.losses.critic_loss` (2.2) |
# | 12 | actor step, the critic frozen, on −mean Q(s, g, μ(s, g)) + penalty | `rl.losses.actor_loss` (2.3) |
# | 13 | every `target_update_interval` updates: θ′ ← τθ + (1 − τ)θ′ | `rl.losses.soft_update_` (2.4) |
# | 14 | every `cycles_per_epoch` cycles: test μ, without noise | `tasks.evaluation.evaluate` |
#
# Which call runs lines 6–9 and which 10–13, and what line 4's normalisers do: the appendix.
#
# ### How many successes does a batch hold? Move `k`.
#
# With `k = 0` (no HER) almost every reward is −1; relabelling turns a large share of
# the batch into successes the critic can learn from.

# %%
import ipywidgets as widgets


def batch_summary(k=4):
    _, _, relabel, reward = her_batch(k, 4096)
    print(
        f"k = {k}: relabelled {relabel.mean():.0%} (k/(k+1) = {k / (k + 1):.0%}); "
        f"reward-0 transitions: {np.mean(reward == 0):.1%}"
    )


widgets.interact(batch_summary, k=widgets.IntSlider(value=4, min=0, max=8))
ks = np.arange(0, 9)
fig, ax = plt.subplots(figsize=(5, 3))
ax.plot(ks, [np.mean(her_batch(k, 4096)[3] == 0) for k in ks], marker="o")
ax.set_xlabel("k (hindsight goals per real goal)")
ax.set_ylabel("share of reward-0 transitions")
plt.show()

# %% [markdown]
# ## The HER paper's own experiment: bit flipping with 15 bits
#
# Bit flipping is the HER paper's motivating example (Andrychowicz et al. 2017, §3.1):
# flip one of $n$ bits per step to reach a target pattern, with reward 0 only when *every*
# bit matches. A random agent sees a success about once in $2^n$ tries, so with
# $n = 15$ successes are far too rare for plain DQN's critic to learn from. The actions
# are discrete, so the learner is DQN (Mnih et al. 2015; `dh2_lite.lessons.dqn`): a
# Q-network with one output per bit. The replay buffer and the HER sampler are the ones DDPG
# uses on Fetch, and *your* four HER functions build every minibatch. Three seeds each, the
# same number of episodes; the band runs from the lowest to the highest seed.

# %%
from dh2_lite.lessons.dqn import DQNConfig, train_bit_flipping
from dh2_lite.plotting import plot_mean_with_band

SEEDS = (0, 1, 2)
N_BITS = 6 if SMOKE else 15
EPISODES = 32 if SMOKE else 1_600
dqn_config = DQNConfig(updates_per_cycle=4) if SMOKE else DQNConfig()
bit_flipping_runs = {
    label: [
        train_bit_flipping(
            N_BITS,
            use_her,
            seconds=600,
            episodes=EPISODES,
            seed=seed,
            config=dqn_config,
            her_functions=impl.her_functions,
            progress=True,
            label=f"{label}, seed {seed}",
        )
        for seed in SEEDS
    ]
    for label, use_her in (("DQN", False), ("DQN + HER", True))
}
plot_mean_with_band(bit_flipping_runs, x="episodes", title=f"bit flipping, n = {N_BITS}")
plt.show()
for label, seeds in bit_flipping_runs.items():  # the same two numbers for both methods
    best = [max(r["success_rate"] for r in rows) for rows in seeds]
    last = [np.mean([r["success_rate"] for r in rows[-5:]]) for rows in seeds]
    print(
        f"{label:>9}, per seed: best test over the run {best}; "
        f"mean of the last 5 tests {np.round(last, 2).tolist()}"
    )

# %% [markdown]
# ## Which goals, and how many: the strategies and k on one plot
#
# Left: the four strategies with $k = 4$. **future** (a goal achieved later in the same
# episode), **final** (the episode's last achieved goal, the DH² paper's §3.3), **episode**
# (any achieved goal of the same episode, even an earlier one), **random** (an achieved
# goal of any stored episode). Right: future with $k = 0$ (no HER), 1, 4 and 8. Bit
# flipping with $n = 10$, three seeds each, the same episode seeds for every run; a run stops at
# its first test at 1.0 (`train_bit_flipping`'s `target_success`) or after 1,000 episodes.

# %%
STRATEGY_BITS = 6 if SMOKE else 10
STRATEGY_EPISODES = 32 if SMOKE else 1_000


def strategy_runs(strategy, k):
    return [
        train_bit_flipping(
            STRATEGY_BITS,
            use_her=k > 0,
            seconds=600,
            episodes=STRATEGY_EPISODES,
            seed=seed,
            config=dataclasses.replace(dqn_config, her_strategy=strategy, her_k=float(k) if k > 0 else 4.0),
            her_functions=impl.her_functions,
            progress=True,
            label=f"{strategy}, k = {k}, seed {seed}",
        )
        for seed in SEEDS
    ]


by_strategy = {strategy: strategy_runs(strategy, 4) for strategy in ("future", "final", "episode", "random")}
by_k = {f"k = {k}": strategy_runs("future", k) for k in (0, 1, 8)}
by_k["k = 4"] = by_strategy["future"]  # the same runs: future with k = 4
by_k = {label: by_k[label] for label in ("k = 0", "k = 1", "k = 4", "k = 8")}
fig, (left, right) = plt.subplots(1, 2, figsize=(12, 3.8), sharey=True)
plot_mean_with_band({f"{s}, k = 4": runs for s, runs in by_strategy.items()}, x="episodes", ax=left)
plot_mean_with_band({f"future, {k}": runs for k, runs in by_k.items()}, x="episodes", ax=right)
left.set_title(f"goal strategies (bit flipping, n = {STRATEGY_BITS})")
right.set_title("hindsight goals per real goal")
plt.show()
for label, seeds in {**by_strategy, **by_k}.items():  # the same two numbers for every run
    best = [max(r["success_rate"] for r in rows) for rows in seeds]
    last = [np.mean([r["success_rate"] for r in rows[-5:]]) for rows in seeds]
    print(
        f"{label:>8}, per seed: best test over the run {best}; "
        f"mean of the last 5 tests {np.round(last, 2).tolist()}"
    )

# %% [markdown]
# What to see: no HER ($k = 0$) learns nothing; **random** goals, achieved in other episodes,
# learn no better. Not because they are out of reach: in bit flipping every pattern is at most
# $n$ flips from every state. But a relabelled transition earns reward 0 only when its new goal
# equals the achieved goal that follows it, `achieved_goal[t + 1]`, and a pattern from another
# episode almost never does (two random patterns match once in $2^n$), so random relabelling
# adds next to no reward-0 transitions and the batches look like $k = 0$'s;
# **future** and **episode** learn fastest; **final** is slower, since every relabelled
# transition of an episode gets the same goal. Once some goals are relabelled, $k$
# matters much less than whether there is HER at all.
#
# Every number here is a test of the greedy policy on 20 fresh episodes, taken after each
# cycle of training; "best" is the best such test over a run (an optimistic number: it picks
# the luckiest test), "last 5" the mean of the run's last five tests (what the run ended at).
# Over three seeds (`python bench/bench_bit_flipping.py`; the table is in `docs/results.md`):
# future, episode and $k = 1, 8$ first test at 0.5 after 224–304 episodes, final after 448–496.
# Their last five tests (each run stopped at its first test at 1.0) average 0.81–0.95, while
# random and $k = 0$ end their 1,000 episodes at 0.00–0.01 (best 0.05–0.10). At $n = 15$, DQN +
# HER's last five tests of 1,600 episodes average 0.79–0.86 (best 0.90–0.95), and plain DQN's
# are 0.00 (best 0.05, in one seed: one test episode in 20). An episode is solved if it reached
# the goal at any step, as in the HER paper (which solves up to $n = 50$ bits).
#
# ## DDPG + HER on the 8 bits that defeated DDPG in lesson 02b
#
# Back to the actor-critic: the same `train` loop as lesson 02b's failed run, on the same
# continuous variant of bit flipping (every bit with a positive action flips), now with
# `algo="ddpg_her"`, your HER, and your exercise 2, 4 and 7 functions (see the FetchReach
# run below). It stops once every test episode succeeds.

# %%
from dh2_lite.plotting import plot_learning_curves
from dh2_lite.run.request import TrainRequest
from dh2_lite.run.training import train

bits_settings = {"hidden_sizes": (64, 64), "batch_size": 128, "torch_threads": 1}  # small nets for 8 bits
ddpg_her_bits = train(
    TrainRequest(
        "BitFlipping-8",
        "ddpg_her",
        seed=0,
        preset="smoke" if SMOKE else "fast",
        overrides=bits_settings,
        **(dict(steps=64) if SMOKE else dict(seconds=90, target_success=1.0)),
    ),
    progress=True,
    functions=impl.training_functions,
)
plot_learning_curves({"DDPG + HER, BitFlipping-8": ddpg_her_bits.history}, x="env_steps")
plt.show()
last = ddpg_her_bits.history[-1]["success_rate"]
best = max(r["success_rate"] for r in ddpg_her_bits.history)
print(  # the same two numbers as lesson 02b's DDPG run
    f"stopped because of the {ddpg_her_bits.stopped_because}; "
    f"last test {last:.2f} (best test over the run {best:.2f})"
)

# %% [markdown]
# ## HER on a Fetch task, with your HER
#
# FetchReach (move the gripper to a point) is easy with HER: well under a minute on a
# laptop. Every minibatch of this run is built by *your* four functions from exercise 3:
# `relabel_mask`, `sample_future_indices`, `relabel_goals` and `recompute_rewards`. The
# cell counts their calls to show it. The run (`impl.training_functions`) trains with more
# of your code than that: `td_target`, `critic_loss` and `soft_update_` from exercise 2,
# the order of each update, `update_step`, from exercise 7, and `dh2_actor_loss` from exercise 4,
# which on a batch without demonstrations is the
# DDPG actor loss (while you have not written it, the course builds it from your
# exercise 2 `actor_loss`). This lesson's DDPG + HER run on 8 bits trains with the same
# functions; its DQN runs use your exercise 3 alone (DQN's losses are the library's).
#
# Which lessons a broken exercise breaks, by what each lesson's code calls: the appendix at the
# end of the lesson.
#
# The object tasks are slow: in **FetchPickAndPlace** the block must be grasped and lifted
# before any goal in the air is ever achieved. Random exploration rarely does that, so for a
# long time even the hindsight goals stay on the table. DDPG + HER does learn it in the end,
# after far more steps than a class budget allows: the course's to-target runs first crossed
# the paper's 0.64 on their 20-episode tests (0.42 ± 0.04 on held-out episodes there), and the
# shipped policy, trained on to 1.4 M steps, reaches the paper's number on held-out episodes.
# Lesson 04 draws those runs, and what
# demonstrations change: how soon.

# %%
from collections import Counter

from dh2_lite.tasks.envs import make_env
from dh2_lite.tasks.rendering import show_video
from dh2_lite.tasks.rollouts import render_episode

calls = Counter()


def counted(name, function):
    def call(*args, **kwargs):
        calls[name] += 1
        return function(*args, **kwargs)

    return call


your_her = impl.her_functions
counted_her = dataclasses.replace(
    your_her, **{f.name: counted(f.name, getattr(your_her, f.name)) for f in dataclasses.fields(your_her)}
)
reach = train(
    TrainRequest(
        "FetchReach-v4",
        "ddpg_her",
        seed=0,
        preset="smoke" if SMOKE else "fast",
        **(dict(steps=200) if SMOKE else dict(seconds=150, target_success=0.95)),
    ),
    progress=True,
    functions=dataclasses.replace(impl.training_functions, her=counted_her),
)
print(
    f"{reach.agent.updates:,} updates; your HER ({impl.folder.name}/ex03_her.py) built their minibatches: "
    + ", ".join(f"{name} called {count:,} times" for name, count in calls.items())
)
plot_learning_curves({"DDPG + HER (your HER), FetchReach": reach.history}, x="wall_seconds")
plt.show()
video_env = make_env(
    "FetchReach-v4", render_mode="rgb_array", width=160 if SMOKE else 320, height=160 if SMOKE else 320
)
show_video(render_episode(video_env, reach.agent.act, seed=1, max_steps=10 if SMOKE else 50), fps=15)
video_env.close()

# %% [markdown]
# ## What happens if…
#
# Each question changes one parameter. Guess first, then try it. The answers are in
# `solutions/lesson_answers.md`.
#
# 1. …the batch slider is at `k = 0`? What share of a batch has reward 0, and why not none?
# 2. …`N_BITS = 25` in the 15-bit cell?
# 3. …the FetchReach cell trains `"ddpg"` (no HER) instead of `"ddpg_her"`?
# 4. …FetchReach uses the DH² paper's final strategy,
#    `overrides={"her_strategy": "final"}` in the FetchReach request?


# %% [markdown]
# ## Check yourself
#
# Write your answers in `answers` below (a letter, or a number where asked) and run the cell:
# each is marked, with why and where to reread. The answers are in
# `dh2_lite/lessons/quiz_questions.json`; look only after trying.
#
# **1.** With k = 4, what share of a minibatch does HER relabel? *(a number)*
#
# **2.** Transition t gets a new goal g′. Which achieved goal does its recomputed reward judge?
# - (a) `achieved_goal[t]`
# - (b) `achieved_goal[t + 1]`
# - (c) the episode's last achieved goal, always
#
# **3.** Which facts make relabelling a stored transition allowed?
# - (a) the dynamics do not depend on the goal, the reward depends only on the achieved goal and the
#   goal, and the learner is off-policy
# - (b) episodes end as soon as the goal is reached, and the policy is stochastic
# - (c) the learner is on-policy, and the old reward is kept
#
# **4.** Which goal strategy does the DH² paper's §3.3 describe?
# - (a) future
# - (b) final
# - (c) episode
# - (d) random

# %%
from dh2_lite.lessons.quiz import check

answers = {1: None, 2: None, 3: None, 4: None}  # your answers: a letter ("b") or a number
_ = check("03", answers)


# %% [markdown]
# ## Appendix: where your functions run
#
# Reference for two sections above, kept here so that they read without it.
#
# **The one-page algorithm, in the library.** Lines 6–9 run inside `rl.her.HerSampler.sample`, in
# that order, for the `future` strategy (the others take line 7's index from
# `rl.her.sample_goal_indices`); `ddpg` runs them with k = 0: no row is relabelled, and line 9
# gives back each episode's own reward. Lines 10–13 are one call of `rl.agent.DDPGAgent.update`,
# which hands them to exercise 7's `rl.update_step.update_step`: it takes line 10's targets from
# `critic_targets`, then the two optimiser steps (11, 12) and the soft update (13). Line 12
# calls `rl.losses.dh2_actor_loss` (4.4), which on a batch with no demonstration rows is
# `actor_loss`. Line 4 is `EpisodeReplayBuffer.add_episodes` and
# `DDPGAgent.update_normalizers`; the normalisers standardise each input of the networks with its
# running mean and standard deviation, then clip it (`rl.normalizer`).
#
# **What a broken exercise breaks.** By what each lesson's code calls, a broken exercise breaks
# these lessons:
#
# | exercise | breaks |
# |---|---|
# | 1 (`ex01_bellman`) | 01 |
# | 2 (`ex02_ddpg`) | 02 (checks, Pendulum runs), 02b (its `td_target` cells), the `train` runs of 03–05, 07 |
# | 3 (`ex03_her`) | 03, 04, 05 and 07 |
# | 4 (`ex04_demos`) | 04, 05 and 07's `dh2_bc` run; 03 and 07's first run only through `dh2_actor_loss` |
# | 5 (`ex05_silent_bug`) | 02b's silent-bug cell |
# | 6 (`ex06_prioritized`, the capstone) | none: only `demo_sampling="prioritized"` runs, the capstone's |
# | 7 (`ex07_update`) | 02's grader cell, and the `train` runs of 03, 04, 05 and 07 |
#
# This lesson's batches hold no demonstrations, so it never calls `mix_batches`, `q_filter`
# or `bc_loss`. Lesson 05 runs your code only with `TRAIN = True`, or in smoke mode; lesson
# 00 grades every exercise but trains nothing, and lesson 06 runs none.
