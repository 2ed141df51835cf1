# ---
# jupyter:
#   jupytext:
#     formats: ipynb,py:percent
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
# # Capstone project · Prioritised demonstrations, measured
#
# Exercise 6 wrote the four steps of prioritised sampling *within the demonstration buffer*:
# demonstration transition i is drawn with probability P(i) ∝ (|δ_i| + ε)^α and its row of the
# critic's loss is weighted by (N P(i))^(−β), normalised to mean 1 over the batch's
# demonstration rows (`dh2_lite/rl/prioritized.py` says why the mean and not PER's max). That is
# proportional prioritised experience replay (Schaul et al. 2016) applied to the demonstrations
# alone: the agent's own rows are still drawn uniformly, and the demonstrations keep their fixed
# share of every batch. It is the DH² paper's §6 future work ("prioritized sampling from human
# demonstrations data"); it is *not* DDPGfD's scheme (Vecerik et al. 2017), which prioritises one
# buffer of agent and demonstration transitions together.
#
# **The question.** Does prioritising the demonstrations change, for `dh2` on
# FetchPickAndPlace,
#
# 1. the time (in env steps) to a success level on the selection tests, or
# 2. the success on held-out test episodes at the end of a fixed budget?
#
# `dh2` is the paper's own method: DDPG + HER with demonstration transitions in every minibatch,
# and no cloning loss (`dh2_bc` adds Nair et al.'s cloning loss and Q-filter, which would blur what
# the sampling alone does).
#
# **This notebook is a skeleton.** It runs the experiment top to bottom: both arms, the same seeds
# and budget, tests during training, a held-out test, a figure, a table of seeds and a paired
# difference. The conclusions are yours to write, in the cells marked **TODO**. The rubric is
# [`capstone_rubric.md`](capstone_rubric.md). In smoke mode (`DH2_SMOKE=1`) every budget shrinks
# to a few hundred steps, so the numbers it prints measure nothing: it only checks that the
# pipeline runs. Run it in full mode for your report; the plan cell below prints how long that is.

# %%
# %matplotlib inline
import os
import statistics

import matplotlib.pyplot as plt
from IPython.display import Markdown, display

import dh2_lite  # first: picks MuJoCo's OpenGL backend before anything imports mujoco  # noqa: F401
from dh2_lite.course.implementation import implementation
from dh2_lite.demos.recording import record_episodes
from dh2_lite.experiments.table1_to_target import (
    REFERENCE_STEPS_PER_SECOND,
    REPORT_EPISODES,
    REPORT_SEED,
    SELECTION_EPISODES,
    time_to_target,
)
from dh2_lite.plotting import plot_mean_with_band
from dh2_lite.rl.prioritized import annealed_beta
from dh2_lite.run.collection import EVAL_SEED
from dh2_lite.run.request import TrainRequest
from dh2_lite.run.training import train
from dh2_lite.tasks.envs import make_env
from dh2_lite.tasks.evaluation import evaluate

# %% tags=["parameters"]
# Smoke mode shrinks every budget so the notebook runs in seconds (CI sets DH2_SMOKE=1).
SMOKE = os.environ.get("DH2_SMOKE", "0") == "1"

ENV_ID = "FetchPickAndPlace-v4"
ALGO = "dh2"  # the paper's method: demonstrations in every minibatch, no cloning
SEEDS = (0, 1, 2)  # the same seeds for both arms: each seed is one paired comparison
# The budget of every run, in env steps (not seconds: a busy machine then changes the wall-clock
# time, not the experiment). bench/bench_prioritized_demos.py gives this task the same number.
STEPS = 400 if SMOKE else 160_000
TARGET = 0.9  # the success level whose first reaching, on a selection test, is timed
PRESET = "smoke" if SMOKE else "fast"
# Tests during training (selection): episodes seeded EVAL_SEED + i, every epoch.
TEST_EPISODES = 2 if SMOKE else SELECTION_EPISODES
# The held-out test, once, after training: episodes seeded REPORT_SEED + i, never used to choose.
HELDOUT_EPISODES = 5 if SMOKE else REPORT_EPISODES
DEMO_EPISODES = 4 if SMOKE else 100

# %% [markdown]
# ## The design
#
# Two arms that differ in one setting, `demo_sampling`: **uniform** (the demonstrations drawn
# uniformly, as the DH² paper does) and **prioritised** (your exercise 6 draws them). Everything
# else is the same in both: the task, the method, the preset, the demonstrations, the budget in env
# steps, and the seeds. A seed sets the episodes, the exploration and the networks' first weights,
# so seed s of one arm and seed s of the other start alike, and their difference is one paired
# measurement.
#
# Two disjoint ranges of test episodes, so that no reported number was used to choose anything:
#
# * **selection**: the tests during training, every epoch, on episodes seeded `EVAL_SEED` + i.
#   The time to `TARGET` is read from these, and so is anything you tune.
# * **held-out**: one test of the policy at the end of the budget (the last one, not the best: the
#   best would be chosen on the selection tests' noise), on episodes seeded `REPORT_SEED` + i,
#   the range the course's Table 1 reports on.
#
# The next cell prints the plan and an estimate of its time.

# %%
ARMS = {"uniform": False, "prioritised": True}
assert len(SEEDS) >= 3 and len(set(SEEDS)) == len(SEEDS), "three different seeds or more"
runs = len(ARMS) * len(SEEDS)
print(
    f"{ALGO} on {ENV_ID}, preset {PRESET!r}:",
    f"{len(ARMS)} arms x {len(SEEDS)} seeds {list(SEEDS)} = {runs} runs",
)
print(f"budget: {STEPS:,} env steps per run; target success {TARGET}")
print(f"selection tests: {TEST_EPISODES} episodes (seeds {EVAL_SEED:,}+) every epoch")
print(f"held-out test: {HELDOUT_EPISODES} episodes (seeds {REPORT_SEED:,}+) after training")
estimate = runs * STEPS / REFERENCE_STEPS_PER_SECOND / 60
print(
    f"estimate: {estimate:.1f} minutes of training at {REFERENCE_STEPS_PER_SECOND:.0f} env steps/s "
    "(the fast preset's serial rate on FetchPush, one idle core of the 2-core reference machine), "
    "plus the tests"
)
if SMOKE:
    print("smoke mode: tiny budgets; the numbers below measure nothing")

# %% [markdown]
# ## Demonstrations
#
# One set, recorded once by the scripted demonstrator and handed to every run of both arms,
# recorded as the course's Table 1 records its own: successful episodes only, no action noise.

# %%
DEMO_SEED = 10_000  # the first seed of the demonstrations' episodes, apart from the two test ranges
demos = record_episodes(
    ENV_ID, episodes=DEMO_EPISODES, seed=DEMO_SEED, only_successful=True, progress=not SMOKE
)
print(f"{demos.num_episodes} successful demonstrations of {ENV_ID} (episode seeds from {DEMO_SEED:,})")

# %% [markdown]
# ## Train both arms, with your functions
#
# `implementation().training_functions` hands your exercises to the library: your TD target,
# losses and soft update (exercise 2), HER (3), the demonstration mix (4.1) and update (7) drive
# both arms, and your exercise 6 draws the prioritised arm's demonstrations and weighs their rows.
# A function you have not written falls back to the reference, with a note.
#
# The seeds go in the outer loop: a run stopped half-way has compared both arms on every seed it
# finished.

# %%
yours = implementation().training_functions
results = {arm: {} for arm in ARMS}  # arm -> seed -> TrainResult
for seed in SEEDS:
    for arm, prioritised in ARMS.items():
        print(f"{arm}, seed {seed}:")
        results[arm][seed] = train(
            TrainRequest(
                ENV_ID,
                ALGO,
                preset=PRESET,
                overrides={
                    "demo_sampling": "prioritized" if prioritised else "uniform",
                    "eval_episodes": TEST_EPISODES,
                },
                steps=STEPS,
                seed=seed,
                demos=demos,
            ),
            progress=not SMOKE,
            functions=yours,
        )
config = (
    TrainRequest(ENV_ID, ALGO, preset=PRESET, overrides={"demo_sampling": "prioritized"}, steps=STEPS)
    .config()
    .algorithm
)  # the priorities' settings are the algorithm's
updates = results["prioritised"][SEEDS[0]].history[-1]["updates"]
beta = annealed_beta(config.priority_beta0, updates, config.priority_beta_updates)
print(
    f"the prioritised runs end at beta = {beta:.2f} after {updates:,} updates (beta = 1 is full correction)"
)

# %% [markdown]
# ## The held-out test
#
# Each run's agent as the budget left it, tested once on the held-out episodes with the
# deterministic policy (`dh2_lite.tasks.evaluation.evaluate`, in this process: the agent is already
# in memory). Nothing is chosen on these episodes.

# %%
test_env = make_env(ENV_ID)
heldout = {
    arm: {
        seed: evaluate(result.agent.act, test_env, HELDOUT_EPISODES, REPORT_SEED)["success_rate"]
        for seed, result in by_seed.items()
    }
    for arm, by_seed in results.items()
}
test_env.close()
for arm, by_seed in heldout.items():
    print(f"{arm:>12}: held-out success per seed", {seed: round(value, 2) for seed, value in by_seed.items()})

# %% [markdown]
# ## The curves
#
# Success on the selection tests against env steps: each arm's mean over its seeds, the band from
# its lowest to its highest seed. Right: each seed's held-out success, the two arms of a seed
# joined by a line.

# %%
figure, (curves, paired) = plt.subplots(1, 2, figsize=(11, 3.8), gridspec_kw={"width_ratios": [2, 1]})
histories = {arm: [result.history for result in by_seed.values()] for arm, by_seed in results.items()}
plot_mean_with_band(histories, x="env_steps", ax=curves, title=f"{ENV_ID}, {ALGO}: selection tests")
curves.axhline(TARGET, color="grey", linestyle=":", linewidth=1, label=f"target {TARGET}")
curves.legend(fontsize=8)
names = list(ARMS)
for seed in SEEDS:
    paired.plot(names, [heldout[arm][seed] for arm in names], marker="o", color="grey", alpha=0.6)
    paired.annotate(f"seed {seed}", (1, heldout[names[1]][seed]), xytext=(6, 0), textcoords="offset points")
paired.set_ylim(-0.02, 1.02)
paired.set_ylabel(f"held-out success\n({HELDOUT_EPISODES} episodes)")
paired.set_title("held-out, per seed")
paired.grid(alpha=0.3)
figure.tight_layout()
plt.show()

# %% [markdown]
# ## Per seed
#
# Steps to target: the env steps of the first selection test at or above `TARGET` ("—": never,
# within the budget). Last test: the final selection test. Held-out: the test above.

# %%
per_seed = {
    arm: {
        seed: {
            "to_target": None
            if (hit := time_to_target(result.history, TARGET)) is None
            else hit["env_steps"],
            "last_test": result.history[-1]["success_rate"],
            "heldout": heldout[arm][seed],
        }
        for seed, result in by_seed.items()
    }
    for arm, by_seed in results.items()
}


def steps_text(value):
    return "—" if value is None else f"{value:,}"


lines = [
    "| seed | arm | steps to target | last selection test | held-out success |",
    "|---|---|---|---|---|",
]
for seed in SEEDS:
    for arm in ARMS:
        row = per_seed[arm][seed]
        cells = [
            str(seed),
            arm,
            steps_text(row["to_target"]),
            f"{row['last_test']:.2f}",
            f"{row['heldout']:.2f}",
        ]
        lines.append("| " + " | ".join(cells) + " |")
display(Markdown("\n".join(lines)))

# %% [markdown]
# ## The paired difference
#
# For each seed, prioritised minus uniform; then the mean of those differences and its standard
# error, the standard deviation of the differences over √(number of seeds). Steps to target are
# paired only over the seeds where both arms reached it: a seed where one arm never did is a
# censored measurement, to be reported, not dropped in silence.


# %%
def paired_difference(measure):
    """(seeds paired, per-seed differences, mean, standard error) of prioritised minus uniform."""
    seeds = [
        seed
        for seed in SEEDS
        if per_seed["prioritised"][seed][measure] is not None
        and per_seed["uniform"][seed][measure] is not None
    ]
    differences = [
        per_seed["prioritised"][seed][measure] - per_seed["uniform"][seed][measure] for seed in seeds
    ]
    if len(differences) < 2:
        return seeds, differences, None, None
    return (
        seeds,
        differences,
        statistics.fmean(differences),
        statistics.stdev(differences) / len(differences) ** 0.5,
    )


for measure, what, shown in (
    ("heldout", "held-out success", "{:+.2f}"),
    ("to_target", f"env steps to {TARGET}", "{:+,.0f}"),
):
    seeds, differences, mean, error = paired_difference(measure)
    if mean is None:
        print(f"{what}: fewer than two seeds where both arms have a value (seeds {seeds}); no standard error")
        continue
    each = ", ".join(shown.format(value) for value in differences)
    print(
        f"{what}, prioritised - uniform: {shown.format(mean)} (standard error {shown.format(error)[1:]}, "
        f"over seeds {seeds}); per seed: {each}"
    )
    if error > 0:
        print(f"    the mean is {abs(mean) / error:.1f} standard errors from 0")
    else:
        print("    the differences are all equal: their standard error is 0, and says nothing of the noise")

# %% [markdown]
# ## TODO: your conclusion
#
# Write it here, in your own words, with the numbers the cells above printed (copy them from the
# output; do not round them into something they are not).
#
# 1. **The claim.** For each of the two measures: is the mean paired difference within about two
#    standard errors of 0 (within seed noise) or beyond it? Say which, with the mean, the standard
#    error and the number of seeds. Two standard errors is a rule of thumb (the course's bench uses
#    it); with three seeds the standard error is itself a rough estimate, so a difference just past
#    it is weak evidence. "No difference found" is a result; "no difference" is not what it says.
# 2. **What it is.** Name what you measured: proportional PER *within the demonstration buffer*,
#    on `dh2`, on one task, at one budget. Not DDPGfD, not PER over the whole replay buffer.
# 3. **The censored seeds.** Did every run reach `TARGET`? If not, what does the steps-to-target
#    difference leave out?
#
# TODO: your conclusion.

# %% [markdown]
# ## TODO: what could change the answer
#
# Name what this experiment holds fixed and could matter: the budget (how far β got, printed after
# training), α, the number of seeds, the number of held-out episodes (the standard error of one
# seed's held-out success from its episodes alone is about √(p(1 − p) / episodes)), the task. Say
# which one you would vary next, and what result would change your conclusion.
#
# TODO: your discussion.
