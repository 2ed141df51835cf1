"""``bench/bench_snapshots.py``: every kept moment of a run played once, resumably, and drawn."""

from __future__ import annotations

import json

import pytest

from dh2_lite.run.request import TrainRequest
from dh2_lite.run.run_folder import RunFolder
from dh2_lite.run.training import train

pytestmark = pytest.mark.slow  # a real (smoke) training run and real test episodes


@pytest.fixture(scope="module")
def bench(bench_script):
    return bench_script("bench_snapshots")


def test_each_kept_moment_is_played_once_and_a_rerun_plays_only_the_new_ones(bench, tmp_path, capsys):
    run = tmp_path / "run"

    def train_to(steps):
        request = TrainRequest(
            "FetchReach-v4", "ddpg_her", "smoke", steps=steps, out_dir=run, snapshot_every=400, resume=True
        )
        train(request, progress=False)

    train_to(600)  # epochs of 200 steps: a snapshot at 400; checkpoint.pt at 600 is newer
    assert [steps for steps, _ in RunFolder(run).kept_moments()] == [400, 600]
    out = tmp_path / "report" / "success"
    bench.main([str(run), "--episodes", "3", "--target", "0.9", "--stop", "400", "--out", str(out)])
    first = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [row["env_steps"] for row in first[:-1]] == [400, 600] and first[-1]["moments"] == 2
    assert out.with_suffix(".png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    train_to(1000)  # 800 passed at 800: snapshots at 400 and 800, checkpoint.pt at 1,000
    bench.main([str(run), "--episodes", "3", "--out", str(out)])
    second = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [row["env_steps"] for row in second[:-1]] == [800, 1000], "only the new moments are played"
    rows = json.loads(out.with_suffix(".json").read_text())["rows"]
    assert [row["env_steps"] for row in rows] == [400, 600, 800, 1000]
    assert all((row["episodes"], row["seed"]) == (3, 3_000_000) for row in rows)


def test_a_run_without_snapshots_or_checkpoint_is_refused_in_one_line(bench, tmp_path, capsys):
    with pytest.raises(SystemExit):
        bench.main([str(tmp_path)])
    assert "keeps no snapshot and no checkpoint.pt" in capsys.readouterr().err
