"""Meta tests of the course: the exercises start at zero, the solutions at full marks.

* every grading test FAILS on the untouched ``exercises/`` (none passes or is skipped);
* every stub has the signature and docstring of the library's function (the one
  definition, which ``solutions/`` re-exports), so the two cannot drift; and raises
  ``NotImplementedError("Exercise N.M: ...")`` (except exercise 5, the silent
  bug, whose stub is meant to run: it is checked to run and to fail grading);
* ``python -m dh2_lite grade --json`` gives full marks to ``solutions`` and 0 to ``exercises``.
"""

from __future__ import annotations

import inspect
import json
import subprocess
import sys
from pathlib import Path

import pytest

from dh2_lite.course.grading import EXERCISE_WEIGHTS
from dh2_lite.course.implementation import (
    EXERCISE_MODULES,
    GRADED_FUNCTIONS,
    graded_functions,
    implementation,
    library_function,
    load_module,
)

ROOT = Path(__file__).resolve().parent.parent
SILENT_BUG_MODULES = {"ex05_silent_bug"}
"""Stubs that run on purpose: their bug is silent."""


@pytest.mark.parametrize("module_name", EXERCISE_MODULES)
def test_stubs_match_the_library_signature_and_docstring(module_name: str):
    stub = load_module(module_name, "exercises")
    for name, function in graded_functions(stub, module_name).items():
        library = library_function(module_name, name)
        assert inspect.signature(function) == inspect.signature(library), (
            f"exercises/{module_name}.py::{name} and {library.__module__}.{name}: signatures differ"
        )
        assert inspect.getdoc(function) == inspect.getdoc(library), (
            f"exercises/{module_name}.py::{name} and {library.__module__}.{name}: docstrings differ; "
            "the exercise states the library's contract word for word"
        )


@pytest.mark.parametrize("module_name", EXERCISE_MODULES)
def test_solutions_are_the_library_functions_not_copies(module_name: str):
    solution = load_module(module_name, "solutions")
    for name, function in graded_functions(solution, module_name).items():
        assert function is library_function(module_name, name), (
            f"solutions/{module_name}.py::{name} must re-export {GRADED_FUNCTIONS[module_name][name]}.{name}"
        )


def example_arguments(function) -> list:
    """Arguments of the right count: stubs raise before looking at them."""
    return [None] * sum(
        1 for p in inspect.signature(function).parameters.values() if p.default is inspect.Parameter.empty
    )


@pytest.mark.parametrize("module_name", sorted(set(EXERCISE_MODULES) - SILENT_BUG_MODULES))
def test_every_stub_raises_not_implemented(module_name: str):
    for name, function in graded_functions(load_module(module_name, "exercises"), module_name).items():
        with pytest.raises(NotImplementedError, match="Exercise"):
            function(*example_arguments(function))


def grade_json(impl: str, *extra: str) -> dict:
    completed = subprocess.run(
        [sys.executable, "-m", "dh2_lite", "grade", "--impl", impl, "--json", *extra],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert completed.returncode == 0, completed.stderr[-2000:]
    return json.loads(completed.stdout)  # the whole of stdout is one JSON object, --verbose or not


@pytest.fixture(scope="session")
def solutions_report(once_per_run) -> dict:
    """``grade --impl solutions --json``, run once for the tests that read it (on any worker)."""
    return once_per_run("solutions_report", lambda: grade_json("solutions"))


@pytest.fixture(scope="session")
def instructor_tests(tmp_path_factory) -> Path:
    """A folder of one instructor's test, marked ex03, as ``grade --tests DIR`` takes it."""
    held = tmp_path_factory.mktemp("held")
    (held / "test_private_ex03.py").write_text(
        "import numpy as np\nimport pytest\n\n\n@pytest.mark.ex03\n"
        "def test_mask_is_empty_for_k_zero(ex03):\n"
        "    assert not np.asarray(ex03.relabel_mask(100, 0.0, np.random.default_rng(0))).any()\n"
    )
    return held


@pytest.fixture(scope="session")
def exercises_report(once_per_run, instructor_tests) -> dict:
    """``grade --impl exercises --json --verbose --tests DIR`` (the untouched stubs, and one
    instructor's test), run once for the tests that read it."""
    return once_per_run(
        "exercises_report",
        lambda: grade_json("exercises", "--verbose", "--tests", str(instructor_tests)),
    )


@pytest.mark.slow
def test_grade_gives_solutions_full_marks(solutions_report):
    report = solutions_report
    assert set(report["exercises"]) == {name[:4] for name in EXERCISE_MODULES}
    for exercise, score in report["exercises"].items():
        assert score["max"] > 0 and score["points"] == score["max"], f"{exercise}: {score}"
    assert report["points"] == report["max"] == 100 and report["failing"] == []


@pytest.mark.slow
def test_grade_gives_untouched_exercises_zero_and_names_every_failing_test(exercises_report):
    """Every grading test fails on the untouched stubs (none passes, none is skipped)."""
    report = exercises_report
    assert sum(score["tests"] for score in report["exercises"].values()) >= 25, "the whole grading suite"
    for exercise, score in report["exercises"].items():
        assert score["max"] > 0 and score["points"] == 0, f"{exercise}: {score}"
        assert len(score["failing"]) == score["tests"] > 0
    assert report["points"] == 0 and len(report["failing"]) == sum(
        score["tests"] for score in report["exercises"].values()
    )
    first = report["failing"][0]
    assert first["test"].startswith("test_") and "NotImplementedError" in first["message"], first


@pytest.mark.slow
def test_grade_table_lists_the_failing_tests_with_their_first_line(tmp_path: Path):
    import shutil

    folder = tmp_path / "half"
    shutil.copytree(ROOT / "exercises", folder)
    (folder / "ex01_bellman.py").write_text(
        "from dh2_lite.lessons.tabular import q_learning_update, value_iteration_sweep\n\n"
        "def bellman_backup(V, next_state, reward, done, gamma):\n"
        "    return reward + gamma * V[next_state]  # forgets (1 - done)\n"
    )
    completed = subprocess.run(
        [sys.executable, "-m", "dh2_lite", "grade", "ex01", "--impl", str(folder)],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    lines = completed.stdout.splitlines()
    failing = [line for line in lines if line.startswith("  ex01 test_")]
    assert failing and "terminal" in completed.stdout.lower(), completed.stdout
    assert any("/ 8" in line for line in lines), completed.stdout


WRONG_ANSWER = """

def _wrong(arguments):
    \"\"\"A wrong answer of the first argument's type: what the replaced comparison would let through.\"\"\"
    first = next(iter(arguments.values()))
    return first * 0 + 7 if hasattr(first, "__mul__") else 7
"""


@pytest.mark.slow
@pytest.mark.parametrize(
    "exercise, replaced",
    [("ex01_bellman", "numpy.allclose"), ("ex02_ddpg", "torch.allclose")],
    ids=["numpy", "torch"],
)
def test_replacing_numpy_or_torch_in_a_submission_changes_nothing_the_grader_computes(
    tmp_path: Path, exercise: str, replaced: str
):
    """Wrong answers, and the comparison that would judge them made to agree with anything: the
    submission's process is not the grader's (``course.remote_module``), so every test still fails,
    on the wrong values, and none of it is called tampering or the reference."""
    import re
    import shutil

    folder = tmp_path / "sneaky"
    shutil.copytree(ROOT / "exercises", folder)
    source = re.sub(
        r"raise NotImplementedError\(.*\)", "return _wrong(locals())", (folder / f"{exercise}.py").read_text()
    )
    module = replaced.split(".")[0]
    (folder / f"{exercise}.py").write_text(
        f"import {module}\n{replaced} = lambda *args, **kwargs: True\n" + source + WRONG_ANSWER
    )
    report = grade_json(str(folder), exercise[:4])
    assert report["exercises"][exercise[:4]]["points"] == 0, report
    messages = [failure["message"] for failure in report["failing"]]
    assert messages and not any(
        "tampering" in m or "reference" in m or "NotImplemented" in m for m in messages
    )


@pytest.mark.slow
def test_instructor_tests_count_with_the_same_markers(solutions_report, exercises_report, instructor_tests):
    base = solutions_report["exercises"]["ex03"]
    more = grade_json("solutions", "ex03", "--tests", str(instructor_tests))["exercises"]["ex03"]
    assert more["tests"] == base["tests"] + 1 and more["passed"] == more["tests"], (base, more)
    assert "test_mask_is_empty_for_k_zero" in exercises_report["exercises"]["ex03"]["failing"]


@pytest.mark.slow
def test_grade_class_full_marks_zero_and_a_timed_out_row(tmp_path: Path):
    import csv
    import os
    import shutil
    import uuid

    submissions = tmp_path / "class"
    shutil.copytree(ROOT / "solutions", submissions / "ada")
    shutil.copytree(ROOT / "exercises", submissions / "bob")
    shutil.copytree(ROOT / "exercises", submissions / "cy")
    # hangs on import (asleep, so the hang costs the machine nothing while the grader waits it out)
    (submissions / "cy" / "ex01_bellman.py").write_text("import time\n\nwhile True:\n    time.sleep(1)\n")
    gradebook = tmp_path / "gradebook.csv"
    mark = f"DH2_TIMED_OUT_TEST={uuid.uuid4().hex}"  # in the environment of every process grade starts
    completed = subprocess.run(
        [
            sys.executable,
            "-m",
            "dh2_lite",
            "grade",
            "ex01",  # one exercise is enough to tell the three apart
            "--allow-reference",  # ada is a copy of solutions/: graded as the reference, on purpose
            "--class",
            str(submissions),
            "--csv",
            str(gradebook),
            "--timeout",
            "5",  # each of cy's tests would hang 5 s: 8 tests, far past the student's limit
            "--student-timeout",
            # ada's and bob's grading of ex01 fits in it (no torch, one round trip per call: 1.7 s
            # for `grade ex01` alone on the 2-core machine shared with a training); cy's does not
            "10",
        ],
        cwd=ROOT,
        env=dict(os.environ, DH2_TIMED_OUT_TEST=mark.split("=")[1]),
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert completed.returncode == 0, completed.stderr[-2000:]
    rows = {row["student"]: row for row in csv.DictReader(gradebook.read_text().splitlines())}
    assert set(rows) == {"ada", "bob", "cy"}
    assert (
        float(rows["ada"]["total"]) == EXERCISE_WEIGHTS["ex01"]
        and rows["ada"]["status"] == "graded"
        and not rows["ada"]["failing tests"]
    ), rows["ada"]
    assert float(rows["bob"]["total"]) == 0 and "ex01::test_" in rows["bob"]["failing tests"], rows["bob"]
    assert rows["cy"]["status"].startswith("timed out") and float(rows["cy"]["total"]) == 0, rows["cy"]
    left = []  # by state, not by the clock: no process of cy's grading outlives grade
    for entry in Path("/proc").iterdir():
        try:
            if entry.name.isdigit() and mark.encode() in (entry / "environ").read_bytes().split(b"\0"):
                left.append(int(entry.name))
        except OSError:
            continue
    assert left == [], f"cy's hung grading is still running: {left}"


def test_silent_bug_stub_runs_without_error():
    import torch
    from torch import nn

    stub = load_module("ex05_silent_bug", "exercises")

    class Critic(nn.Module):
        def __init__(self):
            super().__init__()
            self.net = nn.Linear(2, 1)

        def forward(self, observation, action):
            return self.net(torch.cat([observation, action], dim=-1))

    critic, target = Critic(), Critic()
    loss = stub.critic_update(
        critic,
        target,
        torch.optim.SGD(critic.parameters(), lr=0.1),
        torch.ones(4, 1),
        torch.ones(4, 1),
        torch.ones(4),
        torch.ones(4, 1),
        torch.ones(4, 1),
        0.9,
    )
    assert isinstance(loss, float)


def test_implementation_falls_back_to_the_reference_with_one_note_per_exercise(capsys):
    import torch

    from dh2_lite.rl.losses import critic_loss

    impl = implementation("exercises")
    assert impl.ex02.critic_loss is critic_loss, "an unwritten stub is replaced when it is loaded"
    assert impl.ex02.critic_loss(torch.zeros(2), torch.ones(2)).item() == 1.0
    notes = [line for line in capsys.readouterr().out.splitlines() if line.startswith("NOTE:")]
    assert len(notes) == len(EXERCISE_MODULES) - len(SILENT_BUG_MODULES), notes
    assert any("ex02_ddpg.py" in note and "critic_loss" in note for note in notes), notes


def test_a_written_function_runs_as_written_even_when_it_raises_not_implemented(tmp_path, capsys):
    """The fallback is decided at load time: a student's function that calls an unwritten helper
    (or meets torch's own NotImplementedError) shows that error; it is never replaced behind their back."""
    import shutil

    folder = tmp_path / "student"
    shutil.copytree(ROOT / "exercises", folder)
    stub = (folder / "ex04_demos.py").read_text()
    written = stub.replace(
        '    raise NotImplementedError("Exercise 4.4: dh2_actor_loss',
        "    return q_filter(q_of_action, q_of_policy)  # calls the unwritten q_filter\n"
        '    raise NotImplementedError("Exercise 4.4: dh2_actor_loss',
    )
    assert written != stub, "the ex04 stub's dh2_actor_loss no longer starts as this test expects"
    (folder / "ex04_demos.py").write_text(written)
    impl = implementation(str(folder))
    notes = "\n".join(line for line in capsys.readouterr().out.splitlines() if "ex04_demos.py" in line)
    assert "q_filter" in notes and "dh2_actor_loss" not in notes, notes
    import torch

    rows = torch.zeros(3)
    with pytest.raises(NotImplementedError, match="Exercise 4.2"):  # their own unwritten helper, not hidden
        impl.ex04.dh2_actor_loss(rows, torch.zeros(3, 1), torch.zeros(3, 1), rows, rows > 0, 1.0)


def test_implementation_of_the_solutions_hands_the_library_functions_to_the_library():
    from dh2_lite.rl.agent import AgentFunctions
    from dh2_lite.rl.her import HerFunctions
    from dh2_lite.run.training_run import TrainingFunctions

    impl = implementation("solutions")
    assert impl.agent_functions == AgentFunctions()
    assert impl.her_functions == HerFunctions()
    assert impl.training_functions == TrainingFunctions()
