"""Data-parallel training on torch.distributed (gloo, loopback): ranks agree, runs resume, failures stop.

Every test starts real processes through torchrun or ``train --workers``, on
127.0.0.1 only, each bounded by a timeout.
"""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import socket
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
import torch

from dh2_lite.run.settings import preset

pytestmark = pytest.mark.slow  # real training runs, each seconds to a minute

ROOT = Path(__file__).resolve().parent.parent

RANK_SCRIPT = textwrap.dedent(
    """
    import sys
    from pathlib import Path

    import numpy as np
    import torch

    from dh2_lite.rl.agent import DDPGAgent
    from dh2_lite.run.settings import preset
    from dh2_lite.run.distributed import join, leave
    from dh2_lite.rl.dimensions import EnvDimensions

    workers = join("cpu")
    torch.manual_seed(100 + workers.rank)  # each rank draws other weights: joining must make them equal
    dimensions = EnvDimensions(observation_dim=3, goal_dim=2, action_dim=2, horizon=5)
    agent = DDPGAgent(dimensions, preset("smoke").algorithm, "cpu", workers=workers)
    initial = {name: value.clone() for name, value in agent.actor.state_dict().items()}
    rng = np.random.default_rng(workers.rank)  # and each rank sees its own data
    episodes = {
        "observation": rng.normal(workers.rank, 1.0, size=(4, 6, 3)),
        "achieved_goal": rng.normal(size=(4, 6, 2)),
        "desired_goal": rng.normal(size=(4, 6, 2)),
        "action": rng.uniform(-1, 1, size=(4, 5, 2)),
    }
    agent.update_normalizers(episodes)
    for _ in range(int(sys.argv[2])):
        batch = {
            "observation": rng.normal(size=(16, 3)),
            "action": rng.uniform(-1, 1, size=(16, 2)),
            "next_observation": rng.normal(size=(16, 3)),
            "goal": rng.normal(size=(16, 2)),
            "reward": -rng.integers(0, 2, size=16).astype(np.float32),
        }
        agent.update(batch)
    out = Path(sys.argv[1])
    torch.save(
        {
            "initial_actor": initial,
            "state": {
                key: agent.state_dict()[key] for key in ("actor", "critic", "actor_target", "critic_target")
            },
            "episodes": episodes,
            "observation_normalizer": agent.observation_normalizer.state_dict(),
            "goal_normalizer": agent.goal_normalizer.state_dict(),
        },
        out / f"rank{workers.rank}.pt",
    )
    leave()
    """
)


def torchrun(*args: str, timeout: float = 180) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "torch.distributed.run", *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=timeout,
        env={**os.environ, "OMP_NUM_THREADS": "1"},
    )


def test_two_ranks_end_with_identical_parameters_and_the_union_statistics(tmp_path: Path):
    from dh2_lite.rl.normalizer import RunningNormalizer

    script = tmp_path / "rank.py"
    script.write_text(RANK_SCRIPT)
    completed = torchrun("--standalone", "--nproc-per-node", "2", str(script), str(tmp_path), "25")
    assert completed.returncode == 0, completed.stderr[-3000:]
    ranks = [torch.load(tmp_path / f"rank{rank}.pt", weights_only=False) for rank in (0, 1)]
    for network in ("actor", "critic", "actor_target", "critic_target"):
        for name, value in ranks[0]["state"][network].items():
            assert torch.equal(value, ranks[1]["state"][network][name]), (
                f"{network}.{name} differs between ranks"
            )
    moved = any(
        not torch.equal(value, ranks[0]["initial_actor"][name])
        for name, value in ranks[0]["state"]["actor"].items()
    )
    assert moved, "25 updates left the actor unchanged"
    union = RunningNormalizer(3)
    union.update(np.concatenate([rank["episodes"]["observation"] for rank in ranks]).clip(-200, 200))
    for rank in ranks:
        saved = rank["observation_normalizer"]
        assert saved["count"] == union.count == 2 * 4 * 6
        assert np.allclose(saved["sum"], union.sum, rtol=1e-12) and np.allclose(
            saved["sum_of_squares"], union.sum_of_squares, rtol=1e-12
        )


def test_with_n_workers_each_rank_makes_n_times_the_updates_of_a_cycle_unless_told_not_to():
    fast = preset("fast").loop
    assert [fast.updates_per_rank_cycle(n) for n in (1, 2, 8)] == [40, 80, 320]
    baselines = dataclasses.replace(fast, updates_times_workers=False)
    assert [baselines.updates_per_rank_cycle(n) for n in (1, 2, 8)] == [40, 40, 40]


def dh2(*args: str, timeout: float = 240, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "dh2_lite", *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=timeout,
        **kwargs,
    )


def history(out: Path) -> list[dict]:
    return [json.loads(line) for line in (out / "metrics.jsonl").read_text().splitlines()]


SMOKE_TRAIN = ("train", "--env", "FetchReach-v4", "--preset", "smoke", "--no-progress")


def start_in_own_group(*args: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "dh2_lite", *args],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )


def kill_tree(process: subprocess.Popen) -> None:
    """SIGKILL ``process`` and everything it started (the elastic launcher's ranks have their own group)."""
    import psutil

    tree = [process.pid, *(child.pid for child in psutil.Process(process.pid).children(recursive=True))]
    for pid in tree:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    process.communicate(timeout=30)


def wait_for(path: Path, seconds: float) -> None:
    deadline = time.monotonic() + seconds
    while not path.exists():
        assert time.monotonic() < deadline, f"{path} did not appear within {seconds} s"
        time.sleep(0.5)


@pytest.mark.slow
def test_two_workers_write_a_checkpoint_eval_loads_and_a_killed_run_resumes(tmp_path: Path):
    out = tmp_path / "run"
    trained = dh2(*SMOKE_TRAIN, "--steps", "800", "--out", str(out), "--workers", "2")
    assert trained.returncode == 0, trained.stderr[-2000:]
    rows = history(out)
    assert [row["workers"] for row in rows] == [2, 2] and rows[-1]["env_steps"] == 800  # both ranks' steps
    smoke = preset("smoke").loop
    cycles = 800 // (2 * smoke.episodes_per_cycle * 50)  # FetchReach's episodes last 50 steps
    assert rows[-1]["updates"] == cycles * 2 * smoke.updates_per_cycle, "each rank makes 2x the updates"
    assert (out / "replay_buffer.rank1.pt").exists(), "rank 1 keeps its own buffer for --resume"
    evaluated = dh2("eval", "--checkpoint", str(out / "checkpoint.pt"), "--episodes", "2")
    assert evaluated.returncode == 0 and json.loads(evaluated.stdout)["episodes"] == 2, evaluated.stderr

    killed = tmp_path / "killed"
    process = start_in_own_group(*SMOKE_TRAIN, "--steps", "1000000", "--out", str(killed), "--workers", "2")
    try:
        wait_for(killed / "replay_buffer.rank1.pt", 120)
        time.sleep(2.0)
    finally:
        kill_tree(process)  # the launcher and both ranks, at once
    saved = history(killed)[-1]["env_steps"]
    resumed = dh2(
        *SMOKE_TRAIN, "--steps", str(saved + 800), "--out", str(killed), "--workers", "2", "--resume"
    )
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    steps = [row["env_steps"] for row in history(killed)]
    # Seen once (17 December 2026, a loaded machine): [400, 800] after a resume to 1,200 that
    # exited 0. What fits it: the kill came between rank 0's buffer write at 1,200 and its
    # checkpoint's, so the resumed run's budget was met at its start and it never logged the test
    # pending at 1,200 (fixed; test_pipeline's budget-already-met test makes that state on purpose).
    # What it printed and the files' times are in the message, should it happen again.
    moments = {path.name: path.stat().st_mtime for path in killed.iterdir()}
    said = (resumed.stdout[-500:], resumed.stderr[-1500:])
    assert steps == sorted(steps) and steps[-1] >= saved + 800, (steps, said, moments)


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


@pytest.mark.slow
def test_two_machines_simulated_by_two_torchrun_nodes_train_together(tmp_path: Path):
    out, port = tmp_path / "run", free_port()
    nodes = [
        subprocess.Popen(
            [
                sys.executable,
                "-m",
                "torch.distributed.run",
                "--nnodes",
                "2",
                "--node-rank",
                str(rank),
                "--nproc-per-node",
                "1",
                "--rdzv-backend",
                "c10d",
                "--rdzv-endpoint",
                f"127.0.0.1:{port}",
                "--rdzv-id",
                "dh2-test",
                "-m",
                "dh2_lite",
                *SMOKE_TRAIN,
                "--steps",
                "800",
                "--out",
                str(out),
            ],  # fmt: skip
            cwd=ROOT,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env={**os.environ, "OMP_NUM_THREADS": "1"},
        )
        for rank in (0, 1)
    ]
    try:
        outputs = [node.communicate(timeout=240) for node in nodes]
    finally:
        for node in nodes:
            node.kill()
    for node, (_, stderr) in zip(nodes, outputs):
        assert node.returncode == 0, stderr[-2000:]
    rows = history(out)
    assert rows[-1]["workers"] == 2 and rows[-1]["env_steps"] == 800, rows


@pytest.mark.slow
def test_a_killed_rank_stops_the_run_with_one_line(tmp_path: Path):
    import psutil

    out = tmp_path / "run"
    process = start_in_own_group(*SMOKE_TRAIN, "--steps", "1000000", "--out", str(out), "--workers", "2")
    try:
        wait_for(out / "replay_buffer.rank1.pt", 120)
        ranks = [
            child
            for child in psutil.Process(process.pid).children(recursive=True)
            if child.environ().get("RANK") == "1"
            and "dh2_lite" in " ".join(child.cmdline())
            and child.parent().environ().get("RANK") != "1"  # not the rank's own collector
        ]
        assert len(ranks) == 1, ranks
        ranks[0].kill()
        killed_at = time.monotonic()
        _, stderr = process.communicate(timeout=60)
        stopped_after = time.monotonic() - killed_at
    finally:
        if process.poll() is None:
            kill_tree(process)
    lines = stderr.strip().splitlines()
    assert process.returncode != 0 and len(lines) == 1 and lines[0].startswith("error: worker rank 1"), stderr
    assert "SIGKILL" in lines[0] and "Traceback" not in stderr
    assert stopped_after < 30, f"the other rank took {stopped_after:.0f} s to stop"
    evaluated = dh2("eval", "--checkpoint", str(out / "checkpoint.pt"), "--episodes", "1")
    assert evaluated.returncode == 0, "the last checkpoint must stay loadable"
