"""The pipelined loop (``run.collector``): deterministic, resumable, and no process left behind.

Each run is a short FetchReach run with the smoke preset, budgeted in steps.
"""

import json
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import pytest

from dh2_lite.rl.agent import AgentFunctions
from dh2_lite.rl.losses import critic_loss
from dh2_lite.run.checkpoint import load_checkpoint
from dh2_lite.run.interrupts import TrainingInterrupted
from dh2_lite.run.request import TrainRequest
from dh2_lite.run.settings import preset
from dh2_lite.run.training import train
from dh2_lite.run.training_run import TrainingFunctions

REPO = Path(__file__).resolve().parents[1]
ENVIRONMENT = dict(os.environ, PYTHONPATH=str(REPO))

pytestmark = pytest.mark.slow


def children_of(pid: int) -> set[int]:
    """The living child processes of ``pid`` (Linux's /proc), zombies left out."""
    found: set[int] = set()
    for task in Path(f"/proc/{pid}/task").iterdir():
        try:
            found |= {int(child) for child in (task / "children").read_text().split()}
        except (OSError, ValueError):
            pass
    living = set()
    for child in found:
        try:
            state = Path(f"/proc/{child}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if state != "Z":
            living.add(child)
    return living


def is_running(pid: int) -> bool:
    """Whether process ``pid`` exists and is not a zombie (dead, waiting to be reaped)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


class ChildWatch:
    """Samples this process's children every 10 ms while a ``with`` block runs; ``seen``: all of them."""

    def __init__(self) -> None:
        self.before = children_of(os.getpid())
        self.seen: set[int] = set()
        self._done = threading.Event()

    def __enter__(self) -> "ChildWatch":
        def watch() -> None:
            while not self._done.is_set():
                self.seen |= children_of(os.getpid()) - self.before
                time.sleep(0.01)

        self._thread = threading.Thread(target=watch, daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exception) -> None:
        self._done.set()
        self._thread.join()


def curve(history: list[dict]) -> list[dict]:
    return [{key: value for key, value in row.items() if key != "wall_seconds"} for row in history]


def smoke(pipelined: bool, **changes) -> TrainRequest:
    fields = dict(steps=800, seed=5, preset="smoke", overrides={"pipelined": pipelined})
    fields.update(changes)
    return TrainRequest("FetchReach-v4", "ddpg_her", **fields)


def test_pipelined_and_serial_runs_are_each_deterministic_and_only_pipelined_runs_a_collector():
    curves, collectors = {}, {}
    for pipelined in (True, False):
        runs = []
        for _ in range(2):
            with ChildWatch() as watch:
                runs.append(train(smoke(pipelined), progress=False))
            collectors[pipelined] = watch.seen
        assert curve(runs[0].history) == curve(runs[1].history), (
            f"pipelined={pipelined}: same seed, same curve"
        )
        assert [row["env_steps"] for row in runs[0].history] == [200, 400, 600, 800]
        curves[pipelined] = curve(runs[0].history)
    assert len(collectors[True]) == 1 and not collectors[False], collectors
    # The collector draws its own random streams, so the two loops are two different runs.
    assert curves[True] != curves[False]


def test_a_resumed_pipelined_run_continues_exactly_as_one_that_was_never_stopped(tmp_path):
    whole = train(smoke(True, steps=1200), progress=False)
    train(smoke(True, out_dir=tmp_path / "run", steps=600), progress=False)
    resumed = train(smoke(True, out_dir=tmp_path / "run", steps=1200, resume=True), progress=False)
    assert curve(resumed.history) == curve(whole.history)


def test_a_resumed_run_whose_budget_is_already_met_still_logs_the_test_its_last_epoch_left(tmp_path):
    # The state a SIGKILL between a buffer's write and the checkpoint's leaves (seen once in
    # test_distributed's killed two-worker run): saved after an epoch whose test is still pending.
    # A stop signal in the third cycle's updates leaves it too, deterministically: the buffer holds
    # 300 steps and the pending test of the policy at 200.
    whole = train(smoke(True, steps=400), progress=False)
    calls = []

    def critic_loss_that_stops_in_cycle_3(q, target):
        calls.append(1)
        if len(calls) == 2 * preset("smoke").loop.updates_per_cycle + 2:
            os.kill(os.getpid(), signal.SIGINT)
        return critic_loss(q, target)

    stopping = TrainingFunctions(agent=AgentFunctions(critic_loss=critic_loss_that_stops_in_cycle_3))
    out = tmp_path / "run"
    with pytest.raises(TrainingInterrupted) as interrupted:
        train(smoke(True, out_dir=out, steps=10_000), progress=False, functions=stopping)
    assert interrupted.value.env_steps == 300
    resumed = train(smoke(True, out_dir=out, steps=300, resume=True), progress=False)
    assert resumed.stopped_because == "step budget"
    assert curve(resumed.history) == curve(whole.history)[:1], "the pending test of the policy at 200"
    saved = [json.loads(line) for line in (out / "metrics.jsonl").read_text().splitlines()]
    assert [row["env_steps"] for row in saved] == [200], "and its row is saved"
    assert load_checkpoint(out / "checkpoint.pt")[1]["history"] == saved


NOTEBOOK_LIKE_CALLER = textwrap.dedent(
    """
    import os, signal, sys, threading
    sys.path.insert(0, {tests!r})
    from test_pipeline import children_of
    from dh2_lite.rl.agent import AgentFunctions
    from dh2_lite.run.interrupts import TrainingInterrupted
    from dh2_lite.run.request import TrainRequest
    from dh2_lite.run.training import train
    from dh2_lite.run.training_run import TrainingFunctions

    def request(**changes):
        return TrainRequest("FetchReach-v4", "ddpg_her", preset="smoke", seed=0, **changes)

    def broken_critic_loss(*args, **kwargs):
        raise ValueError("a student's bug")

    train(request(steps=200), progress=False)
    print("finished", len(children_of(os.getpid())), flush=True)

    threading.Timer(1.5, os.kill, (os.getpid(), signal.SIGINT)).start()  # a kernel interrupt
    try:
        train(request(steps=10**7, out_dir={out!r}), progress=False)
    except TrainingInterrupted:
        print("interrupted", len(children_of(os.getpid())), flush=True)

    try:
        train(request(steps=200), progress=False,
              functions=TrainingFunctions(agent=AgentFunctions(critic_loss=broken_critic_loss)))
    except ValueError:
        print("raised", len(children_of(os.getpid())), flush=True)
    """
)


def test_no_process_outlives_train_in_a_notebook_like_caller(tmp_path):
    code = NOTEBOOK_LIKE_CALLER.format(tests=str(REPO / "tests"), out=str(tmp_path / "run"))
    completed = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=ENVIRONMENT, timeout=300
    )
    assert completed.returncode == 0, completed.stderr[-3000:]
    lines = completed.stdout.split()
    assert lines == ["finished", "0", "interrupted", "0", "raised", "0"], (completed.stdout, completed.stderr)


TRAIN_SMOKE = [sys.executable, "-m", "dh2_lite", "train", "--env", "FetchReach-v4", "--preset", "smoke"]


def start_train_with_collector(out: Path) -> tuple[subprocess.Popen, int]:
    """A long smoke ``train`` into ``out``, once it has saved a checkpoint: it and its collector's pid."""
    process = subprocess.Popen(
        [*TRAIN_SMOKE, "--steps", "10000000", "--out", str(out), "--no-progress"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=ENVIRONMENT,
    )
    deadline = time.monotonic() + 120
    while not (out / "checkpoint.pt").exists() or not children_of(process.pid):
        assert process.poll() is None, process.communicate()
        assert time.monotonic() < deadline, "no checkpoint and collector within 120 s"
        time.sleep(0.05)
    (collector,) = children_of(process.pid)
    return process, collector


def test_a_killed_collector_ends_the_run_in_one_line_and_leaves_a_resumable_folder(tmp_path):
    out = tmp_path / "run"
    process, collector = start_train_with_collector(out)
    os.kill(collector, signal.SIGKILL)
    _, err = process.communicate(timeout=120)
    assert process.returncode == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].endswith("continue with --resume"), lines[0]

    _, saved = load_checkpoint(out / "checkpoint.pt")
    assert lines[0].startswith(
        f"error: the collector process (pid {collector}) was killed by signal 9 after "
    )
    resumed = subprocess.run(
        [
            *TRAIN_SMOKE,
            "--steps",
            str(saved["env_steps"] + 400),
            "--out",
            str(out),
            "--no-progress",
            "--resume",
        ],
        capture_output=True,
        text=True,
        env=ENVIRONMENT,
        timeout=300,
    )
    assert resumed.returncode == 0, resumed.stderr
    _, finished = load_checkpoint(out / "checkpoint.pt")
    assert finished["history"][: len(saved["history"])] == saved["history"]
    assert finished["env_steps"] == saved["env_steps"] + 400


def test_a_killed_caller_takes_its_collector_with_it(tmp_path):
    """A notebook kernel restarted (SIGKILL): its collector ends too, it is not left running."""
    code = (
        "from dh2_lite.run.request import TrainRequest\n"
        "from dh2_lite.run.training import train\n"
        "train(TrainRequest('FetchReach-v4', preset='smoke', steps=10**7), progress=False)\n"
    )
    caller = subprocess.Popen([sys.executable, "-c", code], env=ENVIRONMENT, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    while not children_of(caller.pid):
        assert caller.poll() is None, caller.communicate()
        assert time.monotonic() < deadline, "no collector within 120 s"
        time.sleep(0.05)
    (collector,) = children_of(caller.pid)
    caller.kill()
    caller.wait()
    deadline = time.monotonic() + 10
    while is_running(collector) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not is_running(collector), f"the collector {collector} outlived its killed caller"


SPAWNED_COLLECTOR = textwrap.dedent(
    """
    import json
    from dh2_lite.run.request import TrainRequest
    from dh2_lite.run.training import train
    import dh2_lite.run.collector
    dh2_lite.run.collector.START_METHOD = "spawn"  # as on macOS and Windows
    request = TrainRequest("FetchReach-v4", "ddpg_her", steps=400, seed=5, preset="smoke")
    result = train(request, progress=False)
    print(json.dumps([{k: v for k, v in row.items() if k != "wall_seconds"} for row in result.history]))
    """
)


def test_a_spawned_collector_plays_the_same_run_as_a_forked_one():
    """macOS and Windows spawn the collector: it must be startable that way, and play the same run."""
    completed = subprocess.run(
        [sys.executable, "-c", SPAWNED_COLLECTOR],
        capture_output=True,
        text=True,
        env=ENVIRONMENT,
        timeout=300,
    )
    assert completed.returncode == 0, completed.stderr[-3000:]
    spawned = json.loads(completed.stdout.strip().splitlines()[-1])
    forked = train(smoke(True, steps=400), progress=False)
    assert spawned == curve(forked.history)


def test_a_stopped_collector_lets_a_stop_signal_end_the_run_at_once_saved(tmp_path):
    """SIGSTOP of the collector left ``train`` deaf to SIGTERM (issue 38): it waited in a ``recv``."""
    out = tmp_path / "run"
    process, collector = start_train_with_collector(out)
    os.kill(collector, signal.SIGSTOP)
    time.sleep(1.0)  # the learner is now waiting for episodes that will not come
    stopped_at = time.monotonic()
    process.send_signal(signal.SIGTERM)
    try:
        _, err = process.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        process.kill()
        os.kill(collector, signal.SIGKILL)
        raise AssertionError("train ignored SIGTERM while its collector was stopped") from None
    assert process.returncode == 143, err
    assert time.monotonic() - stopped_at < 30, "the stop waited for the stopped collector"
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("saved after ") and "Traceback" not in err, err
    assert not is_running(collector), "the stopped collector was left behind"
    _, saved = load_checkpoint(out / "checkpoint.pt")
    assert saved["env_steps"] > 0


def test_a_silent_collector_is_given_up_in_one_line(tmp_path):
    from dh2_lite.run.collector import Collector, CollectorDied
    from dh2_lite.tasks.envs import env_dimensions, make_env

    config = preset("smoke")
    env = make_env("FetchReach-v4")
    collector = Collector(
        "FetchReach-v4", env_dimensions(env), config, config.algorithm.make_exploration(), 0, 0, silence_s=2
    )
    env.close()
    pid = collector.pid
    os.kill(pid, signal.SIGSTOP)
    started = time.monotonic()
    collector.collect(0, 0.3, {})
    with pytest.raises(CollectorDied, match=rf"the collector process \(pid {pid}\) did not answer for 2 s"):
        collector.episodes()
    assert 2 <= time.monotonic() - started < 15
    assert not is_running(pid), "the silent collector was left running"
