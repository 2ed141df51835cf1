"""The one list of the course's exercises: id, module, title, points, graded functions and their homes.

Everything that needs to know the exercises reads them here: which files a
submission holds (``implementation``), how points are counted (``grading``),
which markers and fixtures the grading tests have (``grading_plugin``).
Points are out of 100, weighted by the work each exercise asks
(``exercises/README.md`` says why).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Exercise:
    """One exercise: ``exNN`` and the ``exNN_<topic>.py`` file a student writes."""

    id: str
    """``ex01`` ... ``ex07``: the pytest marker of its grading tests and the fixture of its module."""
    module: str
    """The file a submission holds, without ``.py``: ``ex01_bellman``..."""
    title: str
    points: int
    functions: dict[str, str]
    """Each graded function, in exercise order → the library module holding its one definition."""
    may_call: tuple[str, ...] = ()
    """Graded functions of other exercises whose library definitions this exercise's functions may
    run (the exercise hands them in); any other library graded function run from a student's graded
    function fails its test, ``uses the reference`` (``course.reference_tripwire``)."""
    steps_optimizers: bool = False
    """Whether its graded functions step a torch optimiser they are handed (exercises 5 and 7): a
    step imports ``torch._dynamo`` (1.56 s), so the grader imports it once before its workers are
    forked (``course.worker_fork_server``) rather than each process on its own."""


EXERCISE_2 = ("td_target", "critic_loss", "actor_loss", "soft_update_")
"""Exercise 2's losses, which later exercises build on: their library versions may be run from them."""

EXERCISES: tuple[Exercise, ...] = (
    Exercise(
        "ex01",
        "ex01_bellman",
        "Bellman backup, value iteration, Q-learning",
        10,
        {
            "bellman_backup": "dh2_lite.lessons.tabular",
            "value_iteration_sweep": "dh2_lite.lessons.tabular",
            "q_learning_update": "dh2_lite.lessons.tabular",
        },
    ),
    Exercise(
        "ex02",
        "ex02_ddpg",
        "DDPG: TD target, critic and actor losses, soft update",
        15,
        {
            "td_target": "dh2_lite.rl.losses",
            "critic_loss": "dh2_lite.rl.losses",
            "actor_loss": "dh2_lite.rl.losses",
            "soft_update_": "dh2_lite.rl.losses",
        },
    ),
    Exercise(
        "ex03",
        "ex03_her",
        "HER: future goals, relabelling, rewards",
        20,
        {
            "relabel_mask": "dh2_lite.rl.her",
            "sample_future_indices": "dh2_lite.rl.her",
            "relabel_goals": "dh2_lite.rl.her",
            "recompute_rewards": "dh2_lite.rl.her",
        },
    ),
    Exercise(
        "ex04",
        "ex04_demos",
        "Demonstrations: batch mixing, BC loss, Q-filter",
        15,
        {
            "mix_batches": "dh2_lite.rl.demo_buffer",
            "q_filter": "dh2_lite.rl.losses",
            "bc_loss": "dh2_lite.rl.losses",
            "dh2_actor_loss": "dh2_lite.rl.losses",
        },
        EXERCISE_2,  # DH²'s actor loss adds to DDPG's (exercise 2), which the lesson imports
    ),
    Exercise(
        "ex05",
        "ex05_silent_bug",
        "Silent bug: a critic update that learns nothing",
        15,
        {"critic_update": "dh2_lite.lessons.classic_ddpg"},
        EXERCISE_2,  # the bug is in the shapes and the gradient's path, not in exercise 2's losses
        steps_optimizers=True,
    ),
    Exercise(
        "ex06",
        "ex06_prioritized",
        "Capstone: prioritised sampling from the demonstrations",
        15,
        {
            "sampling_probabilities": "dh2_lite.rl.prioritized",
            "sample_by_priority": "dh2_lite.rl.prioritized",
            "importance_weights": "dh2_lite.rl.prioritized",
            "updated_priorities": "dh2_lite.rl.prioritized",
        },
    ),
    Exercise(
        "ex07",
        "ex07_update",
        "The order of one update: critic step, frozen critic, actor step, soft update",
        10,
        {"update_step": "dh2_lite.rl.update_step"},
        # ``parts`` holds the losses ("every loss is already written"): the library's, in the tests
        (*EXERCISE_2, "q_filter", "bc_loss", "dh2_actor_loss"),
        steps_optimizers=True,
    ),
)
"""Every exercise, in course order."""

BY_ID: dict[str, Exercise] = {exercise.id: exercise for exercise in EXERCISES}
BY_MODULE: dict[str, Exercise] = {exercise.module: exercise for exercise in EXERCISES}
