"""The training loop: epochs of collecting, updating and testing, saved as it goes, until a budget is met.

``train(TrainRequest(...))`` is the one way a run is trained: by the command
line, by each rank of ``train --workers``, and by a notebook cell. What one
epoch does is ``run.training_run``; what is saved where is ``run.run_folder``.

When it saves (a run's folder, ``request.out_dir``):

* ``checkpoint.pt`` (small), the metrics and ``curve.png`` after every evaluation,
  and a kept copy of it every ``request.snapshot_every`` env steps when asked;
* ``replay_buffer.pt`` (large; the buffer with a copy of the agent of the
  same moment) on its own schedule, ``BUFFER_WRITE_SHARE``, and at the end;
* both, on SIGINT or SIGTERM: the loop finishes the update it is in, saves,
  and raises ``TrainingInterrupted`` (``run.interrupts``).

With ``LoopConfig.pipelined`` (the default) a collector process plays the
episodes and the tests (``run.collector``); ``train`` stops it whatever
happens, and a collector that dies ends the run with one line, after saving.

``resume`` continues from ``replay_buffer.pt``, the newest consistent pair;
when a SIGKILL came after a newer ``checkpoint.pt``, the steps after the
buffer's are trained again (and the run says so). While ``train`` runs it
holds a lock on the folder (``run.run_lock``), taken before the folder is read.
"""

from __future__ import annotations

import contextlib
import math
import sys
import time
from dataclasses import dataclass

import torch

from dh2_lite.atomic_files import remove_stale_partials
from dh2_lite.checks import check_writable_folder
from dh2_lite.errors import RankLost, UserError
from dh2_lite.progress import Bar, advance_to, progress_bar
from dh2_lite.rl.agent import DDPGAgent
from dh2_lite.rl.collectives import Collectives
from dh2_lite.run.checkpoint import save_checkpoint, save_replay_buffer
from dh2_lite.run.collector import CollectorAbandoned, CollectorDied
from dh2_lite.run.distributed import is_lost_rank_error, join, leave
from dh2_lite.run.interrupts import StopFlag, TrainingInterrupted, stop_signals
from dh2_lite.run.request import TrainRequest
from dh2_lite.run.run_folder import RunFolder
from dh2_lite.run.run_lock import RunLock
from dh2_lite.run.training_run import TrainingFunctions, TrainingRun
from dh2_lite.torch_scope import seeded_torch, torch_threads

BUFFER_WRITE_SHARE = 0.05
"""The replay buffer (large at 1 M transitions) is rewritten at an evaluation once the time since its
last write is at least 1 / BUFFER_WRITE_SHARE times what that write took: at most ~5% of a run goes to
it, and a SIGKILL loses at most ~20 writes' worth of training (``bench/bench_checkpoint_writes.py``)."""


@dataclass
class TrainResult:
    """What ``train`` returns: the evaluation rows, the trained agent and why it stopped."""

    history: list[dict]
    agent: DDPGAgent
    stopped_because: str


def train(
    request: TrainRequest, *, progress: bool = True, functions: TrainingFunctions | None = None
) -> TrainResult:
    """Train what ``request`` asks for; return its evaluation rows, the agent and why it stopped.

    Args:
        request: the task, method, settings, budgets, seed, demonstrations and folder.
        progress: a progress bar over the budget (on rank 0 only).
        functions: the graded functions the run calls (default: the library's); a notebook
            passes ``implementation().training_functions`` to train with a student's own.

    Raises ``UserError`` (one line) for anything the request or its folder cannot do,
    before anything is written, and ``TrainingInterrupted`` after saving on SIGINT/SIGTERM.
    Torch's random stream and thread count are as they were once it returns.
    """
    request = request.check()
    workers = join(request.device_name)  # one of torchrun's ranks, or SINGLE
    folder = RunFolder(request.out_dir) if request.out_dir is not None else None
    if folder is not None:
        check_writable_folder("[[out_dir]]", folder.path)  # writes nothing; the lock needs it
    with contextlib.ExitStack() as stack:
        lock = stack.enter_context(RunLock(folder.path)) if folder is not None and workers.is_main else None
        stop = stack.enter_context(stop_signals())
        stack.enter_context(seeded_torch(request.seed))  # before the networks are made
        try:
            run = _start(request, folder, stop, functions, workers)
        except Exception:
            if lock is not None:
                lock.remove_if_unused()
            raise
        stack.enter_context(torch_threads(run.config.loop.torch_threads))  # a resumed run's own, as saved
        stack.callback(run.close)  # the collector process ends with the run, whatever happens
        try:
            result = _train_loop(run, folder, progress)
        except RuntimeError as error:
            if workers.world_size > 1 and is_lost_rank_error(error):  # another rank died mid-collective
                # No leave(): tearing down a group whose peer is gone can abort the process.
                raise RankLost(workers.rank, str(error), request.out_dir) from None
            raise
        leave()
        return result


def _start(
    request: TrainRequest,
    folder: RunFolder | None,
    stop: StopFlag,
    functions: TrainingFunctions | None,
    workers: Collectives,
) -> TrainingRun:
    """The run, fresh or resumed; every folder check is made here, with the lock held (rank 0)."""
    if folder is None:
        return TrainingRun(request, None, stop, functions, workers)
    if workers.is_main:
        folder.check_for(request)
        # What a killed write left (a replay buffer's can be 100+ MB): no rank writes yet, and
        # the others wait for rank 0 at the broadcast below.
        remove_stale_partials(folder.path)
    saved = folder.resume_point() if workers.is_main and request.resume else None
    if saved is not None:  # the moment resumed from may be a buffer whose checkpoint.pt is gone
        folder.check_same_run(saved.metadata, request)
    moment = workers.broadcast(None if saved is None else saved.metadata["env_steps"])
    if workers.is_main or moment is None:
        return TrainingRun(request, saved, stop, functions, workers)
    own = folder.rank_resume_point(workers.rank, moment)  # rank k reads only its own buffer...
    if own is not None:
        return TrainingRun(request, own, stop, functions, workers)
    shared = folder.resume_point()  # ...unless it has none of that moment: rank 0's agent, an empty buffer
    assert shared is not None, "rank 0 resumed from this folder, so it holds a resume point"
    shared.buffer_state = None
    run = TrainingRun(request, shared, stop, functions, workers)
    run.refill_rank_buffer()
    return run


def _save(run: TrainingRun, folder: RunFolder, buffer: bool) -> None:
    """This rank's buffer (when ``buffer``), then rank 0's checkpoint, metrics and curve, all atomic."""
    if buffer:
        save_replay_buffer(
            folder.buffer_path(run.workers.rank), run.buffer.state_dict(), run.agent_state(), run.metadata()
        )
    if run.workers.is_main:
        save_checkpoint(folder.checkpoint_path, run.agent_state(), run.metadata())
        if run.request.snapshot_every is not None:
            folder.keep_snapshot(run.env_steps, run.request.snapshot_every)
        _write_curves(run, folder)


def _write_curves(run: TrainingRun, folder: RunFolder) -> None:
    folder.write_metrics(run.history)
    folder.write_curve(
        run.history, f"{run.algo} on {run.env_id}, preset {run.request.preset}, seed {run.seed}"
    )


def _train_loop(run: TrainingRun, folder: RunFolder | None, progress: bool) -> TrainResult:
    """Epochs until a budget is met or ``run.stop`` is set, saving on the schedule of the module docstring."""
    main, request = run.workers.is_main, run.request
    if run.resume_note is not None and main:
        print(f"note: {run.resume_note}", file=sys.stderr)
    if folder is not None and main:
        _write_curves(run, folder)  # the curve of the state resumed from
    bar = _progress_bar(progress and main, request, run)
    buffer_written_at, buffer_write_seconds = -math.inf, 0.0
    # Decided by rank 0 and shared, so every rank runs the same epochs and saves at the same moments.
    stopped_because = run.stop_reason()
    if stopped_because is not None and run.log_pending_test() is not None and folder is not None:
        # A resumed pipelined run whose budget was already met (a kill after the buffer's write and
        # before the checkpoint's, or a signal): the test its last epoch left pending is its last row.
        _save(run, folder, buffer=True)
    while stopped_because is None and not run.stop_requested():
        try:
            row = run.run_epoch()
        except CollectorAbandoned:  # a stop signal while waiting for the collector: saved below
            break
        except CollectorDied as error:
            raise _saved_after_collector_died(run, folder, error) from None
        if row is None:  # stopped by a signal within the epoch
            break
        _check_finite(run, folder)
        stopped_because = run.stop_reason()  # once per epoch: it both saves the last state and ends the loop
        if stopped_because is not None:
            run.log_pending_test()  # pipelined: the last epoch's test, so the last row is the saved agent's
        if folder is not None:
            since = time.perf_counter() - buffer_written_at
            due = run.workers.broadcast(
                stopped_because is not None or since * BUFFER_WRITE_SHARE >= buffer_write_seconds
            )
            started = time.perf_counter()
            _save(run, folder, buffer=due)
            if due:
                buffer_written_at = time.perf_counter()
                buffer_write_seconds = buffer_written_at - started
        if main:
            _advance_bar(bar, row, run, request)
    bar.close()
    result = TrainResult(run.history, run.agent, stopped_because or "interrupted")
    if run.stop_requested():
        if folder is not None:
            _save(run, folder, buffer=True)
            message = f"saved after {run.env_steps} steps in {folder.path}; continue with resume=True"
        else:
            message = f"interrupted after {run.env_steps} steps; nothing saved (no out_dir)"
        raise TrainingInterrupted(message, run.env_steps, run.stop.exit_code, result)
    if folder is not None and main and not folder.checkpoint_path.exists():
        _save(run, folder, buffer=True)  # a run whose budget was met before its first epoch
    return result


def _check_finite(run: TrainingRun, folder: RunFolder | None) -> None:
    """Stop a run whose networks hold NaN or infinite weights, before it saves them: the folder keeps
    the last finite state (saved at the epoch before), and the message says what usually causes it."""
    for name in ("actor", "critic"):
        network = getattr(run.agent, name)
        if not all(bool(torch.isfinite(parameter).all()) for parameter in network.parameters()):
            kept = f"{folder.path} keeps the last finite state" if folder is not None else "nothing saved"
            raise UserError(
                f"training diverged: the {name} holds NaN or infinite weights after {run.env_steps} steps "
                f"(a learning rate too large, or a loss that returns NaN); {kept}. Lower actor_lr or "
                "critic_lr, or fix the loss, and start again"
            )


def _saved_after_collector_died(
    run: TrainingRun, folder: RunFolder | None, error: CollectorDied
) -> UserError:
    """Save what the learner holds (a consistent moment: the collector's work is asked for again on
    resume) and say so in one line."""
    if folder is None:
        return UserError(f"{error} after {run.env_steps} steps; nothing saved (no [[out_dir]])")
    _save(run, folder, buffer=True)
    return UserError(f"{error} after {run.env_steps} steps; saved in {folder.path}: continue with [[resume]]")


def _progress_bar(enabled: bool, request: TrainRequest, run: TrainingRun) -> Bar:
    if request.steps is not None:
        return progress_bar(enabled, total=request.steps, initial=run.env_steps, unit="step", desc="training")
    if request.seconds is not None:
        initial = round(run.wall_seconds_before)
        return progress_bar(enabled, total=round(request.seconds), initial=initial, unit="s", desc="training")
    return progress_bar(enabled, unit="epoch", desc="training")


def _advance_bar(bar: Bar, row: dict, run: TrainingRun, request: TrainRequest) -> None:
    """Move the bar to where the run is; ``row`` is the newest logged row ({} while a pipelined run's
    first test is still being played)."""
    if request.steps is not None:
        advance_to(bar, min(run.env_steps, request.steps))
    elif request.seconds is not None:
        advance_to(bar, min(round(run.wall_seconds), round(request.seconds)))
    else:
        bar.update(1)
    if row:
        bar.set_postfix(success=f"{row['success_rate']:.2f}", q=f"{row['mean_q']:.1f}")
