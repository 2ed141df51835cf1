"""The pipelined loop against the serial one, side by side on this machine (``run.collector``).

Three measurements, each alternating the two loops seed by seed so that a
change in the machine's load falls on both:

    # env steps/s and updates/s at the same updates per env step (a fixed step budget):
    python bench/bench_pipeline.py throughput --env FetchPush-v4 --algo ddpg_her --seeds 0 1 2
    python bench/bench_pipeline.py throughput --env FetchPickAndPlace-v4 --algo dh2 --seeds 0 1 2
    # success against env steps and minutes, to a success or a time cap, then 100 held-out episodes:
    python bench/bench_pipeline.py curves --env FetchPush-v4 --algo dh2 --minutes 5 --target 0.95
    # the same to the cap (no early stop): the held-out test then scores the cap's policy
    python bench/bench_pipeline.py curves --env FetchPickAndPlace-v4 --algo dh2_bc --minutes 2 --to-the-cap \\
        --set q_filter=false --set bc_weight_half_life=5000
    # what moving a cycle's episodes and an actor through the pipe costs:
    python bench/bench_pipeline.py transfer --env FetchPush-v4
    # the curves' figure (results/pipeline_curves.png), from the records:
    python bench/bench_pipeline.py plot
    # reproduce's layout: two serial runs side by side, or two pipelined runs one after the other:
    python bench/bench_pipeline.py layout --env FetchPush-v4 --algo ddpg_her --steps 20000

Every record is appended to ``results/pipeline.jsonl`` (``--record``), with the
machine's load average at its start: time it on an otherwise idle machine, or
say that it was shared. ``--set FIELD=VALUE`` changes a field of both loops.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

from dh2_lite.rl.config import DEMONSTRATION_ALGORITHMS
from dh2_lite.run.overrides import parse_overrides
from dh2_lite.run.request import TrainRequest
from dh2_lite.run.training import train

HELD_OUT_SEED = 3_000_000
"""The final policy is tested on episodes seeded from here: none is a training or a test episode."""
LOOPS = {"serial": False, "pipelined": True}


def demonstrations(env_id: str, algo: str, seed: int):
    """The scripted expert's 100 successful episodes for a demonstration method, else None."""
    if algo not in DEMONSTRATION_ALGORITHMS:
        return None
    from dh2_lite.demos.recording import record_episodes

    return record_episodes(env_id, 100, seed=10_000 + seed, noise=0.0, only_successful=True, progress=False)


def one_run(args, seed: int, loop: str, demos, **budget) -> tuple[object, float]:
    overrides = {**parse_overrides(args.set), "pipelined": LOOPS[loop]}
    request = TrainRequest(args.env, args.algo, args.preset, overrides, seed=seed, demos=demos, **budget)
    started = time.perf_counter()
    result = train(request, progress=False)
    return result, time.perf_counter() - started


def throughput(args) -> list[dict]:
    records = []
    for seed in args.seeds:
        demos = demonstrations(args.env, args.algo, seed)
        for loop in LOOPS if seed % 2 == 0 else reversed(list(LOOPS)):
            result, seconds = one_run(args, seed, loop, demos, steps=args.steps)
            last = result.history[-1]
            records.append(
                {
                    "measure": "throughput",
                    "loop": loop,
                    "seed": seed,
                    "env_steps": last["env_steps"],
                    "updates": last["updates"],
                    "seconds": round(seconds, 2),
                    "env_steps_per_s": round(last["env_steps"] / seconds, 1),
                    "updates_per_s": round(last["updates"] / seconds, 1),
                }
            )
            print(json.dumps(records[-1]), flush=True)
    for loop in LOOPS:
        rates = [r["env_steps_per_s"] for r in records if r["loop"] == loop]
        print(f"{loop:>9}: {np.mean(rates):6.1f} env steps/s (seeds {args.seeds}: {rates})")
    speedups = [
        p["env_steps_per_s"] / s["env_steps_per_s"]
        for p in records
        if p["loop"] == "pipelined"
        for s in records
        if s["loop"] == "serial" and s["seed"] == p["seed"]
    ]
    print(f"pipelined / serial: {np.mean(speedups):.2f}x (per seed {[round(x, 2) for x in speedups]})")
    return records


def curves(args) -> list[dict]:
    from dh2_lite.tasks.envs import make_task_env
    from dh2_lite.tasks.evaluation import evaluate

    records = []
    loops = [loop for loop in LOOPS if loop in args.loops]
    stop_at = None if args.to_the_cap else args.target
    for seed in args.seeds:
        demos = demonstrations(args.env, args.algo, seed)
        for loop in loops if seed % 2 == 0 else reversed(loops):
            result, seconds = one_run(
                args, seed, loop, demos, seconds=args.minutes * 60, target_success=stop_at
            )
            reached = next((row for row in result.history if row["success_rate"] >= args.target), None)
            held_out = evaluate(result.agent.act, make_task_env(args.env), 100, HELD_OUT_SEED)
            records.append(
                {
                    "measure": "curves",
                    "loop": loop,
                    "seed": seed,
                    "target": args.target,
                    "stops_at_target": not args.to_the_cap,
                    "minutes_cap": args.minutes,
                    "stopped_because": result.stopped_because,
                    "minutes_to_target": None if reached is None else round(reached["wall_seconds"] / 60, 2),
                    "steps_to_target": None if reached is None else reached["env_steps"],
                    "held_out_success": held_out["success_rate"],
                    "held_out_episodes": 100,
                    "minutes": round(seconds / 60, 2),
                    "curve": [
                        [row["env_steps"], round(row["wall_seconds"], 1), row["success_rate"]]
                        for row in result.history
                    ],
                }
            )
            shown = {key: value for key, value in records[-1].items() if key != "curve"}
            print(json.dumps(shown), flush=True)
    return records


def transfer(args) -> list[dict]:
    """Seconds to send one cycle's request (an actor) and receive its episodes, less the playing."""
    import multiprocessing

    from dh2_lite.rl.agent import DDPGAgent
    from dh2_lite.run.collector import _transportable
    from dh2_lite.run.settings import preset
    from dh2_lite.tasks.envs import env_dimensions, make_task_env
    from dh2_lite.tasks.rollouts import collect_episodes

    config = preset(args.preset)
    envs = [make_task_env(args.env) for _ in range(config.loop.episodes_per_cycle)]
    agent = DDPGAgent(env_dimensions(envs[0]), config.algorithm)
    episodes, _ = collect_episodes(envs, agent.policy_action, list(range(len(envs))))
    message = ("collect", 0, 0.3, _transportable(agent.policy_state()))
    here, there = multiprocessing.get_context("fork").Pipe()
    repeats, started = 200, time.perf_counter()
    for _ in range(repeats):
        here.send(message)
        there.recv()
        there.send(("episodes", 0, episodes, np.zeros(len(envs))))
        here.recv()
    seconds = (time.perf_counter() - started) / repeats
    record = {"measure": "transfer", "ms_per_cycle": round(seconds * 1000, 3)}
    print(json.dumps(record))
    return [record]


def layout(args) -> list[dict]:
    """Seconds for two runs (seeds ``args.seeds[:2]``) to finish: side by side serial, or pipelined in turn.

    Each run is its own ``python -m dh2_lite train`` process, as ``reproduce`` runs them.
    """
    import subprocess
    import tempfile

    with tempfile.TemporaryDirectory() as folder:
        command = [sys.executable, "-m", "dh2_lite", "train", "--env", args.env, "--algo", args.algo]
        command += ["--preset", args.preset, "--steps", str(args.steps), "--no-progress"]
        for item in args.set:
            command += ["--set", item]
        demos = demonstrations(args.env, args.algo, 0)
        if demos is not None:
            from dh2_lite.demos.demo_file import save_demonstrations

            command += ["--demos", str(save_demonstrations(demos, Path(folder) / "demos.npz"))]

        def run(seed: int, loop: str) -> list[str]:
            out = Path(folder) / f"{loop}-{seed}"
            return [*command, "--seed", str(seed), "--out", str(out), "--set", f"pipelined={LOOPS[loop]}"]

        seeds, records = args.seeds[:2], []
        for layout_name in ("two serial side by side", "pipelined one at a time"):
            started = time.perf_counter()
            if layout_name.startswith("two serial"):
                running = [subprocess.Popen(run(seed, "serial")) for seed in seeds]
                codes = [process.wait() for process in running]
            else:
                codes = [subprocess.run(run(seed, "pipelined")).returncode for seed in seeds]
            seconds = time.perf_counter() - started
            assert codes == [0] * len(seeds), codes
            records.append(
                {
                    "measure": "layout",
                    "layout": layout_name,
                    "runs": len(seeds),
                    "steps_each": args.steps,
                    "seconds": round(seconds, 1),
                    "env_steps_per_s": round(len(seeds) * args.steps / seconds, 1),
                }
            )
            print(json.dumps(records[-1]), flush=True)
    return records


def plot(args) -> list[dict]:
    """``results/pipeline_curves.png``: per task, success against env steps and against minutes, the
    mean of each loop's seeds with their spread, from the ``curves`` records of ``--record``."""
    from dh2_lite.atomic_files import atomic_write_bytes
    from dh2_lite.plotting import figure_png, offscreen_figure, plot_mean_with_band

    records = [json.loads(line) for line in args.record.read_text().splitlines() if line.strip()]
    curves_by_task: dict[str, dict[str, list]] = {}
    for record in records:
        if record["measure"] == "curves":
            rows = [{"env_steps": s, "wall_seconds": t, "success_rate": y} for s, t, y in record["curve"]]
            task = " ".join([record["env"], record["algo"], *record["set"]])
            curves_by_task.setdefault(task, {}).setdefault(record["loop"], []).append(rows)
    figure, axes = offscreen_figure(2 * len(curves_by_task), figsize=(5.5 * 2 * len(curves_by_task), 3.6))
    for index, (task, by_loop) in enumerate(sorted(curves_by_task.items())):
        for offset, x in enumerate(("env_steps", "wall_seconds")):
            plot_mean_with_band(by_loop, x=x, ax=axes[2 * index + offset], title=task)
    path = args.record.with_name("pipeline_curves.png")
    atomic_write_bytes(path, figure_png(figure, dpi=100))
    print(f"wrote {path}")
    return []


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("measure", choices=["throughput", "curves", "transfer", "layout", "plot"])
    parser.add_argument("--env", default="FetchPush-v4")
    parser.add_argument("--algo", default="ddpg_her")
    parser.add_argument("--preset", default="fast")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--steps", type=int, default=12_000, help="throughput: env steps a run")
    parser.add_argument("--minutes", type=float, default=5.0, help="curves: a run's time cap")
    parser.add_argument("--target", type=float, default=0.9, help="curves: stop at this test success")
    parser.add_argument(
        "--to-the-cap",
        action="store_true",
        help="curves: train to the time cap, not to the target: the held-out test scores the cap's policy",
    )
    parser.add_argument(
        "--loops", nargs="+", choices=list(LOOPS), default=list(LOOPS), help="curves: which loops"
    )
    parser.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE")
    parser.add_argument("--record", type=Path, default=Path("results/pipeline.jsonl"))
    args = parser.parse_args()

    load = os.getloadavg()[0]
    print(f"load average at the start: {load:.2f} on {os.cpu_count()} cores", file=sys.stderr)
    measures = {
        "throughput": throughput,
        "curves": curves,
        "transfer": transfer,
        "layout": layout,
        "plot": plot,
    }
    records = measures[args.measure](args)
    common = {
        "env": args.env,
        "algo": args.algo,
        "preset": args.preset,
        "set": args.set,
        "load_average_at_start": round(load, 2),
        "cores": os.cpu_count(),
        "date": time.strftime("%Y-%m-%d %H:%M"),
    }
    if not records:
        return
    with args.record.open("a") as file:
        for record in records:
            file.write(json.dumps({**common, **record}) + "\n")


if __name__ == "__main__":
    main()
