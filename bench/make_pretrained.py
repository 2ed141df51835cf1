"""Train, measure and ship one policy to ``pretrained/`` (the actor and normalisers, safetensors + JSON).

The run is resumable (its folder keeps the checkpoint). A new policy is compared with the one
already shipped on fresh *selection* episodes (seeds 3,000,000+), with the very float16 weights
that ship, and replaces it only if better; the one shipped is then *reported* on other, disjoint
episodes (seeds 4,000,000+), and its JSON records both ranges (``selection_seeds``,
``report_seeds``): a policy chosen as the best on the episodes that then report it overstates
itself. Examples (the commands of pretrained/):

    python bench/make_pretrained.py --env FetchReach-v4 --algo ddpg_her --seconds 90
    python bench/make_pretrained.py --env FetchPickAndPlace-v4 --algo dh2 --seconds 240

``--from-table results/table1.json`` trains nothing: for every task and algorithm it takes the
``fast`` run of the 10-minute reproduction that scored best on its 100 test episodes, and ships it
if it beats the shipped one on the selection episodes. ``--from-to-target
results/table1_to_target.json`` ships, for every task and method, the best converged run of the
paper's experiment (``reproduce --to-target``), chosen on its own tests and reported on the
table's held-out episodes. ``--remeasure-shipped`` gives every shipped policy without them its
two ranges, reporting it anew on the report episodes. ``--from-run DIR --command "..."`` ships a
finished run's folder the same way (a benchmark's run, say), recording the command that trained it;
a run trained with ``--snapshot-every`` offers each kept moment too, and the best on the selection
episodes is the one compared.
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from pathlib import Path

from dh2_lite.rl.config import DEMONSTRATION_ALGORITHMS
from dh2_lite.run.overrides import parse_overrides
from dh2_lite.run.pretrained import export_policy, load_policy, shipped_policy
from dh2_lite.run.request import TrainRequest
from dh2_lite.run.training import train
from dh2_lite.tasks.envs import make_task_env
from dh2_lite.tasks.evaluation import evaluate

SELECTION_SEED = 3_000_000
"""A new policy is compared with the shipped one on fresh episodes seeded from here (neither
training's nor its tests' seeds)..."""
REPORT_SEED = 4_000_000
"""...and the one shipped is reported on episodes seeded from here: a disjoint range, so the number
in its JSON is not the one it was chosen on."""


def float16_success(agent, description: dict, episodes: int, seed: int) -> tuple[float, Path]:
    """The success of the float16 weights that would ship (exported as a candidate), and the candidate."""
    candidate = Path("runs/pretrained") / f"{description['env_id']}-{description['algo']}.json"
    export_policy(agent, {**description, "success_rate": 0.0, "success_episodes": episodes}, candidate)
    return shipped_success(candidate, episodes, seed), candidate


def shipped_success(path: Path, episodes: int, seed: int) -> float:
    """The success of the policy file ``path`` on ``episodes`` episodes seeded ``seed``, ``seed + 1``, ..."""
    agent, description = load_policy(path)
    env = make_task_env(description["env_id"])
    success = evaluate(agent.act, env, episodes, seed)["success_rate"]
    env.close()
    return float(success)


def ship(agent, description: dict, selection: tuple[list[int], float], report_seed: int, episodes: int):
    """Ship ``agent``: chosen on ``selection`` (seeds ``[first, end)``, success), reported on
    ``episodes`` episodes from ``report_seed`` with the float16 weights that ship."""
    report, _ = float16_success(agent, description, episodes, report_seed)
    seeds, chosen_success = selection
    if set(range(*seeds)) & set(range(report_seed, report_seed + episodes)):
        raise ValueError(f"the selection seeds {seeds} overlap the report seeds from {report_seed}")
    description = {
        **description,
        "success_rate": report,
        "success_episodes": episodes,
        "selection_seeds": list(seeds),
        "selection_success": chosen_success,
        "report_seeds": [report_seed, report_seed + episodes],
    }
    export_policy(agent, description, shipped_policy(description["env_id"], description["algo"]))
    print(json.dumps({**description, "shipped": True}), flush=True)


def ship_if_better(agent, description: dict, episodes: int, success: float | None = None) -> None:
    """Compare ``agent`` with the shipped policy on the selection episodes; ship the better, reported
    on the disjoint report episodes. ``success``: the agent's selection success, when measured already."""
    seeds = [SELECTION_SEED, SELECTION_SEED + episodes]
    if success is None:
        success, _ = float16_success(agent, description, episodes, SELECTION_SEED)
    target = shipped_policy(description["env_id"], description["algo"])
    previous = shipped_success(target, episodes, SELECTION_SEED) if target.exists() else -1.0
    if success > previous:
        ship(agent, description, (seeds, success), REPORT_SEED, episodes)
    else:
        print(json.dumps({**description, "shipped": False, "selection": success, "previous": previous}))


def ship_from_run(folder: Path, command: str, episodes: int) -> None:
    """Ship a finished run's policy if it beats the shipped one on the selection episodes; ``command``
    is what trained it, recorded as given.

    The candidates are every snapshot the run kept (``train --snapshot-every``) and
    ``folder/checkpoint.pt`` when it is newer (``RunFolder.kept_moments``); each is tested on the
    selection episodes and the best goes on. The report episodes never see the others, so the
    number shipped is not the maximum of a choice.
    """
    from dh2_lite.run.run_folder import RunFolder
    from dh2_lite.run.trained_policy import load_agent

    run = RunFolder(folder)
    # Nothing kept: load_agent refuses the missing checkpoint.pt in its own words.
    moments = run.kept_moments() or [(0, run.checkpoint_path)]
    best = None
    for _, path in moments:
        agent, metadata = load_agent(path)
        description = {
            "env_id": metadata["env_id"],
            "algo": metadata["algo"],
            "preset": metadata["request"]["preset"],
            "seed": metadata["seed"],
            "env_steps": metadata["env_steps"],
            "wall_seconds": round(metadata["wall_seconds"], 2),
            "command": command,
            "config": metadata["config"],  # the run's settings: the JSON keeps its loop's
        }
        success, _ = float16_success(agent, description, episodes, SELECTION_SEED)
        if len(moments) > 1:
            print(
                json.dumps({"candidate": str(path), "env_steps": metadata["env_steps"], "selection": success})
            )
        if best is None or success > best[2]:
            best = (agent, description, success)
    assert best is not None
    ship_if_better(*best[:2], episodes, success=best[2])


def remeasure_shipped(episodes: int) -> None:
    """Give every shipped policy that lacks them its ranges: it was chosen on the selection episodes
    (``make_pretrained`` compared candidates on them, seeds 3,000,000+), and is reported anew on the
    report episodes. The weights are not touched (float16 in, float16 out)."""
    from dh2_lite.run.pretrained import RANGE_FIELDS, pretrained_dir

    for path in sorted(pretrained_dir().glob("*.json")):
        agent, description = load_policy(path)
        if all(field in description for field in RANGE_FIELDS):
            continue
        chosen = (
            [SELECTION_SEED, SELECTION_SEED + description["success_episodes"]],
            description["success_rate"],
        )
        ship(agent, description, chosen, REPORT_SEED, episodes)


def run_description(row: dict, command: str) -> dict:
    """A shipped policy's descriptive fields from a reproduction table's row, and the command that made it."""
    fields = ("env_id", "algo", "preset", "seed", "env_steps", "wall_seconds")
    return {**{field: row[field] for field in fields}, "command": command}


def ship_from_to_target(table: Path, episodes: int) -> None:
    """For each task and method of ``reproduce --to-target``'s table: ship the best converged run.

    Best: reached the paper's number, then the highest success on its selection episodes at its
    last test, then the fewest steps to the number. Reported on the table's held-out episodes
    (``REPORT_SEED`` of ``experiments.table1_to_target``) with the float16 weights that ship; the
    selection range is the run's own tests (``EVAL_SEED`` + i).
    """
    from dh2_lite.lessons import table1_to_target
    from dh2_lite.run.trained_policy import load_agent

    best: dict[tuple[str, str], tuple[tuple, dict]] = {}
    for row in json.loads(table.read_text())["runs"]:
        if row["preset"] != "fast":
            continue
        last_selection = row["curve"][-1][2] if row["curve"] else 0.0
        rank = (row["reached"], last_selection, -(row["env_steps_to_target"] or row["env_steps"]))
        key = (row["env_id"], row["algo"])
        if key not in best or rank > best[key][0]:
            best[key] = (rank, row)
    for (env_id, algo), (rank, row) in sorted(best.items()):
        agent, metadata = load_agent(Path(row["run"]) / "checkpoint.pt")
        description = {**run_description(row, to_target_command(row)), "config": metadata["config"]}
        selection = (row["selection_seeds"], rank[1])
        ship(agent, description, selection, table1_to_target.REPORT_SEED, episodes)


def to_target_command(row: dict) -> str:
    """The command that trains a to-target table's cell afresh (``reproduce --to-target`` runs it, in
    ``runs/table1/``, with the task's demonstrations there when the method needs them)."""
    from dh2_lite.lessons import table1_to_target
    from dh2_lite.rl.config import DEMONSTRATION_ALGORITHMS

    fields = ("env_id", "algo", "preset", "seed", "steps_cap", "target")
    cell = table1_to_target.TargetCell(*(row[field] for field in fields))
    runs = Path("runs/table1")
    demos = runs / f"demos-{cell.env_id}.npz" if cell.algo in DEMONSTRATION_ALGORITHMS else None
    arguments = table1_to_target.train_arguments(cell, runs / cell.name, demos, resume=False)
    return "python -m dh2_lite " + shlex.join(arguments)


def ship_from_table(table: Path, episodes: int) -> None:
    """For each (task, algorithm) of ``table``: the best ``fast`` run, shipped if it beats the shipped one."""
    from dh2_lite.run.trained_policy import load_agent

    best: dict[tuple[str, str], dict] = {}
    for row in json.loads(table.read_text())["runs"]:
        key = (row["env_id"], row["algo"])
        if (
            row["preset"] == "fast"
            and row["success_rate"] > best.get(key, {"success_rate": -1})["success_rate"]
        ):
            best[key] = row
    for (env_id, algo), row in sorted(best.items()):
        agent, metadata = load_agent(Path(row["run"]) / "checkpoint.pt")
        command = (
            f"python -m dh2_lite reproduce --tasks {env_id} --algos {algo} --presets {row['preset']} "
            f"--seeds {row['seed']} --seconds {row['budget_seconds']:g}"
        )
        description = {**run_description(row, command), "config": metadata["config"]}
        ship_if_better(agent, description, episodes)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--from-table", type=Path, help="ship the best runs of a table1.json instead")
    parser.add_argument(
        "--from-to-target", type=Path, help="ship the best converged runs of a table1_to_target.json"
    )
    parser.add_argument(
        "--remeasure-shipped", action="store_true", help="give shipped policies without them their ranges"
    )
    parser.add_argument("--from-run", type=Path, help="ship a finished run's folder (with --command)")
    parser.add_argument("--command", help="with --from-run: the command that trained it")
    parser.add_argument("--env")
    parser.add_argument("--algo", default="dh2")
    parser.add_argument("--preset", default="fast")
    parser.add_argument("--seconds", type=float)
    parser.add_argument("--target", type=float, default=0.98, help="stop early at this test success")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--demos", type=int, default=100, help="scripted demonstrations for dh2")
    parser.add_argument("--episodes", type=int, default=100, help="fresh episodes the shipped success uses")
    parser.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE")
    args = parser.parse_args()
    if args.from_table:
        ship_from_table(args.from_table, args.episodes)
        return
    if args.from_to_target:
        ship_from_to_target(args.from_to_target, args.episodes)
        return
    if args.remeasure_shipped:
        remeasure_shipped(args.episodes)
        return
    if args.from_run:
        if not args.command:
            parser.error("--from-run needs --command: the command that trained the run, for its JSON")
        ship_from_run(args.from_run, args.command, args.episodes)
        return
    if args.env is None or args.seconds is None:
        parser.error("--env and --seconds are required unless --from-table is given")

    out = Path("runs/pretrained") / f"{args.env}-{args.algo}-{args.preset}-seed{args.seed}"
    demos = None
    if args.algo in DEMONSTRATION_ALGORITHMS:
        from dh2_lite.demos.recording import PLANNED_TASKS, record_episodes

        planner = args.env in PLANNED_TASKS  # FetchSlide: the planning demonstrator, as reproduce's
        demos = record_episodes(
            args.env, args.demos, seed=10_000, only_successful=True, progress=False, planner=planner
        )
    result = train(
        TrainRequest(
            args.env,
            args.algo,
            out_dir=out,
            overrides=parse_overrides(args.set),
            seconds=args.seconds,
            target_success=args.target,
            seed=args.seed,
            demos=demos,
            resume=(out / "checkpoint.pt").exists(),
            preset=args.preset,
        ),
        progress=False,
    )
    last = result.history[-1]
    description = {
        "env_id": args.env,
        "algo": args.algo,
        "preset": args.preset,
        "seed": args.seed,
        "env_steps": last["env_steps"],
        "wall_seconds": last["wall_seconds"],
        "command": "python bench/make_pretrained.py " + " ".join(sys.argv[1:]),
    }
    ship_if_better(result.agent, description, args.episodes)


if __name__ == "__main__":
    main()
