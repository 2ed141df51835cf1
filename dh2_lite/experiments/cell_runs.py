"""What every experiment's cell is, as commands: its train, its test, its demonstrations, its rows.

A cell trains in a ``python -m dh2_lite train`` process of its own (one core, a crash costs one
cell), is tested by an ``eval`` process, and is recorded as one row of a JSON table. Both tables
(``ten_minute_table``, ``table1_to_target``) and the benches that extend them (``bench/``) build
their cells from these, so a cell means the same in every one.
"""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from dh2_lite.checks import check_regular_file
from dh2_lite.errors import UserError, first_line
from dh2_lite.experiments.cell_progress import run_history
from dh2_lite.run.folder_layout import checkpoint_file
from dh2_lite.run.request import TrainRequest
from dh2_lite.run.request_flags import command_line

DEMONSTRATIONS = 100
"""Scripted demonstrations recorded once per task for ``dh2``."""


def read_table_rows(path: Path, check_row: Callable[[dict], object] | None = None) -> list[dict]:
    """The ``runs`` of a table this command wrote, ``[]`` when there is none yet.

    ``check_row`` reads each row's keys and raises ``KeyError`` or ``TypeError`` on a row that
    lacks one, so a foreign or edited table is refused in one line, never half used.
    """
    check_regular_file(path, "a table this command wrote", "move it away")
    if not path.exists():
        return []
    try:
        rows = list(json.loads(path.read_text())["runs"])
        for row in rows:
            if check_row is not None:
                check_row(row)
        return rows
    except (ValueError, KeyError, TypeError) as error:
        raise UserError(
            f"{path} is not a table this command wrote ({first_line(error)}); move it away"
        ) from None


def kept_curve(history: list[dict]) -> list[list]:
    """A run's evaluation rows as a table row keeps them: ``[env steps, wall seconds, test success]``
    each (``row_curve`` reads them back)."""
    return [[row["env_steps"], row["wall_seconds"], row["success_rate"]] for row in history]


def row_curve(row: dict) -> list[dict]:
    """A table row's learning curve: kept in the row (``curve``: env steps, wall seconds, test
    success), or, for rows written before it was, read from its run folder while that exists."""
    if "curve" in row:
        return [
            {"env_steps": steps, "wall_seconds": seconds, "success_rate": success}
            for steps, seconds, success in row["curve"]
        ]
    return run_history(Path(row["run"]))


def python_command(*args: str) -> list[str]:
    return [sys.executable, "-m", "dh2_lite", *args]


def train_arguments(
    run: tuple[str, str, str, int],
    budget: Mapping[str, Any],
    run_dir: Path,
    demos: Path | None,
    resume: bool,
    settings: Mapping[str, object],
) -> list[str]:
    """The ``python -m dh2_lite`` arguments that train ``run`` (task, method, preset, seed) for
    ``budget`` (``TrainRequest``'s fields: ``{"seconds": S}``, ``{"steps": N, "target_success": X}``...)
    in ``run_dir``, without a progress bar. A fresh run gets ``settings`` as overrides; with
    ``resume`` it continues with the settings it was started with. The flags are
    ``run.request_flags.command_line``'s, the inverse of ``train``'s own reading of them."""
    env_id, algo, preset, seed = run
    overrides = {} if resume else dict(settings)
    request = TrainRequest(
        env_id, algo, preset, overrides, seed=seed, demos=demos, out_dir=run_dir, resume=resume, **budget
    )
    return [*command_line(request), "--no-progress"]


def evaluate_run(run_dir: Path, episodes: int, seed: int, name: str) -> dict:
    """``eval`` of ``run_dir``'s checkpoint on ``episodes`` episodes seeded ``seed`` + i, in a process
    of its own: its JSON line. ``name`` names the run in a refusal."""
    command = python_command("eval", "--checkpoint", str(checkpoint_file(run_dir)))
    command += ["--episodes", str(episodes), "--seed", str(seed)]
    completed = subprocess.run(command, capture_output=True, text=True, check=False)
    if completed.returncode != 0:
        raise UserError(f"testing {name} failed: {first_line(completed.stderr.strip()[-400:])}")
    return json.loads(completed.stdout.strip().splitlines()[-1])


def record_demonstrations(env_id: str, runs_dir: Path) -> Path:
    """The task's demonstration file, recorded once: FetchSlide's from the planning demonstrator
    (0.99 against the scripted strike's 0.65: ``docs/results.md``), the others' from the scripted."""
    from dh2_lite.demos.recording import PLANNED_TASKS

    path = runs_dir / f"demos-{env_id}.npz"
    planned = env_id in PLANNED_TASKS
    if not path.exists():
        kind = "planned" if planned else "scripted"
        print(f"recording {DEMONSTRATIONS} {kind} demonstrations of {env_id}", file=sys.stderr, flush=True)
        subprocess.run(
            python_command(
                "demos",
                "--env",
                env_id,
                "--episodes",
                str(DEMONSTRATIONS),
                "--only-successful",
                "--seed",
                "10000",
                "--out",
                str(path),
                "--no-progress",
                *(["--planner"] if planned else []),
            ),
            check=True,
        )
    return path
