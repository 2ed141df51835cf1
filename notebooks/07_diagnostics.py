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
# # 07 · Diagnostics: looking inside a run
#
# A learning curve says *whether* a run learns, not *why* it does not. DDPG can go wrong in
# ways that raise no error and leave the losses looking fine. This lesson opens a run and
# checks four of them, each from pieces the agent already has, and one way to misread its curve:
#
# 1. **Overestimation.** Does the critic's value of the actor's own action,
#    $Q(s, g, \mu(s, g))$, match the discounted return the actor really collects from $s$?
# 2. **Actor saturation.** How often does the actor's tanh output sit at ±1, where its gradient
#    vanishes (lesson 02b, "Two guards the agent adds")?
# 3. **The Q-filter share** (`dh2_bc`, lesson 04). On what share of the demonstration
#    transitions does the critic still rate the demonstrator's action above the actor's?
# 4. **The normalisers.** What running mean and standard deviation does each input dimension
#    get, and which ones are odd?
# 5. **A dip in the curve.** Did the policy get worse, or did a test of a few episodes draw
#    badly?
#
# Every check is a small function of `dh2_lite.lessons.diagnostics` that reads the agent's own
# `network_input`, `actor`, `critic` and normalisers, on episodes played with
# `dh2_lite.tasks.rollouts.run_episode`. The agent also logs a few numbers at every test, one
# row per epoch: `mean_q` (the critic's mean $Q(s, g, a)$ on its training minibatches),
# `critic_loss`, `actor_loss` and `bc_loss`.
#
# **Time:** about a minute and a half in full mode on a 2-core laptop (measured: 94 s with
# `python bench/run_notebooks_full.py`, on the 2-core machine, idle (22 December 2026));
# under half a minute in smoke mode.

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
# ## A run, one epoch at a time
#
# FetchReach with DDPG + HER and the `fast` preset, as lesson 03 trains it, with your
# exercise functions. To look inside it while it learns, the run is trained in steps of one
# epoch (2,000 environment steps, then a test): each `train` call continues the same run from
# its folder (`resume=True`, what `--resume` does on the command line) up to a larger step
# budget, and hands back the agent. After each epoch, `value_check` plays 10 greedy episodes
# (no exploration noise) on test seeds of its own and records, at every step $t$ of each:
#
# * the critic's prediction $Q(s_t, g, \mu(s_t, g))$, and
# * the discounted return the episode then collected,
#   $G_t = \sum_{k=t}^{T-1} \gamma^{k-t} r_k$ with the run's $\gamma = 0.98$ (the Monte-Carlo
#   return of that state).
#
# One trap in the comparison: an episode stops at its 50-step limit, *truncated*, and the critic
# values the steps after it too (lesson 02b), which $G_t$ leaves out. Rewards are $-1$ or $0$,
# so what $G_t$ leaves out is $\le 0$, and $G_t$ is at least the return with no time limit.
# FetchReach's simulation is deterministic and so is the greedy actor: from $s_t$ on, that
# return is the true value of $\mu$, so $G_t$ is at least the true value, and where $Q > G_t$
# the critic overestimates for sure. In a task with noise, $G_t$ is one draw: only its mean over
# many episodes is at least the true value, and one $Q$ above one $G_t$ proves nothing (a mean
# $Q$ above the mean $G_t$ still does). Where $Q < G_t$, near the end of an episode, part of the
# gap may be the cut-off future.

# %%
import shutil
from pathlib import Path

from dh2_lite.lessons.diagnostics import saturation_share, value_check
from dh2_lite.run.request import TrainRequest
from dh2_lite.run.training import train
from dh2_lite.tasks.envs import make_env

ENV_ID = "FetchReach-v4"
PRESET = "smoke" if SMOKE else "fast"
EPOCH_STEPS = 200 if SMOKE else 2_000  # one epoch of the preset
EPOCHS = 2 if SMOKE else 8
EPISODES = 2 if SMOKE else 10  # greedy episodes per value check
CHECK_SEED = 4_000_000  # test seeds of the diagnostics' own, apart from the training loop's
RUN = Path("course_outputs") / "07_reach"
shutil.rmtree(RUN, ignore_errors=True)  # a fresh run every time the lesson runs

check_env = make_env(ENV_ID)
checks = []  # (env_steps, ValueCheck) after each epoch
for epoch in range(1, EPOCHS + 1):
    reach = train(
        TrainRequest(
            ENV_ID, "ddpg_her", preset=PRESET, seed=0, steps=epoch * EPOCH_STEPS, out_dir=RUN, resume=True
        ),
        progress=True,
        functions=impl.training_functions,
    )
    checks.append((reach.history[-1]["env_steps"], value_check(reach.agent, check_env, EPISODES, CHECK_SEED)))
check_env.close()

# %% [markdown]
# ### What would you see if… the critic were checked after its first epoch?
#
# The run has trained, and its critic was checked after every epoch. Guess before you run the
# next cell: after the first epoch, is the critic's mean $Q(s, g, \mu(s, g))$ on the greedy
# episodes' states above the mean return $G_t$ those episodes collected, or below it, and by
# how much? Write the bias, mean $Q$ − mean $G_t$, in `my_guess` (above 0: the critic promises
# more than the actor gets). The cell prints it, and every later check's, beside the test success.

# %%
my_guess = None  # your prediction: mean Q − mean G_t after the first epoch

success_at = {row["env_steps"]: row["success_rate"] for row in reach.history}
print(f"your guess: {my_guess}; after the first epoch: {checks[0][1].bias:+.2f}")
print(" steps  test success  mean Q(s, μ(s))  mean G_t  bias (Q − G)  saturated |a| > 0.99")
for steps, check in checks:
    q, g, saturated = check.predicted.mean(), check.returns.mean(), saturation_share(check.action).mean()
    print(
        f"{steps:6d}  {success_at[steps]:12.2f}  {q:15.2f}  {g:8.2f}  {check.bias:+12.2f}  {saturated:20.1%}"
    )

# %% [markdown]
# ## Overestimation: the critic's Q against the return
#
# Left: over training, the critic's mean prediction on the greedy episodes' states, the mean
# return they really collected, and the run's own logged `mean_q` (on its training minibatches:
# the stored actions, and goals that HER relabelled, so not the same states). Middle and right:
# every state of the check after the first epoch and after the last, prediction against return;
# on the dashed diagonal the critic is exactly right, above it the critic overestimates.

# %%
steps = [s for s, _ in checks]
fig, axes = plt.subplots(1, 3, figsize=(14, 3.8))
axes[0].plot(
    steps, [c.predicted.mean() for _, c in checks], marker="o", label="mean Q(s, μ(s)), greedy episodes"
)
axes[0].plot(steps, [c.returns.mean() for _, c in checks], marker="o", label="mean return G_t, same states")
axes[0].plot(
    [r["env_steps"] for r in reach.history],
    [r["mean_q"] for r in reach.history],
    ls=":",
    marker=".",
    label="logged mean_q (training batches)",
)
axes[0].set_xlabel("environment steps")
axes[0].set_ylabel("value")
axes[0].legend(fontsize=7)
for ax, (label, (at, check)) in zip(axes[1:], (("first", checks[0]), ("last", checks[-1]))):
    step_index = np.broadcast_to(np.arange(check.returns.shape[1]), check.returns.shape)
    points = ax.scatter(check.returns, check.predicted, c=step_index, s=6, cmap="viridis")
    low = min(check.returns.min(), check.predicted.min()) - 1
    ax.plot([low, 0], [low, 0], "k--", lw=1)
    ax.set_xlabel("return G_t the episode collected")
    ax.set_ylabel("critic's Q(s_t, μ(s_t))")
    ax.set_title(f"after {at:,} steps ({label} check): bias {check.bias:+.2f}", fontsize=9)
fig.colorbar(points, ax=axes[2], label="step t")
fig.tight_layout()
plt.show()

last = checks[-1][1]
by_step = (last.predicted - last.returns).mean(axis=0)  # (T,): the mean gap at each step
print(f"last check, mean Q − G by step: t = 0: {by_step[0]:+.2f}, t = T − 1: {by_step[-1]:+.2f}")
over = np.mean(last.predicted > last.returns + 1)
print(f"share of states with Q > G_t + 1 (a sure overestimate of more than 1): {over:.0%}")

# %% [markdown]
# In our run (seed 0, with `python bench/run_notebooks_full.py 07`) the critic was optimistic
# while the actor still failed. After the first epoch it predicted a mean of −0.72 on the greedy
# episodes' states, where those episodes collected −7.50: a bias of +6.78, at a test success of
# 0.40. Failed episodes return about −32 from their first step, and the critic gave nearly all of
# their states about −1.3 (the middle panel). The bias shrank as the actor learned to reach:
# +4.66 after 4,000 steps, +0.67 after 8,000, then within ±0.02 from 10,000 steps on but for one
# check (+1.39 after 12,000). The run's logged `mean_q` stayed between −0.89 and −0.70
# throughout: it reads the critic on its training minibatches, where HER has relabelled four
# goals in five, and could not have shown this gap; only the returns of the real goals do. One
# seed, one task: rerun with others before you generalise.
#
# Two readings fit a critic above the returns in the first epochs, and one seed cannot tell
# them apart:
#
# * **overestimation**, as Fujimoto et al. (2018) measured it in DDPG: the actor climbs the
#   critic's gradient, so it seeks out the actions where the critic's error happens to be
#   positive, and the TD target $r + \gamma Q'(s', \mu'(s'))$ carries that error into the next
#   estimate;
# * **a critic that has not yet learnt the goals the actor misses**: four goals in five of its
#   minibatches are goals the episodes did reach, and a young critic can carry their values over
#   to the real goals it has seen least. That optimism fades as those goals are learnt or
#   reached, and the bias here did shrink as the actor learned to reach.
#
# The next cell splits each check's gap between the episodes that ended on their goal and those
# that did not. A gap only on the missed goals fits the second reading better, but does not
# rule out the first, whose errors are also largest where the critic knows least. What would
# separate them: more seeds, and the same run with TD3's clipped double Q-learning (below),
# which counters the first and leaves the second.

# %%
print(" steps  ended on the goal: episodes, mean Q − G  |  missed it: episodes, mean Q − G")
for at, check in checks:
    parts = []
    for rows in (check.success.astype(bool), ~check.success.astype(bool)):
        gap = np.mean(check.predicted[rows] - check.returns[rows]) if rows.any() else float("nan")
        parts.append(f"{int(rows.sum()):2d}, {gap:+6.2f}")
    print(f"{at:6d}  {parts[0]:>30}  |  {parts[1]:>22}")

# %% [markdown]
# The course's agent bounds overestimation, but does not remove it: `clip_return` clamps every TD target to
# $[-1/(1-\gamma), 0]$, so no target can promise more than 0, the best return there is, but a
# value that is too high *inside* that range passes.
#
# ### TD3: three changes against the critic's errors
#
# TD3 (Fujimoto, van Hoof and Meger 2018, "Addressing Function Approximation Error in
# Actor-Critic Methods") showed that DDPG's critic overestimates, as Q-learning's does, and
# changes DDPG in three ways: the first against the overestimation, the other two against the
# errors and variance that feed it:
#
# 1. **Clipped double Q-learning.** Two critics, trained on one target that takes the smaller
#    of their two values: $y = r + \gamma \min_{i=1,2} Q'_i(s', \tilde a)$.
# 2. **Target policy smoothing.** The target action gets clipped noise,
#    $\tilde a = \mu'(s') + \epsilon$ with $\epsilon \sim \text{clip}(\mathcal N(0, \sigma^2), -c, c)$
#    ($\sigma = 0.2$, $c = 0.5$ in their experiments), so the target cannot exploit a narrow
#    peak of the critic.
# 3. **Delayed policy updates.** The actor and the target networks are updated once every $d$
#    critic updates ($d = 2$), so the actor climbs a critic that has had time to settle.
#
# `dh2_lite` implements none of the three. Its `target_update_interval` (40 in `fast`) spaces
# out the target networks' soft updates, but the actor still takes a step after every critic
# step.
#
# ## Actor saturation
#
# The actor ends in tanh. Once an output is near ±1, $\tanh'$ is near 0 and the critic's
# gradient barely moves it (lesson 02b). Per action dimension, the share of the greedy actions
# with $|a| > 0.99$, over training:

# %%
shares = np.array([saturation_share(check.action) for _, check in checks])  # (epochs, A)
fig, ax = plt.subplots(figsize=(6, 3.2))
for j, name in enumerate(("dx", "dy", "dz", "fingers")):
    ax.plot(steps, shares[:, j], marker="o", label=name)
ax.set_xlabel("environment steps")
ax.set_ylabel("share with |a| > 0.99")
ax.set_ylim(-0.02, 1.02)
ax.legend(fontsize=8)
plt.show()
print("last check, saturated share per dimension:", ", ".join(f"{v:.1%}" for v in shares[-1]))

# %% [markdown]
# A share that climbs towards 1 and stays there is the fault to look for: the actor has stopped
# listening to the critic. In our run there was none: averaged over the four dimensions, the
# share stayed at or below 0.6% at every check, and at the last it was 1.0%, 0.6%, 0.4% and 0.0%
# for dx, dy, dz and the fingers. The fingers are blocked in FetchReach, so their command
# changes nothing the critic could learn from; the action penalty (`action_l2`) pulls it towards
# 0, and at the last check none of those commands was saturated.
#
# ## The Q-filter share of a `dh2_bc` run
#
# `dh2_bc` clones a demonstration's action only where the critic rates it above the actor's,
# $Q(s, g, a_\text{demo}) > Q(s, g, \mu(s, g))$ (Nair et al. 2018; lesson 04). The share of
# demonstration rows that pass is a diagnostic of its own. Near 1 for long, the critic still rates
# the demonstrator above the actor almost everywhere, and cloning pulls on every row; falling to
# 0, the critic rates the actor above the demonstrator everywhere and the cloning term is off,
# for better (the actor is better) or worse (the critic overestimates the actor's own actions).
#
# Each update computes this share (the `q_filter_share` its `update` returns), and the epoch's
# log row keeps its mean over the epoch's minibatches, beside `bc_loss`, the masked cloning loss
# $\frac1N \sum_i m_i \|\mu(s_i) - a_i\|^2$. A `bc_loss` near 0 has two readings: the actor copies
# the demonstrations, or the filter lets none through; the share tells them apart. The minibatches'
# demonstration rows have HER-relabelled goals, so here the share is also measured after each
# epoch, with `q_filter_share`, on every transition of the 100 demonstrations with its own goal.

# %%
from dh2_lite.demos.recording import record_episodes
from dh2_lite.lessons.diagnostics import demo_transitions, q_filter_share

demos = record_episodes(
    ENV_ID, episodes=4 if SMOKE else 100, seed=0, noise=0.05, only_successful=True, progress=True
)
demo_rows = demo_transitions(demos.episodes())  # observation, goal, action: (N·T, ·) each
BC_RUN = Path("course_outputs") / "07_reach_dh2_bc"
shutil.rmtree(BC_RUN, ignore_errors=True)
filter_shares = []  # (env_steps, share) after each epoch
for epoch in range(1, (2 if SMOKE else 5) + 1):
    cloned = train(
        TrainRequest(
            ENV_ID,
            "dh2_bc",
            preset=PRESET,
            seed=0,
            demos=demos,
            steps=epoch * EPOCH_STEPS,
            out_dir=BC_RUN,
            resume=True,
        ),
        progress=True,
        functions=impl.training_functions,
    )
    filter_shares.append((cloned.history[-1]["env_steps"], q_filter_share(cloned.agent, *demo_rows)))

fig, (left, right) = plt.subplots(1, 2, figsize=(11, 3.4))
left.plot(*zip(*filter_shares), marker="o", label="Q-filter share on the demonstrations")
left.plot(
    [r["env_steps"] for r in cloned.history],
    [r["success_rate"] for r in cloned.history],
    marker=".",
    label="test success",
)
left.set_ylim(-0.02, 1.02)
left.set_xlabel("environment steps")
left.legend(fontsize=8, loc="center right")
right.plot([r["env_steps"] for r in cloned.history], [r["bc_loss"] for r in cloned.history], marker="o")
right.set_xlabel("environment steps")
right.set_ylabel("logged bc_loss (epoch mean)")
fig.tight_layout()
plt.show()
rows = {row["env_steps"]: row for row in cloned.history}
for at, share in filter_shares:
    row = rows[at]
    print(
        f"{at:6d} steps: Q-filter share {share:.2f}, logged bc_loss {row['bc_loss']:.4f}, "
        f"test success {row['success_rate']:.2f}"
    )

# %% [markdown]
# In our run `dh2_bc` solved FetchReach by its first test (1.00 after 2,000 steps), and the
# Q-filter share stayed low: 0.14 after the first epoch, 0.03–0.06 after the next three, 0.13
# after the fifth, with a logged `bc_loss` below 0.007. So the critic rated the
# actor's action above the demonstrator's on most demonstration states, and cloning pulled on
# few rows. That is what the actor is trained for: it climbs the critic, so where the climb has
# worked $\mu(s, g)$ sits near the critic's peak over actions, above most others, the
# demonstrator's among them. A low share says the actor is at the critic's peak;
# whether the actor is also better than the demonstrator, only the test success says (here both
# succeed).
#
# On FetchPickAndPlace the same bias costs something. There the logged share (seed 0) was 0.21–0.31
# at every epoch, from the first, when the policy succeeded 0–15 % of the time and every
# demonstration succeeds; three quarters of the cloning was off from the start. Those runs
# reached 0.9 and then fell to 0.2–0.4 before recovering, and without the filter (`--set
# q_filter=false`) they reached 0.9 in half the steps or fewer and never fell below 0.75 (three seeds
# each: `docs/results.md`). On FetchPush the same change cost the end
# of the run instead (0.77 held-out against 0.91, three seeds): there the filter is what lets the
# critic take the policy past what cloning alone can copy.
#
# A falling weight gets most of both. With the filter off and the cloning weight halved every
# 5,000 updates (`--set q_filter=false --set bc_weight_half_life=5000`), every demonstration is
# cloned while the critic is young, and the critic takes over as the weight falls: 0.97 held-out on
# FetchPush and 0.99 on PickAndPlace (three seeds), the highest of the three settings on both (on
# PickAndPlace within seed noise of the filter off), though PickAndPlace still dipped to 0.45–0.70;
# on FetchSlide it was level with the filter (0.32 with either; `docs/results.md`).
#
# ## The normalisers
#
# Every input is standardised with the running mean and standard deviation of everything the
# agent has seen (`rl.normalizer.RunningNormalizer`). The DDPG + HER run's two, per input
# dimension:

# %%
from matplotlib.patches import Patch

from dh2_lite.lessons.diagnostics import OBSERVATION_NAMES, clipped_share, normalizer_statistics

observation_normalizer, goal_normalizer = reach.agent.observation_normalizer, reach.agent.goal_normalizer
stats, goal_stats = normalizer_statistics(observation_normalizer), normalizer_statistics(goal_normalizer)
size = len(stats["mean"])
names = list(OBSERVATION_NAMES.get(size, tuple(str(i) for i in range(size))))
names += [f"goal {axis}" for axis in "xyz"[: len(goal_stats["mean"])]]
means, stds = (np.concatenate([stats[key], goal_stats[key]]) for key in ("mean", "std"))
at_floor = np.concatenate([stats["at_floor"], goal_stats["at_floor"]])
colours = ["C3" if floor else ("C0" if i < size else "C1") for i, floor in enumerate(at_floor)]
fig, (top, bottom) = plt.subplots(2, 1, figsize=(9, 5), sharex=True)
top.bar(range(len(names)), means, color=colours)
top.axhline(0, color="k", lw=0.5)
top.set_ylabel("running mean")
bottom.bar(range(len(names)), stds, color=colours)
bottom.axhline(observation_normalizer.eps, color="k", ls="--", lw=1)
bottom.set_yscale("log")
bottom.set_ylim(0.005, None)
bottom.set_ylabel("running std (log scale)")
bottom.set_xticks(range(len(names)), names, rotation=45, ha="right", fontsize=8)
top.legend(
    handles=[Patch(color="C0", label="observation"), Patch(color="C1", label="goal")]
    + [Patch(color="C3", label=f"std at the floor, eps = {observation_normalizer.eps}")],
    fontsize=8,
)
top.set_title(f"{ENV_ID}: the normalisers after {reach.history[-1]['env_steps']:,} steps")
fig.tight_layout()
plt.show()

# %% [markdown]
# Two things to look for. The standard deviation is floored at `eps` (the dashed line) before it
# divides, and the standardised input is then clipped to ±5. A dimension whose standard deviation
# sits at the floor barely varies, and is divided by 0.01 rather than its own spread, so a change
# of a millimetre in it is a change of 0.1 in the network's input; and a dimension that is often
# clipped at ±5 has inputs far from what the statistics expect. Which dimensions sit at the floor,
# and the share of the last check's states that are clipped:

# %%
last_states = checks[-1][1].observation.reshape(-1, observation_normalizer.size)
clipped = clipped_share(observation_normalizer, last_states)
print("at the floor:", ", ".join(name for name, floor in zip(names, at_floor) if floor) or "none")
print(
    "clipped at ±5 in the last check's states:",
    ", ".join(f"{name} {share:.1%}" for name, share in zip(names, clipped) if share > 0) or "none",
)

# %% [markdown]
# In our run, after 16,000 steps: the gripper's position had a mean near (1.34, 0.74, 0.54) m
# and a spread of about 8 cm per axis; its velocity, per step, a spread
# of 0.0105, just above the floor; and the fingers and their velocities, blocked in FetchReach,
# never moved (means 0.0000 and 0.0004), so their standard deviation is the floor itself. No
# input of the last check's states was clipped at ±5. A constant input is harmless while it
# stays constant. An input that starts to move late (the fingers, where grasping is learnt late)
# is divided by the spread of all the still steps before, so its first large values can land at
# the clip.
#
# ## Is a dip real?
#
# A test of $n$ episodes of a policy that succeeds with probability $p$ reads its success
# rate with a standard deviation of $\sqrt{p(1-p)/n}$: 0.067 at $p = 0.9$ and $n = 20$. So a run
# whose policy never changes after it reaches 0.9 still draws tests of 0.75 now and then, and
# the lowest of twenty such tests is at or below 0.75 more often than not (59 %). Before reading a
# low test as a collapse, compare the spread of the tests with the spread their mean alone would
# give: `dh2_lite.lessons.curve_noise.spread_over_test_noise` divides the one by the other (about
# 1 when nothing changed) and says, by a chi-square test, where the tests move beyond that noise.
#
# On the bench's FetchPickAndPlace runs, three seeds each (`docs/results.md`, which dips are real),
# it told the two apart. The course's `dh2`, its reading of the paper's method (no cloning,
# demonstrations drawn uniformly), fell to tests of 0.65–0.75 after reaching 0.9, yet its tests
# spread as an unchanging policy's would on two of three seeds: its "dips" were mostly test noise.
# DH² with Nair et al.'s cloning and Q-filter fell to 0.2–0.4, with ratios of 3.2–4.0, beyond the
# noise on every seed: a real fall, which the Q-filter section above explains.
#
# Here, first on tests of a policy that does not change at all, drawn at random, then on this
# lesson's run:

# %%
from dh2_lite.lessons.curve_noise import spread_after_target, spread_over_test_noise, successes_after_target
from dh2_lite.run.settings import preset

rng = np.random.default_rng(0)
unchanging = rng.binomial(20, 0.9, size=25) / 20  # 25 tests of 20 episodes, p = 0.9 throughout
spread = spread_over_test_noise(unchanging, 20)
print(
    f"an unchanging policy at 0.9: lowest test {unchanging.min():.2f}, "
    f"spread / noise {spread.ratio:.2f}, beyond noise: {spread.beyond_noise()}"
)
successes = [row["success_rate"] for row in reach.history]
ours = spread_after_target(successes, 0.9, preset(PRESET).loop.eval_episodes)  # episodes per test
if ours is None:
    print(
        f"this run's tests after its first at 0.9: {successes_after_target(successes, 0.9)}: none, fewer "
        "than 3, or all at 1.0 (a policy that always succeeds draws no noise): no spread to compare"
    )
else:
    print(
        f"this run after its first test at 0.9: {ours.tests} tests, mean {ours.mean:.2f}, "
        f"spread / noise {ours.ratio:.2f}, beyond noise: {ours.beyond_noise()}"
    )

# %% [markdown]
# ## What happens if…
#
# Each question changes one parameter. Guess first, then try it.
#
# 1. …the DDPG + HER run trains `ENV_ID = "FetchPush-v4"` for the same 8 epochs? Where are its
#    Q values against its returns, when it rarely succeeds?
# 2. …it trains with `overrides={"action_l2": 0.0}` in its `TrainRequest`? Watch the saturation.
# 3. …it trains with `overrides={"clip_return": False}`? Do the critic's values leave
#    $[-50, 0]$?
# 4. …the unchanging policy of "Is a dip real?" is tested on 100 episodes a test instead of 20
#    (`rng.binomial(100, 0.9, size=25) / 100`, and `spread_over_test_noise(unchanging, 100)`)? How
#    low is its lowest test now?


# %% [markdown]
# ## Check yourself
#
# Write your answers in `answers` below (a letter, or a number where asked) and run the cell:
# each is marked, with why and where to reread. The answers are in
# `dh2_lite/lessons/quiz_questions.json`; look only after trying.
#
# **1.** Rewards are −1 or 0, an episode is cut off at its time limit, and the task and the greedy
# policy are deterministic, as FetchReach's are. Where the critic's Q(s_t, μ(s_t)) lies above the
# return G_t the episode collected from s_t, the critic...
# - (a) overestimates, for sure
# - (b) may be right: the cut-off future explains the gap
# - (c) underestimates
#
# **2.** Which three changes does TD3 (Fujimoto et al. 2018) make to DDPG against its critic's errors?
# - (a) return clipping, the action penalty and input normalisers
# - (b) clipped double Q-learning, target policy smoothing and delayed policy updates
# - (c) HER, a demonstration buffer and the Q-filter
#
# **3.** A normaliser's standard deviation sits at its floor, eps = 0.01. By how much does the
# network's input change when that dimension moves by 0.001 (a millimetre)? *(a number)*
#
# **4.** After a run first tests 0.9 on 20 episodes, its next twenty 20-episode tests average 0.9, and
# the lowest of them reads 0.75. What does that lowest test show?
# - (a) the policy collapsed for a while
# - (b) the critic overestimates
# - (c) nothing by itself: an unchanging policy at 0.9 draws a test that low more often than not

# %%
from dh2_lite.lessons.quiz import check

answers = {1: None, 2: None, 3: None, 4: None}  # your answers: a letter ("b") or a number
_ = check("07", answers)
