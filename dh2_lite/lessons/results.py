"""Measured results beside the paper's: what notebooks 05 and 06 show and the benchmarks record.

Two files of ``results/``, both one row per measured run:

* ``table1.json``, written by ``python -m dh2_lite reproduce``: Table 1's cells
  (task, algorithm, preset) over three seeds, each run under its task's one
  wall-clock budget and tested on 100 fresh episodes. ``read_table1`` groups its
  rows into ``SeedRuns``, one per cell and budget, with the seeds' mean and spread;
* ``results.json``, appended by the benchmarks (``record_result``, never
  replacing, so every seed's run stays), each row with the command that
  produced it and the commit it ran on.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dh2_lite.atomic_files import atomic_write_bytes
from dh2_lite.checks import check_regular_file
from dh2_lite.json_output import to_json

PAPER_TABLE_1: dict[str, dict[str, float]] = {
    "FetchReach-v4": {"dh2": 0.99, "ddpg_her": 0.86},
    "FetchPush-v4": {"dh2": 0.99, "ddpg_her": 0.86},
    "FetchPickAndPlace-v4": {"dh2": 0.86, "ddpg_her": 0.64},
    "FetchSlide-v4": {"dh2": 0.72, "ddpg_her": 0.67},
}
"""The DH² paper's Table 1: final success rates, "our method" (dh2) vs "Baseline (DDPG + HER)"."""


def current_commit() -> str | None:
    """The git commit of the working tree the library runs from (None outside a git checkout)."""
    try:
        completed = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"],
            cwd=Path(__file__).resolve().parent,
            capture_output=True,
            text=True,
            timeout=10,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return completed.stdout.strip() or None


def machine() -> str:
    """A short description of this machine, for the table: its processor too, since the minutes of a
    row compare only with those of the same kind of core (this project's 2-core machines have been
    Intel Xeons and AMD EPYCs)."""
    return (
        f"{os.cpu_count()} CPU cores ({cpu_model()}), {platform.machine()}, "
        f"{platform.system()} {platform.release()}"
    )


def cpu_model(cpuinfo: Path = Path("/proc/cpuinfo")) -> str:
    """The processor's name: Linux's first ``model name`` line of ``cpuinfo``, else what ``platform``
    says (empty on some systems: then "unknown processor")."""
    try:
        for line in cpuinfo.read_text().splitlines():
            key, _, value = line.partition(":")
            if key.strip() == "model name" and value.strip():
                return value.strip()
    except OSError:
        pass
    return platform.processor() or "unknown processor"


def record_result(row: dict, path: str | os.PathLike) -> None:
    """Append ``row`` (with ``env_id``, ``algo``, ``success_rate``) to the results file, atomically.

    Older rows are kept: a second seed of the same task and algorithm adds a row.
    """
    path = Path(path)
    check_regular_file(path, "a results file", "move it away")
    rows = json.loads(path.read_text())["results"] if path.exists() else []
    rows.append({**row, "commit": row.get("commit") or current_commit()})
    atomic_write_bytes(path, (to_json({"results": rows}, indent=1) + "\n").encode())


def read_results(path: str | os.PathLike) -> tuple[dict[str, dict[str, float]], str]:
    """Measured success rates ``{env_id: {algo: mean success_rate over its runs}}``, and a note.

    The file is what ``record_result`` writes: ``{"results": [{"env_id": ...,
    "algo": ..., "success_rate": ..., ...}, ...]}``. Read defensively: a missing
    or malformed file gives ``({}, reason)``.
    """
    path = Path(path)
    if not path.is_file():
        return {}, f"{path} does not exist yet: no measured numbers to show"
    try:
        runs: dict[str, dict[str, list[float]]] = {}
        for row in json.loads(path.read_text())["results"]:
            runs.setdefault(str(row["env_id"]), {}).setdefault(str(row["algo"]), []).append(
                float(row["success_rate"])
            )
    except (OSError, ValueError, KeyError, TypeError) as error:
        return {}, f"{path} could not be read ({type(error).__name__}: {error})"
    measured = {
        env_id: {algo: sum(values) / len(values) for algo, values in by_algo.items()}
        for env_id, by_algo in runs.items()
    }
    count = sum(len(values) for by_algo in runs.values() for values in by_algo.values())
    return measured, f"measured numbers read from {path} (mean over each cell's runs; {count} runs in all)"


REPRODUCE_COMMAND = "python -m dh2_lite reproduce"
"""What writes ``results/table1.json`` (about 2 h on two cores; resumable)."""


@dataclass(frozen=True)
class SeedRuns:
    """One cell of Table 1 under one budget: a task, an algorithm and a preset, over its seeds.

    The budget is part of the cell because success after 90 s and after 10
    minutes are different quantities: averaging them would hide both.
    ``success_rates[i]`` is seed ``seeds[i]``'s success on fresh test episodes.
    """

    env_id: str
    algo: str
    preset: str
    budget_seconds: float
    seeds: tuple[int, ...]
    success_rates: tuple[float, ...]

    @property
    def mean(self) -> float:
        """The mean success over the seeds."""
        return float(np.mean(self.success_rates))

    @property
    def std(self) -> float:
        """The seeds' population standard deviation (``numpy.std``, as ``table1.md`` writes it).

        With three seeds this is a rough measure of spread, not an error bar to trust:
        show every seed's value beside it.
        """
        return float(np.std(self.success_rates))

    def summary(self) -> str:
        """``"0.74 ± 0.05 (3 seeds)"``."""
        seeds = f"{len(self.seeds)} seed{'' if len(self.seeds) == 1 else 's'}"
        return f"{self.mean:.2f} ± {self.std:.2f} ({seeds})"


def group_over_seeds(rows: Iterable[dict]) -> list[SeedRuns]:
    """``table1.json`` rows grouped by (env_id, algo, preset, budget_seconds), each group's seeds in order.

    Groups come sorted by task (in Table 1's order), budget, preset and
    algorithm, so a task's ``ddpg_her`` and ``dh2`` under one budget stand side by side.
    """
    tasks = list(PAPER_TABLE_1)
    groups: dict[tuple[str, str, str, float], list[tuple[int, float]]] = {}
    for row in rows:
        key = (str(row["env_id"]), str(row["algo"]), str(row["preset"]), float(row["budget_seconds"]))
        groups.setdefault(key, []).append((int(row["seed"]), float(row["success_rate"])))
    cells = []
    for (env_id, algo, preset, budget), runs in groups.items():
        runs.sort()
        cells.append(
            SeedRuns(
                env_id,
                algo,
                preset,
                budget,
                tuple(seed for seed, _ in runs),
                tuple(success for _, success in runs),
            )
        )

    def order(cell: SeedRuns) -> tuple:
        task = tasks.index(cell.env_id) if cell.env_id in tasks else len(tasks)
        return task, cell.env_id, cell.budget_seconds, cell.preset, cell.algo

    return sorted(cells, key=order)


def read_table1(path: str | os.PathLike) -> tuple[list[SeedRuns], str]:
    """The cells of ``table1.json`` over their seeds (``group_over_seeds``), and a one-line note.

    Read defensively, like ``read_results``: a missing, empty or
    malformed file gives ``([], note)``, the note saying what is wrong and the
    command that makes the file.
    """
    path = Path(path)
    if not path.is_file():
        return [], f"{path} does not exist yet: make it with  {REPRODUCE_COMMAND}  (about 2 h on two cores)"
    try:
        rows = json.loads(path.read_text())["runs"]
        cells = group_over_seeds(rows)
    except (OSError, ValueError, KeyError, TypeError) as error:
        reason = f"{type(error).__name__}: {error}"
        return [], f"{path} could not be read ({reason}); remake it with  {REPRODUCE_COMMAND}"
    if not cells:
        return [], f"{path} holds no runs yet: {REPRODUCE_COMMAND}  writes one row per finished run"
    groups = f"{len(cells)} cell{'' if len(cells) == 1 else 's'}"
    return cells, f"read {len(rows)} runs from {path}, in {groups} (task, algorithm, preset, budget)"
