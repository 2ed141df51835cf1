"""Shipped policies: safetensors + JSON, loaded without pickle, and one line for any damaged file."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from dh2_lite.errors import UserError
from dh2_lite.run.pretrained import export_policy, load_policy, pretrained_dir

DESCRIPTION = {
    "env_id": "FetchReach-v4",
    "algo": "ddpg_her",
    "preset": "smoke",
    "seed": 0,
    "env_steps": 200,
    "wall_seconds": 1.0,
    "success_rate": 0.0,
    "success_episodes": 2,
    "command": "python -m dh2_lite train --env FetchReach-v4 --preset smoke --steps 200 --out runs/x",
}


@pytest.fixture(scope="module")
def exported(tmp_path_factory, smoke_run_template):
    from dh2_lite.run.trained_policy import load_agent

    agent, _ = load_agent(smoke_run_template / "checkpoint.pt")
    folder = tmp_path_factory.mktemp("pretrained")
    return agent, export_policy(agent, DESCRIPTION, folder / "FetchReach-v4-ddpg_her.json")


def test_a_shipped_policy_acts_like_the_agent_it_came_from(exported):
    from dh2_lite.tasks.envs import make_env

    agent, path = exported
    loaded, description = load_policy(path)
    assert description["env_id"] == "FetchReach-v4" and description["config"]["algorithm"][
        "hidden_sizes"
    ] == [32, 32]
    env = make_env("FetchReach-v4")
    observation, _ = env.reset(seed=3)
    # float16 weights: the same actions to about three decimals
    assert np.allclose(loaded.act(observation), agent.act(observation), atol=5e-3)
    assert path.with_suffix(".safetensors").stat().st_size < 20_000
    with path.with_suffix(".safetensors").open("rb") as file:
        assert b"pickle" not in file.read() and not path.with_suffix(".safetensors").read_bytes().startswith(
            b"PK"
        )


def damaged(tmp_path: Path, source: Path) -> Path:
    shutil.copy(source, tmp_path / source.name)
    shutil.copy(source.with_suffix(".safetensors"), tmp_path / source.with_suffix(".safetensors").name)
    return tmp_path / source.name


@pytest.mark.parametrize(
    "breakage, names",
    [
        (lambda p: p.write_text("{ not json"), ".json"),
        (lambda p: p.write_text("[1, 2]"), ".json"),
        (lambda p: p.write_text(json.dumps({**json.loads(p.read_text()), "seed": "zero"})), ".json"),
        (lambda p: p.write_text(json.dumps({**json.loads(p.read_text()), "success_rate": 7})), ".json"),
        (
            lambda p: p.write_text(
                json.dumps({k: v for k, v in json.loads(p.read_text()).items() if k != "env_id"})
            ),
            ".json",
        ),
        (
            lambda p: p.write_text(
                json.dumps({**json.loads(p.read_text()), "dimensions": {"observation_dim": 4}})
            ),
            ".json",
        ),
        (lambda p: p.with_suffix(".safetensors").write_bytes(b"\x00" * 64), ".safetensors"),
        (
            lambda p: p.with_suffix(".safetensors").write_bytes(
                p.with_suffix(".safetensors").read_bytes()[:100]
            ),
            ".safetensors",
        ),
        (lambda p: p.with_suffix(".safetensors").unlink(), ".safetensors"),
        (
            lambda p: p.write_text(
                json.dumps(
                    {
                        **json.loads(p.read_text()),
                        "config": {
                            "algorithm": {
                                **json.loads(p.read_text())["config"]["algorithm"],
                                "hidden_sizes": [64, 64],
                            }
                        },
                    }
                )
            ),
            ".safetensors",
        ),
    ],
)
def test_a_damaged_or_edited_policy_gives_one_line_naming_the_file(exported, tmp_path, breakage, names):
    path = damaged(tmp_path, exported[1])
    breakage(path)
    with pytest.raises(UserError) as error:
        load_policy(path)
    message = str(error.value)
    assert len(message.splitlines()) == 1 and str(path.with_suffix(names)) in message, message


SHIPPED = sorted(pretrained_dir().glob("*.json"))


def test_the_repository_ships_policies():
    assert SHIPPED, "pretrained/ holds no policy (make one with bench/make_pretrained.py)"
    total = sum(path.stat().st_size + path.with_suffix(".safetensors").stat().st_size for path in SHIPPED)
    assert total < 1_000_000, f"the shipped policies take {total / 1e3:.0f} KB; keep them small"


@pytest.mark.parametrize("path", SHIPPED, ids=[path.stem for path in SHIPPED])
def test_every_shipped_policy_was_chosen_on_other_episodes_than_those_that_report_it(path):
    description = json.loads(path.read_text())
    for field in ("selection_seeds", "selection_success", "report_seeds"):
        assert field in description, f"{path.name} does not say how it was chosen and reported ({field})"
    chosen, reported = (range(*description[key]) for key in ("selection_seeds", "report_seeds"))
    assert len(chosen) > 0 and len(reported) == description["success_episodes"], description
    assert not set(chosen) & set(reported), f"{path.name}: chosen on the episodes that report it"


FRESH_SEED = 6_000_000
"""Episodes no shipped policy was trained, chosen or reported on."""


@pytest.mark.slow
@pytest.mark.parametrize("path", SHIPPED, ids=[path.stem for path in SHIPPED])
def test_a_shipped_policy_scores_what_its_json_claims_on_fresh_episodes(path):
    """On 100 seeded episodes it has never seen, at least the success its JSON reports, less three
    standard errors of a 100-episode rate (with the rate taken within [0.05, 0.95], so that a
    claimed 1.00 may lose a few episodes): 0.07 at 0.05 or 0.95, 0.15 at 0.5."""
    from dh2_lite.tasks.envs import make_task_env
    from dh2_lite.tasks.evaluation import evaluate

    agent, description = load_policy(path)
    measured = evaluate(agent.act, make_task_env(description["env_id"]), 100, seed=FRESH_SEED)["success_rate"]
    claimed = description["success_rate"]
    rate = min(max(claimed, 0.05), 0.95)
    allowance = 3 * (rate * (1 - rate) / 100) ** 0.5
    assert measured >= claimed - allowance, (path.name, measured, claimed, round(allowance, 3))


@pytest.mark.slow
def test_show_writes_a_playable_video_and_eval_takes_a_shipped_policy(tmp_path):
    import subprocess
    import sys

    from dh2_lite.tasks.rendering import read_video

    policy = SHIPPED[0]
    env_id, algo = json.loads(policy.read_text())["env_id"], json.loads(policy.read_text())["algo"]
    video = tmp_path / "show.mp4"
    shown = subprocess.run(
        [
            sys.executable,
            "-m",
            "dh2_lite",
            "show",
            env_id,
            "--algo",
            algo,
            "--episodes",
            "1",
            "--out",
            str(video),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert shown.returncode == 0, shown.stderr[-2000:]
    assert "recorded success" in shown.stdout and "just now" in shown.stdout, shown.stdout
    assert len(read_video(video)) == 51, "one Fetch episode: the reset frame and 50 steps"
    evaluated = subprocess.run(
        [sys.executable, "-m", "dh2_lite", "eval", "--checkpoint", str(policy), "--episodes", "2"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert evaluated.returncode == 0 and json.loads(evaluated.stdout)["env_id"] == env_id, evaluated.stderr


@pytest.mark.slow
def test_a_policy_loaded_to_play_has_no_optimizers_and_refuses_to_update(exported, tmp_path):
    """Playing needs no ``torch._dynamo`` (an optimizer imports it: about a second of every
    ``eval`` and ``show``); a loaded policy says so if asked to learn, instead of failing inside Adam."""
    import subprocess
    import sys

    _, path = exported
    script = (
        "import sys\n"
        "from dh2_lite.run.pretrained import load_policy\n"
        "from dh2_lite.tasks.envs import make_task_env\n"
        "from dh2_lite.tasks.evaluation import evaluate\n"
        f"agent, _ = load_policy({str(path)!r})\n"
        "evaluate(agent.act, make_task_env('FetchReach-v4'), 1, seed=0)\n"
        "print('torch._dynamo' in sys.modules)\n"
    )
    played = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert played.returncode == 0, played.stderr[-2000:]
    assert played.stdout.strip() == "False", "a policy that only plays imported torch._dynamo"

    loaded, _ = load_policy(path)
    assert not hasattr(loaded, "actor_optimizer")
    with pytest.raises(RuntimeError, match="learns=False"):
        loaded.update({})
    with pytest.raises(RuntimeError, match="learns=False"):
        loaded.state_dict()


def test_the_readme_table_of_shipped_policies_says_what_their_jsons_say():
    """The README quotes every shipped policy's held-out success beside the paper's number
    (``showcase.shipped_against_paper_markdown``, which lesson 06 prints): a policy shipped anew
    without the README changed fails here."""
    from dh2_lite.lessons.showcase import shipped_against_paper_markdown

    table = shipped_against_paper_markdown()
    readme = (pretrained_dir().parent / "README.md").read_text()
    assert table in readme, f"README.md's table of shipped policies is not:\n{table}"
    assert "none shipped" not in table, table


def test_the_shipped_table_holds_each_policy_to_its_methods_paper_number(tmp_path, monkeypatch):
    """DH² with cloning is held to DH²'s number, DDPG + HER to its own; a policy below it says so."""
    from dh2_lite.lessons import showcase

    folder = tmp_path / "pretrained"
    folder.mkdir()
    for algo, success in (("ddpg_her", 0.70), ("dh2", 0.85), ("dh2_bc", 0.90)):
        source = pretrained_dir() / f"FetchPickAndPlace-v4-{algo}.json"
        description = json.loads(source.read_text())
        (folder / source.name).write_text(json.dumps({**description, "success_rate": success}))
    monkeypatch.setattr("dh2_lite.run.pretrained.pretrained_dir", lambda: folder)
    row = [line for line in showcase.shipped_against_paper_markdown().splitlines() if "PickAndPlace" in line]
    assert row == ["| FetchPickAndPlace | 0.70 (0.64) | 0.85 (0.86, not reached) | 0.90 (0.86) |"], row
