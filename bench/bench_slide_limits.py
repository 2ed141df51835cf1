"""What limits FetchSlide: where a policy's episodes fail, by goal distance and by failure kind.

    python bench/bench_slide_limits.py         # the shipped dh2, dh2_bc and ddpg_her, and the expert
    python bench/bench_slide_limits.py --policy runs/x/checkpoint.pt --episodes 200
    python bench/bench_slide_limits.py --clone 3000   # also: behaviour cloning alone, 3,000 updates
    python bench/bench_slide_limits.py --policy pretrained/FetchSlide-v4-dh2.json \\
        --demos runs/table1/demos-FetchSlide-v4.npz   # its actions beside the planner's

For each policy it plays ``--episodes`` fresh episodes (seeds 3,000,000 and up, so
neither training nor the usual tests saw them) and sorts every episode into one kind:

* ``success``: the puck stopped within the 5 cm goal radius;
* ``untouched``: the puck never moved 2 cm: the policy did not reach it, or missed it;
* ``short`` / ``long``: the puck stopped short of the goal or slid past it, measured
  along the line from its start to the goal (more than 5 cm off along it);
* ``aside``: it went the right distance but too far to one side.

It prints success by initial puck-goal distance (bins of 10 cm) and the share of each
failure kind, which says which fix would pay most: a policy that leaves most pucks
``untouched`` needs exploration or demonstrations, one that leaves them ``short`` needs
a harder push than it has learned (or than the arm can give), ``aside`` needs aim.

It also counts, for near goals (under ``FAR`` m) and far ones, the steps of an episode whose
planar action is at full strength (``|a_xy| > 0.9``: close to the largest move an action asks for)
the gripper's speed in the step it first moves the puck, and the puck's launch speed (its fastest
move in one step), and ``--demos FILE`` gives the same for
a demonstration file's episodes: whether a policy that stops short holds back (the action penalty
``action_l2`` pulls actions toward zero), or moves hard and still strikes the puck more softly.
"""

from __future__ import annotations

import argparse
from collections import Counter
from pathlib import Path

import numpy as np

from dh2_lite.demos.scripted_experts import make_expert
from dh2_lite.tasks.envs import make_env
from dh2_lite.tasks.rollouts import run_episode

ENV_ID = "FetchSlide-v4"
SEED = 3_000_000
GOAL_RADIUS = 0.05
"""FetchSlide's ``distance_threshold``: success is the puck within 5 cm of the goal."""
BINS = (0.0, 0.3, 0.4, 0.5, 0.6, 0.7, 1.0)
"""Edges of the puck-to-goal distance bins, in metres (goals lie 0.3–0.6 m or so away)."""
FAR = 0.6
"""Goals at least this far (m) from the puck's start count as far in the action counts."""
FULL_STRENGTH = 0.9
"""A planar action (x, y) of at least this norm counts as full strength (the actions lie in [-1, 1])."""


def full_strength_steps(actions: np.ndarray) -> np.ndarray:
    """Per episode, the steps whose planar action is at full strength: ``actions`` (N, T, A) → (N,)."""
    return (np.linalg.norm(actions[:, :, :2], axis=2) > FULL_STRENGTH).sum(axis=1)


def launch_speed(pucks: np.ndarray) -> np.ndarray:
    """Per episode, the puck's fastest planar move in one step (m per step): ``pucks`` (N, T+1, 3) → (N,).
    How hard it was struck: the puck only slows once it slides free."""
    return np.linalg.norm(np.diff(pucks[:, :, :2], axis=1), axis=2).max(axis=1)


def gripper_speed_at_contact(grippers: np.ndarray, pucks: np.ndarray) -> np.ndarray:
    """Per episode, the gripper's planar move (m per step) in the step the puck first moves 1 mm, NaN
    where it never does: ``grippers`` and ``pucks`` (N, T+1, 3) positions → (N,). A strike meets the
    puck fast; a push from close by meets it slowly."""
    puck_moves = np.linalg.norm(np.diff(pucks[:, :, :2], axis=1), axis=2) > 0.001  # (N, T)
    gripper_moves = np.linalg.norm(np.diff(grippers[:, :, :2], axis=1), axis=2)
    first = puck_moves.argmax(axis=1)
    speed = gripper_moves[np.arange(len(first)), first]
    return np.where(puck_moves.any(axis=1), speed, np.nan)


def print_strength(
    distances: np.ndarray, actions: np.ndarray, pucks: np.ndarray, grippers: np.ndarray
) -> None:
    """For the near and the far episodes: the mean full-strength steps, the gripper's speed when it
    meets the puck and the puck's launch speed. ``distances`` (N,), ``actions`` (N, T, A), ``pucks``
    and ``grippers`` (N, T+1, 3) positions (the gripper's are the observation's first three)."""
    steps, speed = full_strength_steps(actions), launch_speed(pucks)
    contact = gripper_speed_at_contact(grippers, pucks)
    for name, inside in (("near", distances < FAR), ("far", distances >= FAR)):
        if inside.any():
            print(
                f"  {name} goals ({inside.sum()} episodes): {steps[inside].mean():.1f} steps at full "
                f"strength (|a_xy| > {FULL_STRENGTH}); the gripper met the puck at "
                f"{np.nanmean(contact[inside]):.3f} m/step; the puck launched at "
                f"{speed[inside].mean():.3f} m/step"
            )


def failure_kind(puck: np.ndarray, goal: np.ndarray) -> str:
    """Sort one episode by its puck's path: ``puck`` (T+1, 3) positions, ``goal`` (3,)."""
    start, end = puck[0, :2], puck[-1, :2]
    if np.linalg.norm(end - goal[:2]) < GOAL_RADIUS:
        return "success"
    if np.linalg.norm(puck[:, :2] - start, axis=1).max() < 0.02:
        return "untouched"
    line = goal[:2] - start
    length = float(np.linalg.norm(line))
    along = float((end - start) @ line) / length  # how far the puck went toward the goal
    if along < length - GOAL_RADIUS:
        return "short"
    if along > length + GOAL_RADIUS:
        return "long"
    return "aside"


def measure(name: str, policy_for_episode, episodes: int) -> None:
    """Play the episodes, then print success per distance bin and the failure kinds."""
    env = make_env(ENV_ID)
    distances, kinds, actions, pucks, grippers = [], [], [], [], []
    for i in range(episodes):
        episode = run_episode(env, policy_for_episode(), SEED + i)
        puck = episode.achieved_goal  # FetchSlide's achieved goal is the puck's position
        distances.append(float(np.linalg.norm(episode.desired_goal[0, :2] - puck[0, :2])))
        kinds.append(failure_kind(puck, episode.desired_goal[0]))
        actions.append(episode.action)
        pucks.append(puck)
        grippers.append(episode.observation[:, :3])  # Fetch's observation starts with the gripper's position
    env.close()
    distances, kinds = np.array(distances), np.array(kinds)
    counts = Counter(kinds.tolist())
    print(f"\n{name}: success {counts['success'] / episodes:.2f} on {episodes} fresh episodes")
    print("  " + ", ".join(f"{kind} {counts[kind] / episodes:.2f}" for kind in
                           ("untouched", "short", "long", "aside")))  # fmt: skip
    for low, high in zip(BINS[:-1], BINS[1:]):
        inside = (distances >= low) & (distances < high)
        if inside.any():
            print(
                f"  goal {low:.1f}-{high:.1f} m away: {inside.sum():3d} episodes, "
                f"success {np.mean(kinds[inside] == 'success'):.2f}, "
                f"short {np.mean(kinds[inside] == 'short'):.2f}"
            )
    print_strength(distances, np.array(actions), np.array(pucks), np.array(grippers))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument(
        "--policy", type=Path, action="append", help="checkpoint.pt or pretrained .json (default: shipped)"
    )
    parser.add_argument(
        "--clone",
        type=int,
        metavar="UPDATES",
        help="also clone 100 scripted demonstrations (as reproduce records them) with this many updates",
    )
    parser.add_argument(
        "--demos", type=Path, help="also count the full-strength steps of a demonstration file's episodes"
    )
    args = parser.parse_args(argv)
    from dh2_lite.run.pretrained import shipped_policy
    from dh2_lite.run.trained_policy import load_agent

    if args.clone:
        from dh2_lite.demos.recording import record_episodes
        from dh2_lite.lessons.behaviour_cloning import train_behaviour_cloning
        from dh2_lite.run.settings import preset

        demos = record_episodes(ENV_ID, 100, seed=10_000, only_successful=True, progress=False)
        cloned = train_behaviour_cloning(
            ENV_ID, demos, preset("fast"), updates=args.clone, eval_every=args.clone
        )
        measure(f"behaviour cloning alone ({args.clone} updates)", lambda: cloned.agent.act, args.episodes)

    paths = args.policy or [shipped_policy(ENV_ID, algo) for algo in ("dh2", "dh2_bc", "ddpg_her")]
    print(f"{ENV_ID}, seeds from {SEED}")
    if args.demos:
        from dh2_lite.demos.demo_file import load_demonstrations

        demos = load_demonstrations(args.demos)
        distances = np.linalg.norm(demos.desired_goal[:, 0, :2] - demos.achieved_goal[:, 0, :2], axis=1)
        print(f"\n{args.demos}: {len(distances)} demonstrations, success {demos.success.mean():.2f}")
        print_strength(distances, demos.action, demos.achieved_goal, demos.observation[:, :, :3])
    if not args.policy:

        def fresh_expert():
            return make_expert(ENV_ID)

        measure("scripted expert", fresh_expert, args.episodes)
    for path in paths:
        agent, _ = load_agent(path)
        measure(str(path), lambda agent=agent: agent.act, args.episodes)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
