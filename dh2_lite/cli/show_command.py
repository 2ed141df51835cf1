"""``show``: play a policy shipped in pretrained/ and write its video."""

from __future__ import annotations

import argparse
from pathlib import Path

from dh2_lite.checks import check_at_least, check_output_file, check_seed
from dh2_lite.lessons.showcase import SHOW_SEED, show_policy
from dh2_lite.tasks.envs import check_env_id


def run(args: argparse.Namespace) -> int:
    from dh2_lite.tasks.rendering import VIDEO_SUFFIXES

    check_env_id(args.env, toys=False)
    check_at_least("--episodes", args.episodes, 1, 100)
    check_at_least("--size", args.size, 16, 2048)
    check_seed("--seed", args.seed)
    out = args.out if args.out is not None else Path(f"{args.env}-{args.algo}.mp4")
    check_output_file("--out", out, VIDEO_SUFFIXES)
    shown = show_policy(
        args.env, args.algo, args.episodes, out, args.size, args.seed, inline=False, progress=args.progress
    )
    print(
        f"{args.algo} on {args.env}: recorded success {shown['recorded_success']:.2f} on "
        f"{shown['recorded_episodes']} held-out episodes; just now {shown['success_now']:.2f} on "
        f"{shown['episodes']}; video: {shown['video']}"
    )
    return 0


def add_subcommand(subparsers) -> None:
    parser = subparsers.add_parser(
        "show",
        help="render a policy shipped in pretrained/ (no training needed)",
        description="Render the shipped policy of a task, print its recorded and its measured success.",
    )
    parser.add_argument(
        "env", metavar="ENV", help="FetchReach-v4, FetchPush-v4, FetchPickAndPlace-v4, FetchSlide-v4"
    )
    parser.add_argument(
        "--algo",
        default="dh2",
        help="a shipped method: dh2 (default; the paper's DH²), dh2_bc (DH² with cloning) or ddpg_her",
    )
    parser.add_argument("--out", type=Path, help="the video (.mp4 or .gif; default ENV-ALGO.mp4)")
    parser.add_argument("--episodes", type=int, default=3, help="episodes to render (default 3)")
    parser.add_argument("--size", type=int, default=320, help="frame width and height (default 320)")
    parser.add_argument("--seed", type=int, default=SHOW_SEED, help="first episode's seed")
    parser.add_argument(
        "--no-progress", dest="progress", action="store_false", help="no progress bar over the episodes"
    )
    parser.set_defaults(func=run)
