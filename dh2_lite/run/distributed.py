"""Data-parallel training on ``torch.distributed``: the same run on every core, then on more machines.

The HER literature trains the Fetch tasks with many workers that collect in
parallel and average their gradients (baselines' ``her`` with MPI). This module
does the same with torch's own engine (gloo on the CPU, nccl on CUDA), launched
either way:

* ``python -m dh2_lite train ... --workers N`` starts N local ranks itself,
  through torch's elastic launcher (``launch_local``);
* ``torchrun --nproc-per-node N [--nnodes M --node-rank K --rdzv-endpoint HOST:PORT]
  -m dh2_lite train ...`` runs the very same code across machines.

A run's ranks (``Workers``) each collect their own episodes into their own
replay buffer; every update averages the gradients over the ranks
(``average_gradients``), so all ranks keep identical parameters; the
normalisers add up every rank's statistics (``sum_arrays``), as one process
fed the union of the data would; rank 0 evaluates, logs and saves, and its
decision to stop is shared (``broadcast``). With one worker nothing here runs:
``SINGLE`` is a world of one, and its methods return what they are given.
"""

from __future__ import annotations

import datetime
import logging
import os
import signal
import sys
import threading
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from torch import nn

from dh2_lite.checks import check_at_least
from dh2_lite.errors import UserError
from dh2_lite.rl.collectives import SINGLE, Collectives

if TYPE_CHECKING:  # torch's elastic launcher, imported where it is used (launch_local)
    from torch.distributed.elastic.multiprocessing.errors import ChildFailedError, ProcessFailure

COLLECTIVE_TIMEOUT_S = 120
"""How long a rank waits for the others in one collective before giving up (a dead peer usually
breaks the connection at once; this bounds the rare case where it does not)."""


@dataclass(frozen=True)
class Workers:
    """This process's place in a data-parallel run: rank ``rank`` of ``world_size``."""

    rank: int = 0
    world_size: int = 1

    @property
    def is_main(self) -> bool:
        """Rank 0: the one that evaluates, logs, saves and renders."""
        return self.rank == 0

    def average_gradients(self, module: nn.Module) -> None:
        """Replace every gradient of ``module`` by its mean over the ranks (one all-reduce)."""
        if self.world_size == 1:
            return
        gradients = [p.grad for p in module.parameters() if p.grad is not None]
        if not gradients:
            return
        flat = torch.cat([gradient.reshape(-1) for gradient in gradients])
        torch.distributed.all_reduce(flat)
        flat /= self.world_size
        offset = 0
        for gradient in gradients:
            gradient.copy_(flat[offset : offset + gradient.numel()].view_as(gradient))
            offset += gradient.numel()

    def sum_arrays(self, array: np.ndarray) -> np.ndarray:
        """The element-wise sum of ``array`` over the ranks (float64, same shape on every rank)."""
        if self.world_size == 1:
            return array
        tensor = torch.as_tensor(np.asarray(array, dtype=np.float64)).clone()
        torch.distributed.all_reduce(tensor)
        return tensor.numpy()

    def broadcast(self, value: Any) -> Any:
        """Rank 0's ``value`` (any picklable object of ours: a stop decision, a seed), on every rank."""
        if self.world_size == 1:
            return value
        holder = [value]
        torch.distributed.broadcast_object_list(holder, src=0)
        return holder[0]

    def broadcast_parameters(self, module: nn.Module) -> None:
        """Copy rank 0's parameters and buffers into every rank's ``module``, so all start equal."""
        if self.world_size == 1:
            return
        with torch.no_grad():
            for tensor in [*module.parameters(), *module.buffers()]:
                torch.distributed.broadcast(tensor, src=0)


def launched_by_torchrun() -> bool:
    """True in a process that torchrun (or ``launch_local``) started as one rank of a run."""
    return "TORCHELASTIC_RUN_ID" in os.environ or ("RANK" in os.environ and "WORLD_SIZE" in os.environ)


WORKERS_VARIABLE = "DH2_WORKERS"
"""Set by ``launch_local`` for the ranks it starts (their number), so they know who launched them."""


def launched_by_workers() -> bool:
    """True in a rank that ``train --workers`` started (not a bare torchrun)."""
    return WORKERS_VARIABLE in os.environ


def join(device: str) -> Collectives:
    """Join the run torchrun started (gloo on the CPU, nccl on CUDA); ``SINGLE`` outside torchrun."""
    if not launched_by_torchrun() or int(os.environ.get("WORLD_SIZE", "1")) == 1:
        return SINGLE
    if not torch.distributed.is_initialized():
        backend = "nccl" if device.startswith("cuda") else "gloo"
        torch.distributed.init_process_group(
            backend, timeout=datetime.timedelta(seconds=COLLECTIVE_TIMEOUT_S)
        )
        if launched_by_workers():
            _stop_with_the_launcher()
    return Workers(torch.distributed.get_rank(), torch.distributed.get_world_size())


def _stop_with_the_launcher() -> None:
    """A rank of ``train --workers`` ends itself if its launcher dies (say by SIGKILL), not train on alone."""
    launcher = os.getppid()

    def watch() -> None:
        while os.getppid() == launcher:
            time.sleep(1.0)
        os._exit(1)

    threading.Thread(target=watch, name="dh2-launcher-watch", daemon=True).start()


def leave() -> None:
    """Leave the run cleanly (every rank calls it at the end)."""
    if torch.distributed.is_available() and torch.distributed.is_initialized():
        torch.distributed.destroy_process_group()


def check_workers(workers: int) -> None:
    """Refuse what cannot work, then warn past the core count.

    Refused: ``--workers 0``, more than 64, more ranks than this machine's memory holds (each
    rank is a Python with torch, its environments and its own replay buffer: about 450 MB), and
    ``--workers`` under torchrun. The warning comes after every refusal, so a refused command
    says one line.
    """
    most, bytes_per_rank = 64, 450 * 10**6
    check_at_least("--workers", workers, 1, most)
    try:
        memory = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, OSError, ValueError):  # no sysconf (Windows) or no such name: not checked
        memory = 0
    if memory > 0 and workers * bytes_per_rank > memory:
        fits = max(1, memory // bytes_per_rank)
        raise UserError(
            f"--workers {workers} needs about {workers * bytes_per_rank / 1e9:.1f} GB of memory (some "
            f"450 MB per rank), but this machine has {memory / 1e9:.1f} GB: use --workers {fits} or fewer"
        )
    if workers > 1 and launched_by_torchrun() and os.environ.get(WORKERS_VARIABLE) != str(workers):
        raise UserError(
            "--workers starts its own ranks, but this process is already one rank of a torchrun launch "
            "(RANK/WORLD_SIZE are set): drop --workers and let torchrun's --nproc-per-node say how many"
        )
    cores = os.cpu_count() or 1
    if workers > cores and not launched_by_workers():  # said once, by the launcher, not by every rank
        print(
            f"warning: --workers {workers} is more than the {cores} CPU cores here; the ranks will share "
            "cores and each will run slower",
            file=sys.stderr,
        )


def _cause(failure: ProcessFailure) -> str:
    code = failure.exitcode
    if code is not None and code < 0:
        try:
            return f"was killed by {signal.Signals(-code).name}"
        except ValueError:
            pass
    return f"exited with code {code}"


LOST_RANK_EXIT_CODE = 3
"""A rank that stops because another one died exits with this code (``cli.main``)."""


def _failure_line(error: ChildFailedError) -> str:
    """One sentence naming the rank that failed and why, from torch elastic's ``ChildFailedError``.

    The cause is a rank that failed on its own: not one that stopped because
    another died (``LOST_RANK_EXIT_CODE``), nor one the launcher stopped
    (SIGTERM); the earliest of those, else the earliest failure.
    """
    failures = sorted(error.failures.items(), key=lambda item: item[1].timestamp)
    own = [item for item in failures if item[1].exitcode not in (LOST_RANK_EXIT_CODE, -signal.SIGTERM)]
    rank, failure = (own or failures)[0]
    others = sorted(set(error.failures) - {rank})
    stopped = f"; rank {', '.join(map(str, others))} stopped with it" if others else ""
    return (
        f"worker rank {rank} {_cause(failure)}{stopped}; the run's last checkpoint is intact: "
        "continue with the same command and --resume"
    )


def is_lost_rank_error(error: BaseException) -> bool:
    """Whether ``error``, raised in a collective, means another rank is gone (not a bug of ours)."""
    text = str(error)
    return isinstance(error, torch.distributed.DistError) or any(
        clue in text for clue in ("Connection closed by peer", "Connection reset by peer", "gloo")
    )


LAUNCHER_LOGGERS = ("torch.distributed.elastic", "torch.distributed.launcher", "torch.distributed.run")
"""The loggers of torch's elastic launcher, quiet while ``launch_local`` runs."""


def launch_local(workers: int, argv: list[str]) -> int:
    """Run ``python -m dh2_lite ARGV`` as ``workers`` local ranks through torch's elastic launcher.

    Returns 0 when every rank finished, 128 + the signal's number when a
    signal stopped the run (each rank saved; rank 0 printed how to resume);
    raises ``UserError`` (one line) naming the rank that failed, after the
    launcher stopped the others.
    """
    from torch.distributed.elastic.multiprocessing.api import SignalException
    from torch.distributed.elastic.multiprocessing.errors import ChildFailedError
    from torch.distributed.launcher.api import LaunchConfig, elastic_launch

    quieted = {  # the launcher's warnings would bury our one line; their levels come back at the end
        name: logging.getLogger(name).level
        for name in list(logging.root.manager.loggerDict)
        if name.startswith(
            ("torch.distributed.elastic", "torch.distributed.launcher", "torch.distributed.run")
        )
    }
    for name in quieted:
        logging.getLogger(name).setLevel(logging.CRITICAL)
    config = LaunchConfig(
        min_nodes=1,
        max_nodes=1,
        nproc_per_node=workers,
        run_id=f"dh2-{os.getpid()}",
        rdzv_backend="c10d",
        rdzv_endpoint="127.0.0.1:0",  # a free port on the loopback interface, as torchrun --standalone
        max_restarts=0,
        monitor_interval=0.5,
    )
    environment_before = {name: os.environ.get(name) for name in ("OMP_NUM_THREADS", WORKERS_VARIABLE)}
    os.environ.setdefault("OMP_NUM_THREADS", "1")  # each rank uses one core (LoopConfig.torch_threads)
    os.environ[WORKERS_VARIABLE] = str(workers)
    try:
        elastic_launch(config, sys.executable)("-m", "dh2_lite", *argv)
    except ChildFailedError as error:
        raise UserError(_failure_line(error)) from None
    except SignalException as interrupt:  # Ctrl-C or SIGTERM: the ranks saved; rank 0 said how to resume
        return 128 + int(interrupt.sigval)
    finally:
        for name, level in quieted.items():
            logging.getLogger(name).setLevel(level)
        for name, value in environment_before.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value
    return 0
