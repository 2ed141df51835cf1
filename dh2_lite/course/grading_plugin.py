"""The pytest plugin the grading tests run under: fixtures, time limits, exercise labels, a tamper check.

``tests/grading/conftest.py`` takes everything from here, and ``grade --tests DIR``
loads it with ``-p dh2_lite.course.grading_plugin`` for an instructor's own test folder,
so both get the same things:

* one fixture per exercise (``ex01`` ... ``ex07``) holding the graded module of
  the implementation under test (``--impl``, else ``DH2_IMPL``, else
  ``solutions``) as a ``course.remote_module.RemoteModule``: the submission is
  loaded, afresh for each test, in a worker process of its own
  (``course.submission_worker``, forked from a copy of this process made when the
  tests are collected: ``course.worker_fork_server``), never in this one. Its functions run there; what
  they return and what they leave in their arguments comes back as data
  (``course.wire_format``), gradients included, so nothing the student's code does
  (replacing numpy, pytest or this plugin, writing to descriptors, exit handlers)
  reaches the tests, the plugin or the report;
* one marker per exercise (``@pytest.mark.ex03``), recorded in the JUnit report
  as the test's ``exercise`` property, which is how ``grade`` counts points;
* a time limit per test (pytest-timeout), so an infinite loop costs one test (and
  the worker it ran in, which the next test replaces);
* a tamper check, now of this process alone: every function of numpy, torch,
  builtins and the grader is noted when the tests are collected, and each test
  function's ``__code__`` and defaults; a test fails, ``tampering: ...``, if one
  is different when it runs (an instructor's test folder that patches them);
* when ``grade`` runs it (``-p dh2_lite.course.grading_plugin``): the report,
  written to an inherited descriptor, never a file (``course.report_channel``),
  which the workers close (nor keep its number) and, this process being made non-dumpable
  (``PR_SET_DUMPABLE``), cannot open through ``/proc``; and, unless the reference is
  allowed, a graded function that is the library's own fails the tests that call it,
  ``uses the reference: <name>`` (``course.reference_check``), and so does a test in
  which a student's graded function runs a library graded function the exercise does
  not hand in (``course.reference_tripwire``). Both checks run in the worker, where
  the functions are: the one verdict a student's code could still reach.
"""

from __future__ import annotations

import importlib
import os
import sys
from collections.abc import Set as AbstractSet
from pathlib import Path
from typing import Any

import pytest

from dh2_lite.course import report_channel
from dh2_lite.course.exercises import BY_ID, EXERCISES
from dh2_lite.course.implementation import GRADED_FUNCTIONS, resolve_impl
from dh2_lite.course.remote_module import RemoteModule, WorkerProcess
from dh2_lite.course.worker_fork_server import ForkServer, thread_count
from dh2_lite.errors import first_line
from dh2_lite.process_links import set_dumpable

GRADING_TIMEOUT_S = 60
"""Per-test limit in seconds unless ``--timeout`` is given (``grade`` passes its own)."""

EXERCISE_TITLES = {exercise.id: exercise.title for exercise in EXERCISES}

WATCHED_MODULES = (
    "builtins",
    "math",
    "numpy",
    "numpy.random",
    "numpy.testing",
    "torch",
    "torch.nn",
    "torch.nn.functional",
    "pytest",
    "_pytest.python",
    "_pytest.runner",
    "dh2_lite.course.grading_plugin",
    "dh2_lite.course.implementation",
    "dh2_lite.course.reference_check",
    "dh2_lite.course.reference_tripwire",
)
"""Modules whose functions a submission must leave alone (and ``torch.Tensor``'s methods)."""

CLASSES_WATCHED = ("pytest", "_pytest.python", "_pytest.runner")
"""Modules whose classes' methods are watched too: ``pytest.Function.runtest = lambda self: None``
replaced no function of a module, and gave full marks (issue 38)."""

GRADER_HELPERS = "student_calls"
"""``tests/grading/student_calls.py``, through which the graders call a submission's functions (and
turn its raw errors into messages): watched too, once the tests have imported it."""

REWRAPPED = ("torch.manual_seed",)
"""Functions torch itself replaces when ``torch._dynamo`` is first imported (an optimiser's first
step imports it): not watched, rather than importing ``torch._dynamo`` (seconds) in every grading."""

_SNAPSHOT: dict[str, int] = {}

_os_write, _os_close = os.write, os.close  # a submission replacing os.write cannot touch the report

_STATE: dict = {"fd": None, "configured": False, "collected": False, "check_reference": False, "threads": 0}
"""The report descriptor (``None`` outside ``grade``), whether reference functions are refused, and
the threads this process ran when configured (``_fork_server``)."""

_TEST_CODE: dict[str, list[tuple[str, Any, Any, Any, Any]]] = {}
"""node id → ``(name, function, __code__, __defaults__, __kwdefaults__)`` noted at collection."""

_REFERENCE_CALLS: dict[str, list[str]] = {}
"""node id → the library functions, handed in as the student's, that the test called."""


def function_snapshot() -> dict[str, int]:
    """``{"numpy.allclose": id(numpy.allclose), ...}`` for every callable of the watched modules.

    torch's modules are watched when torch is imported already: the tests of the exercises that use
    it import it when they are collected, and the others' processes are spared its import (a second
    of each grading process's few).
    """
    torch = sys.modules.get("torch")
    names = [name for name in WATCHED_MODULES if torch is not None or name.split(".")[0] != "torch"]
    owners: list[tuple[str, object]] = [(name, importlib.import_module(name)) for name in names]
    if torch is not None:
        owners.append(("torch.Tensor", torch.Tensor))
    helpers = sys.modules.get(GRADER_HELPERS)
    if helpers is not None:
        owners.append((GRADER_HELPERS, helpers))
    owners += [
        (f"{owner_name}.{name}", value)
        for owner_name in CLASSES_WATCHED
        for name, value in list(vars(importlib.import_module(owner_name)).items())
        if isinstance(value, type) and value.__module__.split(".")[0] in ("pytest", "_pytest")
    ]
    snapshot = {}
    for owner_name, owner in owners:
        for name, value in list(vars(owner).items()):
            if callable(value) and not name.startswith("__") and f"{owner_name}.{name}" not in REWRAPPED:
                snapshot[f"{owner_name}.{name}"] = id(value)
                code = getattr(value, "__code__", None)
                if code is not None:  # a function kept, its code swapped
                    snapshot[f"{owner_name}.{name}.__code__"] = id(code)
    return snapshot


def _state_now() -> dict[str, int]:
    """The plugin's own switches, noted in the snapshot: ``_STATE["check_reference"] = False`` let the
    library's functions through, ``_SNAPSHOT.clear()`` switched the tamper check off (issue 38). A
    check of this process, which no submission shares (``course.remote_module``)."""
    return {"(grader) check_reference": int(bool(_STATE["check_reference"])), "(grader) watched": 1}


def replaced_functions(snapshot: dict[str, int]) -> list[str]:
    """The names in ``snapshot`` now bound to a different object (or deleted)."""
    now = {**function_snapshot(), **_state_now()}
    return sorted(name for name, identity in snapshot.items() if now.get(name) != identity)


def check_untampered(when: str) -> None:
    """Fail the current test if the submission replaced a watched function."""
    replaced = replaced_functions(_SNAPSHOT) if _SNAPSHOT else ["the grader's record of them (cleared)"]
    if replaced:
        shown = ", ".join(replaced[:5]) + (f" and {len(replaced) - 5} more" if len(replaced) > 5 else "")
        pytest.fail(
            f"tampering: {when}, {shown} no longer is the original function; grading refuses a "
            "submission that replaces functions of numpy, torch, builtins or the grader",
            pytrace=False,
        )


def pytest_configure(config) -> None:
    for marker, title in EXERCISE_TITLES.items():
        config.addinivalue_line("markers", f"{marker}: grading tests of exercise {marker[2:]} ({title})")
    if not _STATE["configured"]:  # the hook is registered twice under ``grade`` (conftest and -p)
        _STATE["configured"] = True
        _STATE["threads"] = thread_count()  # more when collected: no fork server forked from here
        number = os.environ.pop(report_channel.REPORT_FD_ENV, None)  # gone before any submission loads
        if number is not None and number.isdigit():
            _STATE["fd"] = int(number)
            os.set_inheritable(int(number), False)  # not handed on to what a submission runs
            set_dumpable(False)  # the workers (the same user, in the sandbox) kept out of it
            # The fork server is a fork of this process: it and its workers keep no report, not even
            # its number (the descriptor itself they close).
            os.register_at_fork(after_in_child=lambda: _STATE.update(fd=None))
        _STATE["check_reference"] = os.environ.pop(report_channel.CHECK_REFERENCE_ENV, "") == "1"


def _send(record: dict) -> None:
    fd = _STATE["fd"]
    if fd is None:
        return
    data = report_channel.encode(record)
    while data:
        data = data[_os_write(fd, data) :]


def _exercise_of(item) -> str | None:
    return next((marker.name for marker in item.iter_markers() if marker.name in EXERCISE_TITLES), None)


def _functions_of(item) -> list[tuple[str, Any, Any, Any, Any]]:
    """The test function and every function of its module, with their code and defaults now."""
    found = {}
    test = getattr(item, "obj", None)
    if callable(test):
        found["(test)"] = test
    module: Any = getattr(item, "module", None)
    for name, value in list(vars(module).items()) if module is not None else []:
        if getattr(value, "__module__", None) == module.__name__ and hasattr(value, "__code__"):
            found[name] = value
    return [
        (name, function, function.__code__, function.__defaults__, function.__kwdefaults__)
        for name, function in found.items()
    ]


@pytest.hookimpl(trylast=True)
def pytest_collection_finish(session) -> None:
    if _STATE["collected"]:  # registered twice under ``grade`` (conftest and -p): once is the record
        return
    _STATE["collected"] = True
    _start_workers({exercise for item in session.items if (exercise := _exercise_of(item)) is not None})
    if not _SNAPSHOT:  # the tests are imported, no submission is yet: what the tests use is original
        _SNAPSHOT.update(function_snapshot(), **_state_now())
    tests = []
    for item in session.items:
        exercise = _exercise_of(item)
        if exercise is not None:
            tests.append([item.nodeid, exercise, item.name])
            _TEST_CODE[item.nodeid] = _functions_of(item)
    _send({"kind": "collected", "tests": tests})


def changed_test_code(item) -> list[str]:
    """The functions of ``item``'s test whose code or defaults differ from those noted at collection."""
    module: Any = getattr(item, "module", None)
    changed = []
    for name, function, code, defaults, kwdefaults in _TEST_CODE.get(item.nodeid, []):
        now = getattr(item, "obj", None) if name == "(test)" else vars(module or object).get(name)
        current = [getattr(function, key, None) for key in ("__code__", "__defaults__", "__kwdefaults__")]
        if now is not function or any(a is not b for a, b in zip(current, (code, defaults, kwdefaults))):
            changed.append(item.name if name == "(test)" else name)
    return list(dict.fromkeys(changed))


@pytest.hookimpl(wrapper=True, tryfirst=True)
def pytest_runtest_call(item):
    changed = changed_test_code(item)
    if changed:
        pytest.fail(
            f"tampering: the code of {', '.join(changed[:5])} was replaced before the test ran",
            pytrace=False,
        )
    return (yield)


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(item, call):
    report = yield
    used = _REFERENCE_CALLS.get(item.nodeid, [])
    if used and report.when == "call":
        report.outcome = "failed"
        report.longrepr = f"{report_channel.REFERENCE_PREFIX}{', '.join(sorted(set(used)))}"
    return report


def _message(report) -> str:
    longrepr = report.longrepr
    crash = getattr(longrepr, "reprcrash", None)
    if crash is not None:
        text = crash.message
    elif isinstance(longrepr, tuple) and len(longrepr) == 3:  # a skip: (path, line, reason)
        text = str(longrepr[2])
    else:
        text = str(longrepr or report.outcome)
    text = text.removeprefix("Failed: ")  # pytest.fail's own prefix: the message is what it says
    return first_line(text, 400) or report.outcome


def pytest_runtest_logreport(report) -> None:
    if _STATE["fd"] is None or report.nodeid not in _TEST_CODE:
        return
    record = {"kind": "test", "id": report.nodeid, "when": report.when, "outcome": report.outcome}
    if report.outcome != "passed":
        record["message"] = _message(report)
    _send(record)


@pytest.hookimpl(tryfirst=True)
def pytest_sessionfinish(session, exitstatus) -> None:
    """The end of the report, and its descriptor closed: exit handlers run later, with nothing to write to."""
    for worker in _WORKERS.values():
        worker.close()
    _WORKERS.clear()
    for server in _FORK_SERVER:
        server.close()
    _FORK_SERVER.clear()
    fd, _STATE["fd"] = _STATE["fd"], None
    if fd is not None:
        data = report_channel.encode({"kind": "end"})
        while data:
            data = data[_os_write(fd, data) :]
        _os_close(fd)


def pytest_collection_modifyitems(config, items) -> None:
    explicit_timeout = config.getoption("timeout", None) is not None  # `grade` passes its own
    for item in items:
        exercises = [marker.name for marker in item.iter_markers() if marker.name in EXERCISE_TITLES]
        if not exercises:
            continue
        if ("exercise", exercises[0]) not in item.user_properties:
            item.user_properties.append(("exercise", exercises[0]))
        if not explicit_timeout and item.get_closest_marker("timeout") is None:
            item.add_marker(pytest.mark.timeout(GRADING_TIMEOUT_S))


def implementation_under_test(config) -> str:
    """``--impl``, else ``DH2_IMPL``, else ``solutions`` (a bare ``pytest`` grades the reference)."""
    return config.getoption("--impl", None) or os.environ.get("DH2_IMPL") or "solutions"


_WORKERS: dict[str, WorkerProcess] = {}
"""One worker process per exercise module, reused from test to test while it stays in step."""


_FORK_SERVER: list[ForkServer] = []
"""The process the workers are forked from (``course.worker_fork_server``), made once collected."""


def _fork_server(exercise_ids: AbstractSet[str] = frozenset()) -> ForkServer:
    """The first is a fork of this process as collected (with an optimiser's imports where one of
    ``exercise_ids`` steps optimisers); one made later, after tests ran here, is a fresh ``python``."""
    if not _FORK_SERVER:
        optimizers = any(BY_ID[exercise].steps_optimizers for exercise in exercise_ids if exercise in BY_ID)
        _FORK_SERVER.append(ForkServer.forked_here(_STATE["threads"], optimizers))
    elif not _FORK_SERVER[0].alive():
        _FORK_SERVER[:] = [ForkServer.spawned("torch" in sys.modules)]
    return _FORK_SERVER[0]


def _worker_for(module_name: str) -> WorkerProcess:
    worker = _WORKERS.get(module_name)
    if worker is None or not worker.in_step or worker.process.poll() is not None:
        if worker is not None:
            worker.close()
        worker = _WORKERS[module_name] = WorkerProcess(_fork_server())
    return worker


def _start_workers(exercise_ids: set[str]) -> None:
    """A worker for each of these exercises, asked for now: each is a fork of one made of this
    process as collected, with its imports (``course.worker_fork_server``), none of its tests run."""
    _fork_server(exercise_ids)
    for exercise in EXERCISES:
        if exercise.id in exercise_ids:
            _worker_for(exercise.module)


def _module_fixture(module_name: str):
    @pytest.fixture
    def fixture(pytestconfig, request):
        impl = str(resolve_impl(implementation_under_test(pytestconfig), "solutions"))
        test = request.node.nodeid
        worker = _worker_for(module_name)

        def note_reference(names: list[str]) -> None:
            _REFERENCE_CALLS.setdefault(test, []).extend(names)

        folder = str(Path(str(request.node.path)).parent)
        worker.load(module_name, impl, bool(_STATE["check_reference"]), test, [folder])
        yield RemoteModule(worker, module_name, tuple(GRADED_FUNCTIONS[module_name]), note_reference)
        if not worker.in_step:  # a call that timed out or failed mid-way: the next test gets a new one
            worker.close()
            _WORKERS.pop(module_name, None)
        check_untampered("after the test ran")

    return fixture


for _exercise in EXERCISES:  # one fixture per exercise, named by its id: ex01 ... ex07
    globals()[_exercise.id] = _module_fixture(_exercise.module)
