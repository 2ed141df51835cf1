"""Uniform against prioritised demonstrations: the paper's DH² and DH² with cloning, 3 seeds each.

The DH² paper's §6 names its next step, "prioritized sampling from human demonstrations data";
``AlgorithmConfig.demo_sampling=prioritized`` does it as PER within the demonstration buffer
(``dh2_lite.rl.prioritized``). This script measures whether it helps, on FetchPickAndPlace and FetchSlide:

    python bench/bench_prioritized_demos.py              # train and test every cell (resumable)
    python bench/bench_prioritized_demos.py --report     # only rewrite the table and the figure
    python bench/bench_prioritized_demos.py --tasks FetchPickAndPlace-v4 --seeds 0
    # a variant of some cells: here DH² with cloning without the Q-filter, beside the table's own
    python bench/bench_prioritized_demos.py --algos dh2_bc --sampling uniform --set q_filter=false

Each cell is one serial run (one core; ``--set pipelined=false``) of a fixed budget in env
steps, ``STEPS``, tested every epoch on 20 episodes (the curve) and, at the end, on the 100
held-out episodes of Table 1 (``REPORT_SEED`` + i). The cells go seed by seed, so that a
stopped measurement has compared every variant on the seeds it finished. A finished cell (a
row of ``results/prioritized_demos.json``) is never trained again; a stopped one resumes.
Ctrl-C (or SIGTERM) saves the running cell.

Written: ``results/prioritized_demos.json`` (rows with their curves), ``.md`` (time to
``TARGETS`` and held-out success per seed) and ``.png`` (success against env steps).

``--set FIELD=VALUE`` trains cells of its own, named and recorded with their settings, and the
report compares each with the same cell without them (``--reuse FILE`` takes the cells already
in another table of this bench instead of training them again).
"""

from __future__ import annotations

import argparse
import shlex
import signal
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from dh2_lite.atomic_files import atomic_write_bytes
from dh2_lite.errors import UserError
from dh2_lite.experiments.cell_progress import run_history
from dh2_lite.experiments.cell_runs import (
    evaluate_run,
    kept_curve,
    python_command,
    read_table_rows,
    record_demonstrations,
    row_curve,
    train_arguments,
)
from dh2_lite.experiments.table1_to_target import (
    REFERENCE_STEPS_PER_SECOND,
    REPORT_EPISODES,
    REPORT_SEED,
    SELECTION_EPISODES,
    time_to_target,
)
from dh2_lite.json_output import to_json
from dh2_lite.lessons.curve_noise import spread_after_target
from dh2_lite.lessons.results import current_commit, machine
from dh2_lite.process_links import stop_with_parent
from dh2_lite.run.collection import EVAL_SEED
from dh2_lite.run.folder_layout import holds_saved_run

STEPS = {"FetchPickAndPlace-v4": 160_000, "FetchSlide-v4": 240_000, "FetchPush-v4": 160_000}
"""Each cell's budget in env steps: about 7, 11 and 7 minutes of one idle core (serial ``fast``)."""

TARGETS = {"FetchPickAndPlace-v4": 0.9, "FetchSlide-v4": 0.7, "FetchPush-v4": 0.9}
"""The success whose first reaching (on the 20-episode tests) the table times, as the issue asks."""

TASKS = ("FetchPickAndPlace-v4", "FetchSlide-v4")
"""The tasks of the table the issue asks for (``--tasks FetchPush-v4`` for a variant's check)."""

ALGOS = ("dh2", "dh2_bc")
SEEDS = (0, 1, 2)
LAST_TESTS = 5
"""The curve's end: the mean of the last few tests says whether a run stayed up after its peak."""


@dataclass(frozen=True)
class PriorityCell:
    """One run: a task, a method, uniform or prioritised demonstrations, a seed."""

    env_id: str
    algo: str
    prioritized: bool
    seed: int
    steps: int
    settings: tuple[tuple[str, str], ...] = ()
    """More ``--set`` fields of this cell, sorted (none: the table's own cells)."""

    @property
    def name(self) -> str:
        variant = "".join(f"-{field}={value}" for field, value in self.settings)
        return f"{self.env_id}-{self.algo}-{sampling(self.prioritized)}{variant}-seed{self.seed}"

    def key(self) -> tuple:
        return (self.env_id, self.algo, self.prioritized, self.settings, self.seed)


def sampling(prioritized: bool) -> str:
    return "prioritized" if prioritized else "uniform"


def row_key(row: dict) -> tuple:
    settings = tuple(sorted(row.get("settings", {}).items()))
    return (row["env_id"], row["algo"], row["prioritized"], settings, row["seed"])


def plan(
    tasks: list[str],
    seeds: list[int],
    steps: dict[str, int],
    algos: tuple[str, ...] = ALGOS,
    samplings: tuple[bool, ...] = (False, True),
    settings: tuple[tuple[str, str], ...] = (),
) -> list[PriorityCell]:
    """Task by task, seed by seed, every method uniform then prioritised."""
    return [
        PriorityCell(env_id, algo, prioritized, seed, steps[env_id], settings)
        for env_id in tasks
        for seed in seeds
        for algo in algos
        for prioritized in samplings
    ]


def train_command(cell: PriorityCell, run_dir: Path, demos: Path) -> list[str]:
    settings = {
        "eval_episodes": SELECTION_EPISODES,
        "pipelined": "false",
        "demo_sampling": "prioritized" if cell.prioritized else "uniform",
        **dict(cell.settings),
    }
    run = (cell.env_id, cell.algo, "fast", cell.seed)
    budget = {"steps": cell.steps}
    return python_command(*train_arguments(run, budget, run_dir, demos, holds_saved_run(run_dir), settings))


def test_cell(cell: PriorityCell, run_dir: Path) -> dict:
    """The finished cell's row: its curve, time to its target, success on the held-out episodes."""
    heldout = evaluate_run(run_dir, REPORT_EPISODES, REPORT_SEED, cell.name)
    history = run_history(run_dir)
    reached = time_to_target(history, TARGETS[cell.env_id])
    last = history[-1]
    return {
        "env_id": cell.env_id,
        "algo": cell.algo,
        "prioritized": cell.prioritized,
        "seed": cell.seed,
        "settings": dict(cell.settings),
        "steps": cell.steps,
        "target": TARGETS[cell.env_id],
        "env_steps_to_target": None if reached is None else reached["env_steps"],
        "wall_seconds_to_target": None if reached is None else reached["wall_seconds"],
        "best_test_success": max(row["success_rate"] for row in history),
        "last_tests_success": statistics.fmean(row["success_rate"] for row in history[-LAST_TESTS:]),
        "env_steps": last["env_steps"],
        "wall_seconds": last["wall_seconds"],
        "heldout_success": heldout["success_rate"],
        "test_seeds": [EVAL_SEED, EVAL_SEED + SELECTION_EPISODES],
        "report_seeds": [REPORT_SEED, REPORT_SEED + REPORT_EPISODES],
        "curve": kept_curve(history),
        "run": str(run_dir),
        "commit": current_commit(),
        "machine": machine(),
    }


def lowest_after(history: list[dict], target: float) -> float | None:
    """The lowest test success after the first test that reached ``target`` (None if none did):
    how far a curve falls after its peak."""
    reached = [index for index, row in enumerate(history) if row["success_rate"] >= target]
    return None if not reached else min(row["success_rate"] for row in history[reached[0] :])


def run(cells: list[PriorityCell], runs_dir: Path, table: Path, reuse: Path | None = None) -> None:
    """Train and test every cell not yet in ``table``, one at a time, each row recorded at once.
    A cell already in ``reuse`` (another table of this bench) is copied from it, not trained."""
    rows = read_table_rows(table, row_key)
    done = {row_key(row) for row in rows}
    if reuse is not None:
        wanted = {cell.key() for cell in cells} - done
        copied = [row for row in read_table_rows(reuse, row_key) if row_key(row) in wanted]
        if copied:
            rows += copied
            atomic_write_bytes(table, (to_json({"runs": rows}, indent=1) + "\n").encode())
            done |= {row_key(row) for row in copied}
            print(f"{len(copied)} cells taken from {reuse}", file=sys.stderr)
    todo = [cell for cell in cells if cell.key() not in done]
    left = sum(cell.steps for cell in todo) / REFERENCE_STEPS_PER_SECOND / 3600
    print(f"{len(cells) - len(todo)} of {len(cells)} cells done; about {left:.1f} h left", file=sys.stderr)
    runs_dir.mkdir(parents=True, exist_ok=True)
    for cell in todo:
        run_dir = runs_dir / cell.name
        print(f"training {cell.name} ({cell.steps:,} steps)", file=sys.stderr, flush=True)
        demos = record_demonstrations(cell.env_id, runs_dir)
        process = subprocess.Popen(
            train_command(cell, run_dir, demos), stdout=subprocess.DEVNULL, preexec_fn=stop_with_parent
        )
        try:
            while process.poll() is None:
                time.sleep(1.0)
        finally:
            if process.poll() is None:  # Ctrl-C or SIGTERM: the run saves and stops
                process.send_signal(signal.SIGTERM)
                process.wait(timeout=300)
        if process.returncode != 0:
            raise UserError(f"training {cell.name} stopped with exit code {process.returncode}; run again")
        row = test_cell(cell, run_dir)
        rows = read_table_rows(table, row_key) + [row]
        atomic_write_bytes(table, (to_json({"runs": rows}, indent=1) + "\n").encode())
        print(
            f"done {cell.name}: held-out {row['heldout_success']:.2f}, "
            f"last tests {row['last_tests_success']:.2f}",
            file=sys.stderr,
            flush=True,
        )


def _mean_sd(values: list[float]) -> str:
    if len(values) < 2:
        return f"{values[0]:.2f}" if values else "—"
    return f"{statistics.fmean(values):.2f} ± {statistics.stdev(values):.2f}"


def _steps(value: int | None) -> str:
    return "—" if value is None else f"{value / 1000:.0f}k"


def variant(row: dict) -> str:
    """How a row's cell drew demonstrations, and any settings of its own: "uniform, q_filter=false"."""
    settings = ", ".join(f"{field}={value}" for field, value in sorted(row.get("settings", {}).items()))
    return ("prioritised" if row["prioritized"] else "uniform") + (f", {settings}" if settings else "")


def markdown(rows: list[dict], command: str) -> str:
    """One line per (task, method, sampling): per-seed time to target, last tests, held-out success."""
    lines = [
        "# Demonstration cells: uniform, prioritised, and variants (bench/bench_prioritized_demos.py)",
        "",
        f"`{command}`; each cell one serial run of a fixed number of env steps; tests during training",
        f"on {SELECTION_EPISODES} episodes, the held-out success on {REPORT_EPISODES} others "
        f"(seeds {REPORT_SEED:,}+). Minutes are this machine's, which may have been shared.",
        "",
        "| task | method | demonstrations | seeds | steps to target, per seed | minutes to target | "
        f"lowest test after it | tests after it: spread / noise | mean of last {LAST_TESTS} tests | "
        "held-out success |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    groups: dict[tuple, list[dict]] = {}
    for row in sorted(rows, key=lambda r: (r["env_id"], r["algo"], variant(r), r["seed"])):
        groups.setdefault((row["env_id"], row["algo"], variant(row)), []).append(row)
    for (env_id, algo, drawn), group in groups.items():
        target = group[0]["target"]
        minutes = ", ".join(
            "—" if r["wall_seconds_to_target"] is None else f"{r['wall_seconds_to_target'] / 60:.1f}"
            for r in group
        )
        lowest = ", ".join(_fraction(lowest_after(row_curve(r), r["target"])) for r in group)
        spreads = ", ".join(_spread(r) for r in group)
        lines.append(
            f"| {env_id} | `{algo}` | {drawn} | "
            f"{', '.join(str(r['seed']) for r in group)} | "
            f"to {target}: {', '.join(_steps(r['env_steps_to_target']) for r in group)} | {minutes} | "
            f"{lowest} | {spreads} | {_mean_sd([r['last_tests_success'] for r in group])} | "
            f"{_mean_sd([r['heldout_success'] for r in group])} |"
        )
    lines += ["", SPREAD_NOTE, "", *verdicts(groups)]
    return "\n".join(lines) + "\n"


SPREAD_NOTE = (
    '"Tests after it: spread / noise": the variance of a run\'s tests after its first at the target '
    f"(that one left out), over the variance {SELECTION_EPISODES}-episode tests of a policy that "
    "never changed would have at their mean (`dh2_lite.lessons.curve_noise`). Near 1: the curve "
    "stays up, and its lowest test is test noise; * marks a run whose tests move beyond that noise "
    "(p < 0.01): a real fall."
)


def _spread(row: dict) -> str:
    """One run's "spread / noise" after its target, * where beyond test noise; — if none."""
    successes = [test["success_rate"] for test in row_curve(row)]
    spread = spread_after_target(successes, row["target"], SELECTION_EPISODES)
    return "—" if spread is None else f"{spread.ratio:.1f}" + ("*" if spread.beyond_noise() else "")


def _fraction(value: float | None) -> str:
    return "—" if value is None else f"{value:.2f}"


def verdicts(groups: dict[tuple, list[dict]]) -> list[str]:
    """Prioritised minus uniform, and each variant with settings of its own minus the same cells
    without them, and minus each variant with a part of its settings (two settings against one of
    them alone): held-out success, and the lowest test after the target, against the noise of
    the seeds that both finished."""
    lines = []
    for env_id, algo, drawn in sorted(groups):
        base, *settings = drawn.split(", ")  # the sampling, then a variant's settings
        if drawn == "prioritised":
            against = ["uniform"]
        elif settings:  # a variant: against the same sampling without its settings, or with fewer
            fewer = [
                other
                for (task, method, other) in sorted(groups)
                if (task, method) == (env_id, algo)
                and other.split(", ")[0] == base
                and set(other.split(", ")[1:]) < set(settings)
                and other != base
            ]
            against = [base, *fewer]
        else:
            continue
        for other in against:
            if (env_id, algo, other) not in groups:
                continue
            for measure in ("heldout_success", "lowest_test_after_target"):
                line = _paired(groups[(env_id, algo, drawn)], groups[(env_id, algo, other)], measure)
                if line:
                    lines.append(f"- {env_id}, `{algo}`: {drawn} − {other}, {line}")
    return lines


def _measure(row: dict, measure: str) -> float | None:
    if measure == "lowest_test_after_target":
        return lowest_after(row_curve(row), row["target"])
    return row[measure]


def _paired(rows: list[dict], baseline: list[dict], measure: str) -> str | None:
    """The mean paired difference of ``measure`` over the seeds both sets finished, with its verdict."""
    ours = {r["seed"]: _measure(r, measure) for r in rows}
    theirs = {r["seed"]: _measure(r, measure) for r in baseline}
    seeds = sorted(
        seed for seed in set(ours) & set(theirs) if ours[seed] is not None and theirs[seed] is not None
    )
    if len(seeds) < 2:
        return None
    differences = [ours[seed] - theirs[seed] for seed in seeds]
    mean = statistics.fmean(differences)
    error = statistics.stdev(differences) / len(differences) ** 0.5
    verdict = "beyond seed noise" if abs(mean) > 2 * error else "within seed noise"
    what = "held-out success" if measure == "heldout_success" else "lowest test after the target"
    return f"{what} {mean:+.2f} (standard error {error:.2f} over {len(seeds)} paired seeds): {verdict}."


def plot(rows: list[dict], path: Path) -> None:
    """Per task and method, test success (20 episodes) against env steps (top) and minutes (bottom):
    uniform and prioritised, each its seeds' mean with their min-max band."""
    from dh2_lite.plotting import figure_png, plot_mean_with_band

    panels = sorted({(row["env_id"], row["algo"]) for row in rows})
    if not panels:
        return
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    figure = Figure(figsize=(4.4 * len(panels), 7.0))
    axes = figure.subplots(2, len(panels), squeeze=False)
    # one colour per variant in every panel, named once under the panels (a panel's own legend
    # would hide its curves' start)
    colours = {name: f"C{i}" for i, name in enumerate(sorted({variant(row) for row in rows}, reverse=True))}
    for column, (env_id, algo) in enumerate(panels):
        runs: dict[str, list[list[dict]]] = {}
        for row in rows:
            if (row["env_id"], row["algo"]) == (env_id, algo):
                runs.setdefault(variant(row), []).append(row_curve(row))
        title = f"{env_id.removesuffix('-v4')}, {algo}"
        for axis, x in zip(axes[:, column], ("env_steps", "wall_seconds")):
            plot_mean_with_band(
                dict(sorted(runs.items(), reverse=True)), x=x, ax=axis, title=title, colours=colours
            )
            axis.get_legend().remove()
            axis.axhline(TARGETS[env_id], color="grey", linestyle=":", linewidth=1)
    handles = [Line2D([], [], color=colour, label=name) for name, colour in colours.items()]
    labels = [*colours, "a panel's line: the mean of its seeds; its band: lowest to highest seed"]
    handles.append(Line2D([], [], color="none"))
    figure.legend(handles, labels, loc="lower center", ncol=2, fontsize=8, frameon=False)
    figure.tight_layout(rect=(0, 0.02 + 0.03 * ((len(labels) + 1) // 2), 1, 1))
    atomic_write_bytes(path, figure_png(figure, dpi=110))


def write_reports(table: Path, command: str) -> None:
    rows = read_table_rows(table, row_key)
    table.with_suffix(".md").write_text(markdown(rows, command))
    plot(rows, table.with_suffix(".png"))


def _setting(text: str) -> tuple[str, str]:
    """``FIELD=VALUE`` → (field, value), checked as ``train --set`` would check it."""
    from dh2_lite.run.overrides import parse_overrides

    ((field, _),) = parse_overrides([text]).items()  # refuses an unknown field or a bad value
    return field, text.split("=", 1)[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="+", default=list(TASKS), choices=list(STEPS))
    parser.add_argument("--seeds", nargs="+", type=int, default=list(SEEDS))
    parser.add_argument("--runs", type=Path, default=Path("runs/prioritized_demos"))
    parser.add_argument("--results", type=Path, default=Path("results/prioritized_demos.json"))
    parser.add_argument("--steps", type=int, help="one budget for every task (a smoke check); default STEPS")
    parser.add_argument("--algos", nargs="+", default=list(ALGOS), choices=list(ALGOS))
    parser.add_argument(
        "--sampling", nargs="+", default=["uniform", "prioritized"], choices=["uniform", "prioritized"]
    )
    parser.add_argument(
        "--set", action="append", default=[], metavar="FIELD=VALUE", help="a variant's setting"
    )
    parser.add_argument(
        "--reuse", type=Path, help="another table of this bench: its cells are not trained again"
    )
    parser.add_argument("--report", action="store_true", help="only rewrite the .md and .png from the .json")
    args = parser.parse_args()
    # the command that trains the rows (--report only redraws them)
    trains = [argument for argument in sys.argv[1:] if argument != "--report"]
    command = "python bench/bench_prioritized_demos.py " + shlex.join(trains)
    args.results.parent.mkdir(parents=True, exist_ok=True)
    signal.signal(signal.SIGTERM, signal.default_int_handler)  # SIGTERM saves like Ctrl-C
    try:
        if not args.report:
            steps = {task: args.steps or STEPS[task] for task in args.tasks}
            samplings = tuple(choice == "prioritized" for choice in args.sampling)
            settings = tuple(sorted(_setting(text) for text in args.set))
            cells = plan(args.tasks, args.seeds, steps, tuple(args.algos), samplings, settings)
            run(cells, args.runs, args.results, args.reuse)
    except KeyboardInterrupt:
        print("interrupted: the running cell saved; run the same command to continue", file=sys.stderr)
    except UserError as error:
        sys.exit(f"error: {error}")
    finally:
        if args.results.exists():
            write_reports(args.results, command.strip())


if __name__ == "__main__":
    main()
