"""How a long run's policy moves: every snapshot it kept, tested on the same fresh episodes.

    python bench/bench_snapshots.py RUN                      # RUN/snapshots/*.pt and RUN/checkpoint.pt
    python bench/bench_snapshots.py RUN --target 0.72 --stop 588600 --out results/slide_long

A run trained with ``train --snapshot-every N`` keeps its checkpoint as it was every N env steps
(``RUN/snapshots/checkpoint-<steps>.pt``). The tests a run logs while it trains are few episodes
each (20 in the paper's experiment), so its curve is too noisy to say whether more training still
helps; this plays each kept moment on ``--episodes`` episodes (100, seeds 3,000,000 and up: the
episodes ``make_pretrained`` chooses on, neither training's nor its tests'), and draws success
against env steps with one standard error of each measurement as a band. ``--target`` draws the
paper's number, ``--stop`` the moment the run first stopped.

It writes ``OUT.json`` (a row per moment) and ``OUT.png``, and is resumable: a moment already
in ``OUT.json`` (same steps, episodes and seed) is not played again.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from dh2_lite.atomic_files import atomic_write_bytes
from dh2_lite.plotting import figure_png, label_x, offscreen_figure
from dh2_lite.run.run_folder import RunFolder
from dh2_lite.run.trained_policy import load_agent
from dh2_lite.tasks.envs import make_task_env
from dh2_lite.tasks.evaluation import evaluate

SELECTION_SEED = 3_000_000
"""``make_pretrained``'s selection episodes: the runs' own tests never play them."""


def measure(run: Path, rows_path: Path, episodes: int, seed: int) -> list[dict]:
    """Every kept moment's success on ``episodes`` episodes from ``seed``; rows already in ``rows_path``
    are kept, not played again. Each row: ``{"env_steps", "success_rate", "episodes", "seed"}``."""
    rows = json.loads(rows_path.read_text())["rows"] if rows_path.exists() else []
    done = {(row["env_steps"], row["episodes"], row["seed"]) for row in rows}
    env = None
    for steps, path in RunFolder(run).kept_moments():
        if (steps, episodes, seed) in done:
            continue
        agent, metadata = load_agent(path)
        env = env or make_task_env(metadata["env_id"])
        success = evaluate(agent.act, env, episodes, seed)["success_rate"]
        row = {"env_steps": steps, "success_rate": success, "episodes": episodes, "seed": seed}
        rows = sorted([*rows, row], key=lambda row: (row["seed"], row["episodes"], row["env_steps"]))
        atomic_write_bytes(rows_path, json.dumps({"run": str(run), "rows": rows}, indent=1).encode())
        print(json.dumps(row), flush=True)
    if env is not None:
        env.close()
    return [row for row in rows if (row["episodes"], row["seed"]) == (episodes, seed)]


def plot(rows: list[dict], title: str, path: Path, target: float | None, stop: int | None) -> None:
    """Success against env steps, one standard error of each 100-episode rate as a band."""
    import numpy as np

    figure, (ax,) = offscreen_figure(figsize=(7, 3.5))
    steps = np.array([row["env_steps"] for row in rows], dtype=float)
    success = np.array([row["success_rate"] for row in rows])
    error = np.sqrt(success * (1 - success) / np.array([row["episodes"] for row in rows]))
    ax.plot(steps, success, marker="o", color="C0", label=f"each moment, {rows[0]['episodes']} episodes")
    ax.fill_between(
        steps, success - error, success + error, color="C0", alpha=0.2, label="± one standard error"
    )
    if target is not None:
        ax.axhline(target, color="k", linestyle="--", linewidth=1, label=f"the paper's {target:.2f}")
    if stop is not None:
        ax.axvline(stop, color="C3", linestyle=":", linewidth=1, label="the run's first stop")
    ax.set(ylabel="success", ylim=(0, 1), title=title)
    label_x(ax, "env_steps")
    ax.legend(loc="lower right", fontsize=8)
    figure.tight_layout()
    atomic_write_bytes(path, figure_png(figure))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("run", type=Path, help="a run folder with snapshots/ (train --snapshot-every)")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=SELECTION_SEED, help="episode i uses seed SEED + i")
    parser.add_argument("--target", type=float, help="draw this success as a line (the paper's number)")
    parser.add_argument("--stop", type=int, help="draw this env step as a line (where the run first stopped)")
    parser.add_argument("--out", type=Path, help="OUT.json and OUT.png (default: RUN/snapshots/success)")
    args = parser.parse_args(argv)
    if not RunFolder(args.run).kept_moments():
        parser.error(f"{args.run} keeps no snapshot and no checkpoint.pt (train it with --snapshot-every N)")
    out = args.out or args.run / "snapshots" / "success"
    out.parent.mkdir(parents=True, exist_ok=True)
    rows = measure(args.run, out.with_suffix(".json"), args.episodes, args.seed)
    metadata = RunFolder(args.run).checkpoint()[1]
    title = f"{metadata['algo']} on {metadata['env_id']}, seed {metadata['seed']}: every kept moment"
    plot(rows, title, out.with_suffix(".png"), args.target, args.stop)
    best = max(rows, key=lambda row: row["success_rate"])
    print(
        json.dumps(
            {"moments": len(rows), "best": best, "last": rows[-1], "figure": str(out.with_suffix(".png"))}
        )
    )


if __name__ == "__main__":
    main()
