"""``train``, ``eval`` and ``render``: the learning engine on the command line."""

from __future__ import annotations

import argparse

from dh2_lite.checks import (
    check_at_least,
    check_output_file,
    check_seed,
    check_writable_folder,
    path_argument,
)
from dh2_lite.json_output import to_json
from dh2_lite.rl.config import ALGORITHMS
from dh2_lite.run.folder_layout import checkpoint_file
from dh2_lite.run.overrides import parse_overrides
from dh2_lite.run.request import TrainRequest
from dh2_lite.run.settings import PRESETS

FRAME_SIZES = (16, 2048)
"""``render --size``: smaller shows nothing; larger exceeds what an offscreen OpenGL buffer reliably holds."""


def add_subcommand(subparsers: argparse._SubParsersAction) -> None:
    train_parser = subparsers.add_parser("train", help="train ddpg, ddpg_her or dh2 on a Fetch task")
    train_parser.add_argument(
        "--env",
        required=True,
        help="FetchReach-v4, FetchPush-v4, FetchPickAndPlace-v4, FetchSlide-v4 (or BitFlipping-N)",
    )
    train_parser.add_argument(
        "--algo", default="ddpg_her", help=f"one of {', '.join(ALGORITHMS)} (default ddpg_her)"
    )
    train_parser.add_argument("--preset", default="fast", help=f"one of {', '.join(PRESETS)} (default fast)")
    train_parser.add_argument(
        "--demos", type=path_argument, help="demonstration file (.npz) for --algo dh2 or dh2_bc"
    )
    budget = train_parser.add_mutually_exclusive_group()
    budget.add_argument("--seconds", type=float, help="wall-clock budget of the whole run")
    budget.add_argument("--steps", type=int, help="environment-step budget of the whole run")
    train_parser.add_argument(
        "--target-success", type=float, help="stop once the test success rate reaches this"
    )
    train_parser.add_argument(
        "--confirm-episodes",
        type=int,
        metavar="N",
        help="with --target-success: stop only if N further test episodes confirm it (serial loop)",
    )
    train_parser.add_argument("--seed", type=int, default=0)
    train_parser.add_argument(
        "--out",
        type=path_argument,
        required=True,
        help="run directory: checkpoint.pt, replay_buffer.pt, metrics.jsonl/csv, curve.png",
    )
    train_parser.add_argument("--resume", action="store_true", help="continue the run saved in --out")
    train_parser.add_argument(
        "--snapshot-every",
        type=int,
        metavar="STEPS",
        help="keep a copy of checkpoint.pt every STEPS env steps in OUT/snapshots/, to choose among later "
        "(bench/make_pretrained.py --from-run OUT tests each)",
    )
    train_parser.add_argument("--device", help="cpu or cuda (default: cuda when present)")
    train_parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    train_parser.add_argument(
        "--workers",
        type=int,
        default=1,
        help="data-parallel ranks on this machine, started through torch's elastic launcher (default 1; "
        "across machines, use torchrun --nnodes ... -m dh2_lite train instead)",
    )
    train_parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="FIELD=VALUE",
        help="change one setting of the preset, e.g. --set her_k=8 --set hidden_sizes=256,256 (repeatable; "
        "the checkpoint records them)",
    )
    train_parser.set_defaults(func=run_train)

    eval_parser = subparsers.add_parser("eval", help="test a checkpoint's deterministic policy")
    eval_parser.add_argument(
        "--checkpoint",
        type=path_argument,
        required=True,
        help="a run's checkpoint.pt, or a shipped policy (pretrained/ENV-ALGO.json)",
    )
    eval_parser.add_argument("--episodes", type=int, default=100)
    eval_parser.add_argument("--seed", type=int, default=0, help="test episode i uses seed SEED + i")
    eval_parser.set_defaults(func=run_eval)

    render_parser = subparsers.add_parser("render", help="render a checkpoint's policy to an mp4 or gif")
    render_parser.add_argument(
        "--checkpoint",
        type=path_argument,
        required=True,
        help="a run's checkpoint.pt, or a shipped policy (pretrained/ENV-ALGO.json)",
    )
    render_parser.add_argument(
        "--out", type=path_argument, required=True, help="video file: video.mp4 or video.gif"
    )
    render_parser.add_argument("--episodes", type=int, default=3)
    render_parser.add_argument("--seed", type=int, default=0)
    render_parser.add_argument("--size", type=int, default=480, help="frame width and height in pixels")
    render_parser.set_defaults(func=run_render)


def train_request(args: argparse.Namespace) -> TrainRequest:
    """The ``TrainRequest`` that ``train``'s flags describe (``--set`` parsed into overrides)."""
    return TrainRequest(
        env_id=args.env,
        algo=args.algo,
        preset=args.preset,
        overrides=parse_overrides(args.set),
        seconds=args.seconds,
        steps=args.steps,
        target_success=args.target_success,
        confirm_episodes=args.confirm_episodes,
        seed=args.seed,
        demos=args.demos,
        out_dir=args.out,
        resume=args.resume,
        device=args.device,
        snapshot_every=args.snapshot_every,
    )


def run_train(args: argparse.Namespace) -> int:
    # Before any work, and before torch is loaded: a typo costs nothing. train() takes the checked
    # request as it is, and checks the folder once it holds its lock.
    request = train_request(args).check()
    from dh2_lite.run.distributed import check_workers, launch_local, launched_by_torchrun
    from dh2_lite.run.run_folder import RunFolder
    from dh2_lite.run.run_lock import check_not_in_use
    from dh2_lite.run.training import train

    check_workers(args.workers)
    if args.workers > 1 and not launched_by_torchrun():
        check_not_in_use(args.out)  # the launcher refuses early; rank 0 checks again under the lock
        check_writable_folder("[[out_dir]]", args.out)
        RunFolder(args.out).check_for(request)
        return launch_local(args.workers, args.argv)  # the same command, as N ranks
    result = train(request, progress=not args.no_progress)
    if result.history:
        last = result.history[-1]
        print(
            to_json(
                {
                    "stopped_because": result.stopped_because,
                    **{k: last[k] for k in ("wall_seconds", "env_steps", "updates", "success_rate")},
                    "checkpoint": str(checkpoint_file(args.out)),
                }
            )
        )
    return 0


def run_eval(args: argparse.Namespace) -> int:
    from dh2_lite.run.trained_policy import check_fits, load_agent
    from dh2_lite.tasks.envs import make_task_env
    from dh2_lite.tasks.evaluation import evaluate

    check_at_least("--episodes", args.episodes, 1)
    check_seed("--seed", args.seed)
    agent, metadata = load_agent(args.checkpoint)
    env = make_task_env(metadata["env_id"])
    check_fits(metadata, env, args.checkpoint)
    result = evaluate(agent.act, env, args.episodes, args.seed)
    print(to_json({"env_id": metadata["env_id"], "algo": metadata["algo"], **result}))
    return 0


def run_render(args: argparse.Namespace) -> int:
    from dh2_lite.run.trained_policy import check_fits, load_agent
    from dh2_lite.tasks.envs import make_task_env
    from dh2_lite.tasks.rendering import VIDEO_SUFFIXES, VideoFile
    from dh2_lite.tasks.rollouts import run_episode

    check_output_file("--out", args.out, VIDEO_SUFFIXES)
    check_at_least("--episodes", args.episodes, 1)
    check_at_least("--size", args.size, *FRAME_SIZES)
    check_seed("--seed", args.seed)
    agent, metadata = load_agent(args.checkpoint)
    env = make_task_env(metadata["env_id"], render_mode="rgb_array", width=args.size, height=args.size)
    try:
        check_fits(metadata, env, args.checkpoint)
        with VideoFile(args.out) as video:  # frames stream to the file as they are rendered
            for episode in range(args.episodes):
                run_episode(env, agent.act, args.seed + episode, render=True, on_frame=video.add)
    finally:
        env.close()  # frees the GL context now, not in a noisy __del__ at exit
    print(f"wrote {video.frames} frames of {metadata['algo']} on {metadata['env_id']} to {video.path}")
    return 0
