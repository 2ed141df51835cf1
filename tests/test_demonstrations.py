"""Demonstrations: the scripted experts, the .npz file format, teleoperation, the commands.

The expert tests run real Fetch episodes (about 1 ms a step); everything
else uses small synthetic files.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from dh2_lite.demos.demo_file import (
    DemoFileError,
    Demonstrations,
    append_demonstrations,
    load_demonstrations,
    save_demonstrations,
)
from dh2_lite.demos.recording import record_episodes, success_rate
from dh2_lite.demos.scripted_experts import glide_displacement, launch_velocity, make_expert
from dh2_lite.rl.dimensions import EnvDimensions

PUSH_DIMENSIONS = EnvDimensions(observation_dim=25, goal_dim=3, action_dim=4, horizon=50)

# Bars on 10 seeded episodes; the 100-episode figures are in bench/bench_scripted_experts.py.
EXPERT_BARS = {
    "FetchReach-v4": 0.9,
    "FetchPush-v4": 0.9,
    "FetchPickAndPlace-v4": 0.9,
    "FetchSlide-v4": 0.5,
}


def fake_demos(n: int = 3, horizon: int = 5, env_id: str = "FetchPush-v4", seed0: int = 0) -> Demonstrations:
    """Random arrays with the right layout (not a real episode)."""
    rng = np.random.default_rng(seed0)
    return Demonstrations(
        env_id=env_id,
        observation=rng.normal(size=(n, horizon + 1, 25)),
        achieved_goal=rng.normal(size=(n, horizon + 1, 3)),
        desired_goal=rng.normal(size=(n, horizon + 1, 3)),
        action=rng.uniform(-1, 1, size=(n, horizon, 4)),
        success=rng.random(n) < 0.5,
        source=np.array(["scripted"] * n),
        seed=np.arange(seed0, seed0 + n, dtype=np.int64),
    )


def write_npz(path: Path, demos: Demonstrations, **overrides) -> Path:
    """Write a file as save_demonstrations would, with some arrays replaced (or None = left out)."""
    arrays = {
        "schema_version": np.int64(1),
        "env_id": np.str_(demos.env_id),
        **{k: getattr(demos, k) for k in ("observation", "achieved_goal", "desired_goal", "action")},
        **{k: getattr(demos, k) for k in ("success", "source", "seed")},
    }
    arrays.update(overrides)
    np.savez(path, **{k: v for k, v in arrays.items() if v is not None})
    return path


# --- scripted experts ----------------------------------------------------------------------
@pytest.mark.parametrize("env_id", sorted(EXPERT_BARS))
def test_scripted_expert_succeeds(env_id: str) -> None:
    rate = success_rate(env_id, episodes=10, seed=1000)
    assert rate >= EXPERT_BARS[env_id], f"{env_id} expert solved only {rate:.0%} of 10 episodes"


def test_noisy_expert_actions_stay_in_range() -> None:
    expert = make_expert("FetchReach-v4", noise=5.0, rng=np.random.default_rng(0))
    observation = {"observation": np.zeros(10), "achieved_goal": np.zeros(3), "desired_goal": np.ones(3)}
    actions = np.array([expert(observation) for _ in range(100)])
    assert actions.shape == (100, 4) and np.all(np.abs(actions) <= 1.0)
    assert np.std(actions[:, 3]) > 0.3  # the noise is really there


def test_launch_velocity_inverts_glide() -> None:
    for displacement in ([0.4, 0.1], [-0.2, 0.3], [0.05, -0.05], [0.0, -0.3]):
        velocity = launch_velocity(np.array(displacement), 0.0016)
        assert np.allclose(glide_displacement(velocity, 0.0016), displacement)


def test_record_episodes_layout_and_seeds() -> None:
    demos = record_episodes("FetchReach-v4", 3, seed=7, progress=False)
    assert demos.observation.shape == (3, 51, 10) and demos.action.shape == (3, 50, 4)
    assert demos.seed.tolist() == [7, 8, 9] and set(demos.source) == {"scripted"}
    assert demos.episodes()["desired_goal"].shape == (3, 51, 3)


# --- the file format ----------------------------------------------------------------------
def test_round_trip_is_exact(tmp_path: Path) -> None:
    demos = fake_demos()
    path = save_demonstrations(demos, tmp_path / "d.npz")
    loaded = load_demonstrations(path, env_id="FetchPush-v4")
    for key in ("observation", "achieved_goal", "desired_goal", "action", "success", "source", "seed"):
        assert np.array_equal(getattr(loaded, key), getattr(demos, key)), key
        assert getattr(loaded, key).dtype == getattr(demos, key).dtype, key
    assert loaded.env_id == "FetchPush-v4" and loaded.num_episodes == 3 and loaded.horizon == 5
    assert not list(tmp_path.glob("*.tmp")), "the temporary file was left behind"


def test_append_keeps_earlier_episodes(tmp_path: Path) -> None:
    path = tmp_path / "d.npz"
    first, second = fake_demos(2, seed0=0), fake_demos(3, seed0=10)
    append_demonstrations(path, first)  # creates the file
    combined = append_demonstrations(path, second)
    loaded = load_demonstrations(path)
    assert loaded.num_episodes == 5 == combined.num_episodes
    assert np.array_equal(loaded.observation[:2], first.observation)
    assert loaded.seed.tolist() == [0, 1, 10, 11, 12]
    with pytest.raises(DemoFileError, match="cannot combine demonstrations of FetchPush-v4"):
        append_demonstrations(path, fake_demos(1, env_id="FetchSlide-v4"))
    assert load_demonstrations(path).num_episodes == 5


def test_subset_and_concatenate() -> None:
    demos = fake_demos(4)
    assert demos.subset([0, 2]).seed.tolist() == [0, 2]
    assert demos.subset(demos.success).num_episodes == int(demos.success.sum())
    assert demos.concatenate(demos).num_episodes == 8


def test_other_env_is_refused(tmp_path: Path) -> None:
    path = save_demonstrations(fake_demos(), tmp_path / "d.npz")
    with pytest.raises(DemoFileError) as error:
        load_demonstrations(path, env_id="FetchPickAndPlace-v4")
    assert "demonstrations were recorded on FetchPush-v4 but you are training FetchPickAndPlace-v4" in str(
        error.value
    )


def test_wrong_shape_for_the_env_is_refused(tmp_path: Path) -> None:
    path = save_demonstrations(fake_demos(horizon=50), tmp_path / "d.npz")
    load_demonstrations(path, dimensions=PUSH_DIMENSIONS)  # fits
    reach = EnvDimensions(observation_dim=10, goal_dim=3, action_dim=4, horizon=50)
    with pytest.raises(
        DemoFileError, match="'observation' in .* has 25 values per step, but FetchPush-v4 has 10"
    ):
        load_demonstrations(path, dimensions=reach)
    short = save_demonstrations(fake_demos(horizon=5), tmp_path / "short.npz")
    with pytest.raises(DemoFileError, match="are 5 steps long, but FetchPush-v4 episodes are 50"):
        load_demonstrations(short, dimensions=PUSH_DIMENSIONS)


def test_inconsistent_arrays_are_refused(tmp_path: Path) -> None:
    demos = fake_demos()
    path = write_npz(tmp_path / "n.npz", demos, seed=np.arange(2, dtype=np.int64))
    with pytest.raises(
        DemoFileError, match="disagree on the number of episodes: 'action' has 3 but 'seed' has 2"
    ):
        load_demonstrations(path)
    path = write_npz(tmp_path / "t.npz", demos, observation=demos.observation[:, :-1])
    with pytest.raises(DemoFileError, match="has 5 steps per episode, but with 5 actions it should have 6"):
        load_demonstrations(path)
    path = write_npz(tmp_path / "dt.npz", demos, observation=demos.observation.astype(np.float32))
    with pytest.raises(
        DemoFileError, match="'observation' of .* has dtype float32, but it should be float64"
    ):
        load_demonstrations(path)


def test_nan_and_out_of_range_actions_are_refused(tmp_path: Path) -> None:
    demos = fake_demos()
    observation = demos.observation.copy()
    observation[1, 2, 0] = np.nan
    path = write_npz(tmp_path / "nan.npz", demos, observation=observation)
    with pytest.raises(DemoFileError, match="holds NaN or infinite values \\(first at episode 1, step 2\\)"):
        load_demonstrations(path)
    action = demos.action.copy()
    action[0, 3, 1] = 1.5
    path = write_npz(tmp_path / "big.npz", demos, action=action)
    with pytest.raises(DemoFileError, match="values outside \\[-1, 1\\]"):
        load_demonstrations(path)
    with pytest.raises(DemoFileError, match="NaN or infinite"):
        Demonstrations(**{**fake_demos().__dict__, "observation": observation})


def test_pickled_objects_are_refused(tmp_path: Path) -> None:
    demos = fake_demos()
    path = write_npz(
        tmp_path / "p.npz", demos, source=np.array(["scripted", {"evil": 1}, None], dtype=object)
    )
    with pytest.raises(DemoFileError) as error:
        load_demonstrations(path)
    assert (
        "holds pickled Python objects, which dh2_lite never loads because unpickling runs arbitrary code"
        in str(error.value)
    )
    assert "python -m dh2_lite demos" in str(error.value)


def test_missing_corrupt_and_foreign_files_are_refused(tmp_path: Path) -> None:
    with pytest.raises(DemoFileError, match="does not exist; record one with python -m dh2_lite demos"):
        load_demonstrations(tmp_path / "nothing.npz")
    (tmp_path / "junk.npz").write_bytes(b"this is not a zip file")
    with pytest.raises(DemoFileError, match="is not a demonstration file \\(.npz\\) or it is corrupted"):
        load_demonstrations(tmp_path / "junk.npz")
    demos = fake_demos()
    with pytest.raises(DemoFileError, match="has no schema_version"):
        load_demonstrations(write_npz(tmp_path / "nv.npz", demos, schema_version=None))
    with pytest.raises(DemoFileError, match="has schema_version 99, but this dh2_lite reads version 1"):
        load_demonstrations(write_npz(tmp_path / "v99.npz", demos, schema_version=np.int64(99)))
    with pytest.raises(DemoFileError, match="is missing the array\\(s\\) action"):
        load_demonstrations(write_npz(tmp_path / "na.npz", demos, action=None))


# --- teleoperation ------------------------------------------------------------------------
def test_teleop_recorder_makes_a_valid_file(tmp_path: Path) -> None:
    from dh2_lite.demos.teleop import TeleopRecorder

    recorder = TeleopRecorder("FetchReach-v4", seed=3, image_size=(64, 64))
    try:
        assert recorder.frame().shape == (64, 64, 3)
        # Drive the gripper to the goal by hand, with the expert's arithmetic.
        for _ in range(20):
            states = recorder._states
            delta = np.clip(10 * (states["desired_goal"][-1] - states["achieved_goal"][-1]), -1, 1)
            info = recorder.step(*delta, 0.0)
        assert info["step"] == 20 and recorder.is_success
        assert recorder.finish_episode() is True  # padded to 50 steps with "hold"
        recorder.step(1, 0, 0, 0)
        recorder.discard()
        recorder.finish_episode()  # an episode of only "hold" steps
        recorder.save(tmp_path / "human.npz")
        recorder.finish_episode()
        everything = recorder.save(tmp_path / "human.npz")
    finally:
        recorder.close()
    loaded = load_demonstrations(tmp_path / "human.npz", env_id="FetchReach-v4")
    assert everything.num_episodes == 3 == loaded.num_episodes
    assert loaded.action.shape == (3, 50, 4) and loaded.source.tolist() == ["human"] * 3
    assert loaded.seed.tolist() == [3, 5, 6] and loaded.success[0]
    assert np.all(loaded.action[0, 20:] == 0.0)

    # The file plugs into the learning engine's demonstration buffer.
    from dh2_lite.rl.demo_buffer import DemoBuffer
    from dh2_lite.rl.her import HerSampler
    from dh2_lite.tasks.envs import make_env

    env = make_env("FetchReach-v4")
    batch = DemoBuffer(loaded.episodes(), HerSampler(env.unwrapped.compute_reward, k=0)).sample(
        64, np.random.default_rng(0)
    )
    assert batch["observation"].shape == (64, 10) and batch["action"].shape == (64, 4)
    recorded_actions = {tuple(row) for row in loaded.action.reshape(-1, 4).astype(np.float32)}
    assert all(tuple(row) in recorded_actions for row in batch["action"])
    env.close()


def test_teleop_refuses_a_51st_step() -> None:
    from dh2_lite.demos.teleop import TeleopRecorder
    from dh2_lite.errors import UserError

    recorder = TeleopRecorder("FetchReach-v4", image_size=(64, 64))
    for _ in range(50):
        recorder.step(0, 0, 0, 0)
    with pytest.raises(UserError, match="already has all 50 steps"):
        recorder.step(0, 0, 0, 0)
    recorder.close()


def test_teleop_close_up_follows_the_gripper_and_leaves_the_overview_alone() -> None:
    from dh2_lite.demos.teleop import TeleopRecorder, describe

    recorder = TeleopRecorder("FetchPickAndPlace-v4", seed=100, image_size=(64, 64))
    try:
        overview, close_up = recorder.frame(), recorder.close_up_frame()
        assert close_up.shape == overview.shape == (64, 64, 3)
        assert not np.array_equal(close_up, overview)
        assert np.array_equal(recorder.frame(), overview)  # the overview camera was put back
        for _ in range(3):
            recorder.step(0, 1, 0, 1)  # the gripper moves 3 steps along +y
        moved_overview, moved_close_up = recorder.frame(), recorder.close_up_frame()
        # The close-up follows the gripper: the gripper stays in the middle, the table slides by.
        middle = (slice(8, 40), slice(24, 40))
        assert np.abs(moved_close_up[middle].astype(int) - close_up[middle]).mean() < 25
        assert np.abs(moved_close_up.astype(int) - close_up).mean() > 1
        assert not np.array_equal(moved_overview, overview)
        feedback = recorder.feedback()
        states = recorder._states
        expected = np.linalg.norm(states["achieved_goal"][-1] - states["desired_goal"][-1])
        assert feedback.step == 3 and feedback.distance_to_goal == pytest.approx(expected)
        offset = states["observation"][-1][3:6] - states["observation"][-1][:3]  # object - gripper
        assert np.allclose(feedback.gripper_to_object, offset)
        text = describe(feedback)
        assert text.startswith("step 3/50 · goal not reached · distance to goal ")
        assert f"{100 * expected:.1f} cm" in text and "block from gripper: x " in text
        x, y, z = 100 * (states["desired_goal"][-1] - states["achieved_goal"][-1])
        assert f"goal from block: x {x:+.1f} y {y:+.1f} z {z:+.1f} cm" in text
    finally:
        recorder.close()
    reach = TeleopRecorder("FetchReach-v4", image_size=(64, 64))
    assert reach.feedback().gripper_to_object is None and "block" not in describe(reach.feedback())
    assert "goal from gripper: x " in describe(reach.feedback())
    reach.close()


def test_held_keys_ignore_auto_repeat_and_other_keys() -> None:
    from dh2_lite.demos.teleop_keys import HeldKeys, motion_of, step_scale

    keys = HeldKeys()
    assert keys.handle({"type": "keydown", "key": "ArrowRight"}) == "ArrowRight"
    assert keys.handle({"type": "keydown", "key": "ArrowRight", "repeat": True}) is None
    assert keys.handle({"type": "keydown", "key": "W"}) == "w"  # Shift or Caps Lock
    assert keys.handle({"type": "keydown", "key": "q"}) is None and keys.held == {"ArrowRight", "w"}
    assert motion_of(keys.held).tolist() == [0.0, 1.0, 1.0]  # right and up together
    keys.handle({"type": "keydown", "key": "ArrowLeft"})
    assert motion_of(keys.held).tolist() == [0.0, 0.0, 1.0]  # opposite keys cancel
    keys.handle({"type": "keyup", "key": "w"})
    assert keys.held == {"ArrowRight", "ArrowLeft"}
    assert step_scale(keys.held, 0.5) == 0.5
    keys.handle({"type": "keydown", "key": "Shift"})
    assert step_scale(keys.held, 0.5) == 1.0 and step_scale(keys.held, 0.8) == 1.0
    keys.release_all()
    assert not keys


def test_control_loop_steps_at_the_control_rate_while_a_key_is_held() -> None:
    """Held for 0.5 s at a 0.04 s period: about 12 steps, and none after the release."""
    import asyncio

    from dh2_lite.demos.teleop_keys import ControlLoop, HeldKeys

    keys = HeldKeys()
    steps: list[float] = []

    def step() -> bool:
        steps.append(time.monotonic())
        return True

    async def hold_for(seconds: float) -> int:
        loop = ControlLoop(step, keep_going=lambda: bool(keys), period_s=0.04)
        keys.handle({"type": "keydown", "key": "ArrowUp"})
        step()  # the widget takes the first step on the keydown itself
        loop.start()
        loop.start()  # a second start while running changes nothing
        await asyncio.sleep(seconds)
        keys.handle({"type": "keyup", "key": "ArrowUp"})
        held_steps = len(steps)
        await asyncio.sleep(0.3)
        assert not loop.running and len(steps) <= held_steps + 1  # at most one step in flight
        return held_steps

    held_steps = asyncio.run(hold_for(0.5))
    assert 9 <= held_steps <= 14, held_steps
    gaps = np.diff(steps)
    assert np.median(gaps) == pytest.approx(0.04, abs=0.01)


# --- the command line -----------------------------------------------------------------------
def test_demos_command_records_appends_and_refuses_overwrite(tmp_path: Path) -> None:
    from dh2_lite.cli.main import main

    out = tmp_path / "reach.npz"
    args = ["demos", "--env", "FetchReach-v4", "--episodes", "2", "--out", str(out), "--no-progress"]
    assert main(args) == 0
    assert load_demonstrations(out).num_episodes == 2
    assert main(args) == 2  # refuses to overwrite
    assert main(args + ["--append", "--seed", "100", "--noise", "0.1"]) == 0
    loaded = load_demonstrations(out, env_id="FetchReach-v4")
    assert loaded.num_episodes == 4 and loaded.seed.tolist() == [0, 1, 100, 101]
    # Appending demonstrations of another task is refused before recording.
    assert main(["demos", "--env", "FetchPush-v4", "--episodes", "1", "--out", str(out), "--append"]) == 2


@pytest.mark.slow
def test_replay_demos_command_writes_a_video(tmp_path: Path, capsys) -> None:
    from dh2_lite.cli.main import main

    demos = record_episodes("FetchPush-v4", 1, seed=4, progress=False)
    path = save_demonstrations(demos, tmp_path / "push.npz")
    video = tmp_path / "push.mp4"
    assert main(["replay-demos", "--file", str(path), "--out", str(video)]) == 0
    assert video.stat().st_size > 0
    assert "warning" not in capsys.readouterr().err  # the replay reproduces the recording


@pytest.mark.slow
def test_python_dash_m_demos_prints_the_success_rate(tmp_path: Path) -> None:
    out = tmp_path / "reach.npz"
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "dh2_lite",
            "demos",
            "--env",
            "FetchReach-v4",
            "--episodes",
            "2",
            "--out",
            str(out),
            "--no-progress",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, result.stderr
    assert "success rate 1.00" in result.stdout
    bad = subprocess.run(
        [
            sys.executable,
            "-m",
            "dh2_lite",
            "replay-demos",
            "--file",
            str(tmp_path / "none.npz"),
            "--out",
            str(tmp_path / "v.mp4"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert bad.returncode == 2 and bad.stderr.startswith("error: demonstration file")
    assert len(bad.stderr.strip().splitlines()) == 1


@pytest.mark.slow
def test_the_slide_planner_predicts_what_then_happens_and_its_fine_search_wins_a_far_goal():
    """The copy of the simulator plays the strike exactly as the real env then does; the planner
    takes the candidate whose simulated strike ends nearest the goal; and on a far goal (seed 85,
    0.81 m) where the coarse grid's best stops 6 cm off, the degree-by-degree aim succeeds."""
    from dh2_lite.demos.slide_planner import CANDIDATES, PlanningSlideExpert
    from dh2_lite.tasks.envs import make_env
    from dh2_lite.tasks.rollouts import run_episode

    env = make_env("FetchSlide-v4")
    expert = PlanningSlideExpert()
    expert.attach(env)
    predictions: dict = {"searches": []}
    choose, nearest = expert.best_settings, expert.nearest

    def spied(observation):
        best = choose(observation)
        predictions["best"] = expert.simulate(best, observation)
        predictions["first"] = expert.simulate(CANDIDATES[0], observation)
        return best

    def spied_nearest(candidates, observation):
        found = nearest(candidates, observation)
        predictions["searches"].append(found[1])
        return found

    expert.best_settings, expert.nearest = spied, spied_nearest
    expert.reset()
    played = run_episode(env, expert, seed=85)
    final = float(np.linalg.norm(played.achieved_goal[-1] - played.desired_goal[-1]))
    assert final == pytest.approx(predictions["best"], abs=1e-9), "the copy must play exactly like the env"
    assert predictions["best"] <= predictions["first"]
    assert len(predictions["searches"]) == 2, "a coarse search that misses must be followed by the fine one"
    coarse, fine = predictions["searches"]
    assert coarse >= 0.05 and fine < 0.05 and played.success, (
        f"the coarse grid's best should miss ({coarse:.3f} m) and the fine aim search win ({fine:.3f} m)"
    )


@pytest.mark.slow
def test_planned_slide_demonstrations_replay_and_the_planner_is_refused_elsewhere(tmp_path):
    """``demos --planner`` records FetchSlide episodes that replay as recorded, and wins where the
    scripted strike misses (seed 109); another task is refused at once."""
    from dh2_lite.demos.recording import record_episodes
    from dh2_lite.demos.replay import REPLAY_TOLERANCE, replay_episode
    from dh2_lite.tasks.envs import make_env

    scripted = record_episodes("FetchSlide-v4", 1, seed=109, progress=False)
    planned = record_episodes("FetchSlide-v4", 1, seed=109, progress=False, planner=True)
    assert not scripted.success[0] and planned.success[0], "the planner should win where the formula misses"
    env = make_env("FetchSlide-v4")
    try:
        _, error = replay_episode(env, planned, 0, render=False)
    finally:
        env.close()
    assert error < REPLAY_TOLERANCE, "a planned demonstration must replay as it was recorded"
    refused = subprocess.run(
        [sys.executable, "-m", "dh2_lite", "demos", "--env", "FetchPush-v4", "--episodes", "1", "--planner",
         "--out", str(tmp_path / "push.npz")],
        capture_output=True, text=True,
    )  # fmt: skip
    assert refused.returncode == 2 and refused.stderr.startswith("error: --planner: there is no planning")
    assert len(refused.stderr.strip().splitlines()) == 1 and not (tmp_path / "push.npz").exists()
