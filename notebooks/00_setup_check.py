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
# # 00 · Setup check
#
# Before any learning: can this machine run the course? This notebook checks the
# versions, makes a Fetch task, renders a frame, writes and shows a short video,
# and tells you how your exercises stand. If a cell fails, the message says what
# to install; `python -m dh2_lite doctor` runs the same checks from a terminal.
#
# **How the course works.** Each lesson (01–06) is motivated by the failure of the
# one before. The ideas live in small functions you write in `exercises/exNN_*.py`
# (see `exercises/README.md`); the notebooks hand *your* functions to the library through
# `dh2_lite.course.implementation.implementation()`, so your code is what trains the robot.
# Until you have written a function, the notebook uses the reference
# solution instead and prints a `NOTE:` saying so, so every notebook runs top to
# bottom from day one. Set `DH2_IMPL=solutions` to run everything on the reference.
# Two pages to keep open beside the lessons: the [glossary](../docs/glossary.md) (every term,
# with its lesson and library name) and the [references](../docs/references.md) (every paper
# the course cites, with the sections it uses).
#
# **Time:** under half a minute in full mode on a 2-core laptop (measured: 27 s with
# `python bench/run_notebooks_full.py`, on the 2-core machine, idle (22 December 2026,
# kernel start included); seconds in smoke mode.
# Every lesson states its own at the top. The whole course, 00–06, took 15 minutes in full
# mode on that machine (887 s, lesson 05 with `TRAIN = False`); lesson 07, the diagnostics, 94 s
# more.

# %% tags=["parameters"]
import os

# Smoke mode shrinks every budget so the notebook runs in seconds (CI sets DH2_SMOKE=1).
SMOKE = os.environ.get("DH2_SMOKE", "0") == "1"

# %%
# %matplotlib inline
import matplotlib.pyplot as plt

import dh2_lite  # first: picks MuJoCo's OpenGL backend before anything imports mujoco  # noqa: F401
from dh2_lite.course.implementation import repo_root

print(
    "smoke mode" if SMOKE else "full mode", "| DH2_IMPL =", os.environ.get("DH2_IMPL", "exercises (default)")
)

# %% [markdown]
# ## The problem: a goal-conditioned task
#
# Before the setup, what the course is for: what the agent and a task pass each other at every
# step, in one figure, and the road the nine lessons take to solve it, in a second.

# %% [markdown]
# A robot arm, Fetch, must move something to a goal:
# its gripper (FetchReach), a block (FetchPush, FetchPickAndPlace) or a puck (FetchSlide). Each
# episode draws a new goal $g$, a point in space, and hands it to the agent. A task whose goal
# changes from episode to episode and is an input of the policy is **goal-conditioned**: the
# policy (the rule that picks the action) is $a = \mu(s, g)$, not $\mu(s)$.
#
# At every step the task returns a dictionary of three arrays:
#
# | key | what it holds |
# |---|---|
# | `observation`, the state $s$ | the gripper's position and velocity, the fingers, the object's motion |
# | `achieved_goal` | where the object (on FetchReach, which has no object, the gripper) is now |
# | `desired_goal`, the goal $g$ | where it should be |
#
# The agent answers with an **action** of 4 numbers, each in $[-1, 1]$: dx, dy, dz move the
# gripper's target (the task scales them by 0.05: at most 5 cm a step along each axis), and the
# fourth opens or closes the fingers. On FetchReach, FetchPush and FetchSlide the fingers are
# held shut (`block_gripper`) and the fourth number does nothing.
#
# An **episode** is 50 steps. The **reward** is sparse: $-1$ at every step where the distance
# between `achieved_goal` and `desired_goal` is over 5 cm (the task's `distance_threshold`),
# $0$ where it is within. It says *whether*, never *how close*. An episode is a **success** if
# the goal is met at its last step. The cell below reads all of this from a real `FetchPush-v4`
# and draws the loop of one step.

# %%
import numpy as np
from IPython.display import Image, display

from dh2_lite.lessons.course_figures import loop_figure, roadmap_figure
from dh2_lite.plotting import figure_png
from dh2_lite.tasks.envs import make_task_env

push = make_task_env("FetchPush-v4")
obs, info = push.reset(seed=0)
task = push.unwrapped
for key, value in obs.items():
    print(f"{key:<14} shape {value.shape}")
low, high = push.action_space.low, push.action_space.high
print(
    f"action: {low.size} numbers in [{low.min():.0f}, {high.max():.0f}]; fingers shut: {task.block_gripper}"
)
print(f"an episode: {push.spec.max_episode_steps} steps | distance_threshold: {task.distance_threshold} m")


def reward(achieved, goal):
    """The task's own reward for one step (+ 0.0 turns its -0.0 into 0)."""
    return float(task.compute_reward(achieved, goal, info)) + 0.0


distance = np.linalg.norm(obs["achieved_goal"] - obs["desired_goal"])
print(
    f"at the start the block is {distance * 100:.1f} cm from the goal: reward",
    reward(obs["achieved_goal"], obs["desired_goal"]),
)
nearby = obs["achieved_goal"] + [0.04, 0, 0]  # a goal 4 cm from the block, within the threshold
print("with the goal 4 cm from the block: reward", reward(obs["achieved_goal"], nearby))
push.close()
loop = loop_figure(task.distance_threshold, push.spec.max_episode_steps)
display(Image(figure_png(loop, dpi=72 if SMOKE else 90)))

# %% [markdown]
# ## The road: nine lessons
#
# Reaching $g$ from a reward that is $-1$ almost everywhere is hard, and the course gets there in
# steps. Each lesson adds one idea and is motivated by what stopped the one before: the box says
# what a lesson adds, the arrow into it what it fixes. The paper's method, DH², is DDPG (lessons 02
# and 02b) with HER (03) and a demonstration buffer (04); lesson 05 compares it with DDPG + HER on
# the four tasks.

# %%
display(Image(figure_png(roadmap_figure(), dpi=72 if SMOKE else 90)))

# %%
from dh2_lite.tasks import doctor, gl_backend

doctor.report_versions()
print(gl_backend.describe())

# %% [markdown]
# ## A frame of each task
#
# The four tasks of the paper, in the order of difficulty the course follows.

# %%
from dh2_lite.tasks.envs import FETCH_ENV_IDS, env_dimensions, make_env
from dh2_lite.tasks.rendering import render_frame

size = 96 if SMOKE else 240
fig, axes = plt.subplots(1, len(FETCH_ENV_IDS), figsize=(3 * len(FETCH_ENV_IDS), 3))
for ax, env_id in zip(axes, FETCH_ENV_IDS):
    env = make_env(env_id, render_mode="rgb_array", width=size, height=size)
    env.reset(seed=0)
    ax.imshow(render_frame(env))
    ax.set_title(f"{env_id}\n{env_dimensions(env)}", fontsize=7)
    ax.axis("off")
    env.close()

# %% [markdown]
# ## What would you see if… the policy never moved?
#
# Guess before you run the next cell: on FetchPush, what share of episodes would a policy that
# never moves (every action 0) count as successes? Write it in `my_guess`. The cell then counts,
# over fresh episodes, those whose goal is already met when the episode starts, and reads the
# success rate measured for a policy that never moves, on 1,000 episodes of the same seeds.

# %%
import json

my_guess = None  # your prediction: a share between 0 and 1

push = make_task_env("FetchPush-v4")
episodes = 100 if SMOKE else 1000
met_at_start = 0
for seed in range(7_000_000, 7_000_000 + episodes):  # the seeds of results/task_floors.json
    obs, info = push.reset(seed=seed)
    met_at_start += push.unwrapped.compute_reward(obs["achieved_goal"], obs["desired_goal"], info) == 0
push.close()
floors = json.loads((repo_root() / "results" / "task_floors.json").read_text())
still = next(row for row in floors["tasks"] if row["env_id"] == "FetchPush-v4")
print(f"your guess: {my_guess}")
print(f"goal met at the start: {met_at_start / episodes:.3f} of {episodes} FetchPush episodes (counted now)")
print(
    f"success of a policy that never moves: {still['still_success']:.3f} of {still['episodes']:,} (measured)"
)

# %% [markdown]
# ## What a task gives for nothing
#
# An episode is 50 steps. The reward is −1 at every step where the object (a block; on
# FetchSlide a puck; on FetchReach the gripper) is more than 5 cm from the goal and 0 where it
# is within, and
# success is read at the last step only. The reward is not absorbing: reaching the goal does
# not end the episode, so a puck pushed through the goal earns 0 only while it is within
# 5 cm, then −1 again, and fails. Some episodes start with the goal already met, so a policy
# that never moves scores above 0: the cell below reads its measured floor. FetchPickAndPlace
# also puts about half its goals on the table, where pushing the block is enough: a policy
# can succeed there without lifting. A learned policy is to be compared with these numbers, not with 0.

# %%
import json

floors = json.loads((repo_root() / "results" / "task_floors.json").read_text())
print(f"a policy that never moves, {floors['episodes']:,} episodes a task ({floors['command']}):")
print(f"{'task':<22}{'success':>9}{'goal met at the start':>23}{'goals on the table':>20}")
for task in floors["tasks"]:
    table = "-" if task["table_goals"] is None else f"{task['table_goals']:.2f}"
    print(f"{task['env_id']:<22}{task['still_success']:>9.3f}{task['start_satisfied']:>23.3f}{table:>20}")

# %% [markdown]
# ## A video
#
# Twenty random actions in FetchPush. Videos are written with the ffmpeg that the
# `imageio-ffmpeg` wheel ships.

# %%
from dh2_lite.tasks.rendering import show_video
from dh2_lite.tasks.rollouts import render_episode

env = make_env("FetchPush-v4", render_mode="rgb_array", width=size, height=size)
frames = render_episode(env, policy=None, seed=0, max_steps=5 if SMOKE else 20)
env.close()
show_video(frames, fps=10)

# %% [markdown]
# ## Your exercises
#
# `python -m dh2_lite grade` runs the grading tests on your code and prints points
# per exercise (everything at 0 before you start).

# %%
import subprocess
import sys

impl = os.environ.get("DH2_IMPL", "exercises")
if SMOKE:
    print("smoke mode: grading skipped; run  python -m dh2_lite grade  in a terminal")
else:
    # Under a minute: one grading process per exercise. Its lines appear as they are written.
    print(f"grading {impl} (under a minute)...", flush=True)
    with subprocess.Popen(
        [sys.executable, "-m", "dh2_lite", "grade", "--impl", impl],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        cwd=repo_root(),
    ) as grading:
        for line in grading.stdout:
            print(line, end="", flush=True)

# %% [markdown]
# ## What happens if…
#
# Each question changes one thing. Guess first, then try it. The answers are in
# `solutions/lesson_answers.md`.
#
# 1. …you set `size = 480` in the cell that draws a frame of each task?
# 2. …you start the kernel (or the terminal that starts JupyterLab) with `MUJOCO_GL=osmesa`?
# 3. …the video cell plays `max_steps=50` random actions instead of 20? Does the block move?


# %% [markdown]
# ## Check yourself
#
# Write your answers in `answers` below (a letter, or a number where asked) and run the cell:
# each is marked, with why and where to reread. The answers are in
# `dh2_lite/lessons/quiz_questions.json`; look only after trying.
#
# **1.** Which command runs this notebook's checks of the machine from a terminal?
# - (a) `python -m dh2_lite grade`
# - (b) `python -m dh2_lite doctor`
# - (c) `jupyter lab notebooks/`
#
# **2.** Until you have written an exercise function, what does a lesson run in its place?
# - (a) nothing: the cell stops with `NotImplementedError`
# - (b) a random function of the same signature
# - (c) the reference solution, with a `NOTE:` saying so
#
# **3.** Which environment variable makes every lesson run with tiny budgets, in seconds?
# - (a) `DH2_SMOKE=1`
# - (b) `DH2_IMPL=solutions`
# - (c) `MUJOCO_GL=egl`
#
# **4.** How many Fetch tasks does the course train on, as the DH² paper does? *(a number)*

# %%
from dh2_lite.lessons.quiz import check

answers = {1: None, 2: None, 3: None, 4: None}  # your answers: a letter ("b") or a number
_ = check("00", answers)
