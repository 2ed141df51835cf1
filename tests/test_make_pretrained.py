"""``bench/make_pretrained.py --from-run``: a run's kept snapshots are candidates, chosen on the
selection episodes, and the one shipped is reported on the disjoint report episodes."""

from __future__ import annotations

import json

import pytest

from dh2_lite.run.request import TrainRequest
from dh2_lite.run.training import train

pytestmark = pytest.mark.slow  # a real (smoke) training run and real test episodes


@pytest.fixture()
def make_pretrained(tmp_path, monkeypatch, bench_script):
    module = bench_script("make_pretrained")
    shipped = tmp_path / "pretrained"
    shipped.mkdir()
    # Ship into a folder of the test's, never the repository's pretrained/.
    monkeypatch.setattr(module, "shipped_policy", lambda env_id, algo: shipped / f"{env_id}-{algo}.json")
    monkeypatch.chdir(tmp_path)  # its candidates go to ./runs/pretrained
    return module


def test_from_run_tests_every_snapshot_once_and_ships_the_best_on_the_selection_episodes(
    make_pretrained, tmp_path, capsys, reach_demo_file
):
    out = tmp_path / "run"
    # A test every 400 steps (2 cycles of 4 episodes): the fast dh2_bc on FetchReach goes from
    # none to most in these 1,600 steps, so the snapshots differ and the choice shows (here 0.9 at
    # 1,200 and at 1,600: the first of equals is chosen, not the newest).
    settings = {"cycles_per_epoch": 2, "pipelined": False}
    request = TrainRequest(
        "FetchReach-v4",
        "dh2_bc",
        "fast",
        settings,
        steps=1600,
        out_dir=out,
        demos=reach_demo_file,
        snapshot_every=400,
    )
    train(request, progress=False)
    make_pretrained.ship_from_run(out, "the command", episodes=10)
    lines = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    candidates = [line for line in lines if "candidate" in line]
    # checkpoint.pt is the snapshot at 1,600 too: tested once.
    assert [line["env_steps"] for line in candidates] == [400, 800, 1200, 1600]
    selections = [line["selection"] for line in candidates]
    assert len(set(selections)) > 1, f"every snapshot scored {selections}: the choice would not show"
    best = candidates[selections.index(max(selections))]  # the first of equals, as the choice
    shipped = json.loads((tmp_path / "pretrained" / "FetchReach-v4-dh2_bc.json").read_text())
    assert (shipped["env_steps"], shipped["selection_success"]) == (best["env_steps"], best["selection"]), (
        selections
    )
    assert shipped["selection_seeds"] == [3_000_000, 3_000_010]
    assert shipped["report_seeds"] == [4_000_000, 4_000_010]
    assert shipped["command"] == "the command"
