"""Each bad input gives one line saying what to do, exits non-zero, and overwrites nothing."""

import numpy as np
import pytest

from dh2_lite.cli.main import main as cli_main


def run_cli(args, capsys):
    code = cli_main(args)
    captured = capsys.readouterr()
    return code, captured.err.strip()


def train_args(tmp_path, *extra):
    return [
        "train",
        "--preset",
        "smoke",
        "--steps",
        "100",
        "--out",
        str(tmp_path / "run"),
        "--no-progress",
        *extra,
    ]


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--env", "FetchJump-v4"], "unknown env 'FetchJump-v4'; choose one of: FetchReach-v4"),
        (
            ["--env", "FetchReach-v4", "--algo", "sac"],
            "unknown algorithm 'sac'; choose one of: ddpg, ddpg_her, dh2",
        ),
        (
            ["--env", "FetchReach-v4", "--algo", "dh2"],
            "--algo dh2 learns from demonstrations: pass --demos FILE",
        ),
        (["--env", "FetchReach-v4", "--preset", "huge"], "unknown preset 'huge'"),
        (
            ["--env", "FetchReach-v4", "--set", "her_kk=8"],
            "expected FIELD=VALUE with FIELD one of: hidden_sizes",
        ),
        (
            ["--env", "FetchReach-v4", "--set", "her_k"],
            "expected FIELD=VALUE with FIELD one of: hidden_sizes",
        ),
        (["--env", "FetchReach-v4", "--set", "batch_size=big"], "'big' is not a valid int"),
        (["--env", "FetchReach-v4", "--set", "q_filter=maybe"], "'maybe' is not a valid bool"),
        (["--env", "FetchReach-v4", "--set", "tau=0"], "need 0 < tau <= 1"),
        # the upper bounds and finiteness of issue 20: the field, its value and the range accepted
        (
            ["--env", "FetchReach-v4", "--set", "buffer_size=1e15"],
            "config field buffer_size must be a whole number from 1 to 10000000, got 1000000000000000",
        ),
        (
            ["--env", "FetchReach-v4", "--set", "hidden_sizes=100000,100000"],
            "hidden_sizes must be 1 to 8 layers, each a whole number of units from 1 to 4096, "
            "got (100000, 100000)",
        ),
        (
            ["--env", "FetchReach-v4", "--set", "episodes_per_cycle=100000"],
            "episodes_per_cycle must be a whole number from 1 to 256, got 100000",
        ),
        (
            ["--env", "FetchReach-v4", "--set", "batch_size=1e9"],
            "batch_size must be a whole number from 1 to 65536, got 1000000000",
        ),
        (
            ["--env", "FetchReach-v4", "--set", "actor_lr=inf"],
            "actor_lr must be a finite number in (0, 1], got inf",
        ),
        (
            ["--env", "FetchReach-v4", "--set", "her_k=inf"],
            "her_k must be a finite number in [0, 64], got inf",
        ),
        (
            ["--env", "FetchReach-v4", "--set", "eval_episodes=1e9"],
            "eval_episodes must be a whole number from 1 to 10000, got 1000000000",
        ),
        (
            ["--env", "FetchReach-v4", "--set", "noise_std=nan"],
            "noise_std must be a finite number of 0 or more, got nan",
        ),
        (
            ["--env", "FetchReach-v4", "--set", "normalizer_clip=inf"],
            "normalizer_clip must be a finite number greater than 0, got inf",
        ),
        (["--env", "FetchReach-v4", "--workers", "65"], "--workers must be between 1 and 64, got 65"),
    ],
)
def test_bad_training_arguments(tmp_path, capsys, extra, message):
    code, err = run_cli(train_args(tmp_path, *extra), capsys)
    assert code == 2 and message in err and len(err.splitlines()) == 1, err


def test_demo_file_of_another_env_or_with_nan(tmp_path, capsys, reach_demos):
    from dh2_lite.demos.demo_file import save_demonstrations

    path = save_demonstrations(reach_demos, tmp_path / "reach.npz")
    code, err = run_cli(
        train_args(tmp_path, "--env", "FetchPush-v4", "--algo", "dh2", "--demos", str(path)), capsys
    )
    assert code == 2 and "FetchReach-v4" in err and "FetchPush-v4" in err, err
    nan_path = tmp_path / "nan.npz"
    arrays = dict(np.load(path, allow_pickle=False))
    arrays["action"] = arrays["action"].copy()
    arrays["action"][0, 3, 1] = np.nan
    np.savez(nan_path, **arrays)
    code, err = run_cli(
        train_args(tmp_path, "--env", "FetchReach-v4", "--algo", "dh2", "--demos", str(nan_path)), capsys
    )
    assert code == 2 and ("NaN" in err or "finite" in err), err
    assert not (tmp_path / "run").exists(), "a refused run writes nothing"


@pytest.fixture(scope="module")
def trained_run(smoke_run):
    return smoke_run


def test_existing_run_is_not_overwritten_without_resume(capsys, trained_run):
    before = (trained_run / "checkpoint.pt").read_bytes()
    code, err = run_cli(
        [
            "train",
            "--env",
            "FetchReach-v4",
            "--preset",
            "smoke",
            "--steps",
            "200",
            "--out",
            str(trained_run),
            "--no-progress",
        ],
        capsys,
    )
    assert code == 2 and "--resume" in err and "nothing was overwritten" in err
    assert (trained_run / "checkpoint.pt").read_bytes() == before


def test_resuming_with_another_env_is_refused(capsys, trained_run):
    before = (trained_run / "checkpoint.pt").read_bytes()
    code, err = run_cli(
        [
            "train",
            "--env",
            "FetchPush-v4",
            "--preset",
            "smoke",
            "--steps",
            "200",
            "--out",
            str(trained_run),
            "--resume",
            "--no-progress",
        ],
        capsys,
    )
    assert code == 2 and "is a ddpg_her run on FetchReach-v4" in err, err
    assert (trained_run / "checkpoint.pt").read_bytes() == before


def test_missing_and_corrupted_checkpoints(tmp_path, capsys, trained_run):
    code, err = run_cli(["eval", "--checkpoint", str(tmp_path / "nope.pt")], capsys)
    assert code == 2 and "no checkpoint at" in err and "python -m dh2_lite train" in err
    broken = tmp_path / "broken.pt"
    broken.write_bytes((trained_run / "checkpoint.pt").read_bytes()[:5000])
    code, err = run_cli(["eval", "--checkpoint", str(broken)], capsys)
    assert code == 2 and "not a readable dh2_lite checkpoint" in err and len(err.splitlines()) == 1, err


@pytest.mark.filterwarnings("ignore:Detected pickle protocol")
def test_a_pickled_object_in_a_checkpoint_is_refused(tmp_path, capsys):
    import pickle

    class Evil:
        def __reduce__(self):
            return (print, ("this must never run",))

    path = tmp_path / "evil.pt"
    path.write_bytes(pickle.dumps({"version": 1, "agent": Evil()}))
    code, err = run_cli(["eval", "--checkpoint", str(path)], capsys)
    assert code == 2 and "refuse to unpickle" in err
    assert "this must never run" not in capsys.readouterr().out


BOUNDS = [
    ("hidden_sizes", (128,) * 9, "1 to 8 layers"),
    ("hidden_sizes", (4097,), "from 1 to 4096"),
    ("hidden_sizes", (), "1 to 8 layers"),
    ("hidden_sizes", (True, 8), "hidden_sizes"),
    ("buffer_size", 10_000_001, "from 1 to 10000000, got 10000001"),
    ("batch_size", 65_537, "from 1 to 65536, got 65537"),
    ("demo_batch_size", 65_537, "from 1 to 65536, got 65537"),
    ("episodes_per_cycle", 257, "from 1 to 256, got 257"),
    ("updates_per_cycle", 100_001, "from 1 to 100000, got 100001"),
    ("cycles_per_epoch", 100_001, "from 1 to 100000, got 100001"),
    ("eval_episodes", 10_001, "from 1 to 10000, got 10001"),
    ("torch_threads", 257, "from 1 to 256, got 257"),
    ("batch_size", 0, "from 1 to 65536, got 0"),
    ("batch_size", 64.0, "whole number"),
    ("her_k", 64.5, "in [0, 64], got 64.5"),
    ("her_k", float("nan"), "in [0, 64], got nan"),
    ("actor_lr", 1.5, "in (0, 1], got 1.5"),
    ("critic_lr", float("inf"), "in (0, 1], got inf"),
    ("critic_lr", 0.0, "in (0, 1], got 0.0"),
    ("noise_std", float("inf"), "of 0 or more, got inf"),
    ("action_l2", float("-inf"), "of 0 or more, got -inf"),
    ("bc_weight", float("nan"), "of 0 or more, got nan"),
    ("bc_weight_half_life", -1, "at least 0, got -1"),
    ("bc_weight_half_life", 2.5, "whole number"),
    ("clip_observation", float("inf"), "greater than 0, got inf"),
    ("normalizer_clip", float("nan"), "greater than 0, got nan"),
    ("random_eps_start", float("nan"), "in [0, 1], got nan"),
    ("gamma", float("nan"), "need 0 < tau <= 1 and 0 <= gamma < 1"),
    ("tau", float("inf"), "need 0 < tau <= 1 and 0 <= gamma < 1"),
    ("q_filter", "yes", "q_filter must be true or false"),
    ("her_strategy", 3, "unknown HER strategy"),
]
"""(field, value, what the refusal says): every bound ``TrainConfig.validate`` holds (each part's,
the algorithm's and the loop's)."""


@pytest.mark.parametrize("field, value, message", BOUNDS, ids=[f"{f}={v!r}" for f, v, _ in BOUNDS])
def test_each_setting_is_bounded_and_named_with_its_value(field, value, message):
    from dh2_lite.errors import UserError
    from dh2_lite.run.settings import preset

    with pytest.raises(UserError) as error:
        preset("fast").replace(**{field: value}).validate()
    text = str(error.value)
    assert message in text and len(text.splitlines()) == 1, text
    assert field in text or field == "her_strategy", text


def test_the_presets_and_the_bounds_themselves_are_accepted():
    from dh2_lite.run.settings import PRESETS, preset

    for config in PRESETS.values():
        config.validate()
    preset("fast").replace(
        hidden_sizes=(4096,) * 8,
        buffer_size=10_000_000,
        batch_size=65_536,
        demo_batch_size=65_536,
        episodes_per_cycle=256,
        updates_per_cycle=100_000,
        cycles_per_epoch=100_000,
        eval_episodes=10_000,
        torch_threads=256,
        her_k=64,
        actor_lr=1.0,
        critic_lr=1.0,
    ).validate()


def test_grade_csv_rewrites_its_own_gradebook_and_refuses_any_other_file(tmp_path, capsys, trained_run):
    from dh2_lite.cli.grade_command import check_gradebook_target
    from dh2_lite.course.grading import ExerciseScore, GradeReport, gradebook_csv
    from dh2_lite.errors import UserError

    check_gradebook_target(tmp_path / "new.csv")  # a new file
    gradebook = tmp_path / "grades.csv"
    report = GradeReport("ada", {"ex01": ExerciseScore(3, 4, [("test_x", "off by one")])})
    gradebook.write_bytes(gradebook_csv({"ada": report}).encode())  # as grade --csv writes it
    check_gradebook_target(gradebook)  # one this command wrote: it may rewrite it
    for text in ("", "student,notes\nada,brilliant\n", "\x00\xff binary"):
        other = tmp_path / "other.csv"
        other.write_text(text)
        with pytest.raises(UserError, match="is not a gradebook this command wrote"):
            check_gradebook_target(other)
    before = (trained_run / "metrics.csv").read_bytes()
    code, err = run_cli(
        ["grade", "--class", str(tmp_path), "--csv", str(trained_run / "metrics.csv")], capsys
    )
    assert code == 2 and "nothing was overwritten" in err and len(err.splitlines()) == 1, err
    assert (trained_run / "metrics.csv").read_bytes() == before


LONG = "x" * 300
"""A name longer than any file system takes (255 bytes)."""


@pytest.mark.parametrize(
    "arguments, says",
    [
        (
            [
                "train",
                "--env",
                "FetchReach-v4",
                "--preset",
                "smoke",
                "--steps",
                "100",
                "--out",
                "{tmp}/" + LONG,
            ],
            "is 300 bytes long, more than the 255 a file system takes",
        ),
        (
            [
                "train",
                "--env",
                "FetchReach-v4",
                "--preset",
                "smoke",
                "--steps",
                "100",
                "--out",
                "{tmp}/" + LONG + "/run",
            ],
            "is 300 bytes long, more than the 255",
        ),
        (
            ["demos", "--env", "FetchReach-v4", "--episodes", "1", "--out", "{tmp}/" + LONG + ".npz"],
            "is 304 bytes long, more than the 255",
        ),
        (
            ["render", "--checkpoint", "{tmp}/missing.pt", "--out", "{tmp}/" + "x" * 240 + ".mp4"],
            "is 244 bytes long; at most 233 leave room for the temporary file written first",
        ),
        (
            ["replay-demos", "--file", "{tmp}/missing.npz", "--out", "{tmp}/" + "x" * 250 + ".gif"],
            "is 254 bytes long; at most 233 leave room",
        ),
    ],
    ids=["train out", "train out parent", "demos out", "render out 244", "replay-demos out 254"],
)
def test_a_name_too_long_for_the_file_system_is_refused_before_any_work(tmp_path, capsys, arguments, says):
    """These failed only at the write ("File name too long"), after the rendering or the recording, and
    a name that fits but leaves no room for the atomic writer's temporary name failed there too."""
    code, err = run_cli([argument.format(tmp=tmp_path) for argument in arguments], capsys)
    assert code == 2 and err.startswith("error: --out: the name 'xxxxxxxx") and says in err, err
    assert len(err.splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("link", ["dangling", "loop"])
@pytest.mark.parametrize("under", ["", "/run"])
def test_an_out_folder_through_a_broken_symlink_is_one_line(tmp_path, capsys, link, under):
    """mkdir failed on it with "File exists" or "Too many levels of symbolic links"."""
    path = tmp_path / "out"
    path.symlink_to(tmp_path / ("nowhere" if link == "dangling" else "out"))
    out = f"{path}{under}"
    for arguments in (
        ["train", "--env", "FetchReach-v4", "--preset", "smoke", "--steps", "100", "--out", out],
        ["demos", "--env", "FetchReach-v4", "--episodes", "1", "--out", f"{out}/d.npz"],
        ["reproduce", "--runs", out, "--results", str(tmp_path / "results")],
    ):
        code, err = run_cli(arguments, capsys)
        assert code == 2 and len(err.splitlines()) == 1, err
        assert f"{path} is a symlink that leads nowhere" in err and "or round in a loop" in err, err
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


TYPED = [
    ("steps", True, r"steps must be a whole number, got True \(bool\)"),
    ("steps", 2000.0, r"steps must be a whole number, got 2000.0 \(float\)"),
    ("seed", "3", r"seed must be a whole number, got '3' \(str\)"),
    ("seed", False, r"seed must be a whole number, got False \(bool\)"),
    ("confirm_episodes", 1.5, r"confirm_episodes must be a whole number"),
    ("seconds", "10", r"seconds must be a number, got '10' \(str\)"),
    ("target_success", True, r"target_success must be a number, got True \(bool\)"),
]


@pytest.mark.parametrize("field, value, message", TYPED, ids=[f"{f}={v!r}" for f, v, _ in TYPED])
def test_a_request_checks_the_types_of_its_counts_and_budgets(field, value, message):
    """Python counts ``True`` as 1 and compares ``2.0`` with ints: a request written in a notebook
    must still say, in one line, that a count is whole and a budget a number (issue 38)."""
    from dh2_lite.errors import UserError
    from dh2_lite.run.request import TrainRequest

    budget = {"steps": 100, "target_success": 0.5} if field == "confirm_episodes" else {"steps": 100}
    budget[field] = value
    overrides = {"pipelined": False}
    with pytest.raises(UserError, match=message) as refused:
        TrainRequest("FetchReach-v4", "ddpg_her", "smoke", overrides, **budget).check()
    assert "\n" not in str(refused.value)
