"""The run record (``dh2_lite.run.run_record``): what a checkpoint keeps besides tensors, typed, and
read back from today's files and from older ones."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from dh2_lite.rl.config import AlgorithmConfig
from dh2_lite.rl.dimensions import EnvDimensions
from dh2_lite.run.loop_config import LoopConfig
from dh2_lite.run.run_record import RunRecord
from dh2_lite.run.settings import TrainConfig

FIXTURE = Path(__file__).resolve().parent / "fixtures" / "run_record_2026-12-22.json"
"""The metadata of a 100-step smoke run's checkpoint.pt, written by dh2_lite on 22 December 2026."""


def test_a_record_written_on_22_december_2026_still_reads_and_round_trips():
    saved = json.loads(FIXTURE.read_text())
    record = RunRecord.from_dict(saved)
    assert isinstance(record.config, TrainConfig) and isinstance(record.dimensions, EnvDimensions)
    assert (record.env_id, record.algo, record.env_steps) == ("FetchReach-v4", "ddpg_her", saved["env_steps"])
    assert record.history == saved["history"] and record.numpy_rng == saved["numpy_rng"]
    flat = dict(saved["config"])  # today's names: demo_priority is demo_sampling
    flat["demo_sampling"] = "prioritized" if flat.pop("demo_priority") else "uniform"
    # ...and today's form: the flat dict split in two, every field in the part that owns it
    parts = {"algorithm": AlgorithmConfig, "loop": LoopConfig}
    split = {part: {key: flat[key] for key in kind.field_types()} for part, kind in parts.items()}
    assert {**split["algorithm"], **split["loop"]} == flat, "no field is lost in the split"
    written = dict(saved, config=split)
    assert json.loads(json.dumps(record.to_dict())) == written, "what it reads it writes back, key for key"
    assert RunRecord.from_dict(record.to_dict()) == record


def test_an_older_checkpoints_record_migrates_to_todays():
    """Before the pipelined loop, the overrides, the request, the versions and the exploration were
    kept, a checkpoint had none of them; a dh2 that cloned is today's dh2_bc."""
    old = json.loads(FIXTURE.read_text())
    for key in ("pending_test_row", "overrides", "request", "versions"):
        del old[key]
    for key in ("pipelined", "exploration"):
        del old["config"][key]
    old["algo"], old["config"]["bc_weight"] = "dh2", 100.0
    record = RunRecord.from_dict(old)
    assert record.algo == "dh2_bc" and record.overrides == {} and record.pending_test_row is None
    assert record.config.loop.pipelined is False, "a run saved before the pipelined loop was serial"
    assert record.config.algorithm.exploration == "gaussian" and record.demos_sha256 is None


@pytest.mark.parametrize("missing", ["config", "history", "env_steps", "numpy_rng", "dimensions"])
def test_a_record_without_what_a_resume_needs_is_refused(missing):
    values = json.loads(FIXTURE.read_text())
    del values[missing]
    with pytest.raises(KeyError):
        RunRecord.from_dict(values)
