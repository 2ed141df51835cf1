"""The submission's workers, forked from one process that has imported what they need.

A worker started as a fresh ``python`` spent 1.7 s importing torch again, and 1.7 s more on
``torch._dynamo`` at its first optimiser, where the grading process had done both already
(``docs/results.md``, "Grading with the judge apart"). A fork server pays for them once:

* ``ForkServer.forked_here()``: where the grading process runs no other Python thread (as under
  ``grade``), the server is a fork of it, made when the tests are collected, before any test has
  run and before any submission is loaded: it has the grader's imports (torch among them where the tests
  use it) and closes every descriptor but its socket and the standard streams, the report's among
  them. What a worker could read of its memory is then what the tests' own files say;
* ``ForkServer.spawned(preload_torch)``: elsewhere (pytest-xdist's workers run threads, and a
  fork of a process with threads can deadlock; once torch has run an operation on OpenMP's
  threads, a fork's next such operation hangs) a fresh ``python`` that imports torch once.

Either way, a worker is asked for and followed like this:

* the grader sends one byte on a Unix socket with three descriptors (``socket.send_fds``): the
  worker's end of its request pipe, its end of its reply pipe, and the write end of a status pipe;
* the server forks a *keeper*, which forks the worker, writes the worker's pid on the status pipe,
  waits for it, writes its exit code and ends. The server never waits: its ``SIGCHLD`` is ignored,
  so the kernel reaps its keepers;
* the grader's ``ForkedProcess`` reads the status pipe. It stands where ``subprocess.Popen``
  stood (``pid``, ``poll``, ``wait``, ``kill``), as the worker is not the grader's child.

Each link dies with the one before it (``PR_SET_PDEATHSIG``): grader, server, keeper, worker. The
server and the keepers are not dumpable, so a worker (the same user) cannot open their memory or
descriptors through ``/proc``; the worker keeps only its two pipes and the standard streams.
"""

from __future__ import annotations

import faulthandler
import gc
import os
import select
import signal
import socket
import struct
import subprocess
import sys
import threading
import time
import traceback

from dh2_lite.process_links import die_with_parent, set_dumpable

SERVER_COMMAND = "from dh2_lite.course.worker_fork_server import serve; serve({}, {}, {})"

_PID = struct.Struct("<q")
_EXIT_CODE = struct.Struct("<i")


def _preload_torch() -> None:
    """torch, and the ``torch._dynamo`` an optimiser imports when it is made, without running a
    parallel operation (a fork of a process whose OpenMP threads exist may hang in the child)."""
    import torch

    torch.optim.Adam([torch.zeros(1, requires_grad=True)])


def thread_count() -> int:
    """This process's threads, native ones included (NumPy's OpenBLAS starts one when imported)."""
    try:
        return len(os.listdir("/proc/self/task"))
    except OSError:
        return 0


def serve(socket_fd: int, preload_torch: bool, parent: int) -> None:
    """The spawned server's start: import what every worker needs, then serve."""
    die_with_parent()
    if os.getppid() != parent:  # the grader died before the line above
        os._exit(1)
    import numpy  # noqa: F401  (every worker's)

    from dh2_lite.course import submission_worker  # noqa: F401

    if preload_torch:
        _preload_torch()
    _serve(socket.socket(fileno=socket_fd))


def _serve(grader: socket.socket) -> None:
    """Fork a keeper (and so a worker) for each request, until the grader closes its end."""
    set_dumpable(False)
    signal.signal(signal.SIGCHLD, signal.SIG_IGN)
    while True:
        try:
            message, fds, _, _ = socket.recv_fds(grader, 1, 3)
        except OSError:
            return
        if not message:
            return
        try:
            if len(fds) == 3 and os.fork() == 0:
                grader.close()
                _keep(*fds)
        except OSError:
            pass  # no fork: the grader reads the status pipe's end as the worker's
        for fd in fds:
            os.close(fd)


def _keep(request_fd: int, reply_fd: int, status_fd: int) -> None:
    """The keeper: fork the worker, tell the grader its pid, then its exit code. Never returns."""
    try:
        die_with_parent()
        signal.signal(signal.SIGCHLD, signal.SIG_DFL)  # to wait for the worker
        pid = os.fork()
        if pid == 0:
            os.close(status_fd)
            _work(request_fd, reply_fd)
        os.close(request_fd)
        os.close(reply_fd)
        os.write(status_fd, _PID.pack(pid))
        _, status = os.waitpid(pid, 0)
        os.write(status_fd, _EXIT_CODE.pack(os.waitstatus_to_exitcode(status)))
    finally:
        os._exit(0)


def _work(request_fd: int, reply_fd: int) -> None:
    """The worker: as a fresh process would be (dumpable, its own NumPy seed, no other
    descriptors), it serves the grader on its pipes. Never returns."""
    code = 1
    try:
        die_with_parent()
        set_dumpable(True)
        _close_all_but({0, 1, 2, request_fd, reply_fd})
        devnull = os.open(os.devnull, os.O_RDONLY)  # its standard input, as Popen's DEVNULL gave
        os.dup2(devnull, 0)
        os.close(devnull)
        gc.enable()
        import numpy

        numpy.random.seed()  # Python's `random` reseeds itself after a fork; NumPy's does not
        from dh2_lite.course.submission_worker import main

        main(request_fd, reply_fd)
        code = 0
    except SystemExit as end:
        code = end.code if isinstance(end.code, int) else (0 if end.code is None else 1)
    except BaseException:  # noqa: BLE001  (printed as an uncaught error would be)
        traceback.print_exc()
    finally:
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError, AttributeError):
                pass
        os._exit(code)


def _close_all_but(keep: set[int]) -> None:
    low = 0
    for fd in sorted(keep):
        if low < fd:  # never an empty range: CPython 3.11 reads closerange(0, 0) as every descriptor
            os.closerange(low, fd)
        low = fd + 1
    os.closerange(low, os.sysconf("SC_OPEN_MAX"))


def _as_a_fresh_process() -> None:
    """In the forked server: the signal handlers, timers and fault handler of a new interpreter,
    not the grader's (pytest-timeout's alarm, the stop signals')."""
    signal.setitimer(signal.ITIMER_REAL, 0)
    signal.set_wakeup_fd(-1)
    for number in signal.valid_signals():
        if number in (signal.SIGKILL, signal.SIGSTOP):
            continue
        try:
            signal.signal(number, signal.SIG_DFL)
        except (OSError, ValueError):
            pass
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGPIPE, signal.SIG_IGN)
    faulthandler.disable()


class ForkedProcess:
    """A worker forked by the server, followed through its status pipe (``Popen``'s calls)."""

    def __init__(self, status_fd: int):
        self._status: int | None = status_fd
        self._pid: int | None = None
        self.returncode: int | None = None

    @property
    def pid(self) -> int:
        """The worker's pid, once the server has forked it (0 if it never did)."""
        if self._pid is None:
            data = self._read(_PID.size)
            self._pid = _PID.unpack(data)[0] if len(data) == _PID.size else 0
            if not self._pid:
                self._ended(b"")
        return self._pid

    def poll(self) -> int | None:
        """Its exit code if it has ended, else ``None``."""
        if self.returncode is None and self._readable(0) and self.pid and self._readable(0):
            self._ended(self._read(_EXIT_CODE.size))
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        """Its exit code, once it has ended (``subprocess.TimeoutExpired`` after ``timeout`` s)."""
        deadline = None if timeout is None else time.monotonic() + timeout
        for _ in range(2):  # its pid comes first, then its code
            if self.returncode is None:
                left = None if deadline is None else max(0.0, deadline - time.monotonic())
                if not self._readable(left):
                    raise subprocess.TimeoutExpired("the submission's worker", timeout or 0)
                if self.pid and self._readable(0):
                    self._ended(self._read(_EXIT_CODE.size))
        assert self.returncode is not None
        return self.returncode

    def kill(self) -> None:
        if self.poll() is None and self.pid > 0:
            try:
                os.kill(self.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass

    def _readable(self, timeout: float | None) -> bool:
        return self._status is None or bool(select.select([self._status], [], [], timeout)[0])

    def _read(self, size: int) -> bytes:
        data = b""
        while self._status is not None and len(data) < size:
            chunk = os.read(self._status, size - len(data))
            if not chunk:
                break
            data += chunk
        return data

    def _ended(self, data: bytes) -> None:
        """No code: the keeper itself was killed, or the server never forked the worker."""
        self.returncode = _EXIT_CODE.unpack(data)[0] if len(data) == _EXIT_CODE.size else -signal.SIGKILL
        if self._status is not None:
            os.close(self._status)
            self._status = None


class ForkServer:
    """The grader's end of a fork server: ``fork(request_fd, reply_fd)`` starts a worker on them."""

    def __init__(self, pid: int, grader_end: socket.socket, how: str):
        self.pid, self.socket, self.how = pid, grader_end, how
        self.returncode: int | None = None

    @classmethod
    def forked_here(cls, threads_before: int, optimizers: bool = False) -> ForkServer:
        """A fork of this process (see the module), or ``spawned`` where that is not safe: where
        Python runs other threads, or a thread has started since there were ``threads_before``
        (a torch operation's OpenMP threads: a fork's next one would hang). ``optimizers``: the
        workers will step optimisers, so an optimiser's imports are made here first, once for all."""
        if threading.active_count() > 1 or not 0 < thread_count() <= threads_before:
            return cls.spawned("torch" in sys.modules)
        if optimizers:
            _preload_torch()
        ours, theirs = socket.socketpair()
        pid = os.fork()
        if pid == 0:
            try:
                die_with_parent()
                # The grader's objects are never collected here: a file object among them would
                # close, by number, a descriptor that now is a worker's pipe.
                gc.disable()
                gc.freeze()
                ours.close()
                _as_a_fresh_process()
                _close_all_but({0, 1, 2, theirs.fileno()})
                _serve(theirs)
            finally:
                os._exit(0)
        theirs.close()
        return cls(pid, ours, "forked")

    @classmethod
    def spawned(cls, preload_torch: bool) -> ForkServer:
        """A fresh ``python`` as the server, torch imported first if ``preload_torch``."""
        ours, theirs = socket.socketpair()
        os.set_inheritable(theirs.fileno(), True)
        command = SERVER_COMMAND.format(theirs.fileno(), preload_torch, os.getpid())
        pid = os.posix_spawn(sys.executable, [sys.executable, "-c", command], os.environ)
        theirs.close()
        return cls(pid, ours, "spawned")

    def alive(self) -> bool:
        if self.returncode is None:
            try:
                pid, status = os.waitpid(self.pid, os.WNOHANG)
            except ChildProcessError:  # reaped by someone else
                pid, status = self.pid, 255 << 8
            if pid:
                self.returncode = os.waitstatus_to_exitcode(status)
        return self.returncode is None

    def fork(self, request_fd: int, reply_fd: int) -> ForkedProcess:
        """A worker serving on these descriptors (the caller closes its copies): asked for now, and
        forked as soon as the server has imported what it preloads."""
        status_read, status_write = os.pipe()
        try:
            socket.send_fds(self.socket, [b"w"], [request_fd, reply_fd, status_write])
        except OSError:
            pass  # the server has gone: the worker's pid reads as 0 and its end as a kill
        finally:
            os.close(status_write)
        return ForkedProcess(status_read)

    def close(self) -> None:
        """End the server (its keepers and workers end with it)."""
        self.socket.close()  # its next receive returns nothing, and it ends
        deadline = time.monotonic() + 5
        while self.alive() and time.monotonic() < deadline:
            time.sleep(0.01)
        if self.alive():
            os.kill(self.pid, signal.SIGKILL)
            os.waitpid(self.pid, 0)
            self.returncode = -signal.SIGKILL
