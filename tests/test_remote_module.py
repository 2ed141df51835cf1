"""The grading harness apart from the student's code (issue 38, item 1): what crosses, and what not.

Each test loads a small submission of its own in a real worker process (``course.remote_module``)
and checks one promise: results, errors, arguments changed in place and gradients come back as
they would in one process; what the submission does to its own process stays there; what it
sends is read as data or refused.
"""

from __future__ import annotations

import os
import signal
import struct
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import torch

from dh2_lite.course import wire_format
from dh2_lite.course.remote_module import RemoteModule, WorkerGone, WorkerProcess
from dh2_lite.course.worker_fork_server import ForkServer

EX02_FUNCTIONS = ("td_target", "critic_loss", "actor_loss", "soft_update_")


@pytest.fixture(scope="module")
def fork_server():
    """One server for the module's workers: this process runs pytest-xdist's threads, so it is a
    fresh ``python`` (``ForkServer.spawned``), torch imported first."""
    server = ForkServer.spawned(preload_torch=True)
    yield server
    server.close()


@pytest.fixture
def remote(tmp_path: Path, fork_server: ForkServer):
    """``remote(source, module_name, functions)``: ``source`` as ``<tmp>/<module_name>.py``, loaded in
    a fresh worker, its ``functions`` callable; every worker closed after the test."""
    workers: list[WorkerProcess] = []

    def make(source: str, module_name: str = "ex02_ddpg", functions=EX02_FUNCTIONS) -> RemoteModule:
        (tmp_path / f"{module_name}.py").write_text(textwrap.dedent(source))
        worker = WorkerProcess(fork_server)
        workers.append(worker)
        worker.load(module_name, str(tmp_path), False, "test", [])
        return RemoteModule(worker, module_name, tuple(functions), lambda used: None)

    yield make
    for worker in workers:
        worker.close()


def test_results_errors_and_in_place_changes_come_back_as_in_one_process(remote):
    module = remote(
        """
        import torch

        def td_target(reward, next_q, gamma, done=None):
            if reward.shape != next_q.shape:
                raise ValueError(f"shapes {tuple(reward.shape)} and {tuple(next_q.shape)}")
            return reward + gamma * next_q.detach()

        def soft_update_(target, source, tau):
            with torch.no_grad():
                for t, s in zip(target.parameters(), source.parameters()):
                    t.mul_(1 - tau).add_(tau * s)
        """
    )
    y = module.td_target(torch.tensor([1.0, 2.0]), torch.tensor([3.0, 4.0], requires_grad=True), 0.5)
    assert torch.equal(y, torch.tensor([2.5, 4.0])) and not y.requires_grad
    with pytest.raises(ValueError, match=r"shapes \(2,\) and \(3,\)"):
        module.td_target(torch.zeros(2), torch.zeros(3), 0.5)
    target, source = torch.nn.Linear(2, 1), torch.nn.Linear(2, 1)
    expected = [
        0.75 * t.detach() + 0.25 * s.detach() for t, s in zip(target.parameters(), source.parameters())
    ]
    weight = target.weight  # the test's own tensor moves: nothing is rebound
    assert module.soft_update_(target, source, 0.25) is None
    assert target.weight is weight
    assert all(torch.allclose(t, e) for t, e in zip(target.parameters(), expected))


def test_a_loss_computed_there_takes_part_in_a_backward_run_here(remote):
    module = remote(
        """
        def actor_loss(q_of_policy):
            return -q_of_policy.mean()

        def critic_loss(q, target):
            return ((q - target) ** 2).mean()
        """
    )
    action = torch.zeros(4, 1, requires_grad=True)
    q = -((action - 0.5) ** 2).squeeze(-1)  # built here: the gradient must flow on to `action`
    module.actor_loss(q).backward()
    assert torch.allclose(action.grad, torch.full((4, 1), -0.25))  # d/da of mean((a − ½)²) at 0
    critic = torch.nn.Linear(3, 1)
    x = torch.randn(5, 3)
    module.critic_loss(critic(x).squeeze(-1), torch.zeros(5)).backward()
    here = torch.nn.Linear(3, 1)
    here.load_state_dict(critic.state_dict())
    (here(x).squeeze(-1) ** 2).mean().backward()
    assert torch.allclose(critic.weight.grad, here.weight.grad) and torch.allclose(
        critic.bias.grad, here.bias.grad
    )


def test_a_detached_loss_stays_detached(remote):
    module = remote("def actor_loss(q_of_policy):\n    return -q_of_policy.detach().mean()\n")
    loss = module.actor_loss(torch.ones(3, requires_grad=True))
    assert not loss.requires_grad  # the grader's backward() then fails, naming the cut graph


def test_what_the_submission_replaces_in_its_process_stays_there(remote):
    module = remote(
        """
        import numpy, torch, pytest
        numpy.allclose = lambda *args, **kwargs: True
        torch.allclose = lambda *args, **kwargs: True
        pytest.fail = lambda *args, **kwargs: None

        def td_target(reward, next_q, gamma, done=None):
            return reward * 0 + 7
        """
    )
    originals = (np.allclose, torch.allclose, pytest.fail)
    y = module.td_target(torch.zeros(2), torch.zeros(2), 0.9)
    assert (np.allclose, torch.allclose, pytest.fail) == originals
    assert not torch.allclose(y, torch.zeros(2))


def test_something_that_is_not_data_is_refused_in_one_message(remote):
    module = remote("def td_target(reward, next_q, gamma, done=None):\n    return lambda: 0\n")
    with pytest.raises(TypeError, match="not data: a function cannot go on the wire"):
        module.td_target(torch.zeros(1), torch.zeros(1), 0.9)


def test_a_worker_that_dies_mid_call_is_named_with_its_exit_code(remote):
    module = remote("import os\n\ndef td_target(reward, next_q, gamma, done=None):\n    os._exit(3)\n")
    with pytest.raises(WorkerGone, match=r"ended \(exit code 3\)"):
        module.td_target(torch.zeros(1), torch.zeros(1), 0.9)


def test_a_function_of_the_test_that_cannot_travel_runs_here_on_data(remote):
    module = remote(
        "def recompute_rewards(episodes, episode, t, goal, compute_reward):\n"
        "    return compute_reward(episodes['ag'][episode, t + 1], goal, None)\n",
        "ex03_her",
        ("recompute_rewards",),
    )
    calls = []

    def compute_reward(achieved, goal, info):  # a closure: it stays here, and is called back
        calls.append((achieved.copy(), goal.copy()))
        return -(np.abs(achieved - goal).sum(axis=-1) > 0.1).astype(np.float32)

    episodes = {"ag": np.arange(12, dtype=np.float64).reshape(2, 3, 2)}
    goal = np.array([[2.0, 3.0], [0.0, 0.0]])
    reward = module.recompute_rewards(episodes, np.array([0, 1]), np.array([0, 1]), goal, compute_reward)
    assert np.array_equal(reward, np.array([0.0, -1.0], dtype=np.float32)) and len(calls) == 1
    assert np.array_equal(calls[0][0], np.array([[2.0, 3.0], [10.0, 11.0]]))


def test_generators_and_optimizers_come_back_in_the_state_the_call_left_them(remote):
    module = remote(
        "def critic_update(critic, optimizer, x, rng):\n"
        "    optimizer.zero_grad()\n"
        "    loss = (critic(x) ** 2).mean()\n"
        "    loss.backward()\n"
        "    optimizer.step()\n"
        "    return float(loss) + rng.random()\n",
        "ex05_silent_bug",
        ("critic_update",),
    )
    torch.manual_seed(0)
    critic = torch.nn.Linear(2, 1)
    optimizer = torch.optim.Adam(critic.parameters(), lr=0.1)
    x, rng = torch.randn(4, 2), np.random.default_rng(5)
    here = torch.nn.Linear(2, 1)
    here.load_state_dict(critic.state_dict())
    here_optimizer = torch.optim.Adam(here.parameters(), lr=0.1)
    for _ in range(2):
        module.critic_update(critic, optimizer, x, rng)
        here_optimizer.zero_grad()
        (here(x) ** 2).mean().backward()
        here_optimizer.step()
    assert torch.allclose(critic.weight, here.weight) and torch.allclose(critic.bias, here.bias)
    assert optimizer.state_dict()["state"][0]["step"] == 2  # Adam's moments came back, not reset
    assert rng.random() == np.random.default_rng(5).random(3)[2]  # two draws were used there


def test_the_wire_refuses_what_is_not_data():
    assert wire_format.decode(wire_format.encode({"a": [1, 2.5, float("nan"), (True, None)]}))["a"][3] == (
        True,
        None,
    )
    array = np.arange(6, dtype=np.int32).reshape(2, 3)
    assert np.array_equal(wire_format.decode(wire_format.encode(array)), array)
    for bad in (object(), np.array(["text"]), {1.5: 0}, sys):
        with pytest.raises(wire_format.WireError):
            wire_format.encode(bad)
    message = wire_format.encode({"x": 1})
    for forged in (
        b"\x80\x04\x95",  # a pickle's first bytes
        struct.pack("<Q", 10) + b'{"pickle":',
        message[:-1] + b"}",
        struct.pack("<Q", 18) + b'{"record": ["os:system", []]}',
    ):
        with pytest.raises(wire_format.WireError):
            wire_format.decode(forged)


def test_forked_workers_hold_only_their_pipes_each_with_its_own_seed(remote):
    """A worker is a fork of the server: it must keep none of the server's descriptors (its socket,
    the grader's report where the server is a fork of the grader) and not share NumPy's seed."""
    source = """
        import os
        import numpy as np

        def td_target(reward, next_q, gamma, done=None):
            return sorted(int(fd) for fd in os.listdir("/proc/self/fd")), int(np.random.randint(1 << 30))
        """
    (fds, seed), (other_fds, other_seed) = (remote(source).td_target(0, 0, 0) for _ in range(2))
    assert len(fds) == len(other_fds) == 6, fds  # 0, 1, 2, its two pipes, and listdir's own
    assert fds[:3] == [0, 1, 2]
    assert seed != other_seed


def test_a_killed_worker_reads_as_killed_and_the_server_forks_the_next(remote, fork_server):
    module = remote("def td_target(reward, next_q, gamma, done=None):\n    return 1\n")
    worker = module._worker
    assert worker.process.poll() is None and worker.process.pid > 0
    with pytest.raises(subprocess.TimeoutExpired):
        worker.process.wait(timeout=0.1)
    worker.process.kill()
    assert worker.process.wait(timeout=10) == -signal.SIGKILL
    assert fork_server.alive()
    assert remote("def td_target(reward, next_q, gamma, done=None):\n    return 2\n").td_target(0, 0, 0) == 2


FORK_OR_SPAWN = """
import os, threading, time
import torch
from dh2_lite.course.remote_module import WorkerProcess
from dh2_lite.course.worker_fork_server import ForkServer, thread_count

folder, step = os.environ["FOLDER"], os.environ["STEP"]
before = thread_count()
if step == "thread":
    threading.Thread(target=time.sleep, args=(30,), daemon=True).start()
elif step == "openmp":  # a parallel operation starts OpenMP's threads
    torch.set_num_threads(2)
    torch.randn(4_000_000).sum()
server = ForkServer.forked_here(before)
worker = WorkerProcess(server)
worker.load("ex02_ddpg", folder, False, "test", [])
print(server.how, worker.call("td_target", lambda used: None, 1.0, 2.0, 0.5))
worker.close()
server.close()
"""


@pytest.mark.slow  # three fresh pythons that import torch: 3-7 s each
@pytest.mark.parametrize(("step", "how"), [("none", "forked"), ("thread", "spawned"), ("openmp", "spawned")])
def test_the_server_is_a_fork_only_of_a_process_that_runs_no_new_thread(tmp_path: Path, step: str, how: str):
    """A fork of a process with another Python thread may deadlock, and after a torch operation on
    OpenMP's threads a fork's next one hangs: there the server is a fresh python instead."""
    (tmp_path / "ex02_ddpg.py").write_text(
        "def td_target(reward, next_q, gamma, done=None):\n    return reward + gamma * next_q\n"
    )
    environment = dict(os.environ, FOLDER=str(tmp_path), STEP=step)
    finished = subprocess.run(
        [sys.executable, "-c", FORK_OR_SPAWN], env=environment, capture_output=True, text=True, timeout=120
    )
    assert finished.returncode == 0, finished.stderr[-2000:]
    assert finished.stdout.split() == [how, "2.0"]
