"""Real training runs, kept short: HER beats plain replay, FetchReach is learnt, runs resume."""

import json

import numpy as np
import pytest

from dh2_lite.cli.main import main as cli_main
from dh2_lite.lessons.dqn import train_bit_flipping
from dh2_lite.run.request import TrainRequest
from dh2_lite.run.settings import preset
from dh2_lite.run.trained_policy import load_agent
from dh2_lite.run.training import train

pytestmark = pytest.mark.slow  # real training runs, each seconds to a minute


def test_her_learns_15_bit_flipping_and_plain_dqn_does_not():
    # Budgets in episodes: HER reached 0.5 after 1,168 / 880 / 816 episodes at seeds 0 / 1 / 2.
    with_her = train_bit_flipping(15, use_her=True, seconds=600, episodes=3000, target_success=0.5, seed=0)
    without = train_bit_flipping(15, use_her=False, seconds=600, episodes=1000, seed=0)
    assert max(row["success_rate"] for row in with_her) >= 0.5, with_her[-5:]
    # Chance alone solves a test episode now and then (a goal a flip or two from the start):
    # measured 1 of 5,160 test episodes at seed 0, none at seeds 1 and 2. Learning would be far more.
    assert np.mean([row["success_rate"] for row in without]) < 0.01, [row["success_rate"] for row in without]
    assert without[-1]["episodes"] >= 1000, "the plain run had its whole budget of tries"


def test_ddpg_her_learns_fetch_reach():
    from dh2_lite.rl.agent import DDPGAgent
    from dh2_lite.tasks.envs import env_dimensions, make_env
    from dh2_lite.tasks.evaluation import evaluate

    result = train(
        # Budgeted in steps: it reached 0.9 after 6,000 steps at seed 0 (on 10 test episodes).
        TrainRequest("FetchReach-v4", "ddpg_her", steps=30_000, target_success=0.9, seed=0, preset="fast"),
        progress=False,
    )
    assert result.stopped_because == "target success", [row["success_rate"] for row in result.history]
    env = make_env("FetchReach-v4")
    untrained = DDPGAgent(env_dimensions(env), preset("fast").algorithm)
    trained_success = evaluate(result.agent.act, env, 20, seed=5)["success_rate"]
    assert trained_success >= 0.8 > evaluate(untrained.act, env, 20, seed=5)["success_rate"] + 0.3


def smoke_history(history):
    return [{k: v for k, v in row.items() if k != "wall_seconds"} for row in history]


def test_same_seed_gives_the_same_curve():
    runs = [
        train(TrainRequest("FetchReach-v4", "ddpg_her", steps=400, seed=3, preset="smoke"), progress=False)
        for _ in range(2)
    ]
    assert smoke_history(runs[0].history) == smoke_history(runs[1].history)
    other = train(
        TrainRequest("FetchReach-v4", "ddpg_her", steps=400, seed=4, preset="smoke"), progress=False
    )
    assert smoke_history(other.history) != smoke_history(runs[0].history)


def test_checkpoint_round_trip_and_resume(tmp_path):
    out = tmp_path / "run"
    first = train(
        TrainRequest("FetchReach-v4", "ddpg_her", out_dir=out, steps=400, seed=0, preset="smoke"),
        progress=False,
    )
    agent, metadata = load_agent(out / "checkpoint.pt")
    observation = {"observation": np.linspace(-1, 1, 10), "desired_goal": np.array([1.3, 0.7, 0.5])}
    assert np.allclose(agent.act(observation), first.agent.act(observation))
    assert metadata["env_steps"] == 400 and len(metadata["history"]) == len(first.history)

    resumed = train(
        TrainRequest(
            "FetchReach-v4", "ddpg_her", out_dir=out, steps=800, seed=0, resume=True, preset="smoke"
        ),
        progress=False,
    )
    assert resumed.history[: len(first.history)] == first.history, "the resumed curve continues the saved one"
    assert resumed.history[-1]["env_steps"] == 800
    assert resumed.agent.updates == 2 * first.agent.updates
    rows = [json.loads(line) for line in (out / "metrics.jsonl").read_text().splitlines()]
    assert rows == resumed.history


def test_dh2_trains_from_a_demonstration_file(tmp_path):
    from dh2_lite.demos.demo_file import save_demonstrations
    from dh2_lite.demos.recording import record_episodes

    path = save_demonstrations(
        record_episodes("FetchReach-v4", 3, seed=0, progress=False), tmp_path / "reach.npz"
    )
    request = TrainRequest("FetchReach-v4", "dh2", "smoke", {"q_filter": False}, steps=200, demos=path)
    result = train(request, progress=False)
    assert result.history[-1]["bc_loss"] > 0.0
    assert 0.0 <= result.history[-1]["q_filter_share"] <= 1.0, "the Q-filter's share is logged per epoch"


def test_metrics_csv_has_every_rows_columns_when_a_newer_version_logs_one_more(tmp_path):
    """A run resumed by a version that logs a new column still writes its CSV (the older rows
    leave that column empty), instead of failing at its first save."""
    import csv

    from dh2_lite.run.run_folder import RunFolder

    RunFolder(tmp_path).write_metrics(
        [{"env_steps": 1, "success_rate": 0.5}, {"env_steps": 2, "success_rate": 0.7, "q_filter_share": 0.25}]
    )
    rows = list(csv.DictReader((tmp_path / "metrics.csv").read_text().splitlines()))
    assert rows == [
        {"env_steps": "1", "success_rate": "0.5", "q_filter_share": ""},
        {"env_steps": "2", "success_rate": "0.7", "q_filter_share": "0.25"},
    ]


def test_cli_train_eval_render(tmp_path, capsys):
    out = tmp_path / "reach"
    assert (
        cli_main(
            [
                "train",
                "--env",
                "FetchReach-v4",
                "--algo",
                "ddpg_her",
                "--preset",
                "smoke",
                "--steps",
                "200",
                "--seed",
                "1",
                "--out",
                str(out),
                "--no-progress",
                "--snapshot-every",
                "200",
            ]
        )
        == 0
    )
    assert [path.name for path in (out / "snapshots").iterdir()] == ["checkpoint-200.pt"]
    assert (
        (out / "checkpoint.pt").is_file()
        and (out / "metrics.csv").is_file()
        and (out / "curve.png").is_file()
    )
    capsys.readouterr()
    assert cli_main(["eval", "--checkpoint", str(out / "checkpoint.pt"), "--episodes", "3"]) == 0
    line = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    from dh2_lite.tasks.envs import make_task_env
    from dh2_lite.tasks.evaluation import evaluate

    agent, _ = load_agent(out / "checkpoint.pt")
    expected = evaluate(agent.act, make_task_env("FetchReach-v4"), 3, seed=0)
    assert {key: line[key] for key in expected} == expected, "eval tests the saved policy on seeds 0, 1, 2"
    assert line["env_id"] == "FetchReach-v4" and line["algo"] == "ddpg_her"
    video = tmp_path / "reach.mp4"
    assert (
        cli_main(
            [
                "render",
                "--checkpoint",
                str(out / "checkpoint.pt"),
                "--out",
                str(video),
                "--episodes",
                "1",
                "--size",
                "64",
            ]
        )
        == 0
    )
    from dh2_lite.tasks.rendering import read_video

    assert len(read_video(video)) >= 50


def test_batch_norm_networks_train_and_act():
    """The paper's networks use batch norm: updates run in train mode, acting (one sample) in eval mode."""
    overrides = {"batch_norm": True, "hidden_sizes": (16, 16, 16, 16)}
    result = train(TrainRequest("FetchReach-v4", "ddpg_her", "smoke", overrides, steps=200), progress=False)
    assert np.isfinite(result.history[-1]["critic_loss"])
    assert result.agent.actor_target.body[1].running_mean.abs().sum() > 0, (
        "target batch-norm statistics follow the online network"
    )


def test_set_overrides_a_field_and_the_checkpoint_records_it(tmp_path, capsys):
    from dh2_lite.run.checkpoint import load_checkpoint

    out = tmp_path / "run"
    args = ["train", "--env", "FetchReach-v4", "--preset", "smoke", "--steps", "200", "--no-progress"]
    code = cli_main([*args, "--out", str(out), "--set", "her_k=8", "--set", "hidden_sizes=16,16"])
    assert code == 0, capsys.readouterr().err
    _, metadata = load_checkpoint(out / "checkpoint.pt")
    assert metadata["overrides"] == {"her_k": 8.0, "hidden_sizes": [16, 16]}
    algorithm = metadata["config"]["algorithm"]
    assert algorithm["her_k"] == 8.0 and algorithm["hidden_sizes"] == [16, 16]
    assert algorithm["batch_size"] == preset("smoke").algorithm.batch_size  # the rest is the preset's


def test_resume_takes_the_newest_consistent_pair_when_the_checkpoint_is_newer(tmp_path, capfd):
    """Killed after a checkpoint.pt newer than replay_buffer.pt: the run resumes from the buffer."""
    out = tmp_path / "run"
    train(TrainRequest("FetchReach-v4", "ddpg_her", out_dir=out, steps=400, preset="smoke"), progress=False)
    older_pair = (out / "replay_buffer.pt").read_bytes()
    saved = [json.loads(line) for line in (out / "metrics.jsonl").read_text().splitlines()]
    train(
        TrainRequest("FetchReach-v4", "ddpg_her", out_dir=out, steps=800, resume=True, preset="smoke"),
        progress=False,
    )
    (out / "replay_buffer.pt").write_bytes(older_pair)  # as if killed before the buffer's next write
    capfd.readouterr()
    resumed = train(
        TrainRequest("FetchReach-v4", "ddpg_her", out_dir=out, steps=1000, resume=True, preset="smoke"),
        progress=False,
    )
    note = capfd.readouterr().err
    assert "resuming from 400 steps, the newest consistent pair" in note and "800 steps" in note, note
    assert resumed.history[: len(saved)] == saved and resumed.history[len(saved)]["env_steps"] == 600
    assert resumed.history[-1]["env_steps"] == 1000


def test_resume_without_a_replay_buffer_refills_it(tmp_path, capfd):
    out = tmp_path / "run"
    train(TrainRequest("FetchReach-v4", "ddpg_her", out_dir=out, steps=400, preset="smoke"), progress=False)
    (out / "replay_buffer.pt").unlink()
    capfd.readouterr()
    resumed = train(
        TrainRequest("FetchReach-v4", "ddpg_her", out_dir=out, steps=600, resume=True, preset="smoke"),
        progress=False,
    )
    assert "empty replay buffer, which refills" in capfd.readouterr().err
    assert [row["env_steps"] for row in resumed.history][-2:] == [400, 600]


def test_eval_prints_strict_json(tmp_path, capsys):
    out = tmp_path / "run"
    train(TrainRequest("FetchReach-v4", "ddpg_her", out_dir=out, steps=200, preset="smoke"), progress=False)
    capsys.readouterr()
    assert cli_main(["eval", "--checkpoint", str(out / "checkpoint.pt"), "--episodes", "1"]) == 0

    def refuse(constant):
        raise ValueError(f"not JSON: {constant}")

    line = json.loads(capsys.readouterr().out.strip().splitlines()[-1], parse_constant=refuse)
    assert line["episodes"] == 1 and line["env_id"] == "FetchReach-v4"
    for row in (out / "metrics.jsonl").read_text().splitlines():
        json.loads(row, parse_constant=refuse)


def test_resuming_a_folder_of_another_run_is_refused_even_without_its_checkpoint(tmp_path):
    from dh2_lite.errors import UserError

    out = tmp_path / "run"
    train(TrainRequest("FetchReach-v4", "ddpg_her", "smoke", steps=100, out_dir=out), progress=False)
    (out / "checkpoint.pt").unlink()  # only replay_buffer.pt says what the run was
    with pytest.raises(UserError, match="is a ddpg_her run on FetchReach-v4, not ddpg on FetchReach-v4"):
        train(
            TrainRequest("FetchReach-v4", "ddpg", "smoke", steps=200, out_dir=out, resume=True),
            progress=False,
        )
    with pytest.raises(UserError, match="was trained with seed=0"):
        train(
            TrainRequest("FetchReach-v4", "ddpg_her", "smoke", steps=200, seed=3, out_dir=out, resume=True),
            progress=False,
        )


def test_a_run_whose_weights_turn_nan_stops_in_one_line_and_keeps_its_last_finite_save(tmp_path, monkeypatch):
    import torch

    monkeypatch.chdir(tmp_path)  # MuJoCo writes MUJOCO_LOG.TXT where it runs when NaN actions reach it

    from dh2_lite.errors import UserError
    from dh2_lite.rl import losses
    from dh2_lite.rl.agent import AgentFunctions
    from dh2_lite.run.checkpoint import load_checkpoint
    from dh2_lite.run.training_run import TrainingFunctions

    def nan_critic_loss(*args, **kwargs):  # a student's loss that returns NaN
        return losses.critic_loss(*args, **kwargs) * float("nan")

    out = tmp_path / "run"
    request = TrainRequest("FetchReach-v4", "ddpg_her", out_dir=out, steps=200, seed=0, preset="smoke")
    train(request, progress=False)
    broken = TrainingFunctions(agent=AgentFunctions(critic_loss=nan_critic_loss))
    resumed = TrainRequest(
        "FetchReach-v4", "ddpg_her", out_dir=out, steps=800, seed=0, resume=True, preset="smoke"
    )
    with pytest.raises(UserError, match="training diverged: the (actor|critic) holds NaN") as raised:
        train(resumed, progress=False, functions=broken)
    assert "keeps the last finite state" in str(raised.value) and "\n" not in str(raised.value)
    state, metadata = load_checkpoint(out / "checkpoint.pt")  # refuses non-finite tensors
    assert metadata["env_steps"] == 200
    assert all(torch.isfinite(value).all() for value in state["critic"].values())


def test_snapshot_every_keeps_each_moment_as_it_was_and_a_resume_goes_on_numbering(tmp_path):
    import torch

    out = tmp_path / "run"

    def request(steps, **fields):
        return TrainRequest("FetchReach-v4", "ddpg_her", "smoke", steps=steps, seed=2, **fields)

    # Smoke epochs end every 200 steps: at 200, 400, 600; multiples of 300 are passed at 400 and 600.
    train(request(600, out_dir=out, snapshot_every=300), progress=False)
    train(request(1000, out_dir=out, snapshot_every=300, resume=True), progress=False)  # 900 passed at 1000
    kept = sorted((out / "snapshots").iterdir())
    assert [path.name for path in kept] == ["checkpoint-1000.pt", "checkpoint-400.pt", "checkpoint-600.pt"]

    alone = tmp_path / "alone"
    train(request(400, out_dir=alone), progress=False)  # the same seed, stopped at 400
    kept_400, metadata = load_agent(out / "snapshots" / "checkpoint-400.pt")
    stopped_400, _ = load_agent(alone / "checkpoint.pt")
    assert metadata["env_steps"] == 400
    for kept_tensor, stopped_tensor in zip(
        kept_400.actor.state_dict().values(), stopped_400.actor.state_dict().values(), strict=True
    ):
        assert torch.equal(kept_tensor, stopped_tensor), "the snapshot is not the checkpoint of its moment"
    final, _ = load_agent(out / "checkpoint.pt")
    assert not torch.equal(
        next(iter(final.actor.state_dict().values())), next(iter(kept_400.actor.state_dict().values()))
    ), "later saves of checkpoint.pt changed the snapshot kept at 400"


@pytest.mark.parametrize(
    ("fields", "says"),
    [
        ({"snapshot_every": 0}, "snapshot_every must be at least 1"),
        ({"snapshot_every": 100, "out_dir": None}, "give out_dir too"),
    ],
)
def test_a_snapshot_request_that_cannot_work_is_refused_in_one_line(fields, says):
    from dh2_lite.errors import UserError

    fields = {"out_dir": "unused", **fields}
    with pytest.raises(UserError, match=says):
        TrainRequest("FetchReach-v4", "ddpg_her", "smoke", steps=200, **fields).check()


def test_a_file_where_the_snapshots_go_is_refused_before_training(tmp_path):
    from dh2_lite.errors import UserError

    (tmp_path / "snapshots").write_text("not a folder")
    with pytest.raises(UserError, match="is not a folder"):
        train(
            TrainRequest(
                "FetchReach-v4", "ddpg_her", "smoke", steps=200, out_dir=tmp_path, snapshot_every=100
            ),
            progress=False,
        )
    assert not (tmp_path / "checkpoint.pt").exists()


def test_a_file_system_without_hard_links_gets_a_copy_of_each_snapshot(tmp_path, monkeypatch):
    import os

    from dh2_lite.run.run_folder import RunFolder

    folder = RunFolder(tmp_path)
    folder.checkpoint_path.write_bytes(b"the checkpoint at 400")

    def no_links(source, target):
        raise OSError(1, "Operation not permitted")  # as on a FAT or some network file systems

    monkeypatch.setattr(os, "link", no_links)
    assert folder.keep_snapshot(400, every=300) == tmp_path / "snapshots" / "checkpoint-400.pt"
    assert folder.keep_snapshot(500, every=300) is None, "no multiple of 300 passed since 400"
    folder.checkpoint_path.write_bytes(b"the checkpoint at 600")
    folder.keep_snapshot(600, every=300)
    assert [(steps, path.read_bytes()) for steps, path in folder.snapshots()] == [
        (400, b"the checkpoint at 400"),
        (600, b"the checkpoint at 600"),
    ]
    assert not list((tmp_path / "snapshots").glob(".*partial*")), "the copy's temporary file is gone"


@pytest.mark.slow
def test_a_dh2_checkpoint_names_its_demonstrations_and_refuses_others_on_resume(tmp_path, reach_demo_file):
    """The checkpoint keeps the demonstration file and its content's hash; resuming with other
    episodes is refused in one line before anything is written, the same episodes under another
    name are accepted."""
    import shutil

    from dh2_lite.demos.demo_file import load_demonstrations, save_demonstrations
    from dh2_lite.demos.provenance import content_sha256
    from dh2_lite.demos.recording import record_episodes
    from dh2_lite.errors import UserError
    from dh2_lite.run.checkpoint import load_checkpoint

    out = tmp_path / "run"
    first = TrainRequest("FetchReach-v4", "dh2", "smoke", steps=200, demos=reach_demo_file, out_dir=out)
    train(first, progress=False)
    saved = load_checkpoint(out / "checkpoint.pt")[1]["request"]
    assert saved["demos"] == str(reach_demo_file), "the file it trained on, not 'N episodes in memory'"
    assert saved["demos_sha256"] == content_sha256(load_demonstrations(reach_demo_file))

    other = save_demonstrations(
        record_episodes("FetchReach-v4", 3, seed=7, progress=False), tmp_path / "other.npz"
    )
    before = (out / "checkpoint.pt").read_bytes()
    resumed = dict(steps=400, resume=True, out_dir=out)
    with pytest.raises(UserError, match=r"holds other episodes \(sha256 [0-9a-f]{12}\)") as refused:
        train(TrainRequest("FetchReach-v4", "dh2", "smoke", demos=other, **resumed), progress=False)
    assert "\n" not in str(refused.value) and str(reach_demo_file) in str(refused.value)
    assert (out / "checkpoint.pt").read_bytes() == before, "the refusal wrote nothing"

    renamed = shutil.copy(reach_demo_file, tmp_path / "renamed.npz")
    result = train(TrainRequest("FetchReach-v4", "dh2", "smoke", demos=renamed, **resumed), progress=False)
    assert result.history[-1]["env_steps"] == 400, "the same episodes under another name resume"


@pytest.mark.slow
def test_a_resumed_run_trains_on_the_thread_count_it_was_started_with(tmp_path):
    """``torch_threads`` set at the start (``--set torch_threads=2``) holds on resume, where the
    request names no overrides: the saved settings win, not the preset's 1."""
    import dataclasses

    import torch

    from dh2_lite.rl import losses
    from dh2_lite.rl.agent import AgentFunctions
    from dh2_lite.run.training_run import TrainingFunctions

    seen: list[int] = []

    def critic_loss(*args, **kwargs):
        seen.append(torch.get_num_threads())
        return losses.critic_loss(*args, **kwargs)

    functions = TrainingFunctions(agent=dataclasses.replace(AgentFunctions(), critic_loss=critic_loss))
    out, before = tmp_path / "run", torch.get_num_threads()
    request = TrainRequest("FetchReach-v4", "ddpg_her", "smoke", {"torch_threads": 2}, steps=200, out_dir=out)
    train(request, progress=False, functions=functions)
    assert set(seen) == {2}
    seen.clear()
    resumed = TrainRequest("FetchReach-v4", "ddpg_her", "smoke", steps=400, out_dir=out, resume=True)
    train(resumed, progress=False, functions=functions)
    assert seen and set(seen) == {2}, f"the resumed run's updates ran on {sorted(set(seen))} threads"
    assert torch.get_num_threads() == before, "the thread count is given back"


@pytest.mark.slow
def test_a_request_is_checked_and_its_settings_built_once_on_the_way_to_training(tmp_path, monkeypatch):
    """``check`` returns a ``CheckedRequest`` carrying its settings; ``train`` takes it as it is, so
    from the command line's check to the first update nothing is checked or built twice."""
    import dh2_lite.checks
    import dh2_lite.run.request as request_module
    import dh2_lite.run.training as training_module

    counts = {"settings": 0, "env id": 0, "writable folder": 0}

    def counted(name, function):
        def wrapper(*args, **kwargs):
            counts[name] += 1
            return function(*args, **kwargs)

        return wrapper

    monkeypatch.setattr(request_module, "settings_for", counted("settings", request_module.settings_for))
    monkeypatch.setattr(request_module, "check_env_id", counted("env id", request_module.check_env_id))
    writable = counted("writable folder", dh2_lite.checks.check_writable_folder)
    import dh2_lite.run.run_folder as run_folder_module

    monkeypatch.setattr(training_module, "check_writable_folder", writable)
    monkeypatch.setattr(run_folder_module, "check_writable_folder", writable, raising=False)
    checked = TrainRequest("FetchReach-v4", "ddpg_her", "smoke", steps=100, out_dir=tmp_path / "run").check()
    assert checked.check() is checked and checked.config() is checked.config()
    train(checked, progress=False)
    assert counts == {"settings": 1, "env id": 1, "writable folder": 1}, counts


def test_a_crossing_stops_the_run_only_once_a_confirmation_test_agrees(monkeypatch):
    """``confirm_episodes``: a test at the target is tested again on further episodes, and only a
    confirmed crossing stops the run; the confirmation's success is kept in the row."""
    from dh2_lite.errors import UserError
    from dh2_lite.run.collection import CONFIRM_SEED, EVAL_SEED
    from dh2_lite.run.training_run import TrainingRun

    serial = {"pipelined": False}
    request = TrainRequest(
        "FetchReach-v4", "ddpg_her", "smoke", serial, steps=10_000, target_success=0.9, confirm_episodes=5
    )
    with TrainingRun(request.check()) as run:
        run.history = [{"env_steps": 0, "success_rate": 1.0}]  # a lucky test of an untrained agent
        assert run.stop_reason() is None, "an untrained FetchReach agent cannot confirm 0.9 on 5 episodes"
        assert run.history[-1]["confirm_success"] < 0.9
        confirmed: list[int] = []
        monkeypatch.setattr(
            run.collection, "confirm", lambda agent, episodes: confirmed.append(episodes) or 1.0
        )
        run.history.append({"env_steps": 100, "success_rate": 0.95})
        assert run.stop_reason() == "target success" and confirmed == [5]
        run.history.append({"env_steps": 200, "success_rate": 0.5})
        assert run.stop_reason() is None and confirmed == [5], "no confirmation below the target"
    assert CONFIRM_SEED - EVAL_SEED >= 10_000, "apart from every epoch's tests"
    with pytest.raises(UserError, match="pipelined=false"):
        TrainRequest(
            "FetchReach-v4", "ddpg_her", "smoke", steps=100, target_success=0.5, confirm_episodes=5
        ).check()
    with pytest.raises(UserError, match="confirms a"):
        TrainRequest("FetchReach-v4", "ddpg_her", "smoke", serial, steps=100, confirm_episodes=5).check()


def test_a_confirmed_resume_is_checked_against_the_settings_the_run_was_saved_with(tmp_path):
    """A resumed run keeps its own settings, so the pipelined refusal of ``confirm_episodes`` must
    read those, not the preset's: the Table 1 driver resumes a serial run with no overrides."""
    from dh2_lite.errors import UserError

    serial_run, pipelined_run = tmp_path / "serial", tmp_path / "pipelined"
    budget = {"steps": 100, "target_success": 1.0}
    train(
        TrainRequest(
            "FetchReach-v4", "ddpg_her", "smoke", {"pipelined": False}, out_dir=serial_run, **budget
        ),
        progress=False,
    )
    train(
        TrainRequest(
            "FetchReach-v4", "ddpg_her", "smoke", {"pipelined": True}, out_dir=pipelined_run, **budget
        ),
        progress=False,
    )
    more = {"steps": 200, "target_success": 1.0, "confirm_episodes": 2, "resume": True}
    result = train(
        TrainRequest("FetchReach-v4", "ddpg_her", "smoke", out_dir=serial_run, **more), progress=False
    )
    assert result.history[-1]["env_steps"] >= 200, "the serial run resumed and went on"
    with pytest.raises(UserError, match="pipelined=false"):
        train(
            TrainRequest("FetchReach-v4", "ddpg_her", "smoke", out_dir=pipelined_run, **more), progress=False
        )
