"""``python -m dh2_lite grade``: run the grading tests and score a student, or a whole class.

The grading tests live in ``tests/grading/test_exNN_*.py``, one marker per
exercise (``dh2_lite.course.grading_plugin``). A student's exercises are graded in one
*subprocess* (pytest with pytest-timeout, method ``signal``), and each exercise's code runs
in a worker process of its own (``course.remote_module``), so a function stuck in an
infinite loop fails its own test after ``--timeout`` seconds and the rest still run, an
``os._exit`` costs that exercise only, and nothing a student's code does can crash this
process. The grading process runs in a sandbox where ``bwrap`` exists
(``course.sandbox``), from a fresh copy of the tests checked by hash
(``course.grading_copies``), and reports on a descriptor no submission can name
(``course.report_channel``). It has one time limit, so one student's crash or hang costs
that student's row only. A graded function
that is the library's own earns nothing (``uses the reference``) except in the
repository's ``solutions/`` or with ``--allow-reference``.

Points: each exercise is worth ``EXERCISE_WEIGHTS[exercise]`` points (out of
100, weighted by the work it asks; ``exercises/README.md`` says why), shared
equally by its tests (``course.grade_report`` holds the scores and prints them).

Examples::

    python -m dh2_lite grade                     # all exercises, your code in exercises/
    python -m dh2_lite grade ex03                # only exercise 3
    python -m dh2_lite grade --impl solutions    # the reference: full marks
    python -m dh2_lite grade --json              # one JSON object: points, failing tests
    python -m dh2_lite grade --class submissions/ --csv gradebook.csv   # one row per student
    python -m dh2_lite grade --tests instructor_tests/ ...               # add tests of your own
"""

from __future__ import annotations

import os
import re
import stat
import sys
import tempfile
from pathlib import Path

from dh2_lite.course import report_channel
from dh2_lite.course.grade_report import (  # re-exported below: importers know them from here
    EXERCISE_WEIGHTS,
    ExerciseScore,
    GradeReport,
    format_table,
    gradebook_csv,
)
from dh2_lite.course.grading_copies import TestFiles, copy_digest
from dh2_lite.course.implementation import repo_root, resolve_impl
from dh2_lite.course.report_channel import CHECK_REFERENCE_ENV
from dh2_lite.course.sandbox import (
    NO_SANDBOX_NOTE,
    SANDBOX_TMP,
    bwrap_path,
    raise_if_stopped,
    run_contained,
    sandboxed,
    seccomp_fd,
    stop_signals_raise,
)
from dh2_lite.errors import UserError, first_line

__all__ = [
    "ALLOW_REFERENCE_ENV",
    "DEFAULT_STUDENT_TIMEOUT_S",
    "DEFAULT_TIMEOUT_S",
    "EXERCISE_PATTERN",
    "EXERCISE_WEIGHTS",
    "ExerciseScore",
    "GradeReport",
    "available_exercises",
    "format_table",
    "grade",
    "grade_class",
    "gradebook_csv",
    "grading_dir",
    "pytest_command",
    "reference_allowed",
    "student_folders",
]
"""Running the grading is here; the scores and how they print are in ``course.grade_report``."""

EXERCISE_PATTERN = re.compile(r"test_(ex\d\d)_")
"""Grading test files are named ``test_exNN_<topic>.py``; NN names the exercise."""

DEFAULT_TIMEOUT_S = 60
"""Seconds each test may take."""

DEFAULT_STUDENT_TIMEOUT_S = 600
"""Seconds one student's whole grading (every exercise) may take before it is stopped."""

ALLOW_REFERENCE_ENV = "DH2_ALLOW_REFERENCE"
"""``1``: a graded function may be the library's own (as ``--allow-reference``)."""


def grading_dir() -> Path:
    """``<repo>/tests/grading``."""
    return repo_root() / "tests" / "grading"


def available_exercises() -> list[str]:
    """``["ex01", "ex02", ...]`` from the grading test files present."""
    found = {
        match.group(1)
        for path in grading_dir().glob("test_ex*_*.py")
        if (match := EXERCISE_PATTERN.match(path.name))
    }
    return sorted(found)


def pytest_command(
    exercises: list[str], tests: list[Path], timeout_s: int, ini: Path, verbose: bool = False
) -> list[str]:
    """The pytest command line that grades ``exercises`` from the test files or folders ``tests``.

    No report file: the plugin writes the report to an inherited descriptor (``course.report_channel``).
    The implementation travels as ``DH2_IMPL`` (``grading_plugin.implementation_under_test``).
    """
    command = [sys.executable, "-m", "pytest", *map(str, tests), "-p", "dh2_lite.course.grading_plugin"]
    command += [
        f"--timeout={timeout_s}",
        "--timeout-method=signal",
        "-c",
        str(ini),
        "--rootdir",
        str(ini.parent),
        "-p",
        "no:cacheprovider",
        "-q" if verbose else "-qq",
        "--no-header",
        "-rN",
        "-m",
        " or ".join(exercises),
        "-s",  # no capture: a submission's output goes to grade, which keeps its end, not to memory here
    ]
    return command


def _check_exercises(exercises: list[str]) -> None:
    known = available_exercises()
    unknown = sorted(set(exercises) - set(known))
    if unknown:
        raise UserError(f"unknown exercise {', '.join(unknown)}; choose from: {', '.join(known)}")


def _check_extra_tests(extra_tests: str | os.PathLike | None) -> Path | None:
    if extra_tests is None:
        return None
    folder = Path(extra_tests).expanduser().resolve()
    if not folder.is_dir():
        raise UserError(f"--tests {folder}: no such folder; give the folder holding your own test_*.py files")
    return folder


HANDED_ON_ENV = ("PATH", "HOME", "LANG", "LANGUAGE", "TZ", "TERM")
"""What of ``grade``'s environment a grading process gets (with ``PYTHON*``, ``LC_*``, ``DH2_*``,
``*_NUM_THREADS``): an instructor's tokens and paths stay out of the student's reach."""


def grading_environment() -> dict[str, str]:
    """The environment a grading process starts with (``HANDED_ON_ENV``)."""
    return {
        name: value
        for name, value in os.environ.items()
        if name in HANDED_ON_ENV
        or name.startswith(("PYTHON", "LC_", "DH2_"))
        or name.endswith("_NUM_THREADS")
    }


def submission_problems(folder: Path, limit: int = 10_000) -> list[str]:
    """What in a student's ``folder`` grading refuses: links that leave it (``ex01.py -> /elsewhere``,
    a classmate's file) and sockets or devices (a socket reaches the host, bound or not). At most
    ``limit`` entries are looked at; past that, the folder itself is refused."""
    found: list[str] = []
    pending, seen = [folder], 0
    while pending:
        with os.scandir(pending.pop()) as entries:
            for entry in entries:
                seen += 1
                if seen > limit:
                    return [*found, f"more than {limit} files"]
                name = Path(entry.path).relative_to(folder).as_posix()
                if entry.is_symlink():
                    target = Path(os.path.realpath(entry.path))
                    if target != folder and folder not in target.parents:
                        found.append(f"{name} -> {target}")
                elif entry.is_dir(follow_symlinks=False):
                    pending.append(Path(entry.path))
                elif not entry.is_file(follow_symlinks=False):
                    mode = entry.stat(follow_symlinks=False).st_mode
                    if stat.S_ISSOCK(mode):
                        found.append(f"{name} is a socket")
                    elif stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
                        found.append(f"{name} is a device")
    return sorted(found)


def reference_allowed(folder: Path, allow_reference: bool = False) -> bool:
    """Whether ``folder`` may hand in the library's functions: the repository's ``solutions/``,
    ``--allow-reference`` or ``DH2_ALLOW_REFERENCE=1``."""
    return (
        allow_reference or os.environ.get(ALLOW_REFERENCE_ENV) == "1" or folder == resolve_impl("solutions")
    )


def grade(
    exercises: list[str],
    impl: str | os.PathLike,
    timeout_s: int = DEFAULT_TIMEOUT_S,
    verbose: bool = False,
    extra_tests: str | os.PathLike | None = None,
    process_timeout_s: float | None = DEFAULT_STUDENT_TIMEOUT_S,
    allow_reference: bool = False,
    originals: TestFiles | None = None,
) -> GradeReport:
    """Run the grading tests for ``exercises`` (all if empty) on ``impl``, in one grading process.

    The process runs sandboxed where ``bwrap`` exists (``course.sandbox``), from a
    fresh copy of the tests (``course.grading_copies``); a change to the tests marks
    the student ``tampering: test files changed``, with no points.

    Args:
        timeout_s: the limit of each test.
        verbose: show pytest's own output, on stderr (stdout stays for the report).
        extra_tests: a folder of further tests (instructor-held) with the same markers.
        process_timeout_s: a limit for the whole run, all exercises together; past
            it the run is stopped and the report says ``timed out``, with no points.
        allow_reference: let graded functions be the library's (``reference_allowed``).
        originals: the tests as read when grading started (``grade_class`` reads them once).
    """
    _check_exercises(exercises)
    folder = resolve_impl(impl)
    extra = _check_extra_tests(extra_tests)
    if originals is None:
        originals = TestFiles.read(grading_dir(), extra)
    wanted = exercises or available_exercises()
    scores = {exercise: ExerciseScore() for exercise in wanted}
    environment = dict(grading_environment(), PYTHONDONTWRITEBYTECODE="1", MPLCONFIGDIR="/tmp/dh2-grade-mpl")
    environment.pop(ALLOW_REFERENCE_ENV, None)
    environment["DH2_IMPL"] = str(folder)
    if not reference_allowed(folder, allow_reference):
        environment[CHECK_REFERENCE_ENV] = "1"
    refused = submission_problems(folder)
    if refused:
        shown = "; ".join(refused[:5]) + (f" and {len(refused) - 5} more" if len(refused) > 5 else "")
        return GradeReport(str(folder), scores, f"refused: {shown}", "", sandbox="not run")
    with stop_signals_raise(), tempfile.TemporaryDirectory(prefix="dh2-grade-") as scratch_name:
        bwrap = bwrap_path()  # inside: its probe is a process, and a stop that comes during it counts
        sandbox = "bubblewrap" if bwrap else "unconfined"
        scratch = Path(scratch_name)
        before = originals.write_copy(scratch / "tests")
        (scratch / "pytest.ini").write_text("[pytest]\n")
        inside = SANDBOX_TMP if bwrap else scratch  # where the child sees the scratch folder
        binds = [(scratch, SANDBOX_TMP), (folder, folder)]
        tests = [
            inside / "tests" / "grading" / name
            for name in sorted(originals.grading)
            if (match := EXERCISE_PATTERN.match(name)) and match.group(1) in wanted
        ]
        tests += [inside / "tests" / "extra"] if extra is not None else []
        command = pytest_command(wanted, tests, timeout_s, inside / "pytest.ini", verbose)
        with seccomp_fd() as seccomp:
            finished = run_contained(
                sandboxed(command, binds, bwrap, seccomp),
                scratch,
                environment,
                process_timeout_s,
                sys.stderr if verbose else None,
                pass_fds=() if seccomp is None or not bwrap else (seccomp,),
            )
        changed = originals.restore_originals() or copy_digest(scratch / "tests") != before
        if changed:
            return GradeReport(str(folder), scores, "tampering: test files changed", "", sandbox)
        if finished.returncode is None:
            stopped = f"stopped after {process_timeout_s:.0f} s"
            return GradeReport(str(folder), scores, "timed out", stopped, sandbox)
        report = report_channel.parse(finished.report)
        if not report.collected and (not report.ended or finished.returncode not in (0, 1, 5)):
            detail = f"pytest exit code {finished.returncode}: {finished.output[-2000:]}"
            return GradeReport(str(folder), scores, "did not run", detail, sandbox)
        scores = {exercise: _score(report, exercise) for exercise in wanted}
        problems = _problems(report, finished.returncode)
    status = "; ".join(dict.fromkeys(problems)) if problems else "graded"
    return GradeReport(str(folder), scores, status, sandbox=sandbox)


def _score(report: report_channel.ChannelReport, exercise: str) -> ExerciseScore:
    """``exercise``'s tests in the report: how many, how many passed, the failing ones' first lines."""
    score = ExerciseScore()
    for test, name in report.names.items():
        if report.collected.get(test) != exercise:
            continue
        score.tests += 1
        message = "tampering: the report was forged" if report.forged else report.outcome(test)
        if message is None:
            score.passed += 1
        else:
            score.failing.append((name, first_line(message, 300)))
    return score


def _problems(report: report_channel.ChannelReport, returncode: int) -> list[str]:
    """What the status says beside ``graded``: tampering, the reference used, a process that stopped early."""
    problems = [f"tampering: the report was forged ({report.forged[0]})"] if report.forged else []
    if not report.ended:
        how = f"was killed by signal {-returncode}" if returncode < 0 else f"exited with code {returncode}"
        kind = "tampering" if returncode == 0 else "crashed"
        problems.append(f"{kind}: the grading process {how} before its tests finished")
    messages = list(report.failures.values())
    if any(message.startswith("tampering:") for message in messages):
        problems.append("tampering: the tests found replaced functions or test code")
    used = sorted(
        {
            name.strip()
            for message in messages
            if message.startswith(report_channel.REFERENCE_PREFIX)
            for name in message[len(report_channel.REFERENCE_PREFIX) :].split(",")
        }
    )
    if used:
        problems.append(f"{report_channel.REFERENCE_PREFIX}{', '.join(used)}")
    return problems


def student_folders(class_dir: str | os.PathLike) -> list[Path]:
    """The submissions of a class: every sub-folder of ``class_dir`` holding an ``exNN_*.py`` file."""
    root = Path(class_dir).expanduser()
    if not root.is_dir():
        raise UserError(f"--class {root}: no such folder; give the folder holding one folder per student")
    folders = sorted(path for path in root.iterdir() if path.is_dir() and any(path.glob("ex[0-9][0-9]_*.py")))
    if not folders:
        raise UserError(f"--class {root} holds no student folder (a sub-folder with exNN_*.py files)")
    return folders


def grade_class(
    class_dir: str | os.PathLike,
    exercises: list[str],
    timeout_s: int = DEFAULT_TIMEOUT_S,
    student_timeout_s: float = DEFAULT_STUDENT_TIMEOUT_S,
    extra_tests: str | os.PathLike | None = None,
    progress: bool = True,
    allow_reference: bool = False,
) -> dict[str, GradeReport]:
    """Grade every submission under ``class_dir``, each in its own grading process and time limit.

    The tests are read once, here: every student is graded from a copy of the same bytes.
    """
    folders = student_folders(class_dir)
    _check_exercises(exercises)
    originals = TestFiles.read(grading_dir(), _check_extra_tests(extra_tests))
    reports: dict[str, GradeReport] = {}
    with stop_signals_raise():  # one Ctrl-C stops the class, between two students too
        if bwrap_path() is None:
            print(NO_SANDBOX_NOTE, file=sys.stderr, flush=True)
        for number, folder in enumerate(folders, start=1):
            if progress:
                print(f"[{number}/{len(folders)}] grading {folder.name}", file=sys.stderr, flush=True)
            raise_if_stopped()
            if folder.is_symlink():  # another student's folder, or anything else: never graded as theirs
                target = os.path.realpath(folder)
                empty = {name: ExerciseScore() for name in exercises or available_exercises()}
                status = f"refused: the student's folder is a link (to {target})"
                reports[folder.name] = GradeReport(str(folder), empty, status, "", sandbox="not run")
                continue
            reports[folder.name] = grade(
                exercises,
                folder,
                timeout_s,
                extra_tests=extra_tests,
                process_timeout_s=student_timeout_s,
                allow_reference=allow_reference,
                originals=originals,
            )
    return reports
