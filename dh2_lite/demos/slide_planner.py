"""A FetchSlide demonstrator that plans with the simulator: a privileged oracle.

The scripted ``SlideExpert`` strikes the puck from a formula (where a puck
sliding at a velocity stops) and succeeds about three times in four: small
errors in the contact and the arm's top speed send the puck short or wide.
``PlanningSlideExpert`` keeps its strike but chooses three of its settings per
episode, by trying them: at the episode's first step it copies the MuJoCo
state into a second environment, plays the whole strike there for each
candidate (run-up length, aim turned a few degrees, distance scaled a few per
cent), and then plays the best one for real. The search is coarse, then fine:
when no candidate of the coarse grid gets close enough, the aim is tried
degree by degree around the best one. Far goals need it: their strikes win
with a short run-up and an aim within a degree or two, where the coarse grid's
3-degree steps miss (``docs/results.md``, scripted demonstrators).

Like every expert of the course it is *privileged*: the others read the
object's position and velocity from the observation; this one also reads the
simulator's whole state and runs it ahead. A learner sees only what the
demonstrations record: the observations and actions of the episode played.
"""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np

from dh2_lite.demos.scripted_experts import SlideExpert

RUN_UPS = (0.08, 0.04, 0.12, 0.16, 0.22)
AIM_ANGLES_DEG = (0.0, -3.0, 3.0, -6.0, 6.0)
DISTANCE_SCALES = (1.0, 0.94, 1.06, 1.12, 1.2)
CANDIDATES = [
    {"run_up": run_up, "aim_angle": np.radians(angle), "distance_scale": scale}
    for run_up, angle, scale in itertools.product(RUN_UPS, AIM_ANGLES_DEG, DISTANCE_SCALES)
]
"""The coarse grid, the scripted expert's own settings first (125 in all; most episodes stop at the first)."""

FINE_AIM_STEPS_DEG = (-2.0, -1.0, 1.0, 2.0)
FINE_DISTANCE_SCALES = (0.9, 1.0, 1.1)
"""The fine search: the aim turned by these degrees from the coarse best, at these distance scales."""

GOOD_ENOUGH_M = 0.02
"""A candidate that stops the puck this close to the goal is taken at once (success is < 0.05 m)."""


def copy_simulation(source: Any, target: Any) -> None:
    """Make ``target``'s MuJoCo state (and goal) ``source``'s: two unwrapped Fetch envs of one task."""
    import mujoco

    for name in ("qpos", "qvel", "act", "mocap_pos", "mocap_quat", "qacc_warmstart"):
        getattr(target.data, name)[:] = getattr(source.data, name)
    target.data.time = source.data.time
    target.goal = source.goal.copy()
    mujoco.mj_forward(target.model, target.data)


class PlanningSlideExpert(SlideExpert):
    """``SlideExpert`` whose run-up, aim and distance are chosen per episode by simulating each.

    ``attach(env)`` hands it the environment it plays (to copy its state); without
    one it plays the scripted expert's own settings. ``steps`` is the episode length T.
    """

    def __init__(self, noise: float = 0.0, rng: np.random.Generator | None = None) -> None:
        super().__init__(noise, rng)
        self.env: Any = None
        self.simulator: Any = None
        self.horizon = 50

    def attach(self, env: Any) -> None:
        from dh2_lite.tasks.envs import make_env

        self.env = env
        self.simulator = make_env(env.spec.id)
        self.simulator.reset(seed=0)
        self.horizon = int(env.spec.max_episode_steps)

    def reset(self) -> None:
        super().reset()
        self.planned = False
        self.choose(CANDIDATES[0])

    def choose(self, settings: dict) -> None:
        for name, value in settings.items():
            setattr(self, name, value)

    def clean_action(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        if not self.planned and self.env is not None:
            self.planned = True
            self.choose(self.best_settings(observation))
        return super().clean_action(observation)

    def best_settings(self, observation: dict[str, np.ndarray]) -> dict:
        """The candidate whose simulated strike ends nearest the goal (the first good enough one):
        from the coarse grid, then, if none was good enough, from the fine aims around its best."""
        best, distance = self.nearest(CANDIDATES, observation)
        if distance >= GOOD_ENOUGH_M:
            finer = [
                {**best, "aim_angle": best["aim_angle"] + np.radians(step), "distance_scale": scale}
                for step, scale in itertools.product(FINE_AIM_STEPS_DEG, FINE_DISTANCE_SCALES)
            ]
            fine_best, fine_distance = self.nearest(finer, observation)
            if fine_distance < distance:
                best = fine_best
        return best

    def nearest(self, candidates: list[dict], observation: dict[str, np.ndarray]) -> tuple[dict, float]:
        """The candidate whose strike ends nearest the goal and that distance (m), stopping at the
        first good enough one."""
        best, best_distance = candidates[0], np.inf
        for settings in candidates:
            distance = self.simulate(settings, observation)
            if distance < best_distance:
                best, best_distance = settings, distance
            if distance < GOOD_ENOUGH_M:
                break
        return best, best_distance

    def simulate(self, settings: dict, observation: dict[str, np.ndarray]) -> float:
        """Final puck-to-goal distance (metres) of a whole strike with ``settings``, played in the copy."""
        simulator = self.simulator.unwrapped
        copy_simulation(self.env.unwrapped, simulator)
        trial = SlideExpert()
        trial.reset()
        for name, value in settings.items():
            setattr(trial, name, value)
        current = observation
        for _ in range(self.horizon):
            current, _, _, _, _ = simulator.step(trial.clean_action(current))
        return float(np.linalg.norm(current["achieved_goal"] - current["desired_goal"]))
