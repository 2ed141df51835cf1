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
# # 05 · DH² on the Fetch tasks
#
# All three pieces together: DDPG (lesson 02), HER (03) and the demonstration
# buffer (04). The DH² paper's method is DDPG + HER with demonstration transitions
# in every minibatch (its §4.1) and no cloning loss. Demonstrations in replay came before
# DH²: DDPGfD (Vecerik et al. 2017; the DH² paper's §3.1 names "DDPG from Demonstrations",
# with no reference) fills one replay buffer with demonstrations and the agent's own
# transitions, and Nair et al. (2018) keep demonstrations in a second buffer and draw a
# fixed number of them into every minibatch, as DH² does. This notebook's runs also add
# the behaviour-cloning loss and Q-filter of Nair et al. (2018), which the DH² paper
# does not use (`dh2_bc`, the course's variant; lesson 06 sets it beside the paper's DH²,
# `dh2`, on all four tasks). It compares them
# with the baseline, DDPG + HER, on the Fetch tasks by the success rate of the
# deterministic policy on fresh test episodes (the paper reports success rates but
# states no test protocol; lesson 06 says more), and shows the learnt policies at work.
#
# It runs in one of two modes, set by `TRAIN` in the parameters cell below:
#
# * **`TRAIN = False`, for class** (the default): nothing is trained. The comparison is
#   read from the course's Table 1 (`results/table1.json`: three seeds per method, one
#   budget per task), and the policies that ship in `pretrained/` play on all four tasks;
# * **`TRAIN = True`, for homework**: DH² with cloning and its baseline also train live on one task,
#   driven by *your* exercise functions, and the agent you trained plays too.
#
# **Time:** in full mode on a 2-core laptop, with `TRAIN = False` under half a minute
# (measured: 20 s with `python bench/run_notebooks_full.py`, on the 2-core machine, idle,
# 22 December 2026); with `TRAIN = True` about 9 minutes (516 s with `python
# bench/run_notebooks_full.py --homework 05`, the same machine idle on 17 December 2026, the
# pipelined loop; its two live runs are four minutes each by the clock). Under a minute in smoke
# mode.

# %% tags=["parameters"]
import os

# Smoke mode shrinks every budget so the notebook runs in seconds (CI sets DH2_SMOKE=1).
SMOKE = os.environ.get("DH2_SMOKE", "0") == "1"
# False for class: watch the shipped policies and read the shipped Table 1 (under a minute).
# True for homework: train DH² with cloning and its baseline live with your own functions (~9 min).
TRAIN = False

# %% [markdown]
# **Settings.** `preset("paper")` takes the settings the paper states (§5.3–5.4), read one way
# where the words allow several: "a 4 layer network with 512 hidden units per layer" as four
# *hidden* layers of 512, for one (it could mean four layers in all). What the paper leaves
# unsaid keeps the library's choice, so even `paper` is not the paper's system alone: HER's
# `future` strategy (the HER paper's; the DH² paper's §3.3 describes `final`), the exploration
# noise (OpenAI baselines' defaults), the input normalisers, return clipping, the action penalty
# and the training loop. `preset("fast")` is what learns fastest on a 2-core laptop. "Settings"
# below draws the fields where the two differ, and the loop they share; every reading, and where
# each addition comes from, is in the appendix [`docs/settings.md`](../docs/settings.md). The same
# runs, longer, come from the command line: `python -m dh2_lite train --env FetchPush-v4 --algo
# dh2_bc --demos demos.npz --seconds 3600` (`--algo dh2` for the paper's DH²).

# %%
# %matplotlib inline
import matplotlib.pyplot as plt

import dh2_lite  # first: picks MuJoCo's OpenGL backend before anything imports mujoco  # noqa: F401
from dh2_lite.course.implementation import repo_root

# Smoke mode trains too, for a few seconds, so the tests run the homework path as well.
TRAIN_HERE = TRAIN or SMOKE
if TRAIN:
    plan = "TRAIN = True: trains live"
elif SMOKE:
    plan = "TRAIN = False, but smoke mode trains for a few seconds"
else:
    plan = "TRAIN = False: shipped results and policies only"
print(
    "smoke mode" if SMOKE else "full mode",
    "|",
    plan,
    "| DH2_IMPL =",
    os.environ.get("DH2_IMPL", "exercises (default)"),
)

# %% [markdown]
# ## First, how long each method takes
#
# The paper's claim is about learning speed: demonstrations increase "learning rate in the
# early stage of training" (§5.5). Lesson 06's first table races each method to the
# paper's number for it and records when (`python -m dh2_lite reproduce --to-target`). Its
# headline, written from the shipped `results/table1_to_target.json`: the env steps at which a
# run's 20-episode test *first* reached the number (a first crossing, which overstates: lesson
# 06 measures by how much), those steps as minutes of one idle core of the 2-core reference
# machine at its preset's measured rate, and the held-out success on 100 episodes the run was
# not chosen on:

# %%
from dh2_lite.experiments.table1_to_target import read_rows
from dh2_lite.experiments.to_target_reports import headline_sentences

for sentence in headline_sentences(read_rows(repo_root() / "results" / "table1_to_target.json")):
    print(sentence)

# %% [markdown]
# ## Settings
#
# A run's settings (`TrainConfig`) come in two parts: the algorithm's (`.algorithm`), where
# `preset("paper")` and `preset("fast")` differ in the fields below, and the training loop's
# (`.loop`), which both run the same way. Why `paper` holds what it holds, and where each of
# the library's additions comes from: [`docs/settings.md`](../docs/settings.md).

# %%
import dataclasses

from IPython.display import Markdown, display

from dh2_lite.run.settings import preset

paper, fast = preset("paper"), preset("fast")
names = [field.name for field in dataclasses.fields(paper.algorithm)]
differ = [name for name in names if getattr(paper.algorithm, name) != getattr(fast.algorithm, name)]


def shown(value):
    return f"{value:,}" if isinstance(value, int) and not isinstance(value, bool) else str(value)


table = ["| field | `paper` | `fast` |", "|---|---|---|"]
table += [
    f"| `{name}` | {shown(getattr(paper.algorithm, name))} | {shown(getattr(fast.algorithm, name))} |"
    for name in differ
]
display(Markdown(f"**{len(differ)} of the algorithm's {len(names)} fields differ:**\n\n" + "\n".join(table)))
LOOP = {
    "episodes_per_cycle": "episodes played (side by side) before each round of updates",
    "updates_per_cycle": "gradient updates after each cycle's episodes are stored",
    "cycles_per_epoch": "cycles between tests",
    "eval_episodes": "deterministic test episodes at the end of each epoch",
    "pipelined": "the next episodes and the tests play in a second process during the updates",
}
assert paper.loop == fast.loop  # one loop for both
loop = ["| setting | value | what it means |", "|---|---|---|"]
loop += [f"| `{name}` | {shown(getattr(fast.loop, name))} | {meaning} |" for name, meaning in LOOP.items()]
display(Markdown("**The loop, the same in both:**\n\n" + "\n".join(loop)))

# %% [markdown]
# ### What would you see if… a `fast` run had ten minutes?
#
# Table 1 gives each FetchPush run 10 minutes by the clock. Guess before you run the next cell:
# in those 600 s, how many environment steps does one `ddpg_her` run of the `fast` preset make,
# on the course's 2-core reference machine, with the loop above (its episodes, its updates after
# each cycle and its tests) played serially? Table 1's `ddpg_her` runs were trained on 12 December
# 2026, before the loop was `pipelined`, which makes about 1.7 times the env steps a second on
# FetchPush (`docs/results.md`, The pipelined loop). Write it in `my_guess`. The cell reads each
# run's `env_steps` from `results/table1.json`, with the other methods' and the `paper` preset's
# beside them.

# %%
import json

my_guess = None  # your prediction: env steps of one ddpg_her run of `fast` in 600 s

runs = json.loads((repo_root() / "results" / "table1.json").read_text())["runs"]
push_runs = sorted(
    (run for run in runs if run["env_id"] == "FetchPush-v4" and run["budget_seconds"] == 600),
    key=lambda run: (run["preset"], run["algo"], run["seed"]),
)
print(f"your guess: {my_guess}")
for preset_name, algo in sorted({(run["preset"], run["algo"]) for run in push_runs}):
    steps = [run["env_steps"] for run in push_runs if (run["preset"], run["algo"]) == (preset_name, algo)]
    mean = sum(steps) / len(steps)
    print(
        f"{algo:>8} `{preset_name}`: {', '.join(f'{n:,}' for n in steps)} env steps in 600 s "
        f"({mean / 600:.0f} a second, {mean / 50:,.0f} episodes of 50 steps)"
    )

# %% [markdown]
# ## The task
#
# Change `ENV_ID` to any of the four tasks: the comparison below, the baseline's video
# and (with `TRAIN = True`) the live runs follow it. FetchReach learns in a minute or two;
# Push, PickAndPlace and Slide need much longer than a notebook cell, which is why the
# course ships their results and policies.

# %%
ENV_ID = "FetchPush-v4"

# %% [markdown]
# ## Train (homework: `TRAIN = True`)
#
# Both methods, one seed each, four minutes each. Your exercises drive both runs, so this
# is *your* DH² with cloning learning. With `TRAIN = False` this cell and the next do nothing.

# %%
from dh2_lite.course.implementation import implementation
from dh2_lite.demos.recording import record_episodes
from dh2_lite.plotting import plot_learning_curves
from dh2_lite.run.request import TrainRequest
from dh2_lite.run.training import train

results = {}
if TRAIN_HERE:
    budget = dict(steps=200) if SMOKE else dict(seconds=240)
    demos = record_episodes(
        ENV_ID, episodes=4 if SMOKE else 100, seed=0, noise=0.05, only_successful=True, progress=True
    )
    # Your exercises drive both runs: TD target, losses, Q-filter and soft update (2 and 4),
    # HER's relabelling (3), the demonstration mix (4.1) and the order of one update (7).
    yours = implementation().training_functions
    for algo in ("ddpg_her", "dh2_bc"):  # dh2_bc: DH² + Nair et al.'s cloning loss and Q-filter
        print(f"{algo}, seed 0:")
        results[algo] = train(
            TrainRequest(
                ENV_ID,
                algo,
                seed=0,
                demos=demos if algo == "dh2_bc" else None,
                preset="smoke" if SMOKE else "fast",
                **budget,
            ),
            progress=True,
            functions=yours,
        )
    plot_learning_curves(
        {f"{algo} (1 seed)": result.history for algo, result in results.items()},
        x="wall_seconds",
        title=ENV_ID,
    )
    plt.show()
else:
    print("TRAIN = False: nothing trained here. Set TRAIN = True in the parameters cell to train live.")

# %% [markdown]
# ## Measure
#
# `dh2_lite.tasks.evaluation.evaluate` runs the deterministic policy (no exploration noise)
# on seeded test episodes, the same for every agent.

# %%
from dh2_lite.tasks.envs import make_env
from dh2_lite.tasks.evaluation import evaluate

trained_success = {}
if results:
    test_env = make_env(ENV_ID)
    for algo, result in results.items():
        measured = evaluate(result.agent.act, test_env, episodes=5 if SMOKE else 50, seed=2_000_000)
        trained_success[algo] = measured["success_rate"]
        print(f"{algo:>9}: success {measured['success_rate']:.2f}, mean return {measured['mean_return']:.1f}")
    test_env.close()
else:
    print("nothing trained here to measure: the shipped Table 1 below is measured for you")

# %% [markdown]
# ## Across seeds: the course's Table 1
#
# One live seed per method is an anecdote, and three seeds of each would take 24 minutes
# here. `python -m dh2_lite reproduce` ran them for you: DDPG + HER, DH² and DH² with cloning
# with `fast` on every task (and DH² with `paper` on Reach and Push), three seeds each, all
# under the task's one wall-clock budget, each run then tested on
# 100 fresh episodes. It wrote `results/table1.json`, one row per run. Below, for
# `ENV_ID`: every seed's success (dots), their mean ± std (bar and line), and the paper's
# numbers (dashed). Compare two methods only under the same budget (the label under each
# column), and only where they had the same chance: a wall-clock budget buys what the machine
# gives, and the `dh2` `fast` rows ran later on a shared machine that gave them 45–81 % of the
# other `fast` rows' env steps, in the mean over seeds (`results/table1.md` lists each run's steps;
# lesson 06 prints them). With three
# seeds, look at the dots as much as at the bars: do the two
# methods' seeds overlap?

# %%
from dh2_lite.lessons.results import PAPER_TABLE_1, REPRODUCE_COMMAND, read_table1
from dh2_lite.plotting import plot_final_success

TABLE1 = repo_root() / "results" / "table1.json"
cells, note = read_table1(TABLE1)
ours = [cell for cell in cells if cell.env_id == ENV_ID]
if not cells:
    print(note)
elif not ours:
    print(f"no runs of {ENV_ID} in {TABLE1} yet: make them with  {REPRODUCE_COMMAND} --tasks {ENV_ID}")
else:
    for cell in ours:
        seeds = ", ".join(f"{value:.2f}" for value in cell.success_rates)
        under = f"{cell.algo} ({cell.preset}, {cell.budget_seconds:.0f} s)"
        print(f"{under:>28}: {cell.summary()}; per seed: {seeds}")
    paper = PAPER_TABLE_1[ENV_ID]
    print(f"{'paper':>28}: dh2 {paper['dh2']:.2f}, ddpg_her {paper['ddpg_her']:.2f}")
    plot_final_success(ours, paper=paper, title=f"{ENV_ID}: final success over seeds")
    plt.show()

# %% [markdown]
# ## Watch it
#
# The paper's DH² (`dh2`: the demonstration buffer, no cloning) as it ships for each task
# (`pretrained/`, trained with the `fast` preset; `python -m dh2_lite show TASK` does the
# same from a terminal, and `--algo dh2_bc` shows DH² with cloning), then the shipped
# baseline on `ENV_ID`, where one ships. Under each video: its success when it was
# recorded, on 100 held-out episodes (not those it was chosen on), and just now, on the
# few episodes you watched. Few
# episodes make a coarse measurement: with 3 of them, "just now" can only be 0, 0.33,
# 0.67 or 1.

# %%
from dh2_lite.lessons.showcase import show_policy
from dh2_lite.run.pretrained import shipped_policy
from dh2_lite.tasks.envs import FETCH_ENV_IDS

tasks = FETCH_ENV_IDS[:1] if SMOKE else FETCH_ENV_IDS  # smoke mode: one task, one tiny episode
shown = [(env_id, "dh2") for env_id in tasks] + [(ENV_ID, "ddpg_her")]
for env_id, algo in shown:
    policy = shipped_policy(env_id, algo)
    if not policy.exists():
        print(f"{algo} on {env_id}: no shipped policy ({policy.name} is not in pretrained/)")
        continue
    print(f"{algo} on {env_id} (shipped):")
    watched = show_policy(env_id, algo, episodes=1 if SMOKE else 3, size=64 if SMOKE else 320)
    recorded, episodes = watched["recorded_success"], watched["episodes"]
    print(
        f"    success when recorded {recorded:.2f} ({watched['recorded_episodes']} episodes), "
        f"just now {watched['success_now']:.2f} ({episodes} episode{'' if episodes == 1 else 's'})"
    )

# %% [markdown]
# With `TRAIN = True`, the agent this notebook trained (DH² with cloning, `dh2_bc`), on a
# test episode.

# %%
from dh2_lite.tasks.rendering import show_video
from dh2_lite.tasks.rollouts import render_episode

if results:
    print(f"dh2_bc on {ENV_ID}, trained here (success {trained_success['dh2_bc']:.2f} on the tests above):")
    size = 64 if SMOKE else 320
    video_env = make_env(ENV_ID, render_mode="rgb_array", width=size, height=size)
    show_video(
        render_episode(
            video_env, results["dh2_bc"].agent.act, seed=2_000_001, max_steps=10 if SMOKE else None
        ),
        fps=15,
    )
    video_env.close()
else:
    print("TRAIN = False: no agent was trained here")

# %% [markdown]
# ## What happens if…
#
# Each question changes one parameter. Guess first, then try it. The answers are in
# `solutions/lesson_answers.md`.
#
# 1. …`ENV_ID = "FetchReach-v4"`? Watch the table and the baseline's video.
# 2. …`TRAIN = True` and, in the training cell, `budget = dict(seconds=480)`, twice as
#    long, on FetchPush?
# 3. …the `show_policy` call plays `episodes=20`? Look at FetchSlide: how close is "just
#    now" to "when recorded" with 3 episodes, and with 20?


# %% [markdown]
# ## Check yourself
#
# Write your answers in `answers` below (a letter, or a number where asked) and run the cell:
# each is marked, with why and where to reread. The answers are in
# `dh2_lite/lessons/quiz_questions.json`; look only after trying.
#
# **1.** With `TRAIN = False` (class mode, full mode), what does the lesson train?
# - (a) nothing
# - (b) DH² and DDPG + HER on `ENV_ID`
# - (c) all four tasks, one seed each
#
# **2.** How does `preset("paper")` read §5.4's "a 4 layer network with 512 hidden units per layer"?
# - (a) four layers in all, 512 units wide
# - (b) four hidden layers of 512 units
# - (c) the library's three hidden layers of 128
#
# **3.** What test protocol does the DH² paper state for its success rates?
# - (a) 100 fresh test episodes per seed
# - (b) 10 test episodes at the end of every epoch
# - (c) none
#
# **4.** In the `fast` loop (4 episodes of 50 steps a cycle, 10 cycles an epoch), how many environment
# steps lie between two tests? *(a number)*

# %%
from dh2_lite.lessons.quiz import check

answers = {1: None, 2: None, 3: None, 4: None}  # your answers: a letter ("b") or a number
_ = check("05", answers)
