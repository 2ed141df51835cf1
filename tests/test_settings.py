"""A run's settings in two parts (``run.settings.TrainConfig``: ``rl.config.AlgorithmConfig`` and
``run.loop_config.LoopConfig``), and the migration that reads what dh2_lite saved before the split.

``tests/fixtures/fetchreach_smoke_flat_settings`` is a run written by the version before the split
(its ``README.md`` has the command): its checkpoint holds the settings as one flat dict. It must
still load, play and resume, and the shipped policies, flat too, must still load.
"""

from __future__ import annotations

import dataclasses
import json
import shutil
from pathlib import Path

import pytest

from dh2_lite.errors import UserError
from dh2_lite.rl.config import AlgorithmConfig
from dh2_lite.run.checkpoint import check_run_description, load_checkpoint
from dh2_lite.run.loop_config import LoopConfig
from dh2_lite.run.overrides import apply_overrides, parse_overrides
from dh2_lite.run.pretrained import load_policy, pretrained_dir
from dh2_lite.run.settings import PRESETS, TrainConfig, preset

FLAT_RUN = Path(__file__).resolve().parent / "fixtures" / "fetchreach_smoke_flat_settings"
"""A smoke run of FetchReach, 400 steps, ``--set her_k=2``, saved with one flat config dict."""

SHIPPED = sorted(pretrained_dir().glob("*.json"))


def flat(config: TrainConfig) -> dict:
    """``config`` as the one flat dict dh2_lite saved before the split."""
    return {**config.algorithm.to_dict(), **config.loop.to_dict()}


def as_json(values: dict) -> dict:
    """``values`` as JSON reads them back (tuples as lists)."""
    return json.loads(json.dumps(values))


def test_the_fixture_is_a_flat_config_of_before_the_split():
    """Guard the fixture itself: were it rewritten by today's code, the tests below would prove nothing."""
    _, metadata = load_checkpoint(FLAT_RUN / "checkpoint.pt")
    saved = metadata["config"]
    assert "algorithm" not in saved and "loop" not in saved and saved["her_k"] == 2.0
    assert saved["pipelined"] is True and saved["eval_episodes"] == 2


def test_the_flat_fixture_loads_into_both_parts_and_plays():
    from dh2_lite.run.trained_policy import load_agent
    from dh2_lite.tasks.envs import make_task_env
    from dh2_lite.tasks.evaluation import evaluate

    agent, metadata = load_agent(FLAT_RUN / "checkpoint.pt")
    smoke = preset("smoke")
    assert agent.config == dataclasses.replace(smoke.algorithm, her_k=2.0)  # the algorithm's part alone
    assert TrainConfig.from_dict(metadata["config"]).loop == smoke.loop
    result = evaluate(agent.act, make_task_env("FetchReach-v4"), 2, seed=0)
    assert result["episodes"] == 2 and 0.0 <= result["success_rate"] <= 1.0


def test_the_flat_fixture_resumes_with_its_own_settings_and_saves_them_in_two_parts(tmp_path):
    from dh2_lite.run.request import TrainRequest
    from dh2_lite.run.run_record import RunRecord
    from dh2_lite.run.training import train

    run = tmp_path / "run"
    shutil.copytree(FLAT_RUN, run)
    _, before = load_checkpoint(run / "checkpoint.pt")
    request = TrainRequest(
        "FetchReach-v4", "ddpg_her", "smoke", {"her_k": 2.0}, steps=600, seed=0, out_dir=run, resume=True
    )
    result = train(request, progress=False)
    assert result.history[: len(before["history"])] == before["history"], "it went on from the saved moment"
    assert result.history[-1]["env_steps"] == 600
    _, after = load_checkpoint(run / "checkpoint.pt")
    expected = TrainConfig.from_dict(before["config"])
    assert RunRecord.from_dict(after).config == expected
    assert after["config"] == as_json(expected.to_dict()) and set(after["config"]) == {"algorithm", "loop"}
    assert {**after["config"]["algorithm"], **after["config"]["loop"]} == before["config"], (
        "the same settings, every field in the part that owns it"
    )


@pytest.mark.parametrize("path", SHIPPED, ids=[path.stem for path in SHIPPED])
def test_every_shipped_policy_still_loads_with_the_settings_its_json_records(path):
    description = json.loads(path.read_text())
    agent, _ = load_policy(path)
    saved = description["config"]
    algorithm = saved.get("algorithm", saved)  # the flat dict of the policies shipped before the split
    assert agent.config == TrainConfig.from_dict(saved).algorithm
    assert agent.config.hidden_sizes == tuple(algorithm["hidden_sizes"])
    assert agent.actor.state_dict()  # the weights went in
    for name, value in agent.config.to_dict().items():
        if name in algorithm:
            assert value == (tuple(algorithm[name]) if name == "hidden_sizes" else algorithm[name]), name


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_a_flat_and_a_nested_dict_give_the_same_settings(name):
    config = preset(name).replace(her_k=8.0, demo_batch_size=16, pipelined=False, eval_episodes=7)
    nested = as_json(config.to_dict())  # as a checkpoint's JSON holds it
    assert set(nested) == {"algorithm", "loop"}
    assert TrainConfig.from_dict(nested) == config
    assert TrainConfig.from_dict(as_json(flat(config))) == config
    assert TrainConfig.from_dict(flat(config)).loop.eval_episodes == 7
    assert TrainConfig.from_dict(flat(config)).algorithm.her_k == 8.0


def test_the_older_migrations_still_apply_to_a_flat_dict():
    old = flat(preset("fast"))
    del old["pipelined"], old["demo_sampling"]
    old["demo_priority"] = True
    config = TrainConfig.from_dict(old)
    assert config.loop.pipelined is False, "a run saved before the pipelined loop was serial"
    assert config.algorithm.demo_sampling == "prioritized"


@pytest.mark.parametrize(
    "values, named",
    [
        ({**flat(preset("smoke")), "warp_factor": 9}, "warp_factor"),
        ({"algorithm": {"warp_factor": 9}, "loop": {}}, "warp_factor"),
        ({"algorithm": {}, "loop": {"her_k": 4.0}}, "her_k"),  # a field in the other part
        ({"algorithm": {}, "loop": {}, "extra": {}}, "extra"),
        ({"algorithm": {}, "her_k": 4.0}, "her_k"),  # the two forms mixed
    ],
    ids=["flat", "nested", "wrong part", "unknown part", "mixed"],
)
def test_an_unknown_field_is_refused_in_one_line_naming_it(values, named):
    with pytest.raises(UserError) as error:
        TrainConfig.from_dict(values)
    text = str(error.value)
    assert named in text and "another version of dh2_lite" in text and len(text.splitlines()) == 1, text
    dimensions = {"observation_dim": 10, "goal_dim": 3, "action_dim": 4, "horizon": 50}
    with pytest.raises(UserError) as refused:
        check_run_description("FetchReach-v4", dimensions, values, Path("run/checkpoint.pt"))
    assert "run/checkpoint.pt" in str(refused.value) and named in str(refused.value)


def test_set_of_an_algorithm_field_and_of_a_loop_field_each_apply_to_their_own_part():
    overrides = parse_overrides(["her_k=8", "pipelined=false", "hidden_sizes=64,64", "eval_episodes=5"])
    assert overrides == {"her_k": 8.0, "pipelined": False, "hidden_sizes": (64, 64), "eval_episodes": 5}
    smoke = preset("smoke")
    config = apply_overrides(smoke, overrides)
    assert config.algorithm == dataclasses.replace(smoke.algorithm, her_k=8.0, hidden_sizes=(64, 64))
    assert config.loop == dataclasses.replace(smoke.loop, pipelined=False, eval_episodes=5)


def test_set_refuses_an_unknown_field_or_a_bad_value_listing_both_parts_fields():
    with pytest.raises(UserError) as unknown:
        parse_overrides(["warp_factor=9"])
    with pytest.raises(UserError) as bad_loop_value:
        parse_overrides(["eval_episodes=lots"])
    with pytest.raises(UserError) as bad_algorithm_value:
        parse_overrides(["her_k=lots"])
    for error in (unknown, bad_loop_value, bad_algorithm_value):
        text = str(error.value)
        assert "her_k (float)" in text and "pipelined (bool)" in text and len(text.splitlines()) == 1, text
    assert "'lots' is not a valid int" in str(bad_loop_value.value)
    assert "'lots' is not a valid float" in str(bad_algorithm_value.value)
    with pytest.raises(UserError, match="eval_episodes must be a whole number from 1 to 10000, got 0"):
        apply_overrides(preset("smoke"), {"eval_episodes": 0})  # the loop's own bounds


def test_each_part_knows_its_own_fields_and_no_name_is_in_both():
    algorithm = set(AlgorithmConfig.field_types())
    loop = set(LoopConfig.field_types())
    assert not algorithm & loop, "a --set FIELD must name one part's field"
    assert {"her_k", "hidden_sizes", "demo_sampling", "priority_eps"} <= algorithm
    assert loop == {
        "episodes_per_cycle",
        "updates_per_cycle",
        "updates_times_workers",
        "cycles_per_epoch",
        "eval_episodes",
        "torch_threads",
        "pipelined",
    }


def test_an_exported_policy_keeps_the_algorithm_it_plays_with_and_the_loop_it_trained_with(tmp_path):
    from dh2_lite.run.pretrained import export_policy
    from dh2_lite.run.trained_policy import load_agent

    agent, metadata = load_agent(FLAT_RUN / "checkpoint.pt")
    description = {
        "env_id": "FetchReach-v4",
        "algo": "ddpg_her",
        "preset": "smoke",
        "seed": 0,
        "env_steps": metadata["env_steps"],
        "wall_seconds": 1.0,
        "success_rate": 0.0,
        "success_episodes": 2,
        "command": "python -m dh2_lite train ...",
    }
    with_loop = export_policy(agent, {**description, "config": metadata["config"]}, tmp_path / "a.json")
    written = json.loads(with_loop.read_text())["config"]
    assert written == as_json(TrainConfig.from_dict(metadata["config"]).to_dict())
    alone = export_policy(agent, description, tmp_path / "b.json")
    assert json.loads(alone.read_text())["config"] == as_json({"algorithm": agent.config.to_dict()})
    for path in (with_loop, alone):
        assert load_policy(path)[0].config == agent.config
