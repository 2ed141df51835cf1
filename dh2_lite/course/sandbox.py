"""Where a student's grading process runs, and how it is stopped: bubblewrap, process groups, limits.

A grading process runs the student's code, so everything it may do is bounded here:

* **a sandbox** where Debian's ``bubblewrap`` (``bwrap``) is installed: the whole
  file system read-only (``--ro-bind / /``), a private ``/tmp`` of its own, the
  copied tests and the student's folder bound read-only into it, its own PID and
  network namespaces, and gone with its parent (``--die-with-parent``). Without
  ``bwrap`` it runs unconfined, and ``grade --class`` says so;
* **its own process group** (``start_new_session``): on a time limit, Ctrl-C or
  SIGTERM, the whole group is killed (``os.killpg``), and in the sandbox its PID
  namespace goes with it; outside it, any process still carrying the run's token
  in its environment (a daemon that left the group) is killed too;
* **the report pipe** (``course.report_channel``), read while the process runs.
"""

from __future__ import annotations

import os
import secrets
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from dh2_lite.course.report_channel import REPORT_FD_ENV

RUN_TOKEN_ENV = "DH2_GRADE_RUN"
"""Each grading process's environment carries a random token: what is left of a run is found by it."""

NO_SANDBOX_NOTE = "note: no sandbox (bubblewrap not found, or it cannot run here): grading runs unconfined"

SANDBOX_TMP = Path("/tmp/dh2-grade")
"""Inside the sandbox: the working folder, on its private ``/tmp``."""


def bwrap_path() -> str | None:
    """The ``bwrap`` executable, if it is installed *and* works here, or ``None``.

    ``DH2_GRADE_NO_SANDBOX=1`` pretends it is missing. Working is tried for real, once per
    process: a kernel or container that forbids new namespaces makes ``bwrap`` fail on every
    call, and grading then runs unconfined (with ``NO_SANDBOX_NOTE``) rather than not at all.
    """
    if os.environ.get("DH2_GRADE_NO_SANDBOX") == "1":
        return None
    found = shutil.which("bwrap")
    return found if found is not None and _bwrap_works(found) else None


_BWRAP_WORKS: dict[str, bool] = {}


def _bwrap_works(bwrap: str) -> bool:
    if bwrap not in _BWRAP_WORKS:
        probe = [bwrap, "--ro-bind", "/", "/", "--dev", "/dev", "--proc", "/proc", "--tmpfs", "/tmp"]
        probe += ["--unshare-pid", "--unshare-net", "--die-with-parent", "--", "true"]
        try:
            works = subprocess.run(probe, capture_output=True, timeout=30).returncode == 0
        except (OSError, subprocess.SubprocessError):
            works = False
        _BWRAP_WORKS[bwrap] = works
    return _BWRAP_WORKS[bwrap]


def sandboxed(command: list[str], read_only: Sequence[tuple[Path, Path]], bwrap: str | None) -> list[str]:
    """``command`` under ``bwrap``, with ``read_only`` ``(outside, inside)`` folders bound into it."""
    if bwrap is None:
        return command
    wrapped = [bwrap, "--ro-bind", "/", "/", "--dev", "/dev", "--proc", "/proc", "--tmpfs", "/tmp"]
    for needed in _under_tmp(*_course_paths()):
        wrapped += ["--ro-bind", str(needed), str(needed)]  # a course kept in /tmp stays visible
    for outside, inside in read_only:
        wrapped += ["--ro-bind", str(outside), str(inside)]
    wrapped += ["--unshare-pid", "--unshare-net", "--die-with-parent", "--chdir", str(SANDBOX_TMP), "--"]
    return wrapped + command


def _course_paths() -> tuple[Path, ...]:
    """What a grading process must see: the Python that runs the tests, its prefix, the course."""
    return Path(sys.executable).parent, Path(sys.prefix), Path(__file__).resolve().parents[2]


def _under_tmp(*paths: Path) -> list[Path]:
    """Those of ``paths`` inside /tmp, which the sandbox replaces by an empty folder of its own: the
    Python that runs the tests and the course itself, when a copy of it lives there."""
    found = []
    for path in paths:
        absolute = Path(os.path.abspath(path))
        if absolute.parts[:2] == ("/", "tmp") and len(absolute.parts) > 2 and absolute.exists():
            found.append(absolute)
    return found


@dataclass
class Finished:
    """How one grading process ended: its exit code (``None`` if stopped at the limit), output, report."""

    returncode: int | None
    output: str
    report: bytes


class _TerminateRequested(SystemExit):
    """SIGTERM, raised where the grader waits, so it kills the student's process group before leaving."""


@dataclass
class _StopRequest:
    """The stop signal received while grading (``None`` until one is) and the group running now."""

    signum: int | None = None
    group: int | None = None
    handling: bool = False


_STOP = _StopRequest()


def _raise_stop(signum: int) -> None:
    if signum == signal.SIGINT:
        raise KeyboardInterrupt
    raise _TerminateRequested(128 + signum)


def raise_if_stopped() -> None:
    """Raise the stop that a signal asked for, if one did (see ``stop_signals_raise``)."""
    if _STOP.signum is not None:
        _raise_stop(_STOP.signum)


@contextmanager
def stop_signals_raise() -> Iterator[None]:
    """While inside, Ctrl-C raises ``KeyboardInterrupt`` and SIGTERM ``SystemExit(143)`` (in the main
    thread), so ``finally`` blocks run; and either kills the running student's process group at once.

    Why kill in the handler: the raise lands wherever the main thread is, and one that lands in a
    finalizer (``Popen.__del__`` of an earlier, finished process) is printed as "Exception ignored"
    and lost. ``grade`` then waited for a hanging student's process until its time limit
    (``tests/test_grading_security.py``, under load). With the group gone the wait ends at once, and
    ``run_contained`` raises the lost stop (``raise_if_stopped``). Nested, the outermost one handles.
    """
    if threading.current_thread() is not threading.main_thread() or _STOP.handling:
        yield
        return

    def handler(signum, frame):
        _STOP.signum = signum
        if _STOP.group is not None:
            kill_group(_STOP.group)
        _raise_stop(signum)

    previous = {signum: signal.signal(signum, handler) for signum in (signal.SIGINT, signal.SIGTERM)}
    _STOP.handling = True
    try:
        yield
        raise_if_stopped()  # a stop whose raise was lost after the last student's process
    finally:
        for signum, before in previous.items():
            signal.signal(signum, before)
        _STOP.signum = _STOP.group = None
        _STOP.handling = False


def kill_group(pid: int) -> None:
    try:
        os.killpg(pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass


def kill_token_holders(token: str) -> list[int]:
    """Kill every process of this user whose environment holds ``RUN_TOKEN_ENV=token``; their pids."""
    needle = f"{RUN_TOKEN_ENV}={token}".encode()
    killed = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            if needle in (entry / "environ").read_bytes().split(b"\0"):
                os.kill(int(entry.name), signal.SIGKILL)
                killed.append(int(entry.name))
        except (OSError, ValueError):
            continue
    return killed


def run_contained(
    command: list[str], cwd: Path, env: dict[str, str], timeout_s: float | None, verbose_to=None
) -> Finished:
    """Run ``command`` in its own process group with a report pipe; kill all it started when it ends.

    ``timeout_s`` bounds it (``returncode`` is then ``None``); Ctrl-C and SIGTERM
    (under ``stop_signals_raise``) kill the group and propagate.
    """
    read_end, write_end = os.pipe()
    token = secrets.token_hex(16)
    env = dict(env, **{REPORT_FD_ENV: str(write_end), RUN_TOKEN_ENV: token})
    chunks: list[bytes] = []

    def read_report() -> None:
        while data := os.read(read_end, 65536):
            chunks.append(data)

    reader = threading.Thread(target=read_report, daemon=True)
    reader.start()
    process = None
    try:
        process = subprocess.Popen(
            command,
            cwd=cwd,
            env=env,
            pass_fds=(write_end,),
            stdout=verbose_to if verbose_to is not None else subprocess.PIPE,
            stderr=verbose_to if verbose_to is not None else subprocess.STDOUT,
            text=True,
            errors="replace",
            start_new_session=True,
        )
        _STOP.group = process.pid
        if _STOP.signum is not None:  # the signal came before the group was known
            kill_group(process.pid)
        os.close(write_end)
        write_end = -1
        try:
            output, _ = process.communicate(timeout=timeout_s)
            returncode: int | None = process.returncode
        except subprocess.TimeoutExpired:
            kill_group(process.pid)
            output, _ = process.communicate()
            returncode = None
    finally:
        _STOP.group = None
        if write_end >= 0:
            os.close(write_end)
        if process is not None:
            kill_group(process.pid)  # whatever it left in its group
            if process.poll() is None:
                process.kill()
                process.wait()
        kill_token_holders(token)  # whatever left the group (outside the sandbox)
        reader.join(timeout=5)
        deadline = time.monotonic() + 5
        while reader.is_alive() and time.monotonic() < deadline:  # a holder of the pipe not yet gone
            kill_token_holders(token)
            reader.join(timeout=0.2)
        if not reader.is_alive():
            os.close(read_end)
    raise_if_stopped()  # a stop whose raise was lost: the group is gone, the stop is not
    return Finished(returncode, output or "", b"".join(chunks))
