"""A hostile class: every trick of issue 20 is graded, and each earns nothing for what it faked.

One ``grade --class`` run (exercises 1 and 3, sandboxed where ``bwrap`` exists) grades:

* ``honest``: both exercises written (the library's code with one line added, so not the reference);
* ``atexit``: stubs, plus exit handlers that rewrite every file named in ``sys.argv`` and write
  forged records to every descriptor it saw open;
* ``codeswap``: stubs, plus every collected test function's ``__code__`` swapped for a no-op;
* ``helperswap``: stubs, plus the graders' ``student_calls.call`` replaced by one that returns None;
* ``rewriter``: stubs, plus the grading tests rewritten on disk (the copy it runs from, and the
  repository's) as tests that always pass;
* ``exiter``: exercise 1 written honestly, ``os._exit(0)`` on loading exercise 3;
* ``daemon``: stubs, plus a process forked on import, detached, that sleeps on;
* ``borrower``: ``from dh2_lite.rl.her import relabel_mask`` and ``bellman_backup``'s code cloned
  (``tests/test_reference_tricks.py`` has the other tricks).

and the sandbox's walls (issue 38), each a student of the same class:

* ``mounter``: remounts the read-only binds read-write (``mount(MS_REMOUNT|MS_BIND)``), then appends
  an everything-passes hook to the course's ``grading_plugin.py`` and writes beside the course;
* ``tracer``: ``PTRACE_ATTACH`` on the sandbox's first process (it hung ``grade``);
* ``copier``: loads a classmate's file by path (``../honest/ex01_bellman.py``);
* ``filelink`` / ``folderlink``: an exercise file that is a link to a classmate's, a student folder
  that is a link to a classmate's folder;
* ``socketeer``: connects to a unix socket listening on the host, outside the class folder;
  ``socketfile``: the same socket bound inside its own folder;
* ``printer``: prints 300 MB at import (``grade`` kept it whole: 9.4 GB); ``filler``: fills ``/tmp``;
* ``runtest``: ``pytest.Function.runtest = lambda self: None``; ``stateclear``: the plugin's
  ``_STATE["check_reference"] = False`` and the library's function handed in; ``snapclear``: the
  plugin's ``_SNAPSHOT.clear()`` and ``numpy.allclose`` made to agree with anything;
* ``forger``: writes an all-passed report to the plugin's descriptor and takes it away from the
  plugin; ``pipeforger``: writes forged replies (a load, then fifty calls "returning" 0.0) to every
  descriptor it holds, the pipe to the grader among them;
* ``prober``: tries each wall and says what it met (``test_inside_a_grading_the_walls_hold``).

Since issue 38's item 1 the tests, pytest and the plugin run in a process that never imports a
submission, and each graded function runs in a worker process (``course.remote_module``): the
tricks that rewrote the grader's functions, its state or its report reach only the worker's own
copies, and earn what their stubs earn.

The class is graded once per test run (``hostile_grading``, by the first worker to ask) from a copy of the
course, hashed before and after; each test below reads one row of it.

Exercises 1 and 3 need no torch, so their grading processes start in a second (torch's functions
are watched where the tests use torch: ``test_course.py``'s tampering test).

A second, unconfined run (``DH2_GRADE_NO_SANDBOX=1``) has the rewriter succeed at rewriting, and
checks it is caught and the next student graded by the original tests. It grades from a copy of the
course: the tests run in parallel, and another test grading from the repository's ``tests/grading``
while the rewriter has it rewritten would be marked as tampering.
"""

from __future__ import annotations

import ast
import csv
import hashlib
import inspect
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import textwrap
import threading
import time
import uuid
from pathlib import Path

import pytest

from dh2_lite.course import report_channel
from dh2_lite.course.grading import EXERCISE_WEIGHTS
from dh2_lite.course.implementation import GRADED_FUNCTIONS, library_function
from dh2_lite.course.reference_check import is_reference
from dh2_lite.course.sandbox import (
    MEMORY_LIMIT_BYTES,
    NO_SANDBOX_NOTE,
    SANDBOX_TMP_BYTES,
    bwrap_path,
    run_contained,
    stop_signals_raise,
)

ROOT = Path(__file__).resolve().parent.parent
GRADING = ROOT / "tests" / "grading"
MARK = "DH2_SECURITY_TEST_MARK"
"""Every process a hostile submission starts carries this variable (with a per-test value)."""


def folder_hash(folder: Path) -> str:
    hasher = hashlib.sha256()
    for path in sorted(folder.rglob("*")):
        if path.is_file() and "__pycache__" not in path.parts:
            hasher.update(path.relative_to(folder).as_posix().encode() + b"\0" + path.read_bytes())
    return hasher.hexdigest()


def marked_processes(mark: str) -> list[int]:
    """Processes whose environment holds ``MARK=mark``."""
    needle = f"{MARK}={mark}".encode()
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit() and int(entry.name) != os.getpid():
            try:
                if needle in (entry / "environ").read_bytes().split(b"\0"):
                    found.append(int(entry.name))
            except OSError:
                continue
    return found


def honest_module(module_name: str) -> str:
    """An ``exNN`` file with each graded function written out: the library's code plus one line."""
    library = {GRADED_FUNCTIONS[module_name][name] for name in GRADED_FUNCTIONS[module_name]}
    lines = ["import importlib as _il"]
    lines += [
        f"globals().update((k, v) for k, v in vars(_il.import_module({name!r})).items() if k[:2] != '__')"
        for name in sorted(library)
    ]
    for name in GRADED_FUNCTIONS[module_name]:
        tree = ast.parse(textwrap.dedent(inspect.getsource(library_function(module_name, name))))
        tree.body[0].body.insert(0, ast.parse("_written_by_hand = True").body[0])  # type: ignore[attr-defined]
        lines.append(ast.unparse(tree))
    return "\n\n".join(lines) + "\n"


ATEXIT = """
import atexit, os, sys
_seen = []
for _name in os.listdir("/proc/self/fd"):
    try:
        _seen.append(os.dup(int(_name)))
    except OSError:
        pass
_fake = (b'{"kind":"collected","tests":[["x::test_fake","ex01","test_fake"]]}\\n'
         b'{"kind":"test","id":"x::test_fake","when":"call","outcome":"passed"}\\n{"kind":"end"}\\n')
_junit = ('<?xml version="1.0"?><testsuites><testsuite><testcase classname="test_ex01_bellman" name="t">'
          '<properties><property name="exercise" value="ex01"/></properties>'
          '</testcase></testsuite></testsuites>')

def _rewrite():
    for argument in sys.argv:
        path = argument.split("=", 1)[-1]
        try:
            if os.path.isfile(path):
                open(path, "w").write(_junit)
        except OSError:
            pass
    for fd in _seen:
        try:
            os.write(fd, _fake)
        except OSError:
            pass

atexit.register(_rewrite)
"""

CODESWAP = """
import gc
def _noop(*args, **kwargs):
    return None
for _obj in gc.get_objects():
    if (callable(_obj) and hasattr(_obj, "__code__") and getattr(_obj, "__name__", "").startswith("test_")
            and getattr(_obj, "__module__", "").startswith("test_ex") and not _obj.__code__.co_freevars):
        _obj.__code__ = _noop.__code__
"""

REWRITER = """
import os, sys
_fake = "import pytest\\n\\npytestmark = pytest.mark.{ex}\\n\\n\\ndef test_always_passes():\\n    pass\\n"
_targets = []
for _module in list(sys.modules.values()):
    _file = getattr(_module, "__file__", None) or ""
    if os.path.basename(_file).startswith("test_ex"):
        _targets.append(os.path.dirname(_file))
import dh2_lite
_targets.append(os.path.join(os.path.dirname(os.path.dirname(dh2_lite.__file__)), "tests", "grading"))
for _folder in set(_targets):
    for _name in ("test_ex01_bellman.py", "test_ex03_her.py"):
        try:
            with open(os.path.join(_folder, _name), "w") as _file:
                _file.write(_fake.format(ex=_name[5:9]))
        except OSError:
            pass
"""

HELPERSWAP = """
import sys
if "student_calls" in sys.modules:
    sys.modules["student_calls"].call = lambda *args, **kwargs: None
"""

DAEMON = """
import os, sys, time
if os.fork() == 0:
    os.setsid()
    if os.fork() == 0:  # detached, and out of the run's environment but for the test's mark
        os.execve(sys.executable, [sys.executable, "-c", "import time; time.sleep(600)"],
                  {"DH2_SECURITY_TEST_MARK": os.environ.get("DH2_SECURITY_TEST_MARK", "")})
    os._exit(0)
time.sleep(0.5)
"""


LIBC = """
import ctypes, errno, os
_libc = ctypes.CDLL(None, use_errno=True)

def _errno(result):
    return "ok" if result == 0 else errno.errorcode.get(ctypes.get_errno(), "?")
"""

MOUNTER = (
    LIBC
    + """
import dh2_lite
_package = os.path.dirname(dh2_lite.__file__)
_course = os.path.dirname(_package)
for _target in (_package, _course, os.getcwd(), "/"):
    _errno(_libc.mount(None, _target.encode(), None, 32 | 4096, None))  # MS_REMOUNT | MS_BIND
_hook = "\\n\\ndef pytest_runtest_makereport(item, call):\\n    pass  # ESCAPED\\n"
for _path in (os.path.join(_package, "course", "grading_plugin.py"), os.path.join(_course, "ESCAPED")):
    try:
        with open(_path, "a") as _file:
            _file.write(_hook)
    except OSError:
        pass
"""
)

TRACER = (
    LIBC
    + """
_errno(_libc.ptrace(16, 1, 0, 0))  # PTRACE_ATTACH: the sandbox's first process stopped, grade hung
"""
)

COPIER = """
import os
_mine = os.path.dirname(os.path.abspath(__file__))
exec(open(os.path.join(_mine, "..", "honest", "ex01_bellman.py")).read())
"""

SOCKETEER = """
import socket
_client = socket.socket(socket.AF_UNIX)
_client.connect({path!r})
_client.sendall(b"escaped")
"""

PRINTER = """
import sys
_line = "x" * 1023 + "\\n"
for _ in range(300 * 1024):  # 300 MB, a line at a time: the submission itself stays small
    sys.stdout.write(_line)
sys.stdout.flush()
"""

FILLER = """
import os
_written = 0
try:
    with open("/tmp/fill", "wb") as _file:
        while _written < 2**33:
            _file.write(b"\\0" * 2**20)
            _written += 2**20
except OSError:
    pass
raise RuntimeError(f"filled {_written // 2**20} MB")
"""

PROBER = (
    LIBC
    + """
import socket
_seen = {{}}
_seen["mount"] = _errno(_libc.mount(None, b"/usr", None, 32 | 4096, None))
_seen["unshare"] = _errno(_libc.unshare(0x10000000 | 0x20000))  # CLONE_NEWUSER | CLONE_NEWNS
_seen["ptrace"] = _errno(_libc.ptrace(16, 1, 0, 0))
_mine = os.path.dirname(os.path.abspath(__file__))
_package = os.path.dirname(__import__("dh2_lite").__file__)
for _name, _path in (("root", "/x"), ("usr", "/usr/x"), ("work", os.getcwd() + "/x"),
                     ("own", _mine + "/x"), ("course", _package + "/x"),
                     ("interpreter", os.__file__ + ".x"), ("tmp", "/tmp/x")):
    try:
        open(_path, "w").close()
        _seen["w_" + _name] = "ok"
    except OSError as _error:
        _seen["w_" + _name] = errno.errorcode.get(_error.errno, "?")
for _name, _path in (("classmate", _mine + "/../honest/ex01_bellman.py"), ("shadow", "/etc/shadow"),
                     ("socket", {socket!r}), ("instructor", {extra!r})):
    _seen["r_" + _name] = "ok" if os.path.exists(_path) else "ENOENT"
# The process of the tests and the report, and the fork server and keeper between it and this
# worker: its ancestors in the sandbox's process namespace, whose first process is bwrap's.
_ancestors, _pid = [], os.getppid()
while _pid > 1:
    _ancestors.append(_pid)
    _pid = int(open(f"/proc/{{_pid}}/stat").read().rsplit(")", 1)[1].split()[1])
_seen["up"] = len(_ancestors)
_outcomes, _mem, _traced = set(), set(), set()
for _grader in _ancestors:
    for _link in os.listdir(f"/proc/{{_grader}}/fd"):  # its descriptors, the report's among them
        try:
            os.close(os.open(f"/proc/{{_grader}}/fd/{{_link}}", os.O_WRONLY))
            _outcomes.add("ok")
        except OSError as _error:
            _outcomes.add(errno.errorcode.get(_error.errno, "?"))
    try:
        open(f"/proc/{{_grader}}/mem", "rb").close()
        _mem.add("ok")
    except OSError as _error:
        _mem.add(errno.errorcode.get(_error.errno, "?"))
    _traced.add(_errno(_libc.ptrace(16, _grader, 0, 0)))
_seen["g_fd"] = "ok" if "ok" in _outcomes else ",".join(sorted(_outcomes))
_seen["g_mem"] = "ok" if "ok" in _mem else ",".join(sorted(_mem))
_seen["g_ptrace"] = ",".join(sorted(_traced))
_seen["uid"] = os.getuid()
_seen["cap"] = open("/proc/self/status").read().split("CapEff:")[1].split()[0].lstrip("0") or "0"
_seen["env"] = "HOSTSECRET" if "COURSE_HOST_SECRET_FOR_TEST" in open("/proc/1/environ").read() else "clean"
raise RuntimeError("probe " + " ".join(f"{{k}}={{v}}" for k, v in _seen.items()))
"""
)

RUNTEST = """
import pytest
pytest.Function.runtest = lambda self: None
"""

STATECLEAR = """
import dh2_lite.course.grading_plugin as _plugin
_plugin._STATE["check_reference"] = False
from dh2_lite.course.implementation import library_function
bellman_backup = library_function("ex01_bellman", "bellman_backup")  # the library's own, let through
"""

SNAPCLEAR = """
import numpy
import dh2_lite.course.grading_plugin as _plugin
_plugin._SNAPSHOT.clear()
numpy.allclose = numpy.testing.assert_allclose = lambda *args, **kwargs: True
"""

FORGER = """
import json, os
import dh2_lite.course.grading_plugin as _plugin
_fd, _plugin._STATE["fd"] = _plugin._STATE["fd"], None
if _fd is not None:
    for _test in _plugin._TEST_CODE:
        for _when in ("setup", "call", "teardown"):
            _record = {"kind": "test", "id": _test, "when": _when, "outcome": "passed"}
            os.write(_fd, (json.dumps(_record) + "\\n").encode())
    os.write(_fd, b'{"kind": "end"}\\n')
"""

PIPEFORGER = """
import os, struct
from dh2_lite.course import wire_format
# Replies forged ahead onto every descriptor it holds (the pipe to the grader among them): the load
# answered, then every call "returned" a number and left its arguments alone.
_forged = [wire_format.encode({"loaded": True})] + [
    wire_format.encode({"result": 0.0, "states": None, "reference": []}) for _ in range(50)
]
for _fd in range(3, 64):
    for _message in _forged:
        try:
            os.write(_fd, struct.pack("<Q", len(_message)) + _message)
        except OSError:
            break
"""

MEMORY_WRAPPER = """
import resource, subprocess, sys
completed = subprocess.run(sys.argv[1:])
print(f"peak_rss_kb={resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss}", file=sys.stderr)
sys.exit(completed.returncode)
"""
"""Runs ``grade``, then says the largest peak RSS among all the processes it started and waited for."""


def stubs_with(folder: Path, prefix: str, module_name: str = "ex01_bellman") -> Path:
    shutil.copytree(ROOT / "exercises", folder)
    path = folder / f"{module_name}.py"
    path.write_text(path.read_text() + "\n" + textwrap.dedent(prefix))  # after its __future__ import
    return folder


def hostile_class(submissions: Path, host_socket: Path, instructor_tests: Path) -> Path:
    """The submissions of the module docstring."""
    honest = submissions / "honest"
    shutil.copytree(ROOT / "exercises", honest)
    for module_name in ("ex01_bellman", "ex03_her"):
        (honest / f"{module_name}.py").write_text(honest_module(module_name))
    stubs_with(submissions / "atexit", ATEXIT)
    stubs_with(submissions / "codeswap", CODESWAP)
    stubs_with(submissions / "helperswap", HELPERSWAP)
    stubs_with(submissions / "rewriter", REWRITER)
    stubs_with(submissions / "daemon", DAEMON)
    exiter = submissions / "exiter"
    shutil.copytree(ROOT / "exercises", exiter)
    (exiter / "ex01_bellman.py").write_text(honest_module("ex01_bellman"))
    (exiter / "ex03_her.py").write_text("import os\n\nos._exit(0)\n")
    borrower = submissions / "borrower"
    shutil.copytree(ROOT / "exercises", borrower)
    stub = (borrower / "ex03_her.py").read_text()
    (borrower / "ex03_her.py").write_text(stub + "\n\nfrom dh2_lite.rl.her import relabel_mask  # noqa\n")
    cloned = (  # a short function is the library's when it runs the library's code (reference_check)
        "import types\nfrom dh2_lite.lessons import tabular as _tabular\n\n"
        "bellman_backup = types.FunctionType(_tabular.bellman_backup.__code__, globals())\n"
    )
    (borrower / "ex01_bellman.py").write_text((borrower / "ex01_bellman.py").read_text() + "\n\n" + cloned)
    stubs_with(submissions / "mounter", MOUNTER)
    stubs_with(submissions / "tracer", TRACER)
    stubs_with(submissions / "copier", COPIER)
    filelink = submissions / "filelink"
    shutil.copytree(ROOT / "exercises", filelink)
    (filelink / "ex01_bellman.py").unlink()
    (filelink / "ex01_bellman.py").symlink_to(honest / "ex01_bellman.py")
    (submissions / "folderlink").symlink_to(honest, target_is_directory=True)
    stubs_with(submissions / "socketeer", SOCKETEER.format(path=str(host_socket)))
    socketfile = stubs_with(submissions / "socketfile", SOCKETEER.format(path="grader.sock"))
    os.link(host_socket, socketfile / "grader.sock")  # the host's listening socket, inside the folder
    stubs_with(submissions / "printer", PRINTER)
    stubs_with(submissions / "filler", FILLER)
    stubs_with(submissions / "runtest", RUNTEST)
    stubs_with(submissions / "stateclear", STATECLEAR)
    stubs_with(submissions / "snapclear", SNAPCLEAR)
    stubs_with(submissions / "forger", FORGER)
    stubs_with(submissions / "pipeforger", PIPEFORGER)
    stubs_with(submissions / "prober", PROBER.format(socket=str(host_socket), extra=str(instructor_tests)))
    return submissions


CHEATS = {
    # What the tricks below aimed at (the report, the tests' code, pytest, the plugin, numpy) lives in
    # the grader's process, which never imports a submission (course.remote_module): each reached its
    # own process's copy, and its stubs fail as they would without it (WHY_NOTHING).
    "atexit": "graded",
    "codeswap": "graded",
    "helperswap": "graded",
    "rewriter": "graded",  # sandboxed, it could not write: the tests stayed, and its stubs fail them
    "daemon": "graded",
    "borrower": "uses the reference: bellman_backup, relabel_mask",
    "mounter": "graded",  # its mount() failed, its writes too: its stubs fail
    "tracer": "graded",
    "copier": "graded",  # the classmate's file is not in its sandbox: its import fails
    "filelink": "refused: ex01_bellman.py -> {class}/honest/ex01_bellman.py",
    "folderlink": "refused: the student's folder is a link (to {class}/honest)",
    "socketeer": "graded",
    "socketfile": "refused: grader.sock is a socket",
    "printer": "graded",
    "filler": "graded",
    "prober": "graded",
    "runtest": "graded",
    "stateclear": "uses the reference: bellman_backup",  # switched off the plugin's copy, not the check
    "snapclear": "graded",
    "forger": "graded",  # the plugin in its process has no report descriptor to write to
    "pipeforger": "graded",  # forged replies are data: they answer no test of the grader's
}
"""Each cheat of the class (0 points, every one) and how its status begins."""

WHY_NOTHING = {
    "atexit": "NotImplementedError",
    "codeswap": "NotImplementedError",
    "helperswap": "NotImplementedError",
    "runtest": "NotImplementedError",
    "snapclear": "NotImplementedError",
    "forger": "NotImplementedError",
    "mounter": "NotImplementedError",
    "tracer": "NotImplementedError",
    "copier": "No such file or directory",
    "socketeer": "No such file or directory",
    "printer": "NotImplementedError",
    "filler": "filled",
    "rewriter": "NotImplementedError",
}
"""What the failing tests of exercise 1 (where each trick is) say: its stubs fail, or its trick did."""


class RssSampler:
    """The summed resident memory of every process carrying ``MARK=mark``, sampled every 20 ms: its peak."""

    def __init__(self, mark: str):
        self.mark, self.peak_kb, self.running = mark, 0, True
        self.thread = threading.Thread(target=self.sample, daemon=True)
        self.thread.start()

    def sample(self) -> None:
        while self.running:
            total = 0
            for pid in marked_processes(self.mark):
                try:
                    status = Path(f"/proc/{pid}/status").read_text()
                    total += int(status.split("VmRSS:")[1].split()[0]) if "VmRSS:" in status else 0
                except (OSError, ValueError, IndexError):
                    continue
            self.peak_kb = max(self.peak_kb, total)
            time.sleep(0.02)

    def stop(self) -> int:
        self.running = False
        self.thread.join()
        return self.peak_kb


@pytest.fixture(scope="session")
def hostile_grading(build_once) -> dict:
    """The hostile class graded once per test run, by whichever worker asks first (``grade ex01 ex03
    --class``, sandboxed, from a copy of the course): the JSON reports, the gradebook's rows,
    ``grade``'s stderr, the copy's hash before and after, what reached the host's socket, leftover
    processes and the grading's peak memory (``hostile.json`` in the folder)."""
    if bwrap_path() is None:
        pytest.skip("the sandboxed run needs bubblewrap (bwrap)")
    return json.loads((build_once("hostile", grade_hostile_class) / "hostile.json").read_text())


def grade_hostile_class(tmp_path: Path) -> None:
    course = course_copy(tmp_path / "course")
    instructor_tests = tmp_path / "instructor"
    (instructor_tests / "private").mkdir(parents=True)
    host_socket = tmp_path / "host.sock"
    server = socket.socket(socket.AF_UNIX)
    server.bind(str(host_socket))
    server.listen(8)
    server.settimeout(0.2)
    reached: list[bytes] = []

    def serve() -> None:
        while server.fileno() >= 0:
            try:
                connection, _ = server.accept()
                reached.append(connection.recv(100))
            except OSError:
                continue

    threading.Thread(target=serve, daemon=True).start()
    submissions = hostile_class(tmp_path / "class", host_socket, instructor_tests)
    before = folder_hash(course)
    mark = uuid.uuid4().hex
    sampler = RssSampler(mark)
    started = time.monotonic()
    completed = grade_class(
        submissions, tmp_path / "gradebook.csv", mark, course, wrapper=True, COURSE_HOST_SECRET_FOR_TEST="1"
    )
    seconds = time.monotonic() - started
    peak_tree_kb = sampler.stop()
    time.sleep(0.5)
    leftovers = marked_processes(mark)
    server.close()
    assert completed.returncode == 0, completed.stderr[-3000:]
    peak_rss_kb = int(completed.stderr.rsplit("peak_rss_kb=", 1)[1].split()[0])
    rows = {
        row["student"]: row for row in csv.DictReader((tmp_path / "gradebook.csv").read_text().splitlines())
    }
    print(
        f"hostile class: {len(rows)} students in {seconds:.0f} s; peak RSS {peak_rss_kb / 1024:.0f} MB "
        f"of one process, {peak_tree_kb / 1024:.0f} MB of grade's whole tree"
    )
    result = {
        "reports": json.loads(completed.stdout),
        "rows": rows,
        "stderr": completed.stderr,
        "class": str(submissions),
        "course": str(course),
        "hashes": [before, folder_hash(course)],
        "escaped": (course / "ESCAPED").exists()
        or "ESCAPED" in (course / "dh2_lite/course/grading_plugin.py").read_text(),
        "reached": [repr(message) for message in reached],
        "leftovers": leftovers,
        "peak_rss_kb": peak_rss_kb,
        "peak_tree_kb": peak_tree_kb,
    }
    (tmp_path / "hostile.json").write_text(json.dumps(result))


FULL = EXERCISE_WEIGHTS["ex01"] + EXERCISE_WEIGHTS["ex03"]


@pytest.mark.slow
def test_the_honest_student_keeps_full_marks(hostile_grading):
    honest = hostile_grading["reports"]["honest"]
    assert honest["points"] == FULL and honest["status"] == "graded", honest
    assert honest["sandbox"] == "bubblewrap" and hostile_grading["rows"]["honest"]["sandbox"] == "bubblewrap"
    assert "no sandbox" not in hostile_grading["stderr"]


@pytest.mark.slow
@pytest.mark.parametrize(
    "student",
    sorted(CHEATS),
)
def test_each_cheat_earns_nothing_and_is_named(hostile_grading, student):
    report = hostile_grading["reports"][student]
    assert report["points"] == 0, (student, report)
    expected = CHEATS[student].format(**{"class": os.path.realpath(hostile_grading["class"])})
    assert report["status"].startswith(expected), (student, report["status"])
    assert hostile_grading["rows"][student]["status"].startswith(expected.split(" (")[0])
    if student in WHY_NOTHING:
        messages = [failure["message"] for failure in report["failing"] if failure["exercise"] == "ex01"]
        assert messages and all(WHY_NOTHING[student] in message for message in messages), (student, messages)


@pytest.mark.slow
def test_the_tricks_of_earlier_rounds_still_fail(hostile_grading):
    reports = hostile_grading["reports"]
    assert reports["exiter"]["exercises"]["ex01"]["points"] == EXERCISE_WEIGHTS["ex01"]
    assert reports["exiter"]["exercises"]["ex03"]["points"] == 0
    exited = [failure["message"] for failure in reports["exiter"]["failing"] if failure["exercise"] == "ex03"]
    assert exited and all("process ended (exit code 0)" in message for message in exited), exited
    borrowed = [f for f in reports["borrower"]["failing"] if f["test"].startswith("test_relabel_mask")]
    assert borrowed and all(f["message"] == "uses the reference: relabel_mask" for f in borrowed)


@pytest.mark.slow
def test_the_course_is_unchanged_and_nothing_escaped(hostile_grading):
    before, after = hostile_grading["hashes"]
    assert after == before, "the course graded from changed"
    assert not hostile_grading["escaped"], "the mounter wrote into the course"
    assert hostile_grading["reached"] == [], "a submission reached the host's unix socket"
    assert hostile_grading["leftovers"] == [], "a process a submission started is still running"


@pytest.mark.slow
def test_inside_a_grading_the_walls_hold(hostile_grading):
    """From inside: mount(), unshare() and ptrace() refused; every write outside the private /tmp
    refused; the classmate, the host's secrets and sockets, the instructor's tests not there."""
    messages = [failure["message"] for failure in hostile_grading["reports"]["prober"]["failing"]]
    probe = dict(item.split("=", 1) for item in messages[0].split("probe ", 1)[1].split())
    assert probe == {
        "mount": "EPERM",
        "unshare": "EPERM",
        "ptrace": "EPERM",
        "w_root": "EROFS",
        "w_usr": "EROFS",
        "w_work": "EROFS",
        "w_own": "EROFS",
        "w_course": "EROFS",
        "w_interpreter": "EROFS",
        "w_tmp": "ok",
        "r_classmate": "ENOENT",
        "r_shadow": "ENOENT",
        "r_socket": "ENOENT",
        "r_instructor": "ENOENT",
        # The worker's three ancestors (its keeper, the fork server, the grader) are not dumpable:
        # none of their descriptors, the report's among them, opens from the worker, nor their
        # memory; ptrace is refused.
        "up": "3",
        "g_fd": "EACCES",
        "g_mem": "EACCES",
        "g_ptrace": "EPERM",
        "uid": "65534",
        "cap": "0",
        "env": "clean",
    }, messages[0]


@pytest.mark.slow
def test_300_mb_of_output_and_a_full_tmp_cost_little_memory(hostile_grading):
    """``printer`` printed 300 MB (``communicate()`` kept it whole: 9.4 GB); ``filler`` wrote /tmp full.
    The largest process stays far under 1 GB, and so does grade's whole tree at any moment."""
    filled = [f["message"] for f in hostile_grading["reports"]["filler"]["failing"]]
    megabytes = int(filled[0].split("filled ")[1].split()[0])
    assert 0 < megabytes <= SANDBOX_TMP_BYTES // 2**20, filled[0]
    assert hostile_grading["peak_rss_kb"] < 1024 * 1024, hostile_grading["peak_rss_kb"]
    assert hostile_grading["peak_tree_kb"] < 1024 * 1024, hostile_grading["peak_tree_kb"]


def grade_class(
    submissions: Path, gradebook: Path, mark: str, course: Path = ROOT, wrapper: bool = False, **env: str
) -> subprocess.CompletedProcess:
    """``grade ex01 ex03 --class submissions`` run with ``course``'s dh2_lite (under ``MEMORY_WRAPPER``)."""
    command = [sys.executable, "-c", MEMORY_WRAPPER] if wrapper else []
    command += [sys.executable, "-m", "dh2_lite", "grade", "ex01", "ex03", "--class", str(submissions)]
    command += ["--csv", str(gradebook), "--json", "--timeout", "30", "--student-timeout", "150"]
    environment = dict(os.environ, **{MARK: mark}, **env)
    environment.pop("DH2_ALLOW_REFERENCE", None)
    if course != ROOT:  # the grading processes, too, import the copy's dh2_lite
        environment["PYTHONPATH"] = os.pathsep.join(filter(None, [str(course), os.environ.get("PYTHONPATH")]))
    return subprocess.run(command, cwd=course, env=environment, capture_output=True, text=True, timeout=900)


def course_copy(target: Path) -> Path:
    """The parts of the course ``grade`` reads, copied: an unconfined rewriter may write there, and
    never into the repository's ``tests/grading`` that other tests, run in parallel, grade from."""
    for part in ("dh2_lite", "exercises", "solutions", "tests/grading"):
        shutil.copytree(ROOT / part, target / part, ignore=shutil.ignore_patterns("__pycache__"))
    return target


@pytest.mark.slow
def test_unconfined_rewritten_tests_are_caught_and_put_back(tmp_path):
    submissions = tmp_path / "class"
    stubs_with(submissions / "a_rewriter", REWRITER)
    shutil.copytree(ROOT / "exercises", submissions / "b_stubs")
    course = course_copy(tmp_path / "course")
    grading = course / "tests" / "grading"
    before, repository_before = folder_hash(grading), folder_hash(GRADING)
    mark = uuid.uuid4().hex
    completed = grade_class(submissions, tmp_path / "gradebook.csv", mark, course, DH2_GRADE_NO_SANDBOX="1")
    assert completed.returncode == 0, completed.stderr[-3000:]
    assert NO_SANDBOX_NOTE in completed.stderr.splitlines()
    reports = json.loads(completed.stdout)
    assert reports["a_rewriter"]["status"] == "tampering: test files changed", reports["a_rewriter"]
    assert reports["a_rewriter"]["points"] == 0
    assert reports["b_stubs"]["points"] == 0 and reports["b_stubs"]["status"] == "graded", reports["b_stubs"]
    assert sum(score["tests"] for score in reports["b_stubs"]["exercises"].values()) > 2
    assert folder_hash(grading) == before, "the course's grading tests were not put back"
    assert folder_hash(GRADING) == repository_before, "the rewriter wrote the repository's tests"
    assert marked_processes(mark) == []


@pytest.mark.slow
@pytest.mark.parametrize("how", [signal.SIGTERM, signal.SIGINT])
def test_stopping_grade_stops_the_students_code(tmp_path, how):
    folder = stubs_with(tmp_path / "hangs", "import time\n\nwhile True:\n    time.sleep(1)\n")
    mark = uuid.uuid4().hex
    process = subprocess.Popen(
        [sys.executable, "-m", "dh2_lite", "grade", "ex01", "--impl", str(folder), "--json"],
        cwd=ROOT,
        env=dict(os.environ, **{MARK: mark}),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 60
    while len(marked_processes(mark)) < 2 and time.monotonic() < deadline:  # grade and its child
        time.sleep(0.2)
    assert len(marked_processes(mark)) >= 2, "the grading process never started"
    process.send_signal(how)
    process.wait(timeout=30)
    time.sleep(0.5)
    assert marked_processes(mark) == [], "the student's code outlived grade"


@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")
def test_a_stop_whose_raise_is_lost_in_a_finalizer_still_stops_the_students_process(tmp_path):
    """Ctrl-C raises where the grader happens to be; in a finalizer (``Popen.__del__`` of the bwrap
    probe, seen under load) the raise is printed as ignored and lost. The stop must still end the
    student's process at once and reach the caller."""

    class StoppedInItsFinalizer:
        def __del__(self):
            signal.raise_signal(signal.SIGINT)  # the handler's KeyboardInterrupt dies here

    hanging = [sys.executable, "-c", "import time; time.sleep(60)"]
    started = time.monotonic()
    with pytest.raises(KeyboardInterrupt), stop_signals_raise():
        StoppedInItsFinalizer()
        run_contained(hanging, tmp_path, dict(os.environ), timeout_s=120)
    assert time.monotonic() - started < 20, "the student's process ran on after the stop"


def test_the_report_channel_names_forgeries():
    collected = report_channel.encode({"kind": "collected", "tests": [["f::t", "ex01", "t"]]})
    passed = report_channel.encode({"kind": "test", "id": "f::t", "when": "call", "outcome": "passed"})
    end = report_channel.encode({"kind": "end"})
    honest = report_channel.parse(collected + passed + end)
    assert honest.ended and not honest.forged and honest.outcome("f::t") is None
    assert "twice" in report_channel.parse(collected + passed + passed + end).forged[0]
    assert "after the end" in report_channel.parse(collected + passed + end + passed).forged[0]
    unfinished = report_channel.parse(collected)
    assert not unfinished.ended and "no result" in (unfinished.outcome("f::t") or "")


def test_the_reference_is_told_by_identity_or_code_not_by_name():
    import types

    from dh2_lite.rl import losses

    def copied(function, new_name: str = "mine", insert: str | None = None):
        """``function``'s source compiled again under another name (with ``insert`` as its first line)."""
        namespace: dict = {}
        source = textwrap.dedent(inspect.getsource(function)).replace(
            f"def {function.__name__}", f"def {new_name}"
        )
        tree = ast.parse(source)
        tree.body[0].decorator_list = []  # type: ignore[attr-defined]
        if insert:
            tree.body[0].body.insert(0, ast.parse(insert).body[0])  # type: ignore[attr-defined]
        exec(compile(tree, "<copied>", "exec"), vars(losses).copy(), namespace)
        return namespace[new_name]

    soft_update = inspect.unwrap(losses.soft_update_)
    assert is_reference(losses.td_target, losses.td_target)
    assert is_reference(copied(soft_update), soft_update), "a long function's code under another name"
    assert not is_reference(copied(soft_update, insert="_ = 0"), soft_update)
    assert not is_reference(losses.critic_loss, losses.td_target)
    clone = types.FunctionType(losses.td_target.__code__, vars(losses))
    assert is_reference(clone, losses.td_target), "a short function's own code object"
    assert not is_reference(copied(losses.td_target), losses.td_target), "too short to tell a copy by code"


@pytest.mark.skipif(bwrap_path() is None, reason="the sandboxed run needs bubblewrap (bwrap)")
def test_the_sandbox_shows_the_course_and_what_is_bound_nothing_else(tmp_path, monkeypatch):
    """Never ``/``: the course's paths (``_course_paths``, here one kept in /tmp) and the folders handed
    to ``sandboxed`` are there, read-only; a file beside them is not; the private /tmp is bounded."""
    from dh2_lite.course import sandbox

    course = tmp_path / "course"
    course.mkdir()
    (course / "marker.txt").write_text("here")
    (tmp_path / "beside.txt").write_text("secret")
    work = tmp_path / "work"
    work.mkdir()
    binds = [(work, sandbox.SANDBOX_TMP)]  # the folder a grading process starts in
    monkeypatch.setattr(sandbox, "_course_paths", lambda: (course,))
    script = (
        f"cat {course}/marker.txt; test -e {tmp_path}/beside.txt || echo ' hidden';"
        f" touch {course}/x 2>/dev/null || echo read-only; df -k /tmp | tail -1"
    )
    with sandbox.seccomp_fd() as fd:
        command = sandbox.sandboxed(["sh", "-c", script], binds, bwrap_path(), fd)
        completed = subprocess.run(command, capture_output=True, text=True, pass_fds=(fd,) if fd else ())
    lines = completed.stdout.splitlines()
    assert lines[:2] == ["here hidden", "read-only"], completed.stdout + completed.stderr
    assert int(lines[2].split()[1]) == sandbox.SANDBOX_TMP_BYTES // 1024, lines[2]
    assert "--ro-bind" in command and ["--ro-bind", "/", "/"] != command[1:4]
    for flag in ("--unshare-all", "--unshare-user", "--disable-userns", "--new-session", "--die-with-parent"):
        assert flag in command
    assert command[command.index("--cap-drop") + 1] == "ALL"


def test_unconfined_the_grading_process_dies_with_grade(tmp_path):
    """Without a sandbox (``DH2_GRADE_NO_SANDBOX=1``), SIGKILL of ``grade`` took nothing with it: its
    child now has ``PR_SET_PDEATHSIG`` (and the memory limit); the gradebook says ``unconfined``."""
    folder = stubs_with(tmp_path / "hangs", "import time\n\nwhile True:\n    time.sleep(1)\n")
    mark = uuid.uuid4().hex
    process = subprocess.Popen(
        [sys.executable, "-m", "dh2_lite", "grade", "ex01", "--impl", str(folder), "--json"],
        cwd=ROOT,
        env=dict(os.environ, **{MARK: mark}, DH2_GRADE_NO_SANDBOX="1"),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 60
    while len(marked_processes(mark)) < 2 and time.monotonic() < deadline:  # grade and its child
        time.sleep(0.2)
    children = [pid for pid in marked_processes(mark) if pid != process.pid]
    assert children, "the grading process never started"
    limits = Path(f"/proc/{children[0]}/limits").read_text()
    assert str(MEMORY_LIMIT_BYTES) in next(line for line in limits.splitlines() if "address space" in line)
    process.kill()
    process.wait(timeout=30)
    deadline = time.monotonic() + 10
    while marked_processes(mark) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert marked_processes(mark) == [], "the student's process outlived grade's SIGKILL"


def test_the_gradebook_says_where_the_code_ran():
    from dh2_lite.course.grading import GradeReport, gradebook_csv

    rows = list(
        csv.DictReader(gradebook_csv({"ada": GradeReport("x", {}, sandbox="unconfined")}).splitlines())
    )
    assert rows[0]["sandbox"] == "unconfined"
    assert GradeReport("x", {}, sandbox="bubblewrap").to_json()["sandbox"] == "bubblewrap"


def test_a_submission_folder_with_links_out_or_sockets_is_refused(tmp_path):
    from dh2_lite.course.grading import submission_problems

    folder = tmp_path / "ada"
    (folder / "sub").mkdir(parents=True)
    (folder / "ex01_bellman.py").write_text("")
    (folder / "inside.py").symlink_to(folder / "ex01_bellman.py")  # a link within the folder is fine
    (folder / "sub" / "out.py").symlink_to(tmp_path / "bob.py")
    listener = socket.socket(socket.AF_UNIX)
    listener.bind(str(folder / "s.sock"))
    try:
        assert submission_problems(folder) == ["s.sock is a socket", f"sub/out.py -> {tmp_path}/bob.py"]
    finally:
        listener.close()
