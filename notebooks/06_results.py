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
# # 06 · Results: the paper's Table 1 and ours
#
# The paper reports success rates of DH² ("our method") and DDPG + HER (the baseline) on
# the four Fetch tasks (Table 1), without saying at which point of training, or whether each
# is a last or a best test. Beside them, two tables we measured with this library, both
# shipped with the course:
#
# * first, the paper's experiment as a race: each method trained until it reaches the
#   paper's number, and how long that took (`results/table1_to_target.json`, written by
#   `python -m dh2_lite reproduce --to-target`, many hours of compute, resumable);
# * then, what a class sees in one lesson: every cell (a task, an algorithm, a preset)
#   trained with three seeds under the task's one wall-clock budget of minutes on a 2-core
#   machine, each run's last policy (not its best test) then tested on 100 fresh episodes,
#   other than the ten its training curve was tested on (`results/table1.json`, written by
#   `python -m dh2_lite reproduce`). If it is missing, only the paper's numbers are shown,
#   with the command that makes ours.
#
# Read the comparison with care: the paper does not state its training budget,
# number of seeds or evaluation protocol, and does not say which version of the tasks it
# used (probably the `-v1` tasks of mujoco-py, the ones of its time); we use the `-v4`
# tasks of gymnasium-robotics on MuJoCo 3. Our budgets are minutes on a
# 2-core laptop: our numbers say what each method reaches in that time, not in the end.
#
# **Time:** a few seconds in full mode on a 2-core laptop (measured: 5 s with
# `python bench/run_notebooks_full.py`, on the 2-core machine, idle (22 December 2026)); it trains
# nothing.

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
# ## First, time: how long each method takes to reach the paper's number
#
# The paper's claim is about speed: the demonstration buffer "results in increase in
# learning rate in the early stage of training" (§5.5). One number at one budget cannot
# show that. So `python -m dh2_lite reproduce --to-target` trains every method until its
# test success reaches the paper's Table 1 number for it (DH² with cloning aims at DH²'s),
# or a cap in env steps (5 min on Reach, 45 min on Push, 2 h on PickAndPlace and Slide, of one
# idle core at its preset's rate), and records when. Here, DH² is the paper's method (demonstrations
# in every minibatch, nothing else); DH² with cloning adds Nair et al. (2018)'s loss and
# Q-filter. A run stops at its first selection test (20 episodes during training) at or over
# the number, its *first crossing*, so the steps below are first crossings, and such a test
# overstates (the next cell prints by how much); the success it then reports is measured on 100
# *other* episodes. Budgets are
# env steps, so a run means the same on a busy machine; the time beside them is those
# steps at 361 steps/s, one serial `fast` run on one idle core of the 2-core reference
# machine (157 steps/s for the `paper` preset, whose networks are larger). Those minutes
# leave out the 20 selection episodes after every 2,000 steps: on the 2-core machine
# where that was measured, the tests took about a sixth of a cell's time
# (`docs/results.md`, Table 1 to the paper's number). A stricter stop waits until 100 further
# selection episodes confirm the crossing (`reproduce --to-target --confirm 100`,
# `results/table1_confirmed.md`, still training): on FetchPush it stopped the paper's DH² at
# 182,800, 190,000 and 186,000 steps (seeds 0–2; first crossings 138,800, 120,000 and
# 132,000), held-out 0.93, 0.97 and 0.97; on FetchPickAndPlace at 126,000, 156,000 and 122,000
# (first crossings 106,000, 146,000 and 102,000), held-out 0.92, 0.90 and 0.86. The sentences
# below are written from `results/table1_to_target.json`, so they say what the table holds,
# including what is not measured yet.

# %%
from dh2_lite.experiments.table1_to_target import read_rows
from dh2_lite.experiments.to_target_reports import (
    cloning_sentences,
    headline_sentences,
    stopping_test_sentence,
    table_to_target_markdown,
)

TO_TARGET = repo_root() / "results" / "table1_to_target.json"
to_target_rows = read_rows(TO_TARGET)
for sentence in headline_sentences(to_target_rows):
    print(sentence)
stopping = stopping_test_sentence(to_target_rows)
if stopping:  # why the sentences above quote the held-out episodes, not the test a run stopped on
    print("\n" + stopping)
print("\nWhat cloning adds to the demonstration buffer (the seeds that reached DH²'s number):")
for sentence in cloning_sentences(to_target_rows):
    print(sentence)

# %%
from IPython.display import Image, Markdown, display

if to_target_rows:
    display(Markdown(table_to_target_markdown(to_target_rows)))
    display(Image(filename=str(TO_TARGET.with_suffix(".png"))))
else:
    print(f"{TO_TARGET} does not exist yet: make it with  python -m dh2_lite reproduce --to-target")

# %% [markdown]
# ### What would you see if… a policy at 0.8 were tested on 20 episodes?
#
# Guess before you run the next cell: a policy whose true success rate is 0.8 is tested on 20
# fresh episodes, as a selection test does. By how much does that test's reading typically miss
# 0.8: what is its standard deviation? Write it in `my_guess`. The cell works it out, draws
# 10,000 such tests, then reads the real stops of `results/table1_to_target.json`: how far each
# run's stopping test lay from its 100 held-out episodes.

# %%
import numpy as np

my_guess = None  # your prediction: the standard deviation of a 20-episode test at p = 0.8

p, n = 0.8, 20
tests = np.random.default_rng(0).binomial(n, p, size=10_000) / n
print(f"your guess: {my_guess}")
print(
    f"√(p(1 − p)/n) = {np.sqrt(p * (1 - p) / n):.3f}; 10,000 tests drawn: std {tests.std():.3f}, "
    f"{np.mean(tests <= 0.7):.0%} of them at 0.70 or below, {np.mean(tests >= 0.9):.0%} at 0.90 or above"
)
gaps = np.array(  # the stopping test (the curve's last) minus the held-out success; FetchReach sits at 1.0
    [
        row["curve"][-1][2] - row["heldout_success"]
        for row in to_target_rows
        if row["reached"] and row["env_id"] != "FetchReach-v4" and row["curve"]
    ]
)
if gaps.size:
    noise = np.sqrt(p * (1 - p) / n + p * (1 - p) / 100)  # both tests' noise, at p = 0.8
    print(
        f"{gaps.size} real stops: stopping test − held-out {gaps.mean():+.3f} in the mean, "
        f"std {gaps.std():.3f} (test noise alone, 20 and 100 episodes at p = 0.8: {noise:.3f})"
    )

# %% [markdown]
# ## Trained on: the policies that ship, against the paper
#
# A run stops at its first 20-episode test at the paper's number, and that test is a lucky
# draw more often than not (the sentence above measures by how much). Trained on past that
# stop, a run can reach the paper's number on episodes it was never chosen on. Several of the
# policies in `pretrained/` are such runs' best kept moments (`train --snapshot-every`;
# `docs/results.md` says how each one was made), and every one was chosen on one range of test
# episodes and reported on another. Their success on those 100 report episodes, with the
# paper's Table 1 number in brackets (DH² with cloning is held to DH²'s), read from each
# policy's JSON:

# %%
from dh2_lite.lessons.showcase import shipped_against_paper_markdown

display(Markdown(shipped_against_paper_markdown()))

# %% [markdown]
# ## The table at one budget: what a class sees in one lesson
#
# Ours is the mean ± standard deviation over seeds (n in brackets), one row per task and
# budget. `fast` is the preset that learns fastest on a laptop; `paper` is the paper's
# stated settings (§5.3–5.4, read as `dh2_lite/run/settings.py` says, with the library's choices
# where the paper is silent, and HER's future strategy where its §3.3 describes `final`), run for
# DH² only. The `dh2` `fast` column was trained ten days after the others (22 December 2026), on a
# shared machine, and reached fewer env steps under the same budget (the cell prints each cell's
# steps and machine): it is understated beside them. The first table compares by steps.

# %%
import json

from IPython.display import Markdown, display

from dh2_lite.lessons.results import PAPER_TABLE_1, read_table1

TABLE1 = repo_root() / "results" / "table1.json"
cells, note = read_table1(TABLE1)
print(note)
COLUMNS = [("dh2", "fast"), ("ddpg_her", "fast"), ("dh2_bc", "fast"), ("dh2", "paper")]

rows = [
    "| task | budget | paper: DH² | paper: DDPG + HER | ours: DH² `fast` | ours: DDPG + HER `fast` "
    "| ours: DH² with cloning `fast` (the course's variant) | ours: DH² `paper` |",
    "|---|---|---|---|---|---|---|---|",
]
for env_id, paper in PAPER_TABLE_1.items():
    ours = {(c.budget_seconds, c.algo, c.preset): c for c in cells if c.env_id == env_id}
    for budget in sorted({budget for budget, _, _ in ours}) or [None]:
        measured = [ours.get((budget, algo, preset)) for algo, preset in COLUMNS]
        rows.append(
            f"| {env_id} | {'—' if budget is None else f'{budget:.0f} s'} "
            f"| {paper['dh2']:.2f} | {paper['ddpg_her']:.2f} | "
            + " | ".join("—" if cell is None else cell.summary() for cell in measured)
            + " |"
        )
display(Markdown("\n".join(rows)))

# A wall-clock budget buys as many steps as the machine gives: the env steps each cell reached, and
# on which machine, say whether two columns had the same chance.
table_rows = json.loads(TABLE1.read_text())["runs"] if TABLE1.is_file() else []
reached: dict[tuple, list[int]] = {}
for row in table_rows:
    reached.setdefault((row["env_id"], row["budget_seconds"], row["algo"], row["preset"]), []).append(
        row["env_steps"]
    )
for (env_id, budget, algo, preset), steps in sorted(reached.items()):
    print(f"{env_id} {budget:.0f} s {algo} {preset}: {min(steps):,}–{max(steps):,} env steps")
print("machines:", "; ".join(sorted({row["machine"] for row in table_rows})))

# %% [markdown]
# ## At the same budget, seed by seed
#
# The mean hides how much three seeds disagree, so each seed is a dot; the bar is the
# mean and the line ± one standard deviation. The dashed lines are the paper's numbers.
# Each column is labelled with its preset and budget: compare columns of one panel, never
# across panels.

# %%
from dh2_lite.plotting import plot_final_success

fig, axes = plt.subplots(1, len(PAPER_TABLE_1), figsize=(3.6 * len(PAPER_TABLE_1), 3.8), sharey=True)
for ax, (env_id, paper) in zip(axes, PAPER_TABLE_1.items()):
    plot_final_success([c for c in cells if c.env_id == env_id], paper=paper, ax=ax, title=env_id)
for ax in axes[1:]:
    ax.set_ylabel("")
fig.tight_layout()
plt.show()

# %% [markdown]
# ## Over time: `results/table1.png`
#
# `reproduce` also draws how each cell got there: success against wall-clock minutes per
# task, the mean over seeds as a line and the band from the lowest to the highest seed.
# Those curves come from the 10-episode tests during training, so they are noisier than
# the table's 100-episode numbers, and the `dh2` `fast` curves' minutes are the shared machine's
# (above). Look for where a method takes off, and whether it was still climbing when its budget
# ran out: then a longer budget would change the table.

# %%
from IPython.display import Image

from dh2_lite.lessons.results import REPRODUCE_COMMAND

FIGURE = TABLE1.with_name("table1.png")
if FIGURE.is_file():
    display(Image(filename=str(FIGURE)))
else:
    print(f"{FIGURE} does not exist yet: make it with  {REPRODUCE_COMMAND}")

# %% [markdown]
# ## What to take away
#
# * DDPG alone fails on sparse rewards (lesson 02b); HER's relabelled goals give its
#   critic successes to learn from (03).
# * Demonstrations mixed into every batch (the paper's DH², `dh2`; 04) should help most
#   where even reaching *some* goal needs a skill random exploration rarely finds: grasping
#   in PickAndPlace, where the paper's gap is largest. Check in the panels whether that is
#   where ours is largest too. The course's variant adds Nair et al.'s Q-filtered cloning
#   term (`dh2_bc`): compare it with `dh2` to see what cloning adds, which the paper does
#   not measure.
# * A gap means something only if the seeds agree: when every DH² seed is above every
#   baseline seed, three seeds are convincing; when the dots overlap, they are not.
# * The `paper` column trains the paper's stated settings, with the same library additions as
#   `fast` (HER's `future` strategy, the normalisers, return clipping, the action penalty):
#   beside `fast`, under the same budget, it shows what `fast`'s faster hyperparameters are
#   worth on a laptop, not what the additions are.
# * Whether our numbers match the paper's depends on budgets the paper does not report:
#   look at the curves, not only the final column.
#
# The next cell writes what our table says, task by task.


# %%
def seeds_ahead(a, b):
    """Whether every seed of ``a`` is above every seed of ``b``."""
    return min(a.success_rates) > max(b.success_rates)


by_key = {(c.env_id, c.budget_seconds, c.algo, c.preset): c for c in cells}
NAMES = {"dh2": "DH²", "dh2_bc": "DH² with cloning"}
compared = 0
for algo in ("dh2", "dh2_bc"):  # the paper's method beside the paper's gap first, then the course's variant
    for method in [c for c in cells if (c.algo, c.preset) == (algo, "fast")]:
        baseline = by_key.get((method.env_id, method.budget_seconds, "ddpg_her", "fast"))
        if baseline is None:
            continue
        compared += 1
        if seeds_ahead(method, baseline):
            verdict = f"{NAMES[algo]} ahead, every seed above every baseline seed"
        elif seeds_ahead(baseline, method):
            verdict = f"the baseline ahead, every seed above every seed of {NAMES[algo]}"
        else:
            verdict = "the seeds overlap: no clear winner from these seeds"
        paper = PAPER_TABLE_1[method.env_id]
        beside = (
            f"the paper's DH² − DDPG + HER {paper['dh2'] - paper['ddpg_her']:+.2f}"
            if algo == "dh2"
            else "a variant the paper has no row for"
        )
        print(
            f"{method.env_id}, {method.budget_seconds:.0f} s, {NAMES[algo]} − DDPG + HER: {verdict} "
            f"(gap {method.mean - baseline.mean:+.2f}; {beside})"
        )
if not cells:
    print(note)
elif not compared:
    print("no task has DH² and DDPG + HER `fast` runs under one budget yet: nothing to compare")


# %% [markdown]
# ## Read the paper critically
#
# A paper is a source to check, not an oracle. The DH² paper has slips that a careful reader
# catches, and each one teaches something. They are quoted as our copy prints them, with their
# sections; our copy is a text conversion of the paper, so a slip could be the conversion's,
# but each reads as printed. Wherever the paper slips, the course follows the papers it builds on.
#
# 1. **Eq. 2's misplaced square (§4).** The critic loss is printed
#    $L = \frac1N\sum_i \big(y_i - Q(s_i, a_i\,|\,\theta^Q)^2\big)$, with the square on $Q$,
#    inside the bracket. That is not a squared error: its gradient in $Q$ is $-2Q$, whatever
#    $y$ is, so the target drops out and gradient descent pushes any $Q \neq 0$ away from 0
#    without bound. The loss meant is DDPG's (Lillicrap et al. 2015),
#    $\frac1N\sum_i \big(y_i - Q(s_i, a_i)\big)^2$: lesson 02's eq. 2 and exercise 2.2. The
#    next cell runs both.

# %%
import numpy as np

# Eq. 2 as printed, against the squared error: gradient descent on one Q value, target y = −5.
y, lr = -5.0, 0.1
q_squared_error = q_as_printed = 0.1
for _ in range(30):
    q_squared_error -= lr * -2 * (y - q_squared_error)  # d/dQ (y − Q)² = −2 (y − Q)
    q_as_printed -= lr * -2 * q_as_printed  # d/dQ (y − Q²) = −2 Q: y has dropped out
print(f"target y = {y}; after 30 steps from Q = 0.1:")
print(f"  (y − Q)², DDPG's loss:  Q = {q_squared_error:.2f}")
print(f"  (y − Q²), as printed:   Q = {q_as_printed:.1f}, and growing by a factor 1.2 a step")


# %% [markdown]
# 2. **The soft update without primes (§3.2.2).** "$\theta \leftarrow \tau\theta +
#    (1-\tau)\theta$ with $\tau \ll 1$" says $\theta \leftarrow \theta$: as printed it changes
#    nothing. The target's weights $\theta'$ belong on the left and in the second term,
#    $\theta' \leftarrow \tau\theta + (1-\tau)\theta'$ (Lillicrap et al. 2015, §3; exercise 2.4).
#    §4 drops the primes again: the target $y_i$ comes from "the target actor and critic
#    networks with weights $\theta^\mu$ and $\theta^Q$", the online networks' names, though
#    its eq. 1 has them right. Without the primes a reader cannot tell a target network from
#    the network it follows, and lesson 02 showed what losing the target networks costs.
# 3. **§3.3 reuses $r_0$.** The relabelled trajectory is printed
#    $\{(S_0, S', a_0, r_0, S_1), \dots, (S_n, S', a_n, r_n, S')\}$: the new goal $S'$ with the
#    rewards $r_t$ of the old goal $G$. HER recomputes the reward for the new goal (Andrychowicz
#    et al. 2017, Algorithm 1: $r' := r(s_t, a_t, g')$), as `recompute_rewards` does (exercise
#    3.4). With the old rewards a failed episode stays all −1 under its new goal too, and HER
#    adds no success at all; the next cell counts both ways. The same section calls the
#    start state and the final state both $S$, and promises "Non-zero rewards instead of −1
#    rewards": −1 is non-zero, and on Fetch a success is worth 0.

# %%
from dh2_lite.tasks.toy_envs import BitFlippingEnv

# §3.3 on random 8-bit episodes: each relabelled with its final state S', rewards kept or recomputed.
env = BitFlippingEnv(8)
rng = np.random.default_rng(0)
kept = recomputed = 0
EPISODES = 20 if SMOKE else 200
for seed in range(EPISODES):
    observation, _ = env.reset(seed=seed)
    achieved, goal = [observation["achieved_goal"]], observation["desired_goal"]
    for _ in range(env.max_episode_steps):
        observation, *_ = env.step(np.where(rng.random(env.n_bits) < 0.2, 1.0, -1.0))
        achieved.append(observation["achieved_goal"])
    achieved = np.array(achieved)  # (T + 1, n): achieved[t + 1] is the goal transition t achieves
    kept += int(np.sum(env.compute_reward(achieved[1:], goal) == 0))  # r_t of G, as §3.3 prints
    recomputed += int(np.sum(env.compute_reward(achieved[1:], achieved[-1]) == 0))  # r(s_t+1, S')
transitions = EPISODES * env.max_episode_steps
print(f"{transitions} relabelled transitions; those with reward 0, a success to learn from:")
print(f"  rewards kept, as §3.3 prints:  {kept} ({kept / transitions:.1%})")
print(f"  rewards recomputed, as HER:    {recomputed} ({recomputed / transitions:.1%})")


# %% [markdown]
# 4. **"Silver et al." credited with DDPG (§1).** "Silver et al [4] proposed Deep
#    Deterministic policy gradient for Continuous control". Silver et al. (2014) gave the
#    deterministic policy gradient (lesson 02). DDPG, "Continuous control with deep
#    reinforcement learning", is Lillicrap et al. (2015), as the paper's own §3.2.2 says. The
#    reference numbers slip too: HER is [22] in §1 and [23] in §3.3, the number §3.2.2 gives
#    Lillicrap et al. Credit can be checked: follow a citation to the paper it names before
#    repeating it.
# 5. **Batch norm to "unit mean" (§5.4).** "each feature is normalised across all the samples
#    in a minibatch to have unit mean and variance". Batch normalisation (Ioffe and Szegedy
#    2015) gives each feature zero mean and unit variance over the minibatch, then a learnt
#    scale and shift. The course's input normalisers (`rl.normalizer.RunningNormalizer`)
#    subtract the mean too.
# 6. **Which baseline? (Table 1, §5.5).** Table 1's column is "Baseline (DDPG + HER)", while
#    the text under it says "our method performed better than the baseline method or pure
#    DDPG", and the abstract compares "with baseline DDPG". DDPG with HER and DDPG without it
#    are different baselines, far apart on sparse rewards (lessons 02b and 03). The course takes
#    the table's header, `ddpg_her`, since the table holds the numbers.
#
# More to find, each checkable in the paper: §4 gives the actor "a single real value
# representing an action" (a Fetch action is 4 numbers, lesson 00); §5.4 names "'relu' and
# 'sigmoid'" output activations (a sigmoid lies in (0, 1), Fetch's actions in [−1, 1]; the
# course's actor ends in tanh, as DDPG's did); §4.1 samples "N random minibatches" of
# demonstrations, where §4 defines $N$ as the size of a minibatch (`preset("paper")` reads
# it as $N$ transitions, `dh2_lite/run/settings.py`).
#
# The next cell checks item 5 on a real batch-norm layer: each feature comes out with mean 0 over
# the minibatch, not 1.

# %%
import torch

batch_norm = torch.nn.BatchNorm1d(3)  # scale 1 and shift 0 at the start, as after construction
features = torch.randn(256, 3, generator=torch.Generator().manual_seed(0)) * 4.0 + 7.0
normalised = batch_norm(features)  # training mode: the minibatch's own mean and variance
print("per feature, over the minibatch of 256:")
print("  mean:", [round(value, 3) + 0.0 for value in normalised.mean(dim=0).tolist()])
print("  std: ", [round(value, 3) for value in normalised.std(dim=0, unbiased=False).tolist()])

# %% [markdown]
# ## What happens if…
#
# Each question changes one thing. Guess first, then try it. The answers are in
# `solutions/lesson_answers.md`.
#
# 1. …`reproduce` tested each run on `--eval-episodes 10` instead of 100? How far could
#    one seed's number move from the test alone?
# 2. …you run `python -m dh2_lite reproduce --tasks FetchReach-v4 --seconds 30` and rerun
#    this lesson? Where do the new runs appear in the table, and what happens to the
#    90-second row?


# %% [markdown]
# ## Check yourself
#
# Write your answers in `answers` below (a letter, or a number where asked) and run the cell:
# each is marked, with why and where to reread. The answers are in
# `dh2_lite/lessons/quiz_questions.json`; look only after trying.
#
# **1.** The paper's eq. 2 prints the critic loss as 1/N Σ (y_i − Q(s_i, a_i)²). What goes wrong?
# - (a) the target y drops out of the gradient, which pushes Q away from 0 without bound
# - (b) nothing: it is DDPG's mean squared error
# - (c) it averages over N where it should sum
#
# **2.** §3.2.2 prints the soft update as θ ← τθ + (1 − τ)θ. As printed, what does it do?
# - (a) copies the online network into the target
# - (b) moves the target network slowly towards the online one
# - (c) nothing: it changes no weight
#
# **3.** What is wrong with §3.3's relabelled trajectory {(S_0, S′, a_0, r_0, S_1), ...}?
# - (a) it takes the final state S′ as the new goal
# - (b) it keeps the old goal's rewards r_t instead of recomputing them for S′
# - (c) it stores the episode a second time
#
# **4.** Who proposed DDPG, "Continuous control with deep reinforcement learning"?
# - (a) Silver et al. (2014)
# - (b) Lillicrap et al. (2015)
# - (c) Andrychowicz et al. (2017)
#
# **5.** On how many fresh episodes does the course's Table 1 test each run's last policy? *(a
# number)*

# %%
from dh2_lite.lessons.quiz import check

answers = {1: None, 2: None, 3: None, 4: None, 5: None}  # your answers: a letter ("b") or a number
_ = check("06", answers)
