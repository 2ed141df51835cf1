"""Loops of the grading tests that call a student's function thousands of times, run where it runs.

Exercise 1's convergence test calls ``q_learning_update`` about 9,000 times. Each call from the
grader to the submission's worker is a round trip (``course.remote_module``), 2.6 s for the test,
so the loop itself runs in the worker (``RemoteModule.driven``), which imports this module by name
(the test folder is on its path): one round trip. Only the final table comes back, as data, and
the grader judges it. Running the loop there gives a submission nothing it did not have: its own
function could as well return any table it likes.

Not a test module (no ``test_`` prefix); it imports no torch.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from dh2_lite.lessons.tabular import MAZE
from dh2_lite.tasks.toy_envs import GridWorld


def q_learning_on_the_maze(
    q_learning_update: Callable[..., np.ndarray], episodes: int, seed: int, alpha: float, gamma: float
) -> np.ndarray:
    """``episodes`` ε-greedy episodes (ε = 0.3, at most 200 steps each) on lesson 1's maze, the
    table updated by ``q_learning_update`` after every step; the final (S, A) table."""
    env = GridWorld(MAZE)
    rng = np.random.default_rng(seed)
    Q = np.zeros((env.n_states, env.n_actions))
    for _ in range(episodes):
        state, done, steps = env.reset(), False, 0
        while not done and steps < 200:
            action = int(rng.integers(env.n_actions)) if rng.random() < 0.3 else int(np.argmax(Q[state]))
            next_state, reward, done = env.step(action)
            Q = q_learning_update(Q, state, action, reward, next_state, done, alpha, gamma)
            state, steps = next_state, steps + 1
    return Q
