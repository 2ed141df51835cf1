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
# # 04 · Learning from demonstrations
#
# DH² adds a third ingredient (paper §4.1): a **demonstration buffer**. How it is used, the
# paper says in one sentence: "We sample N random minibatches from the human demonstration buffer
# and these samples are included in actor and critic update." The course reads it as: every update draws $B$
# transitions from the agent's own replay buffer and $N$ transitions (not minibatches) from
# the demonstrations, and both the critic and the actor train on all $B+N$. That reading is the
# course's `dh2`. Demonstrations in replay came
# before DH²: DDPGfD (Vecerik et al. 2017) mixes them into one buffer with the agent's
# own transitions, and Nair et al. (2018) keep them in a second buffer, as DH² does.
#
# The course's `dh2_bc` adds one more thing, which is **not in the DH² paper**: the actor
# gets a behaviour-cloning (BC) term on the demonstration rows, kept only where the
# critic rates the demonstrated action above the actor's own (the **Q-filter**). Both the
# BC loss and the Q-filter are from Nair et al. (2018), "Overcoming Exploration in
# Reinforcement Learning with Demonstrations". `dh2` (and `preset("paper")`) trains without
# them, as the paper describes. The actor loss of DH² with
# cloning (`rl.losses.dh2_actor_loss`; with $\lambda = 0$ it is
# DDPG's, the paper's DH²'s) is
#
# $$L_\text{actor} = -\frac{1}{B+N}\sum_i Q(s_i,\mu(s_i))
#   \;+\; \lambda\,\frac{1}{N}\sum_{i\in\text{demo}} \big[Q(s_i,a_i) > Q(s_i,\mu(s_i))\big]
#   \;\|\mu(s_i)-a_i\|^2 .$$
#
# Demonstrations put successful grasps into the first batches; without them, DDPG + HER must
# find grasping by its own exploration, and on FetchPickAndPlace it does, given enough steps.
# What demonstrations buy is time. The DH² paper's §5.5 claims both that the buffer "greatly
# increases the accuracy" and an "increase in learning rate in the early stage of training"; the
# course's shipped runs (the first section below) bear out the second. You write the mixing and
# the loss in exercise 4. The paper's demonstrations are human; ours come from a scripted expert,
# or from you through the teleoperation panel.
#
# **Time:** about 7 minutes in full mode on a 2-core laptop (measured: 429 s with
# `python bench/run_notebooks_full.py`, on the 2-core machine, idle (22 December 2026));
# about a minute in smoke mode.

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
# ## Sooner, not only better: the shipped PickAndPlace runs
#
# Each curve is a run of `python -m dh2_lite reproduce --to-target`, lesson 06's first table
# (`results/table1_to_target.json`, the `fast` preset): trained until its test success first
# reached the paper's Table 1 number for its method (DDPG + HER's for `ddpg_her`, DH²'s for `dh2`
# and `dh2_bc`), or a step cap. Those tests are the run's *selection tests*, of 20 episodes each,
# on which it is stopped; after the stop, each policy was tested again on 100
# *held-out* episodes it was not chosen on. The grey band marks the env steps that DDPG + HER's
# runs reached in a class budget of 8 minutes (`results/table1.json`). The right panel is the
# left one's start, enlarged.
#
# What to look for: whether DDPG + HER's curve gets there at all, how many times the steps it
# takes, and where it is in the grey band. Two cautions. A run stops on its *first* selection
# test at its target, a lucky draw, so its held-out success is lower (the cell's last line says
# by how much, over the whole table): read the steps as the first crossing of the selection
# tests, not as the time to the paper's number, and quote the held-out numbers. And `ddpg_her` is
# raced to the paper's lower number for it, so the cell reads every method's steps at that level.

# %%
import json

from dh2_lite.course.implementation import repo_root
from dh2_lite.experiments.cell_runs import row_curve
from dh2_lite.experiments.table1_to_target import read_rows
from dh2_lite.experiments.to_target_reports import METHOD_NAMES, stopping_test_sentence
from dh2_lite.lessons.results import PAPER_TABLE_1
from dh2_lite.plotting import ALGORITHM_COLOURS, draw_paper_lines, plot_mean_with_band

RESULTS = repo_root() / "results"
PICK = "FetchPickAndPlace-v4"
METHODS = ("ddpg_her", "dh2", "dh2_bc")
to_target = read_rows(RESULTS / "table1_to_target.json")


def cell_rows(rows, algo):
    """One method's PickAndPlace rows (preset fast), in seed order."""
    return sorted(
        (r for r in rows if (r["env_id"], r["algo"], r["preset"]) == (PICK, algo, "fast")),
        key=lambda r: r["seed"],
    )


raced = {algo: cell_rows(to_target, algo) for algo in METHODS}
class_budget = cell_rows(json.loads((RESULTS / "table1.json").read_text())["runs"], "ddpg_her")
class_budget = [
    r for r in class_budget if r["budget_seconds"] == min(c["budget_seconds"] for c in class_budget)
]
label = {algo: f"{METHOD_NAMES[algo]} ({algo})" for algo in METHODS}
fig, axes = plt.subplots(1, 2, figsize=(12, 3.8))
for ax in axes:
    curves = {label[algo]: [row_curve(row) for row in raced[algo]] for algo in METHODS if raced[algo]}
    plot_mean_with_band(
        curves, x="env_steps", ax=ax, colours={label[a]: ALGORITHM_COLOURS[a] for a in METHODS}
    )
    draw_paper_lines(ax, PAPER_TABLE_1[PICK])
    if class_budget:
        reached = [row["env_steps"] for row in class_budget]
        budget = class_budget[0]["budget_seconds"] / 60
        ax.axvspan(
            min(reached), max(reached), color="0.5", alpha=0.3, label=f"DDPG + HER at {budget:.0f} min"
        )
        ax.legend(fontsize=7)
axes[0].set_title(f"{PICK}, to the paper's number", fontsize=10)
if class_budget:
    axes[1].set_xlim(0, 1.5 * max(reached))
axes[1].set_title("the first steps, enlarged", fontsize=10)
fig.tight_layout()
plt.show()

level = PAPER_TABLE_1[PICK]["ddpg_her"]  # one level for all three: the paper's DDPG + HER number
first = {  # env steps of each seed's first selection test at or above that level
    algo: [
        next(steps for steps, _, success in row["curve"] if success >= level)
        for row in rows
        if row["reached"]
    ]
    for algo, rows in raced.items()
}
print(f"first selection test at or above {level:.2f} (the paper's DDPG + HER number), env steps per seed:")
for algo, rows in raced.items():
    heldout = [row["heldout_success"] for row in rows]
    print(
        f"  {label[algo]:>28}: {', '.join(f'{steps:,}' for steps in first[algo])}; stopped at its target "
        f"{rows[0]['target']:.2f}, held-out then {np.mean(heldout):.2f} ± {np.std(heldout):.2f}"
    )
slowest = np.mean(first["ddpg_her"])
print(
    f"DDPG + HER took {slowest / np.mean(first['dh2']):.1f} times DH²'s steps to that level and "
    f"{slowest / np.mean(first['dh2_bc']):.0f} times DH² with cloning's (means over seeds)"
)
if class_budget:
    heldout = ", ".join(f"{row['success_rate']:.2f}" for row in class_budget)
    print(
        f"in {budget:.0f} minutes (results/table1.json) DDPG + HER reached {min(reached):,}–{max(reached):,} "
        f"env steps; held-out success then {heldout}"
    )
print(stopping_test_sentence(to_target))

# %% [markdown]
# So DDPG + HER is not unable: its selection tests cross the paper's number, after several times
# the steps of either method with demonstrations. At a class budget (the grey band) it has not
# taken off.
#
# ## The whole algorithm: DDPG, DDPG + HER and DH² on one page
#
# Lesson 03's box of DDPG + HER, grown by the demonstration buffer, as the library runs it.
# Untagged lines are DDPG; `[HER]` lines are what `ddpg_her` adds; `[DH²]` lines (marked `+`, new
# here) what `dh2` adds, the course's reading of the paper's method: demonstration transitions in
# every minibatch, no cloning loss. The `[BC]` line is `dh2_bc`'s alone (Nair et al. 2018), not the
# DH² paper's. The figure after it draws the same pieces (`dh2_lite.lessons.architecture`).
#
# ```text
#  1  initialise actor μ and critic Q; target copies μ′ ← μ, Q′ ← Q
#  2+ [DH²] D_demo ← the demonstration episodes; the input normalisers see them
#  3  repeat, one cycle at a time:
#  4    play E episodes with a = clip(μ(s, g) + N(0, σ²), −1, 1), or a random a with probability ε
#  5    store the whole episodes in the replay buffer D; update the input normalisers
#  6    repeat U times, one update each:
#  7      draw B transitions (e, t) uniformly from D
#  8      [HER] relabel a share k/(k+1): g ← achieved_goal[e, t′], t′ uniform in t+1 … T
#  9      [HER] r ← compute_reward(achieved_goal[e, t+1], g)
# 10+     [DH²] draw N demonstration transitions the same way (lines 7–9), stack them under the B
# 11      y ← r + γ Q′(s′, g, μ′(s′, g)), clipped to [−1/(1 − γ), 0]
# 12      critic step on 1/M Σ_i (y_i − Q(s_i, g_i, a_i))², over all M rows (M = B, or B + N)
# 13      actor step, the critic frozen, on −1/M Σ_i Q(s_i, g_i, μ(s_i, g_i)) + λa · mean μ²
# 14+     [BC] … + λ · 1/N Σ_demo m_i ‖μ(s_i, g_i) − a_i‖², m_i = [Q(s_i, g_i, a_i) > Q(s_i, g_i, μ)]
# 15      θ′ ← τθ + (1 − τ)θ′ for both target networks, every target_update_interval updates
# 16    every cycles_per_epoch cycles: test μ, without noise
# ```

# %%
from IPython.display import Image, display

from dh2_lite.lessons.architecture import architecture_figure
from dh2_lite.plotting import figure_png

display(Image(figure_png(architecture_figure(), dpi=72 if SMOKE else 100)))

# %% [markdown]
# Each line of the algorithm is done by (names under `dh2_lite`; the exercise in brackets):
#
# | line | done by |
# |---|---|
# | 1 | `rl.agent.DDPGAgent`, with `rl.networks.Actor` and `rl.networks.Critic` |
# | 2 | `rl.demo_buffer.DemoBuffer`; `rl.agent.DDPGAgent.update_normalizers` |
# | 3 | `run.training_run.TrainingRun.run_cycle` |
# | 4 | `run.collection`, `tasks.rollouts.collect_episodes` (E = `episodes_per_cycle`); `rl.exploration` |
# | 5 | `rl.replay_buffer.EpisodeReplayBuffer.add_episodes`; `rl.agent.DDPGAgent.update_normalizers` |
# | 6 | `rl.agent.DDPGAgent.update` (lines 11–15), U = `updates_per_cycle` times a cycle |
# | 7 | `rl.batch_sources`: `rl.replay_buffer.EpisodeReplayBuffer.sample` → `rl.her.HerSampler.sample` |
# | 8 | `rl.her.relabel_mask`, `rl.her.sample_future_indices`, `rl.her.relabel_goals` (3.1–3.3) |
# | 9 | `rl.her.recompute_rewards` (3.4) |
# | 10 | `rl.batch_sources.DemoMixBatches`: `rl.demo_buffer.DemoBuffer.sample`, `mix_batches` (4.1) |
# | 11 | `rl.agent.DDPGAgent.critic_targets`, which calls `rl.losses.td_target` (2.1) |
# | 12 | `rl.losses.critic_loss` (2.2) |
# | 13 | `rl.losses.dh2_actor_loss` (4.4), which calls `rl.losses.actor_loss` (2.3) |
# | 14 | `rl.losses.q_filter` (4.2) and `rl.losses.bc_loss` (4.3), inside `rl.losses.dh2_actor_loss` |
# | 15 | `rl.update_step.update_step` (exercise 7), which calls `rl.losses.soft_update_` (2.4) |
# | 16 | `run.training_run.TrainingRun.run_epoch`; the test is `tasks.evaluation.evaluate` |
#
# Line 8 is the `future` strategy; the others take their index from
# `rl.her.sample_goal_indices`. Line 10's "the same way" includes lines 8–9, HER's relabelling:
# §4.1 does not say whether HER relabels demonstrations; the course does (`demo_her`). Line 13's
# penalty (its weight λa is `AlgorithmConfig.action_l2`) and line 11's clipping are added by the
# agent around the graded functions, and `dh2` calls the same `dh2_actor_loss` with λ = 0. With
# `LoopConfig.pipelined`, a second process plays line 4's episodes, with the actor as it was
# one cycle before, and runs line 16's tests, while this one makes line 6's updates. Read them
# in [`rl/agent.py`](../dh2_lite/rl/agent.py), [`rl/her.py`](../dh2_lite/rl/her.py),
# [`rl/losses.py`](../dh2_lite/rl/losses.py), [`rl/demo_buffer.py`](../dh2_lite/rl/demo_buffer.py)
# and [`run/training_run.py`](../dh2_lite/run/training_run.py).
#
# ## Demonstrations from a scripted expert
#
# `dh2_lite.demos.scripted_experts` holds a hand-written controller for each task; `dh2_lite.demos.recording`
# runs it and records episodes in the course's demonstration file format (`.npz`, see
# `dh2_lite/demos/demo_file.py`).

# %%
from pathlib import Path

from dh2_lite.demos.demo_file import load_demonstrations, save_demonstrations
from dh2_lite.demos.recording import record_episodes

ENV_ID = "FetchPickAndPlace-v4"
OUT = Path("course_outputs")
OUT.mkdir(exist_ok=True)
demos = record_episodes(
    ENV_ID, episodes=4 if SMOKE else 50, seed=0, noise=0.05, only_successful=True, progress=True
)
save_demonstrations(demos, OUT / "pick_and_place_demos.npz")
demos = load_demonstrations(OUT / "pick_and_place_demos.npz")
print(
    f"{demos.num_episodes} episodes of {demos.horizon} steps, success rate {demos.success_rate:.2f}; "
    f"observation {demos.observation.shape}, action {demos.action.shape}"
)

# %%
from dh2_lite.tasks.envs import make_env
from dh2_lite.tasks.rendering import show_video
from dh2_lite.tasks.rollouts import render_episode


def replay(actions):
    """A 'policy' that plays back recorded actions, one per call."""
    steps = iter(actions)
    return lambda observation: next(steps)


size = 160 if SMOKE else 320
env = make_env(ENV_ID, render_mode="rgb_array", width=size, height=size)
frames = render_episode(
    env, replay(demos.action[0]), seed=int(demos.seed[0]), max_steps=10 if SMOKE else None
)
env.close()
show_video(frames, fps=15)

# %% [markdown]
# ## Or demonstrate it yourself
#
# The panel below drives the arm and records what you do (`dh2_lite.demos.teleop`). Left, the
# overview; right, a close-up camera that follows the gripper, to judge the fingers against
# the block. Point at the cameras and **hold a key**: the arrows move the gripper over the
# table (in the close-up's view), `w`/`s` up and down, `o`/`c` open and close the fingers,
# space waits. A tap is one step; holding moves the arm at the control rate (25 steps a
# second). The buttons do the same, one step per click ("open" and "close" for the fingers).
# Under the cameras: the step count, the distance from the block to the goal, whether the goal
# is reached, and whether the fingers are open.
#
# A pick and place: hover above the block, open, go down around it, close (hold `c` a
# moment), lift and carry it to the red goal, and wait there. "finish" keeps the episode
# (padded to 50 steps), "save" appends your episodes to the file; train on them in lesson 05
# with `demos="course_outputs/my_demos.npz"`. (The panel only responds in a live notebook; if it shows as
# text, see "When the widgets or the kernel do not show" in the README.)

# %%
from IPython.display import display

from dh2_lite.demos.teleop import TeleopRecorder
from dh2_lite.demos.teleop_panel import teleop_widget

recorder = TeleopRecorder(ENV_ID, seed=100, image_size=(160, 160) if SMOKE else (320, 320))
display(teleop_widget(recorder, path=str(OUT / "my_demos.npz")))

# %% [markdown]
# ## Exercise 4.1: a mixed batch
#
# An agent batch and a demonstration batch, both drawn with HER relabelling
# (`dh2_lite.rl.her.HerSampler`), stacked by *your* `mix_batches`. Move the slider: the demo
# share of each batch is $N/(B+N)$.

# %%
import ipywidgets as widgets

from dh2_lite.rl.her import HerSampler

ex04 = impl.ex04
reward_function = make_env(ENV_ID).unwrapped.compute_reward
sampler = HerSampler(reward_function, "future", 4.0, impl.her_functions)  # your HER, exercise 3
agent_episodes = record_episodes(
    ENV_ID, episodes=4, seed=500, noise=1.0, progress=False
)  # a noisy stand-in for the agent's own play
rng = np.random.default_rng(0)


def show_mix(demo_batch_size=64, batch_size=256):
    agent_batch = sampler.sample(agent_episodes.episodes(), agent_episodes.num_episodes, batch_size, rng)
    demo_batch = sampler.sample(demos.episodes(), demos.num_episodes, demo_batch_size, rng)
    mixed, is_demo = ex04.mix_batches(agent_batch, demo_batch)
    print(
        f"{len(is_demo)} rows, demo share {is_demo.mean():.0%}; "
        f"reward-0 rows: agent {np.mean(mixed['reward'][~is_demo] == 0):.0%}, "
        f"demo {np.mean(mixed['reward'][is_demo] == 0):.0%}"
    )
    return mixed, is_demo


_ = widgets.interact(
    show_mix,
    demo_batch_size=widgets.IntSlider(value=64, min=8, max=256, step=8),
    batch_size=widgets.fixed(256),
)

# %% [markdown]
# ## Exercise 4.2–4.4: behaviour cloning with the Q-filter
#
# The Q-filter keeps the demo actions the critic rates above the actor's, which is only as
# right as the critic, and the comparison is not a fair one: from its first update the actor
# is trained to climb the critic, so its own action sits where the critic rates highest. On
# PickAndPlace (seed 0, `docs/results.md`) the filter let only 21–31 % of the demonstration
# rows into the cloning term at every epoch, from the first, when the policy succeeded 0–15 %
# of the time and every demonstration succeeds. Over three seeds, DH² with cloning reached 0.9
# on its tests and then fell to 0.2–0.4 before it recovered; the same runs with
# `q_filter=False` reached 0.9 in under half the steps and never fell below 0.75. On FetchPush
# it goes the other way (three seeds): without the filter the runs ended at 0.77 on held-out
# episodes, against 0.91 with it, since cloning every row at weight 100 holds the policy to
# what it can copy of the expert. So `dh2_bc` keeps the filter, dip and all.
#
# A third way reached 0.9 soonest on both tasks: no filter, and a cloning weight that halves every
# 5,000 updates (`--set q_filter=false --set bc_weight_half_life=5000`), so cloning leads while the
# critic is young and then hands over to it; a falling weight on the demonstrations is how DAPG
# (Rajeswaran et al. 2018) schedules its own. Over the same three seeds it scored 0.97 on FetchPush's
# held-out episodes (0.91 with the filter) and 0.99 on PickAndPlace's (0.96, within seed noise of
# it), and reached 0.9 soonest on both. PickAndPlace still dipped, to 0.45–0.70, less deep than
# with the filter
# (`docs/results.md`, a falling cloning weight). On FetchSlide it made no difference (0.32 held-out
# with either, three seeds), so `dh2_bc` stays Nair et al.'s method, which its name says.

# %%
import torch

from dh2_lite.rl.agent import DDPGAgent
from dh2_lite.run.settings import preset
from dh2_lite.tasks.envs import env_dimensions

dims = env_dimensions(make_env(ENV_ID))
torch.manual_seed(0)  # the fresh networks' weights, the same every run
agent = DDPGAgent(dims, preset("smoke").algorithm)  # the agent takes the algorithm's settings
agent.update_normalizers(demos.episodes())
mixed, is_demo = show_mix(64)
x = agent.network_input(mixed["observation"], mixed["goal"])
action = torch.as_tensor(mixed["action"], dtype=torch.float32)
policy_action = agent.actor(x)
q_of_policy, q_of_action = agent.critic(x, policy_action), agent.critic(x, action)
demo_rows = torch.as_tensor(is_demo)
mask = ex04.q_filter(q_of_action[demo_rows], q_of_policy[demo_rows])
print(f"Q-filter keeps {mask.float().mean():.0%} of the demo rows")
for use_q_filter in (False, True):
    loss = ex04.dh2_actor_loss(
        q_of_policy, policy_action, action, q_of_action, demo_rows, bc_weight=1.0, use_q_filter=use_q_filter
    )
    print(f"actor loss, Q-filter {'on ' if use_q_filter else 'off'}: {loss.item():.3f}")

# %% [markdown]
# ### What would you see if… the actor climbed this critic?
#
# The filter above compared the demonstrated actions with a fresh actor's, on a fresh critic.
# Guess before you run the next cell: a copy of the actor takes 100 steps on its own loss,
# $-Q(s, \mu(s))$ (your exercise 2.3), against this critic, frozen, as the actor step of every
# update does, with no cloning. What share of the demonstration rows does the Q-filter keep
# then? Write it in `my_guess`.

# %%
import copy

my_guess = None  # your prediction after 100 steps: a share between 0 and 1

CLIMB_STEPS = 100
climber = copy.deepcopy(agent.actor)
climb = torch.optim.Adam(climber.parameters(), lr=agent.config.actor_lr)
agent.critic.requires_grad_(False)  # frozen, as in the actor step of an update
kept = {0: mask.float().mean().item()}
for step in range(1, CLIMB_STEPS + 1):
    climb.zero_grad()
    impl.ex02.actor_loss(agent.critic(x, climber(x))).backward()
    climb.step()
    if step in (10, CLIMB_STEPS // 2, CLIMB_STEPS):
        with torch.no_grad():
            q_of_climber = agent.critic(x, climber(x))
        kept[step] = ex04.q_filter(q_of_action[demo_rows], q_of_climber[demo_rows]).float().mean().item()
agent.critic.requires_grad_(True)
print(f"your guess: {my_guess}")
print("Q-filter share of the demo rows after " + ", ".join(f"{n} steps {v:.2f}" for n, v in kept.items()))

# %% [markdown]
# ## Behaviour cloning alone, against DH² with cloning
#
# Why not just copy the demonstrations? Behaviour cloning alone is supervised learning:
# fit $\mu(s, g)$ to the demonstrator's actions with *your* `bc_loss` (exercise 4.3, no
# mask), with no critic, no reward and no exploration (`dh2_lite.lessons.behaviour_cloning`). It
# learns only the states the demonstrator visited. When its own small errors take the arm
# somewhere no demonstration went, it has no data there, and the errors compound. This is
# distribution shift: Ross, Gordon and Bagnell (2011, the DAgger paper), and the first
# homework of Berkeley's CS285. DH² with cloning (`dh2_bc`) uses the same demonstrations, plus
# its own experience and a critic that judges both.
#
# Three seeds of each on the same 50 demonstrations; the band runs from the lowest to the
# highest seed. BC alone and DH² with cloning are tested alike, on the training loop's 10 fixed test
# episodes, and the cell prints the same two numbers for both: each seed's last test (where
# the run ended) and its best test over the run (an optimistic number, the luckiest test).
# The dashed line is the DDPG + HER baseline, read from the course's shipped Table 1
# (`results/table1.json`, as lesson 06 shows: each seed's *last* policy after 8 minutes,
# tested on 100 held-out episodes, the mean over 3 seeds), since training it live for 8
# minutes per seed would take too long here. The dotted line is BC alone's mean last test.

# %%
from dh2_lite.course.implementation import repo_root
from dh2_lite.lessons.behaviour_cloning import train_behaviour_cloning
from dh2_lite.lessons.results import read_table1
from dh2_lite.plotting import plot_mean_with_band
from dh2_lite.run.request import TrainRequest
from dh2_lite.run.training import train

SEEDS = (0, 1, 2)
config = preset("smoke" if SMOKE else "fast")
yours = impl.training_functions  # your exercises 2-4 drive every DH² run
bc_runs = [
    train_behaviour_cloning(
        ENV_ID,
        demos,
        config,
        updates=20 if SMOKE else 1_500,
        eval_every=10 if SMOKE else 150,
        seed=seed,
        bc_loss=ex04.bc_loss,
        progress=True,
        label=f"BC alone, seed {seed}",
    ).history
    for seed in SEEDS
]
dh2_runs = []
for seed in SEEDS:
    print(f"DH² with cloning (dh2_bc), seed {seed}:")
    budget = dict(steps=200) if SMOKE else dict(seconds=120, target_success=0.95)
    dh2_runs.append(
        train(
            TrainRequest(
                ENV_ID, "dh2_bc", seed=seed, demos=demos, preset="smoke" if SMOKE else "fast", **budget
            ),
            progress=True,
            functions=yours,
        ).history
    )

fig, ax = plt.subplots(figsize=(7, 3.8))
plot_mean_with_band(
    {"BC alone": bc_runs, "DH² + BC loss, Q-filter": dh2_runs}, x="wall_seconds", ax=ax, title=ENV_ID
)
bc_last = np.mean([rows[-1]["success_rate"] for rows in bc_runs])
ax.axhline(bc_last, color="C0", ls=":", lw=1)
shipped = repo_root() / "results" / "table1.json"
cells, _ = read_table1(shipped)
baseline = [cell for cell in cells if (cell.env_id, cell.algo, cell.preset) == (ENV_ID, "ddpg_her", "fast")]
for cell in baseline[:1]:
    ax.axhline(
        cell.mean,
        color="C3",
        ls="--",
        lw=1,
        label=f"DDPG + HER after {cell.budget_seconds / 60:.0f} min (Table 1: {cell.summary()})",
    )
ax.legend(fontsize=8)
plt.show()
for label, runs in (("BC alone", bc_runs), ("DH² + BC loss", dh2_runs)):  # the same two numbers for both
    last = [rows[-1]["success_rate"] for rows in runs]
    best = [max(r["success_rate"] for r in rows) for rows in runs]
    print(f"{label:>13}, per seed: last test {last}; best test over the run {best}")
if not baseline:
    print(f"no DDPG + HER result for {ENV_ID} in {shipped}: the baseline line is missing")

# %% [markdown]
# Read it honestly. Fifty clean demonstrations of a *scripted* expert (a consistent
# teacher, unlike a human) take BC alone's tests to about 0.8 within seconds. In our
# measured run that was still ahead of DH² with cloning after two minutes: its best test per seed
# was 0.7–0.8, and its curves were still climbing when the budget ended (the paper's DH², with no
# cloning, had not taken off in two minutes: answer 04.2). Then BC stalls and
# wobbles: it has no reward to tell it which of its own mistakes matter, and more epochs on
# the same states do not help. It cannot do better than the states its demonstrations
# cover, either: give it 10 demonstrations (question 1 below) and it collapses. DH² with
# cloning starts slower, because it must also learn a critic. But it keeps climbing on its own experience
# (the shipped runs at the top of the lesson); the dashed line is where 8 minutes leave
# DDPG + HER.

# %% [markdown]
# ## Check yourself
#
# Write your answers in `answers` below (a letter, or a number where asked) and run the cell:
# each is marked, with why and where to reread. The answers are in
# `dh2_lite/lessons/quiz_questions.json`; look only after trying.
#
# **1.** A minibatch holds B = 512 agent transitions and N = 128 demonstration transitions (the `fast`
# preset). What share of its rows are demonstrations? *(a number)*
#
# **2.** On a demonstration row, when does the Q-filter keep the cloning term?
# - (a) when Q(s, a_demo) > Q(s, μ(s))
# - (b) when Q(s, μ(s)) > Q(s, a_demo)
# - (c) when the demonstration episode succeeded
#
# **3.** Which of these is in the DH² paper itself?
# - (a) the behaviour-cloning loss
# - (b) the Q-filter
# - (c) a demonstration buffer sampled into every minibatch
#
# **4.** Why does behaviour cloning alone stall?
# - (a) its critic overestimates the demonstrations
# - (b) it learns only the states the demonstrator visited, and its own errors take it where no
#   demonstration went
# - (c) its exploration noise is too small

# %%
from dh2_lite.lessons.quiz import check

answers = {1: None, 2: None, 3: None, 4: None}  # your answers: a letter ("b") or a number
_ = check("04", answers)


# %% [markdown]
# ## What happens if…
#
# Each question changes one parameter. Guess first, then try it. The answers are in
# `solutions/lesson_answers.md`.
#
# 1. …the first cell records `episodes=10` demonstrations instead of 50? Watch BC alone.
# 2. …DH² trains with `overrides={"bc_weight": 0.0}` in its `TrainRequest` (add
#    `import dataclasses`)? That is `dh2`, the paper's method as the course reads it.
# 3. …the mixing slider is at `demo_batch_size=256`?
