"""Where a student's grading process runs, and how it is stopped: bubblewrap, process groups, limits.

A grading process runs the student's code, so everything it may do is bounded here:

* **a sandbox** where Debian's ``bubblewrap`` (``bwrap``) is installed (``sandboxed``): never
  ``/``, only ``/usr``, the interpreter, the course package, the copied tests and the
  student's folder, each bound read-only; a private ``/tmp`` of ``SANDBOX_TMP_BYTES`` (the only
  place it can write); new user, PID, network, IPC, UTS and cgroup namespaces, inside which it
  is user ``nobody`` with no capability and cannot make another user namespace; a new session;
  a seccomp filter refusing ``ptrace``, ``mount`` and their kin (``course.seccomp_filter``); gone with
  its parent (``--die-with-parent``). Without ``bwrap`` it runs unconfined, killed with its
  parent (``PR_SET_PDEATHSIG``), and the gradebook says so (its ``sandbox`` column);
* **limits** on both: ``RLIMIT_AS`` of ``MEMORY_LIMIT_BYTES`` per process, no core files, and
  only the last ``OUTPUT_TAIL_BYTES`` of its output kept (``run_contained``);
* **its own process group** (``start_new_session``): on a time limit, Ctrl-C or
  SIGTERM, the whole group is killed (``os.killpg``), and in the sandbox its PID
  namespace goes with it; outside it, any process still carrying the run's token
  in its environment (a daemon that left the group) is killed too;
* **the report pipe** (``course.report_channel``), read while the process runs.
"""

from __future__ import annotations

import os
import resource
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
from dh2_lite.course.seccomp_filter import seccomp_fd
from dh2_lite.process_links import die_with_parent

RUN_TOKEN_ENV = "DH2_GRADE_RUN"
"""Each grading process's environment carries a random token: what is left of a run is found by it."""

NO_SANDBOX_NOTE = "note: no sandbox (bubblewrap not found, or it cannot run here): grading runs unconfined"

SANDBOX_TMP = Path("/tmp/dh2-grade")
"""Inside the sandbox: the working folder, on its private ``/tmp``."""

SANDBOX_TMP_BYTES = 256 * 2**20
"""The size of the sandbox's private ``/tmp`` (a tmpfs, so memory): a submission filling it fills only it."""

MEMORY_LIMIT_BYTES = 4 * 2**30
"""``RLIMIT_AS`` of every grading process: torch's CPU grading needs under 1 GiB of address space."""

OUTPUT_TAIL_BYTES = 16 * 2**10
"""How much of a grading process's output is kept (its end): a submission printing 300 MB costs nothing."""

SANDBOX_UID = 65534
"""Who the student's code is inside the sandbox: ``nobody``, in a user namespace of its own."""

SANDBOX_ENV = {"HOME": "/tmp", "TMPDIR": "/tmp"}
"""Set inside the sandbox, over what ``grade`` hands on."""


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
        try:
            with seccomp_fd() as fd:
                probe = sandboxed(["true"], [], bwrap, fd)
                works = (
                    subprocess.run(probe, capture_output=True, timeout=30, pass_fds=_fds(fd)).returncode == 0
                )
        except (OSError, subprocess.SubprocessError):
            works = False
        _BWRAP_WORKS[bwrap] = works
    return _BWRAP_WORKS[bwrap]


def _fds(fd: int | None) -> tuple[int, ...]:
    return () if fd is None else (fd,)


def sandboxed(
    command: list[str], read_only: Sequence[tuple[Path, Path]], bwrap: str | None, seccomp: int | None = None
) -> list[str]:
    """``command`` under ``bwrap``, with ``read_only`` ``(outside, inside)`` folders bound into it.

    Bound, all read-only: ``/usr`` (and ``/bin``, ``/lib``... where they are links into it), the
    loader's cache, the interpreter and the course package (``_course_paths``), then
    ``read_only``. Nothing else of the host's file system is there: not ``/``, ``/etc``, ``/home``,
    ``/run`` (host sockets), a class's other folders, nor an instructor's own test folder.
    ``seccomp``: a descriptor holding ``seccomp_filter.seccomp_program()``, handed to the process
    (``pass_fds``).
    """
    if bwrap is None:
        return command
    wrapped = [bwrap, "--ro-bind", "/usr", "/usr"]
    for name in ("bin", "sbin", "lib", "lib32", "lib64", "libx32"):
        top = Path("/") / name
        if top.is_symlink():
            wrapped += ["--symlink", os.readlink(top), str(top)]
        elif top.is_dir():
            wrapped += ["--ro-bind", str(top), str(top)]
    wrapped += ["--ro-bind-try", "/etc/ld.so.cache", "/etc/ld.so.cache"]
    wrapped += ["--dev", "/dev", "--proc", "/proc", "--size", str(SANDBOX_TMP_BYTES), "--tmpfs", "/tmp"]
    for needed in _course_paths():
        wrapped += ["--ro-bind", str(needed), str(needed)]
    for outside, inside in read_only:
        wrapped += ["--ro-bind", str(outside), str(inside)]
    wrapped += ["--remount-ro", "/"]  # the folders made to hold the binds, too: only /tmp is written
    wrapped += ["--unshare-all", "--unshare-user", "--uid", str(SANDBOX_UID), "--gid", str(SANDBOX_UID)]
    wrapped += ["--disable-userns", "--cap-drop", "ALL", "--new-session", "--die-with-parent"]
    for name, value in SANDBOX_ENV.items():
        wrapped += ["--setenv", name, value]
    if seccomp is not None:
        wrapped += ["--seccomp", str(seccomp)]
    wrapped += ["--chdir", str(SANDBOX_TMP) if read_only else "/", "--"]
    return wrapped + command


def _course_paths() -> tuple[Path, ...]:
    """What a grading process must see: the interpreter (the virtual environment, the Python it
    was made from, where its executable really is) and the course package, each once."""
    package = Path(__file__).resolve().parents[1]
    candidates = [Path(sys.prefix), Path(sys.base_prefix), Path(os.path.realpath(sys.executable)).parent]
    found: list[Path] = []
    for path in [*candidates, package]:
        absolute = Path(os.path.abspath(path))
        if absolute.parts[:2] != ("/", "usr") and absolute not in found and absolute.is_dir():
            found.append(absolute)
    return tuple(found)


def _limit_child(parent: int) -> None:
    """In the grading process before it starts (``preexec_fn``): its memory bounded, no core file, and
    SIGKILL when ``grade`` dies (``PR_SET_PDEATHSIG``; ``bwrap`` sets its own too)."""
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT_BYTES, MEMORY_LIMIT_BYTES))
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
    die_with_parent()
    if os.getppid() != parent:  # grade died before the line above: nothing would kill this one
        os._exit(1)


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
    command: list[str],
    cwd: Path,
    env: dict[str, str],
    timeout_s: float | None,
    verbose_to=None,
    pass_fds: Sequence[int] = (),
) -> Finished:
    """Run ``command`` in its own process group with a report pipe; kill all it started when it ends.

    ``timeout_s`` bounds it (``returncode`` is then ``None``); Ctrl-C and SIGTERM
    (under ``stop_signals_raise``) kill the group and propagate. Of its output only the last
    ``OUTPUT_TAIL_BYTES`` are kept (``communicate()`` kept it whole: 300 MB printed cost 9 GB);
    the process is limited by ``_limit_child``. ``pass_fds``: further descriptors it inherits.
    """
    read_end, write_end = os.pipe()
    token = secrets.token_hex(16)
    env = dict(env, **{REPORT_FD_ENV: str(write_end), RUN_TOKEN_ENV: token})
    chunks: list[bytes] = []
    tail = bytearray()

    def read_report() -> None:
        while data := os.read(read_end, 65536):
            chunks.append(data)

    def read_output(stream) -> None:
        while data := stream.read1(65536):
            tail.extend(data)
            del tail[:-OUTPUT_TAIL_BYTES]

    readers = [threading.Thread(target=read_report, daemon=True)]
    readers[0].start()
    process = None
    parent = os.getpid()
    try:
        process = subprocess.Popen(
            command,
            cwd=cwd,
            env=env,
            pass_fds=(write_end, *pass_fds),
            stdout=verbose_to if verbose_to is not None else subprocess.PIPE,
            stderr=verbose_to if verbose_to is not None else subprocess.STDOUT,
            start_new_session=True,
            preexec_fn=lambda: _limit_child(parent),
        )
        _STOP.group = process.pid
        if _STOP.signum is not None:  # the signal came before the group was known
            kill_group(process.pid)
        os.close(write_end)
        write_end = -1
        if process.stdout is not None:
            readers.append(threading.Thread(target=read_output, args=(process.stdout,), daemon=True))
            readers[-1].start()
        try:
            returncode: int | None = process.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            kill_group(process.pid)
            process.wait()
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
        for reader in readers:
            reader.join(timeout=5)
        deadline = time.monotonic() + 5
        while any(reader.is_alive() for reader in readers) and time.monotonic() < deadline:
            kill_token_holders(token)  # a holder of a pipe not yet gone
            for reader in readers:
                reader.join(timeout=0.2)
        if not readers[0].is_alive():
            os.close(read_end)
        if process is not None and process.stdout is not None and not readers[-1].is_alive():
            process.stdout.close()
    raise_if_stopped()  # a stop whose raise was lost: the group is gone, the stop is not
    return Finished(returncode, tail.decode(errors="replace"), b"".join(chunks))
