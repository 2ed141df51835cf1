"""Table 1 as the paper's experiment: every method trained until it reaches the paper's number, or a cap.

Each *cell* is one run: a task, a method (``rl.config.ALGORITHMS``), a preset
and a seed. It trains until its test success reaches the paper's Table 1
number for its method (``PAPER_TABLE_1``; ``dh2_bc`` aims at DH²'s) or until
its step cap, ``STEP_CAPS``. Budgets are environment steps, not seconds, so
a cell means the same on a busy machine as on an idle one; the wall-clock
minutes are recorded beside them, with the machine, and ``docs/results.md``
says which numbers were measured on the idle reference machine.

Two disjoint ranges of test episodes, so that no number reports the episodes
it was chosen on:

* **selection**: the tests during training (seeds ``EVAL_SEED`` + i,
  ``SELECTION_EPISODES`` of them per evaluation) decide when a cell has
  reached its target and which run is shipped;
* **report**: after training, ``REPORT_EPISODES`` held-out episodes (seeds
  ``REPORT_SEED`` + i) give the success the table, the README and the lessons quote.

Cells are trained row by row (``ROWS``: one method and preset over every task
and seed) so a finished row is a finished line of the table. Two seeds per
cell; a third where both reached the target (the cell stopped early). The
command is resumable: a finished cell (a row of ``table1_to_target.json``) is
never trained again, and an interrupted one continues with ``train --resume``.
The table's reports (Markdown, figure, the lessons' sentences) are ``experiments.to_target_reports``.
"""

from __future__ import annotations

import math
import subprocess
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from dh2_lite.atomic_files import atomic_write_bytes
from dh2_lite.experiments import cell_runs
from dh2_lite.experiments.cell_progress import CellBars, run_history
from dh2_lite.experiments.cell_runs import (
    evaluate_run,
    kept_curve,
    python_command,
    read_table_rows,
    record_demonstrations,
)
from dh2_lite.experiments.cell_scheduler import run_cell_processes
from dh2_lite.experiments.ten_minute_table import SERIAL_CELLS, finish_seconds
from dh2_lite.json_output import to_json
from dh2_lite.lessons.results import PAPER_TABLE_1, current_commit, machine
from dh2_lite.process_links import stop_with_parent
from dh2_lite.rl.config import DEMONSTRATION_ALGORITHMS
from dh2_lite.run.collection import EVAL_SEED
from dh2_lite.run.folder_layout import holds_saved_run
from dh2_lite.tasks.envs import FETCH_ENV_IDS

STEP_CAPS: dict[str, int] = {
    "FetchReach-v4": 100_000,
    "FetchPush-v4": 1_000_000,
    "FetchPickAndPlace-v4": 2_600_000,
    "FetchSlide-v4": 2_600_000,
}
"""Environment steps a ``fast`` cell may train: the issue's 5 min / 45 min / 2 h / 2 h of one core, at
the ``REFERENCE_STEPS_PER_SECOND`` of the ``fast`` preset on the idle reference machine. Another
preset gets the same minutes at its own rate (``step_cap``)."""

REFERENCE_STEPS_PER_SECOND = 361.0
"""One serial ``fast`` run on FetchPush on the idle 2-core reference machine (DEVELOPERS.md's
measured cycle: 200 steps in 243 ms plus 40 updates in 311 ms). Used for estimates only."""

PRESET_STEPS_PER_SECOND: dict[str, float] = {"fast": REFERENCE_STEPS_PER_SECOND, "paper": 156.5}
"""Serial env steps per second of one run of each preset on the idle reference machine, for the
estimates and the minutes the reports give: the ``paper`` preset's four layers of 512 make each update
slower (``docs/results.md``, "The paper preset's speed"). Any other preset is taken at ``fast``'s."""


def steps_per_second(preset: str) -> float:
    """``PRESET_STEPS_PER_SECOND`` of ``preset``, or the ``fast`` preset's rate for one it does not list."""
    return PRESET_STEPS_PER_SECOND.get(preset, REFERENCE_STEPS_PER_SECOND)


def step_cap(env_id: str, preset: str, caps: dict[str, int] | None = None) -> int:
    """The steps a cell of ``preset`` on ``env_id`` may train: ``caps[env_id]`` as given (``--cap``),
    else the task's ``STEP_CAPS`` in the same minutes of one idle core at the preset's own rate, to two
    significant figures: the issue's caps are minutes of one core, and the ``paper`` preset's larger
    networks make each of its steps slower, so it gets fewer of them."""
    if caps and env_id in caps:
        return caps[env_id]
    steps = STEP_CAPS[env_id] * steps_per_second(preset) / REFERENCE_STEPS_PER_SECOND
    return int(round(steps, 1 - math.floor(math.log10(steps))))


ROWS: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("ddpg_her", "fast", tuple(FETCH_ENV_IDS)),
    ("dh2", "fast", tuple(FETCH_ENV_IDS)),
    ("dh2_bc", "fast", tuple(FETCH_ENV_IDS)),
    ("dh2", "paper", ("FetchReach-v4", "FetchPush-v4")),
)
"""(method, preset, tasks) of each row, in the order they are trained: the baseline first."""

TARGET_OF = {"ddpg_her": "ddpg_her", "dh2": "dh2", "dh2_bc": "dh2", "ddpg": "ddpg_her"}
"""Which of the paper's numbers a method is run to: ``dh2_bc`` is a variant of DH², so DH²'s."""

SEEDS = (0, 1)
EXTRA_SEED = 2
"""Two seeds per cell, and a third where both reached the target before their cap."""

SELECTION_EPISODES = 20
"""Test episodes per evaluation during training (``--set eval_episodes``): the selection range."""

REPORT_SEED = 3_000_000
REPORT_EPISODES = 100
"""The held-out range: seeds REPORT_SEED .. REPORT_SEED + 99, disjoint from the selection range
(EVAL_SEED + i) and from the videos' (``lessons.showcase.SHOW_SEED``)."""


@dataclass(frozen=True)
class TargetCell:
    """One run of the table: trained to ``target`` success, or ``steps_cap`` steps."""

    env_id: str
    algo: str
    preset: str
    seed: int
    steps_cap: int
    target: float
    confirm: int = 0
    """Episodes of the confirmation test a crossing must pass before the cell stops (0: none, the
    first crossing of a selection test stops it; ``TrainRequest.confirm_episodes``)."""

    @property
    def name(self) -> str:
        return f"{self.env_id}-{self.algo}-{self.preset}-seed{self.seed}"

    def key(self) -> tuple:
        return (self.env_id, self.algo, self.preset, self.seed, self.steps_cap, self.target, self.confirm)


def _row_key(row: dict) -> tuple:
    keys = (row["env_id"], row["algo"], row["preset"], row["seed"], row["steps_cap"], row["target"])
    return (*keys, row.get("confirm_episodes", 0))


def plan_to_target(
    tasks: list[str],
    done: list[dict],
    caps: dict[str, int] | None = None,
    rows: tuple[tuple[str, str, tuple[str, ...]], ...] = ROWS,
    confirm: int = 0,
) -> list[TargetCell]:
    """Every cell of ``rows`` for ``tasks``, row by row, each capped at its ``step_cap`` (``caps``: the
    tasks whose cap was given) and stopped by a crossing that ``confirm`` further episodes confirm
    (0: by the first crossing); a third seed where ``done`` shows both first seeds of a cell
    reached the target."""
    finished = {_row_key(row): row for row in done}
    cells: list[TargetCell] = []
    for algo, preset, row_tasks in rows:
        for env_id in [task for task in row_tasks if task in tasks]:
            target = PAPER_TABLE_1[env_id][TARGET_OF[algo]]
            cap = step_cap(env_id, preset, caps)
            first = [TargetCell(env_id, algo, preset, seed, cap, target, confirm) for seed in SEEDS]
            cells += first
            results = [finished.get(cell.key()) for cell in first]
            if all(result is not None and result["reached"] for result in results):
                cells.append(TargetCell(env_id, algo, preset, EXTRA_SEED, cap, target, confirm))
    return cells


def cells_left(cells: list[TargetCell], rows: list[dict]) -> list[TargetCell]:
    """The cells of ``cells`` that no finished row of ``rows`` holds, in their order."""
    done = {_row_key(row) for row in rows}
    return [cell for cell in cells if cell.key() not in done]


def table_cells(rows: list[dict]) -> list[tuple[tuple[str, str, str], list[dict]]]:
    """``rows`` by cell, ``((env_id, algo, preset), its rows by seed)``, in the tables' order: the
    tasks as ``FETCH_ENV_IDS`` lists them, then method and preset."""
    groups: dict[tuple[str, str, str], list[dict]] = {}
    for row in rows:
        groups.setdefault((row["env_id"], row["algo"], row["preset"]), []).append(row)
    order = {env_id: i for i, env_id in enumerate(FETCH_ENV_IDS)}
    return [
        (cell, sorted(group, key=lambda row: row["seed"]))
        for cell, group in sorted(groups.items(), key=lambda item: (order[item[0][0]], item[0]))
    ]


def read_rows(path: Path) -> list[dict]:
    """The finished cells of ``path`` (``table1_to_target.json``), each checked for its keys."""
    return read_table_rows(path, _row_key)


def measured_rate(cell: TargetCell, rows: list[dict], runs_dir: Path | None) -> float:
    """Env steps per second of ``cell`` as this table's own training measured it: its run so far (in
    ``runs_dir``, where given), else the finished rows of its task and preset together, else its
    preset's idle single-run rate (``steps_per_second``). That rate is one machine's, early in a run;
    the table's cells have run well below it on other machines and on shared ones
    (``docs/results.md``), so the rate this table measured is what an estimate should use."""
    history = [] if runs_dir is None else run_history(runs_dir / cell.name)
    if history and history[-1]["wall_seconds"] > 0:
        return history[-1]["env_steps"] / history[-1]["wall_seconds"]
    alike = [
        r for r in rows if (r["env_id"], r["preset"]) == (cell.env_id, cell.preset) and r["wall_seconds"] > 0
    ]
    if alike:
        return sum(r["env_steps"] for r in alike) / sum(r["wall_seconds"] for r in alike)
    return steps_per_second(cell.preset)


def remaining_seconds(cells: list[TargetCell], rows: list[dict], runs_dir: Path, parallel: int) -> float:
    """An upper bound on what is left: each cell's steps still to go up to its cap, at its
    ``measured_rate``, ``parallel`` cells at a time (``ten_minute_table.finish_seconds``)."""
    seconds = []
    for cell in cells:
        history = run_history(runs_dir / cell.name)
        done = history[-1]["env_steps"] if history else 0
        seconds.append(max(0, cell.steps_cap - done) / measured_rate(cell, rows, runs_dir))
    return finish_seconds(seconds, parallel)


def _rates_line(cells: list[TargetCell], rows: list[dict], runs_dir: Path) -> str:
    """Each task and preset of ``cells`` with its ``measured_rate`` (a range where its cells differ)."""
    rates: dict[str, list[float]] = {}
    for cell in cells:
        rates.setdefault(f"{cell.env_id} {cell.preset}", []).append(measured_rate(cell, rows, runs_dir))
    spans = {
        name: f"{min(r):.0f}" if round(min(r)) == round(max(r)) else f"{min(r):.0f}-{max(r):.0f}"
        for name, r in rates.items()
    }
    return ", ".join(f"{name} {span}" for name, span in spans.items())


def train_arguments(cell: TargetCell, run_dir: Path, demos: Path | None, resume: bool) -> list[str]:
    """The ``python -m dh2_lite`` arguments that train ``cell`` in ``run_dir``: a fresh run, or with
    ``resume`` the continuation of one (with the settings it was started with)."""
    settings: dict[str, object] = {"eval_episodes": SELECTION_EPISODES}
    if SERIAL_CELLS:
        settings["pipelined"] = False  # one core a cell
    budget: dict[str, float | int] = {"steps": cell.steps_cap, "target_success": cell.target}
    if cell.confirm:
        budget["confirm_episodes"] = cell.confirm
    run = (cell.env_id, cell.algo, cell.preset, cell.seed)
    return cell_runs.train_arguments(run, budget, run_dir, demos, resume, settings)


def _train_command(cell: TargetCell, run_dir: Path, demos: Path | None) -> list[str]:
    return python_command(*train_arguments(cell, run_dir, demos, holds_saved_run(run_dir)))


def time_to_target(history: list[dict], target: float, confirmed: bool = False) -> dict | None:
    """The first evaluation row whose (selection) test success reached ``target`` (with ``confirmed``:
    and whose confirmation test did too), or None."""
    return next(
        (
            row
            for row in history
            if row["success_rate"] >= target and (not confirmed or row.get("confirm_success", -1.0) >= target)
        ),
        None,
    )


def _test(
    cell: TargetCell, run_dir: Path, episodes: int = REPORT_EPISODES, reproduce_command: str | None = None
) -> dict:
    """The finished cell's row: time to target from its curve, success on ``episodes`` held-out episodes,
    and ``reproduce_command``, the command that trained it (a table is trained in parts, by several)."""
    heldout = evaluate_run(run_dir, episodes, REPORT_SEED, cell.name)
    history = run_history(run_dir)
    reached = time_to_target(history, cell.target, confirmed=cell.confirm > 0)
    crossed = time_to_target(history, cell.target)
    last = history[-1] if history else {"env_steps": 0, "wall_seconds": 0.0}
    confirmation = {}
    if cell.confirm:  # the rule's own columns: what stopped the cell, and the first crossing beside it
        confirmation = {
            "confirm_episodes": cell.confirm,
            "confirm_success": None if reached is None else reached["confirm_success"],
            "first_crossing_steps": None if crossed is None else crossed["env_steps"],
            "confirmations_failed": sum(
                1 for row in history if "confirm_success" in row and row["confirm_success"] < cell.target
            ),
        }
    return {
        "env_id": cell.env_id,
        "algo": cell.algo,
        "preset": cell.preset,
        "seed": cell.seed,
        "steps_cap": cell.steps_cap,
        "target": cell.target,
        "reached": reached is not None,
        "env_steps_to_target": None if reached is None else reached["env_steps"],
        "wall_seconds_to_target": None if reached is None else reached["wall_seconds"],
        "best_selection_success": max((row["success_rate"] for row in history), default=0.0),
        "env_steps": last["env_steps"],
        "wall_seconds": last["wall_seconds"],
        "heldout_success": heldout["success_rate"],
        **confirmation,
        "selection_seeds": [EVAL_SEED, EVAL_SEED + SELECTION_EPISODES],
        "report_seeds": [REPORT_SEED, REPORT_SEED + episodes],
        "curve": kept_curve(history),
        "run": str(run_dir),
        "command": reproduce_command,
        "commit": current_commit(),
        "machine": machine(),
    }


def run_to_target(
    plan: Callable[[list[dict]], list[TargetCell]],
    runs_dir: Path,
    table: Path,
    parallel: int = 1,
    report_episodes: int = REPORT_EPISODES,
    progress: bool = False,
    reproduce_command: str | None = None,
) -> None:
    """Train and test every cell ``plan(rows done)`` gives that is not yet in ``table``, ``parallel``
    at a time, in the plan's order, recording each at once; each finished cell is tested on
    ``report_episodes`` held-out episodes, and its row names ``reproduce_command`` (the command that
    trained it). ``progress``: a bar over each cell in training (``experiments.cell_progress``).

    The plan is asked again after every finished cell, so a third seed that two finished ones
    call for is trained before the next row starts.
    """
    rows = read_rows(table)
    cells = plan(rows)
    todo = cells_left(cells, rows)
    hours = remaining_seconds(todo, rows, runs_dir, parallel) / 3600
    bars = CellBars(progress)
    estimate = (
        f", at most {hours:.2f} h with {parallel} at a time, at the env steps/s this table's runs "
        f"measured ({_rates_line(todo, rows, runs_dir)})"
        if todo
        else ""
    )
    bars.say(f"{len(cells) - len(todo)} of {len(cells)} cells done; {len(todo)} left{estimate}")
    demos: dict[str, Path] = {}  # recorded once per task, when its first demonstration cell starts

    def waiting(busy: set) -> list[TargetCell]:
        rows = read_rows(table)
        return [cell for cell in cells_left(plan(rows), rows) if cell.key() not in busy]

    def start(cell: TargetCell) -> subprocess.Popen:
        run_dir = runs_dir / cell.name
        confirmed = f", confirmed on {cell.confirm} episodes" if cell.confirm else ""
        bars.say(f"training {cell.name} to {cell.target}{confirmed} (cap {cell.steps_cap:,} steps)")
        if cell.algo in DEMONSTRATION_ALGORITHMS and cell.env_id not in demos:
            demos[cell.env_id] = record_demonstrations(cell.env_id, runs_dir)
        demo_file = demos.get(cell.env_id) if cell.algo in DEMONSTRATION_ALGORITHMS else None
        command = _train_command(cell, run_dir, demo_file)
        process = subprocess.Popen(command, stdout=subprocess.DEVNULL, preexec_fn=stop_with_parent)
        bars.start(cell.name, run_dir, cell.steps_cap)
        return process

    def finished(cell: TargetCell) -> None:
        row = _test(cell, runs_dir / cell.name, report_episodes, reproduce_command)
        atomic_write_bytes(table, (to_json({"runs": read_rows(table) + [row]}, indent=1) + "\n").encode())
        reached = (
            f"reached {cell.target} at {row['env_steps_to_target']:,} steps"
            if row["reached"]
            else (f"not within {cell.steps_cap:,} steps (best {row['best_selection_success']:.2f})")
        )
        bars.say(f"done {cell.name}: {reached}; held-out {row['heldout_success']:.2f}")

    run_cell_processes(waiting, start, finished, parallel, bars)
