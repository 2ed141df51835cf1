"""``python -m dh2_lite show TASK``: watch a shipped policy at once, no training needed.

For a class with a projector: ``show`` loads the policy that ships in
``pretrained/`` for a task and algorithm, renders a few fresh episodes, says
how good the policy was when it was recorded (on 100 held-out episodes) and how
it did just now (on the rendered ones), and writes the video. From a notebook,
``show_policy`` also plays the video inline.
"""

from __future__ import annotations

import contextlib
import os

import numpy as np

from dh2_lite.errors import UserError

SHOW_SEED = 2_000_000
"""Rendered episodes use seeds from here: not the ones a policy was trained or measured on."""


def show_policy(
    env_id: str,
    algo: str = "dh2",
    episodes: int = 3,
    out: str | os.PathLike | None = None,
    size: int = 320,
    seed: int = SHOW_SEED,
    inline: bool | None = None,
    progress: bool = True,
) -> dict:
    """Render the shipped ``algo`` policy of ``env_id`` for ``episodes`` fresh episodes.

    Args:
        out: where the video goes (``.mp4`` or ``.gif``); None writes none.
        inline: play it in the notebook (default: when running in one).
        progress: a bar over the rendered episodes (a few seconds each at 320 × 320).

    Returns:
        ``{"env_id", "algo", "recorded_success", "recorded_episodes", "success_now",
        "episodes", "video"}``: the success recorded in the policy's JSON and the
        share of the rendered episodes that succeeded.
    """
    from dh2_lite.progress import progress_bar
    from dh2_lite.run.pretrained import load_policy, shipped_policy
    from dh2_lite.tasks.envs import make_task_env
    from dh2_lite.tasks.rendering import VideoFile, show_video
    from dh2_lite.tasks.rollouts import run_episode

    path = shipped_policy(env_id, algo)
    if not path.exists():
        from dh2_lite.run.pretrained import pretrained_dir

        shipped = sorted(p.stem for p in pretrained_dir().glob("*.json"))
        raise UserError(f"no shipped {algo} policy for {env_id}; shipped: {', '.join(shipped) or 'none'}")
    agent, description = load_policy(path)
    inline = _in_notebook() if inline is None else inline
    video = None if out is None else VideoFile(out)  # a name it cannot write is refused before rendering
    frames: list[np.ndarray] = []  # kept only to play inline when no file is written

    def on_frame(frame: np.ndarray) -> None:
        if video is not None:
            video.add(frame)  # streamed: a long video at a large size never sits in memory
        elif inline:
            frames.append(frame)

    env = make_task_env(env_id, render_mode="rgb_array", width=size, height=size)
    successes = []
    bar = progress_bar(progress, total=episodes, unit="episode", desc=f"rendering {algo} on {env_id}")
    try:
        with video if video is not None else contextlib.nullcontext():
            for episode in range(episodes):
                successes.append(
                    run_episode(env, agent.act, seed + episode, render=True, on_frame=on_frame).success
                )
                bar.update(1)
    finally:
        bar.close()
        env.close()
    if inline:
        show_video(frames if video is None else video.path)
    return {
        "env_id": env_id,
        "algo": algo,
        "recorded_success": description["success_rate"],
        "recorded_episodes": description["success_episodes"],
        "success_now": float(np.mean(successes)),
        "episodes": episodes,
        "video": None if video is None else str(video.path),
    }


def _in_notebook() -> bool:
    try:
        from IPython import get_ipython
    except ImportError:
        return False
    shell = get_ipython()
    return shell is not None and shell.__class__.__name__ == "ZMQInteractiveShell"


SHIPPED_COLUMNS = {
    "ddpg_her": "DDPG + HER (`ddpg_her`)",
    "dh2": "DH² (`dh2`)",
    "dh2_bc": "DH² with cloning (`dh2_bc`)",
}
"""The shipped methods, in the order the table sets them side by side."""


def shipped_against_paper_markdown() -> str:
    """A Markdown table: every shipped policy's success on its 100 report episodes (its JSON's
    ``success_rate``), with the paper's Table 1 number for its method in brackets and ", not
    reached" where it falls short. DH² with cloning is held to DH²'s number. The README quotes
    it, and a test keeps the two the same."""
    from dh2_lite.lessons.results import PAPER_TABLE_1
    from dh2_lite.run.pretrained import read_description, shipped_policy
    from dh2_lite.tasks.envs import FETCH_ENV_IDS

    lines = [
        "| task | " + " | ".join(SHIPPED_COLUMNS.values()) + " |",
        "|---|" + "---|" * len(SHIPPED_COLUMNS),
    ]
    for env_id in FETCH_ENV_IDS:
        cells = []
        for algo in SHIPPED_COLUMNS:
            path = shipped_policy(env_id, algo)
            if not path.exists():
                cells.append("none shipped")
                continue
            success = read_description(path)["success_rate"]
            paper = PAPER_TABLE_1[env_id]["ddpg_her" if algo == "ddpg_her" else "dh2"]
            cells.append(f"{success:.2f} ({paper:.2f}{'' if success >= paper else ', not reached'})")
        lines.append(f"| {env_id.removesuffix('-v4')} | " + " | ".join(cells) + " |")
    return "\n".join(lines)
