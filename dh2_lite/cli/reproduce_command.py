"""``reproduce``: train every cell of Table 1 (resumable), then write results/table1.*"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import shlex
import signal
import sys
from collections.abc import Iterator
from pathlib import Path

from dh2_lite.checks import check_at_least, check_positive, check_seed, check_writable_folder
from dh2_lite.choices import check_choice
from dh2_lite.errors import UserError
from dh2_lite.experiments.ten_minute_table import (
    DEFAULT_BUDGETS_S,
    plan,
    planned_seconds,
    read_table,
    run_cells,
    write_reports,
)
from dh2_lite.run.interrupts import CONTINUE_WITH
from dh2_lite.tasks.envs import FETCH_ENV_IDS


def _budgets(items: list[str]) -> dict[str, float]:
    budgets = dict(DEFAULT_BUDGETS_S)
    for item in items:
        name, equals, value = item.partition("=")
        try:
            seconds = float(value)
        except ValueError:
            seconds = -1.0
        if not equals or not (math.isfinite(seconds) and seconds > 0):
            raise UserError(
                f"--budget {item!r}: expected TASK=SECONDS with SECONDS a finite number > 0 "
                "(--seconds gives every task one budget)"
            )
        check_choice("task", name, budgets, f" (in --budget {item!r})")
        budgets[name] = seconds
    return budgets


def run(args: argparse.Namespace) -> int:
    from dh2_lite.rl.config import ALGORITHMS
    from dh2_lite.run.settings import PRESETS

    for task in args.tasks:
        check_choice("task", task, FETCH_ENV_IDS)
    for algo in args.algos:
        check_choice("algorithm", algo, ALGORITHMS)
    for name in args.presets or []:
        check_choice("preset", name, PRESETS)
    _check_mode(args)
    if args.seeds is None:
        args.seeds = list(TABLE_SEEDS)
    check_positive("--seconds", args.seconds)
    check_at_least("--parallel", args.parallel, 1)
    check_at_least("--confirm", args.confirm, 0, 10_000)
    check_at_least("--eval-episodes", args.eval_episodes, 1)
    for seed in args.seeds:
        check_seed("--seeds", seed)
    twice = sorted({seed for seed in args.seeds if args.seeds.count(seed) > 1})
    if twice:
        named = f"seed {twice[0]} is" if len(twice) == 1 else f"seeds {', '.join(map(str, twice))} are"
        raise UserError(
            f"--seeds {' '.join(map(str, args.seeds))}: {named} given more than once, which would plan "
            "the same cells twice; give each seed once"
        )
    check_writable_folder("--runs", args.runs)
    check_writable_folder("--results", args.results)
    command = "python -m dh2_lite " + shlex.join(args.argv)  # the reports name it; it continues the table
    # A cell's train, stopped, names this command to continue: a teacher continues the table, not a cell.
    with _stop_signal_as_interrupt() as stopped_by, _environment(CONTINUE_WITH, command):
        try:
            return _run_to_target(args, command) if args.to_target else _run_ten_minutes(args, command)
        except KeyboardInterrupt:
            # Each cell in training saved on its own stop signal (reproduce sends SIGTERM to the rest).
            print(
                f"reproduce stopped; the cells in training saved their runs: continue with {command}",
                file=sys.stderr,
            )
            return 128 + stopped_by[0]


@contextlib.contextmanager
def _stop_signal_as_interrupt() -> Iterator[list[int]]:
    """SIGTERM raises ``KeyboardInterrupt`` too, so that a ``kill`` stops the cells and writes the reports
    as Ctrl-C does; yields [the number of the signal that stopped it] (SIGINT until one did)."""
    stopped_by = [int(signal.SIGINT)]

    def interrupt(number: int, frame) -> None:
        stopped_by[0] = number
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield stopped_by
    finally:
        signal.signal(signal.SIGTERM, previous)


@contextlib.contextmanager
def _environment(name: str, value: str) -> Iterator[None]:
    """``name=value`` in this process's environment (and so its children's) within the block."""
    before = os.environ.get(name)
    os.environ[name] = value
    try:
        yield
    finally:
        if before is None:
            os.environ.pop(name, None)
        else:
            os.environ[name] = before


def _bars_shown(args: argparse.Namespace) -> bool:
    """A bar over each cell in training: on a terminal, unless ``--no-progress`` (a log file gets none)."""
    return args.progress and sys.stderr.isatty()


def _run_ten_minutes(args: argparse.Namespace, command: str) -> int:
    """``reproduce``: the 10-minute table, every cell under one budget in seconds per task."""
    # `is not None`: --seconds 0 must be refused by _budgets, not fall back to the default budgets
    one_budget = [f"{task}={args.seconds}" for task in args.tasks] if args.seconds is not None else []
    budgets = _budgets(one_budget or args.budget)
    cells = plan(args.tasks, args.algos, args.presets, args.seeds, budgets)
    read_table(args.results)  # a damaged table1.json (or a named pipe) is refused before the plan is said
    hours = planned_seconds(cells, args.parallel) / 3600
    print(f"{len(cells)} cells, about {hours:.1f} h with {args.parallel} at a time", file=sys.stderr)
    args.results.mkdir(parents=True, exist_ok=True)
    args.runs.mkdir(parents=True, exist_ok=True)
    try:
        progress = _bars_shown(args)
        parallel, episodes = args.parallel, args.eval_episodes
        run_cells(cells, args.runs, args.results, parallel, episodes, progress, command.strip())
    finally:
        write_reports(args.results, command.strip())
    print(f"wrote {args.results / 'table1.json'}, table1.md and table1.png")
    return 0


TABLE_SEEDS = (0, 1, 2)
"""The seeds of every cell of the 10-minute table (``--seeds``); ``--to-target`` plans its own."""


def _check_mode(args: argparse.Namespace) -> None:
    """Refuse, in one line, the options the chosen table would silently ignore."""
    if args.to_target:
        given = {"--seeds": args.seeds, "--seconds": args.seconds, "--budget": args.budget}
        unused = [flag for flag, value in given.items() if value not in (None, [])]
        if unused:
            raise UserError(
                f"{', '.join(unused)}: not used by --to-target, which trains each cell until the paper's "
                "number or its step cap (--cap TASK=STEPS), with seeds of its own; drop "
                + ("it" if len(unused) == 1 else "them")
            )
    elif args.confirm:
        raise UserError("--confirm: only used with --to-target, whose cells stop at the paper's number")
    elif args.cap:
        raise UserError(
            "--cap: only used with --to-target; the 10-minute table takes budgets in seconds "
            "(--seconds, --budget TASK=SECONDS)"
        )


def _caps(items: list[str]) -> dict[str, int]:
    """The step cap of each task ``--cap`` names, for every preset (the others keep ``step_cap``'s)."""
    from dh2_lite.experiments.table1_to_target import STEP_CAPS

    caps: dict[str, int] = {}
    for item in items:
        name, equals, value = item.partition("=")
        if not equals or name not in STEP_CAPS or not (value.isascii() and value.isdigit()) or int(value) < 1:
            raise UserError(
                f"--cap {item!r}: expected TASK=STEPS with TASK one of {', '.join(STEP_CAPS)}, STEPS >= 1"
            )
        caps[name] = int(value)
    return caps


def _run_to_target(args: argparse.Namespace, command: str) -> int:
    """``reproduce --to-target``: every method run to the paper's number (``experiments.table1_to_target``;
    with ``--confirm N``, to a crossing that N further episodes confirm)."""
    from dh2_lite.experiments.table1_to_target import ROWS, plan_to_target, run_to_target
    from dh2_lite.experiments.to_target_reports import write_to_target_reports

    rows = (
        ROWS
        if args.presets is None
        else tuple((algo, name, tuple(FETCH_ENV_IDS)) for algo in args.algos for name in args.presets)
    )
    rows = tuple(row for row in rows if row[0] in args.algos)
    caps = _caps(args.cap)  # refused before anything is created
    args.results.mkdir(parents=True, exist_ok=True)
    table = args.results / ("table1_confirmed.json" if args.confirm else "table1_to_target.json")
    runs = Path("runs/table1_confirmed") if args.confirm and args.runs == Path("runs/table1") else args.runs
    runs.mkdir(parents=True, exist_ok=True)
    try:
        run_to_target(
            lambda done: plan_to_target(args.tasks, done, caps, rows, args.confirm),
            runs,
            table,
            args.parallel,
            args.eval_episodes,
            _bars_shown(args),
            command.strip(),
        )
    finally:
        write_to_target_reports(table)
    print(f"wrote {table}, {table.with_suffix('.md').name} and {table.with_suffix('.png').name}")
    return 0


def add_subcommand(subparsers) -> None:
    parser = subparsers.add_parser(
        "reproduce",
        help="train every cell of the paper's Table 1 (resumable), then write results/table1.*",
        description="Train and test each task x algorithm x preset x seed under one budget per task.",
    )
    parser.add_argument("--tasks", nargs="+", default=list(FETCH_ENV_IDS), metavar="ENV")
    parser.add_argument("--algos", nargs="+", default=["ddpg_her", "dh2", "dh2_bc"], metavar="ALGO")
    parser.add_argument(
        "--to-target",
        action="store_true",
        help="the paper's experiment: train every method until it reaches the paper's number, or a cap in "
        "env steps; write results/table1_to_target.* (default: the 10-minute table of one lesson)",
    )
    parser.add_argument(
        "--cap",
        action="append",
        default=[],
        metavar="TASK=STEPS",
        help="with --to-target: one task's step cap",
    )
    parser.add_argument(
        "--confirm",
        type=int,
        default=0,
        metavar="N",
        help="with --to-target: a cell stops only when N further selection episodes confirm its crossing "
        "(the confirmed table: results/table1_confirmed.*, runs in runs/table1_confirmed)",
    )
    parser.add_argument(
        "--presets", nargs="+", metavar="PRESET", help="default: fast everywhere, paper too on Reach and Push"
    )
    parser.add_argument("--seeds", nargs="+", type=int, help="default: 0 1 2 (not with --to-target)")
    parser.add_argument("--seconds", type=float, help="one budget for every task (default: per task)")
    parser.add_argument(
        "--budget", action="append", default=[], metavar="TASK=SECONDS", help="change one task's budget"
    )
    parser.add_argument("--parallel", type=int, default=2, help="runs side by side (default 2: one per core)")
    parser.add_argument(
        "--eval-episodes",
        type=int,
        default=100,
        help="fresh test episodes per run (with --to-target: the held-out episodes each cell reports)",
    )
    parser.add_argument("--results", type=Path, default=Path("results"), help="where table1.* go")
    parser.add_argument("--runs", type=Path, default=Path("runs/table1"), help="the runs' folders")
    parser.add_argument(
        "--no-progress",
        dest="progress",
        action="store_false",
        help="no bar over each cell in training (there is none when stderr is not a terminal)",
    )
    parser.set_defaults(func=run)
