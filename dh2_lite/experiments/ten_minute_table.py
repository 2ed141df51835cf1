"""``python -m dh2_lite reproduce``: the paper's Table 1, measured, one resumable command.

Every *cell* of the table is one training run: a task, an algorithm, a preset
and a seed, trained for the task's wall-clock budget (the same for every run
of a task), then tested on 100 fresh episodes. The command runs the cells two
at a time (two single-core runs side by side, one per core of a 2-core
laptop), each as its own ``python -m dh2_lite train`` process, and keeps:

* ``results/table1.json``: one row per finished cell (seed, budget, env steps,
  success on the fresh episodes, the run's folder, commit and machine);
* ``results/table1.md``: the paper's numbers beside ours (mean ± std over
  seeds, and each seed's value), with the budgets, machine and command;
* ``results/table1.png``: success against wall-clock time per task, mean and
  spread over seeds, ``dh2`` against ``ddpg_her``.

It is resumable at every level: a finished cell (a row in ``table1.json``) is
skipped; an interrupted one continues with ``train --resume`` (which loses at
most the evaluation interval in progress); so the same command, run again
after a Ctrl-C or a lost machine, continues where it stopped.
"""

from __future__ import annotations

import subprocess
from dataclasses import dataclass
from pathlib import Path

from dh2_lite.atomic_files import atomic_write_bytes
from dh2_lite.experiments.cell_progress import CellBars, run_history
from dh2_lite.experiments.cell_runs import (
    evaluate_run,
    kept_curve,
    python_command,
    read_table_rows,
    record_demonstrations,
    row_curve,
    train_arguments,
)
from dh2_lite.experiments.cell_scheduler import run_cell_processes
from dh2_lite.json_output import to_json
from dh2_lite.lessons.results import PAPER_TABLE_1, current_commit, group_over_seeds, machine
from dh2_lite.process_links import stop_with_parent
from dh2_lite.rl.config import DEMONSTRATION_ALGORITHMS
from dh2_lite.run.folder_layout import holds_saved_run
from dh2_lite.tasks.envs import FETCH_ENV_IDS

DEFAULT_BUDGETS_S: dict[str, float] = {
    "FetchReach-v4": 90.0,
    "FetchPush-v4": 600.0,
    "FetchPickAndPlace-v4": 480.0,
    "FetchSlide-v4": 600.0,
}
"""Seconds per run, per task. With 3 seeds × (ddpg_her, dh2, dh2_bc) of ``fast`` on all four tasks
and 3 seeds of ``dh2`` with the ``paper`` preset on Reach and Push (the default plan, 42 cells),
two runs at a time, the table takes about 2.7 h, testing included: ``planned_seconds`` computes it."""

DEFAULT_PRESETS_FOR: dict[str, tuple[str, ...]] = {
    "FetchReach-v4": ("fast", "paper"),
    "FetchPush-v4": ("fast", "paper"),
    "FetchPickAndPlace-v4": ("fast",),
    "FetchSlide-v4": ("fast",),
}
"""The paper's own preset runs beside ``fast`` on Reach and Push."""

DEFAULT_ALGOS_FOR_PRESET: dict[str, tuple[str, ...]] = {"paper": ("dh2",)}
"""With the default presets, ``paper`` trains only ``dh2``: it is there to measure the system
the paper describes, and ``fast`` already gives each task its ``ddpg_her`` baseline."""

SERIAL_CELLS = True
"""Every cell trains with the serial loop, on one core, and ``--parallel`` cells run side by side.
Measured on the 2-core machine (``bench/bench_pipeline.py layout``, ``docs/results.md``): two serial
runs side by side finished two FetchPush runs sooner than two pipelined runs one after the other
(they overlap their start-up; while they train the two layouts make the same steps per second), and
a serial cell's minutes compare with the cells the tables already hold."""


@dataclass(frozen=True)
class Cell:
    """One run of the table."""

    env_id: str
    algo: str
    preset: str
    seed: int
    budget_s: float

    @property
    def name(self) -> str:
        return f"{self.env_id}-{self.algo}-{self.preset}-seed{self.seed}"

    def key(self) -> tuple:
        return (self.env_id, self.algo, self.preset, self.seed, self.budget_s)


def plan(
    tasks: list[str], algos: list[str], presets: list[str] | None, seeds: list[int], budgets: dict[str, float]
) -> list[Cell]:
    """The cells, slowest task first so the two slots stay busy.

    ``presets=None`` uses the defaults: ``DEFAULT_PRESETS_FOR`` each task, and for each preset
    the ``algos`` that ``DEFAULT_ALGOS_FOR_PRESET`` allows. Named presets train every algorithm.
    """
    cells = [
        Cell(env_id, algo, name, seed, budgets[env_id])
        for env_id in tasks
        for name in (presets or DEFAULT_PRESETS_FOR.get(env_id, ("fast",)))
        for algo in algos
        if presets or algo in DEFAULT_ALGOS_FOR_PRESET.get(name, (algo,))
        for seed in seeds
    ]
    return sorted(cells, key=lambda cell: -cell.budget_s)


def planned_seconds(cells: list[Cell], parallel: int, test_seconds: float = 30.0) -> float:
    """Wall-clock estimate of a plan: each cell's training and testing, ``parallel`` at a time."""
    return finish_seconds([cell.budget_s + test_seconds for cell in cells], parallel)


def finish_seconds(durations: list[float], parallel: int) -> float:
    """Seconds until ``parallel`` slots end jobs of ``durations`` seconds, each in the first free slot."""
    slots = [0.0] * max(1, parallel)  # seconds until each slot is free
    for seconds in durations:
        slots[slots.index(min(slots))] += seconds
    return max(slots)


def _read_rows(path: Path) -> list[dict]:
    return read_table_rows(path, lambda row: (row["env_id"], row["algo"], row["preset"], row["seed"]))


def read_table(results_dir: Path) -> list[dict]:
    """The finished cells of ``results_dir/table1.json`` (``[]`` when none); a damaged one is refused."""
    return _read_rows(results_dir / "table1.json")


def _finished(rows: list[dict], cell: Cell) -> bool:
    return any(
        (row["env_id"], row["algo"], row["preset"], row["seed"], row["budget_seconds"]) == cell.key()
        for row in rows
    )


def _train_command(cell: Cell, run_dir: Path, demos: Path | None) -> list[str]:
    settings: dict[str, object] = {"pipelined": False} if SERIAL_CELLS else {}  # one core a cell
    run = (cell.env_id, cell.algo, cell.preset, cell.seed)
    budget = {"seconds": cell.budget_s}
    return python_command(*train_arguments(run, budget, run_dir, demos, holds_saved_run(run_dir), settings))


def start_training_process(command: list[str]) -> subprocess.Popen:
    """One cell's ``train`` process (``command``: its argv), dying with this one. ``run_cells`` looks
    it up when it starts a cell, so a test can put another in its place (a finished run copied in)."""
    return subprocess.Popen(command, stdout=subprocess.DEVNULL, preexec_fn=stop_with_parent)


def run_cells(
    cells: list[Cell],
    runs_dir: Path,
    results_dir: Path,
    parallel: int,
    eval_episodes: int,
    progress: bool = False,
    command: str | None = None,
) -> None:
    """Train and test every unfinished cell, ``parallel`` at a time; each finished one is recorded at once,
    naming ``command`` (the one that trained it). ``progress``: a bar over each cell in training
    (``experiments.cell_progress``)."""
    table = results_dir / "table1.json"
    rows = _read_rows(table)
    todo = [cell for cell in cells if not _finished(rows, cell)]
    bars = CellBars(progress)
    bars.say(f"{len(cells) - len(todo)} of {len(cells)} cells already done; {len(todo)} to run")
    demos = {
        cell.env_id: record_demonstrations(cell.env_id, runs_dir)
        for cell in todo
        if cell.algo in DEMONSTRATION_ALGORITHMS
    }
    started: set[tuple] = set()

    def waiting(busy: set) -> list[Cell]:
        done = _read_rows(table)
        return [cell for cell in todo if cell.key() not in started and not _finished(done, cell)]

    def start(cell: Cell) -> subprocess.Popen:
        started.add(cell.key())
        run_dir = runs_dir / cell.name
        bars.say(f"training {cell.name} ({cell.budget_s:.0f} s)")
        demo_file = demos.get(cell.env_id) if cell.algo in DEMONSTRATION_ALGORITHMS else None
        process = start_training_process(_train_command(cell, run_dir, demo_file))
        bars.start(cell.name, run_dir, cell.budget_s, key="wall_seconds")
        return process

    def finished(cell: Cell) -> None:
        row = _test(cell, runs_dir / cell.name, eval_episodes, command)
        atomic_write_bytes(table, (to_json({"runs": _read_rows(table) + [row]}, indent=1) + "\n").encode())
        bars.say(f"done {cell.name}: success {row['success_rate']:.2f}")

    run_cell_processes(waiting, start, finished, parallel, bars)


def _test(cell: Cell, run_dir: Path, episodes: int, command: str | None = None) -> dict:
    measured = evaluate_run(run_dir, episodes, 0, cell.name)
    history = run_history(run_dir)
    return {
        "env_id": cell.env_id,
        "algo": cell.algo,
        "preset": cell.preset,
        "seed": cell.seed,
        "budget_seconds": cell.budget_s,
        "env_steps": history[-1]["env_steps"] if history else 0,
        "wall_seconds": history[-1]["wall_seconds"] if history else 0.0,
        "success_rate": measured["success_rate"],
        "episodes": episodes,
        "curve": kept_curve(history),
        "run": str(run_dir),
        "command": command,
        "commit": current_commit(),
        "machine": machine(),
    }


def _duration(seconds: float) -> str:
    return f"{seconds:.0f} s" if seconds < 120 else f"{seconds / 60:.0f} min"


def table_markdown(rows: list[dict], command: str) -> str:
    """``table1.md``: the paper beside our measurements, mean ± std over seeds, and each seed.

    One line per cell of ``results.group_over_seeds``, the grouping notebooks 05 and 06
    read too: runs of a task under another budget get their own line, never a share of
    one mean.
    """
    lines = [
        "# Table 1, measured",
        "",
        "Success rate of the deterministic policy on fresh test episodes after the same wall-clock budget",
        "for every run of a task. Paper: the DH² paper's Table 1 (its training budget is not stated).",
        "",
        "| task | budget | algorithm | preset | paper | ours, mean ± std | seeds | per seed |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for cell in group_over_seeds(rows):  # one line per task, algorithm, preset and budget
        paper = PAPER_TABLE_1.get(cell.env_id, {})
        if cell.algo in paper:
            compared = f"{paper[cell.algo]:.2f}"
        elif cell.algo == "dh2_bc" and "dh2" in paper:  # a variant of DH²: the paper has no row of its own
            compared = f"{paper['dh2']:.2f} (DH²'s)"
        else:
            compared = ""
        lines.append(
            f"| {cell.env_id} | {_duration(cell.budget_seconds)} | `{cell.algo}` | `{cell.preset}` | "
            f"{compared} | {cell.mean:.2f} ± {cell.std:.2f} | "
            f"{len(cell.seeds)} | {', '.join(f'{v:.2f}' for v in cell.success_rates)} |"
        )
    machines = sorted({row["machine"] for row in rows})
    episodes = sorted({row["episodes"] for row in rows})
    lines += [
        "",
        f"Fresh test episodes per run: {', '.join(map(str, episodes))}. Machine: {'; '.join(machines)}; "
        "one core a run (`--parallel` runs side by side).",
        f"Command: `{command}`",
        "",
        "A wall-clock budget buys as many env steps as the machine gives: the steps each run reached, with",
        "the machine it ran on and the command that trained it (rows older than that record name none).",
        "",
        "| task | budget | algorithm | preset | env steps, per seed | machine | command |",
        "|---|---|---|---|---|---|---|",
    ]
    groups: dict[tuple, list[dict]] = {}
    for row in rows:
        key = (row["env_id"], row["budget_seconds"], row["algo"], row["preset"], row["machine"])
        groups.setdefault(key, []).append(row)
    for (env_id, budget, algo, preset, where), group in groups.items():
        steps = ", ".join(f"{row['env_steps']:,}" for row in sorted(group, key=lambda row: row["seed"]))
        commands = sorted({row.get("command") or "" for row in group}) or [""]
        shown = "; ".join(f"`{text}`" if text else "—" for text in commands)
        head = f"| {env_id} | {_duration(budget)} | `{algo}` | `{preset}` |"
        lines.append(f"{head} {steps} | {where} | {shown} |")
    lines.append("")
    return "\n".join(lines)


def plot_table(rows: list[dict], path: Path) -> None:
    """``table1.png``: per task, the 10-episode test success over wall-clock time, mean and seeds' spread.

    A panel says how many of its runs have no curve left (older rows whose run folder is gone).
    """
    from dh2_lite.plotting import figure_png, offscreen_figure, plot_mean_with_band

    tasks = [env_id for env_id in FETCH_ENV_IDS if any(row["env_id"] == env_id for row in rows)]
    figure, axes = offscreen_figure(max(1, len(tasks)), figsize=(4.2 * max(1, len(tasks)), 3.4))
    for ax, env_id in zip(axes, tasks):
        runs: dict[str, list[list[dict]]] = {}
        missing = 0
        for row in (row for row in rows if row["env_id"] == env_id):
            history = row_curve(row)
            if history:
                runs.setdefault(f"{row['algo']} ({row['preset']})", []).append(history)
            else:
                missing += 1
        plot_mean_with_band(dict(sorted(runs.items())), x="wall_seconds", ax=ax, title=env_id)
        if missing:
            ax.text(0.02, 0.5, f"{missing} run(s) without a kept curve", fontsize=7, transform=ax.transAxes)
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(path, figure_png(figure, dpi=110))


def write_reports(results_dir: Path, command: str) -> None:
    rows = _read_rows(results_dir / "table1.json")
    if not rows:
        return
    atomic_write_bytes(results_dir / "table1.md", table_markdown(rows, command).encode())
    plot_table(rows, results_dir / "table1.png")
