"""Exercise 1: Bellman backup, value-iteration sweep, Q-learning update."""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest
from student_calls import call, drive
from tabular_runs import q_learning_on_the_maze

from dh2_lite.lessons.tabular import MAZE
from dh2_lite.tasks.toy_envs import GridWorld

pytestmark = pytest.mark.ex01


def two_state_mdp():
    """State 0: action 0 stays (r = −1), action 1 goes to state 1 (r = +2, terminal).

    State 1 absorbs (r = 0)."""
    next_state = np.array([[0, 1], [1, 1]])
    reward = np.array([[-1.0, 2.0], [0.0, 0.0]])
    done = np.array([[False, True], [True, True]])
    return next_state, reward, done


BACKUP_HINT = "index V with the (S, A) next_state table, V[next_state], and return an (S, A) array"
SWEEP_HINT = "back up every (s, a) as in 1.1, then take the max over the actions (axis 1)"
Q_HINT = (
    "Q is an (S, A) table, state and action are ints and done a bool: copy Q, then change Q[state, action]"
)


def shortest_path_lengths(env: GridWorld) -> np.ndarray:
    """Steps from every free cell to the goal, by breadth-first search backwards from it."""
    next_state, _, _ = env.model()
    distance = np.full(env.n_states, np.inf)
    distance[env.goal] = 0
    queue = deque([env.goal])
    while queue:
        target = queue.popleft()
        for s in range(env.n_states):
            if distance[s] == np.inf and not env.walls[s] and target in next_state[s]:
                distance[s] = distance[target] + 1
                queue.append(s)
    return distance


def test_bellman_backup_hand_computed(ex01):
    next_state, reward, done = two_state_mdp()
    V = np.array([10.0, 5.0])
    Q = call(ex01, "bellman_backup", BACKUP_HINT, V, next_state, reward, done, 0.9)
    # Q(0,0) = −1 + 0.9·V(0) = 8; Q(0,1) = 2 + 0 (terminal: no bootstrap); state 1 is terminal: 0.
    expected = np.array([[8.0, 2.0], [0.0, 0.0]])
    assert np.shape(Q) == (2, 2), (
        f"bellman_backup must return one value per (state, action), shape (S, A); got {np.shape(Q)}"
    )
    assert np.allclose(Q, expected), (
        f"bellman_backup gave {np.asarray(Q).tolist()}, expected {expected.tolist()}: "
        "Q(s,a) = r(s,a) + γ (1 − done) V(next_state[s,a]); a terminal transition adds no γ V term"
    )
    assert np.array_equal(V, [10.0, 5.0]), "bellman_backup must not modify V"


def test_bellman_backup_uses_next_state_value(ex01):
    # Three states in a ring, no terminals: Q(s, 0) = r + γ V(s + 1 mod 3).
    next_state = np.array([[1], [2], [0]])
    reward = np.array([[0.0], [1.0], [2.0]])
    done = np.zeros((3, 1), dtype=bool)
    V = np.array([100.0, 200.0, 300.0])
    Q = call(ex01, "bellman_backup", BACKUP_HINT, V, next_state, reward, done, 0.5)
    assert np.shape(Q) == (3, 1), (
        f"one value per (state, action): (S, A) = (3, 1), got {np.shape(Q)}: V[next_state] is (S, A) already "
        "(V at s, or a V[:, None] that broadcasts, is not)"
    )
    assert np.allclose(np.ravel(Q), [100.0, 151.0, 52.0]), (
        f"got {np.ravel(Q).tolist()}: the bootstrap term must use V at the NEXT state, V[next_state], not V "
        "at s"
    )


def test_value_iteration_sweep_hand_computed(ex01):
    next_state, reward, done = two_state_mdp()
    V = np.array([10.0, 5.0])
    V_new = call(ex01, "value_iteration_sweep", SWEEP_HINT, V, next_state, reward, done, 0.9)
    assert np.shape(V_new) == (2,), f"a sweep returns V of shape (S,), got {np.shape(V_new)}"
    assert np.allclose(V_new, [8.0, 0.0]), (
        f"got {np.asarray(V_new).tolist()}: V_new(s) = max over a of the backup Q(s, a)"
    )
    assert np.array_equal(V, [10.0, 5.0]), "value_iteration_sweep must not modify V"


def test_value_iteration_finds_shortest_paths(ex01):
    env = GridWorld(MAZE)
    next_state, reward, done = env.model()
    V = np.zeros(env.n_states)
    for _ in range(200):
        V = call(ex01, "value_iteration_sweep", SWEEP_HINT, V, next_state, reward, done, 1.0)
    distance = shortest_path_lengths(env)
    reachable = np.isfinite(distance)
    assert np.allclose(V[reachable], -distance[reachable]), (
        "with reward −1 per step and γ = 1, the converged V(s) must be minus the number of steps "
        f"to the goal; V at the start is {V[env.start]}, the shortest path is {distance[env.start]:.0f} steps"
    )


def test_value_iteration_sweep_is_a_contraction(ex01):
    rng = np.random.default_rng(0)
    S, A, gamma = 12, 3, 0.8
    next_state = rng.integers(0, S, size=(S, A))
    reward = rng.normal(size=(S, A))
    done = rng.random((S, A)) < 0.2
    for _ in range(20):
        V1, V2 = rng.normal(size=S) * 5, rng.normal(size=S) * 5
        T1 = np.asarray(call(ex01, "value_iteration_sweep", SWEEP_HINT, V1, next_state, reward, done, gamma))
        T2 = np.asarray(call(ex01, "value_iteration_sweep", SWEEP_HINT, V2, next_state, reward, done, gamma))
        assert T1.shape == (S,), f"a sweep returns V of shape (S,) = ({S},), got {T1.shape}"
        gap = np.abs(T1 - T2).max()
        assert gap <= gamma * np.abs(V1 - V2).max() + 1e-9, (
            "a Bellman sweep must be a γ-contraction: ||T V1 − T V2||∞ ≤ γ ||V1 − V2||∞"
        )


def test_q_learning_update_hand_computed(ex01):
    Q = np.array([[1.0, 2.0], [3.0, 5.0]])
    new_Q = call(ex01, "q_learning_update", Q_HINT, Q, 0, 1, -1.0, 1, False, 0.5, 0.9)
    assert np.shape(new_Q) == (2, 2), (
        f"q_learning_update returns the whole (S, A) table, got {np.shape(new_Q)}"
    )
    # target = −1 + 0.9 · max(3, 5) = 3.5; Q(0,1) = 2 + 0.5 · (3.5 − 2) = 2.75
    expected = np.array([[1.0, 2.75], [3.0, 5.0]])
    assert np.allclose(new_Q, expected), (
        f"got {np.asarray(new_Q).tolist()}, expected {expected.tolist()}: "
        "Q(s,a) += α (r + γ max_a' Q(s',a') − Q(s,a)), and only the entry (s, a) changes"
    )
    assert np.array_equal(Q, [[1.0, 2.0], [3.0, 5.0]]), (
        "q_learning_update must return a new table, not modify Q"
    )
    other = call(ex01, "q_learning_update", Q_HINT, Q.copy(), 0, 0, -1.0, 1, False, 0.5, 0.9)
    # target = −1 + 0.9 · max(3, 5) = 3.5 whichever action was taken; Q(0,0) = 1 + 0.5 · (3.5 − 1) = 2.25
    assert np.isclose(np.asarray(other)[0, 0], 2.25), (
        f"after action 0 Q(0,0) became {np.asarray(other)[0, 0]:.4f}, expected 2.25: the target bootstraps "
        "from the best next action, r + γ max_a' Q(s', a'), not from Q(s', a) of the action just taken"
    )


def test_q_learning_update_terminal_does_not_bootstrap(ex01):
    Q = np.array([[0.0, 0.0], [100.0, 100.0]])
    new_Q = call(ex01, "q_learning_update", Q_HINT, Q, 0, 0, 1.0, 1, True, 1.0, 0.9)
    assert np.shape(new_Q) == (2, 2), (
        f"q_learning_update returns the whole (S, A) table, got {np.shape(new_Q)}"
    )
    assert np.isclose(new_Q[0, 0], 1.0), (
        f"Q(0,0) became {new_Q[0, 0]}; when done is True the target is just r (nothing follows a terminal "
        "state)"
    )


def test_q_learning_converges_on_gridworld(ex01):
    env = GridWorld(MAZE)
    Q = drive(
        ex01, "q_learning_update", q_learning_on_the_maze, Q_HINT, episodes=300, seed=0, alpha=0.5, gamma=1.0
    )
    distance = shortest_path_lengths(env)
    assert np.isclose(Q[env.start].max(), -distance[env.start], atol=0.5), (
        f"after 300 ε-greedy episodes max_a Q(start, a) is {Q[env.start].max():.2f}, "
        f"expected about −{distance[env.start]:.0f} (minus the shortest path length)"
    )
