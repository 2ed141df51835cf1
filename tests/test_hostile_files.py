"""Hostile files handed to eval, render, train and replay-demos: each gets one line, exit 2, nothing run.

Truncated checkpoints and replay buffers, pickles that would run code or
expand without end, a zip bomb, forged and object-array ``.npz`` files,
NaN and inf demonstrations, checkpoints whose shapes are wrong. Then three
tables of edited files (``HOSTILE_CHECKPOINTS``, ``HOSTILE_BUFFERS``,
``HOSTILE_POLICIES``): sizes and settings refused before any env or network
is built, and every NaN or infinity refused where it is loaded.
"""

import io
import json
import math
import os
import pickle
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch

from dh2_lite.cli.main import main as cli_main

TRAIN = ["train", "--env", "FetchReach-v4", "--preset", "smoke", "--no-progress"]


@pytest.fixture(scope="module")
def run(smoke_run) -> Path:
    return smoke_run


@pytest.fixture(scope="module")
def demo_arrays(reach_demo_file) -> dict[str, np.ndarray]:
    return dict(np.load(reach_demo_file, allow_pickle=False))


def refused(arguments: list[str], capfd) -> str:
    """Run the command; assert exit 2 and one ``error:`` line without a traceback; return the line."""
    code = cli_main([str(argument) for argument in arguments])
    err = capfd.readouterr().err.strip()
    assert code == 2, (arguments, code, err)
    assert len(err.splitlines()) == 1 and err.startswith("error: ") and "Traceback" not in err, err
    return err


def with_data_pickle(path: Path, payload: bytes) -> Path:
    """A PyTorch zip file like ``torch.save`` writes, whose pickle is ``payload``."""
    buffer = io.BytesIO()
    torch.save({"version": 1}, buffer)
    with zipfile.ZipFile(buffer) as original, zipfile.ZipFile(path, "w", zipfile.ZIP_STORED) as forged:
        for name in original.namelist():
            forged.writestr(name, payload if name.endswith("data.pkl") else original.read(name))
    return path


class RunsCode:
    """Unpickling this would create ``marker``: the proof that a loader ran foreign code."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


@pytest.mark.parametrize("fraction", [0.0, 0.001, 0.01, 0.1, 0.25, 0.5, 0.75, 0.9, 0.99, 0.9999])
def test_a_truncated_checkpoint(run, tmp_path, capfd, fraction):
    data = (run / "checkpoint.pt").read_bytes()
    cut = tmp_path / "cut.pt"
    cut.write_bytes(data[: int(len(data) * fraction)])
    refused(["eval", "--checkpoint", cut], capfd)


@pytest.mark.parametrize("fraction", [0.05, 0.5, 0.999])
def test_a_truncated_replay_buffer_is_refused_by_resume_and_nothing_changes(run, tmp_path, capfd, fraction):
    import shutil

    copy = tmp_path / "run"
    shutil.copytree(run, copy)
    data = (copy / "replay_buffer.pt").read_bytes()
    (copy / "replay_buffer.pt").write_bytes(data[: int(len(data) * fraction)])
    before = {path.name: path.read_bytes() for path in copy.iterdir()}
    err = refused([*TRAIN, "--steps", "400", "--out", copy, "--resume"], capfd)
    assert "replay buffer" in err
    assert {path.name: path.read_bytes() for path in copy.iterdir()} == before


@pytest.mark.filterwarnings("ignore:Detected pickle protocol")
def test_pickles_that_would_run_code_are_refused_without_running_it(tmp_path, capfd):
    marker = tmp_path / "ran"
    bare = tmp_path / "bare.pt"
    bare.write_bytes(pickle.dumps({"version": 1, "agent": RunsCode(marker)}))
    inside = with_data_pickle(tmp_path / "inside.pt", pickle.dumps({"version": 1, "agent": RunsCode(marker)}))
    for path in (bare, inside):
        refused(["eval", "--checkpoint", path], capfd)
        refused(["render", "--checkpoint", path, "--out", tmp_path / "v.mp4"], capfd)
    assert not marker.exists(), "a refused pickle ran code"


def test_a_pickle_bomb_is_refused_without_expanding_it(tmp_path, capfd):
    laughs: list = []
    for _ in range(64):
        laughs = [laughs, laughs]  # 2**64 leaves once expanded; a few hundred bytes as a pickle
    bomb = with_data_pickle(tmp_path / "bomb.pt", pickle.dumps({"version": 1, "agent": laughs}, protocol=2))
    assert bomb.stat().st_size < 10_000
    refused(["eval", "--checkpoint", bomb], capfd)


def npy_header(shape: tuple[int, ...], dtype: str = "<f8") -> bytes:
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(header, {"descr": dtype, "fortran_order": False, "shape": shape})
    return header.getvalue()


@pytest.mark.slow
def test_a_zip_bomb_npz_is_refused_before_it_inflates(tmp_path, capfd):
    path = tmp_path / "bomb.npz"
    episodes = (1 << 30) // (51 * 10 * 8) + 1000  # just over 1 GiB of float64 observations
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED, compresslevel=1) as archive:
        with archive.open("observation.npy", "w", force_zip64=True) as member:
            member.write(npy_header((episodes, 51, 10)))
            left, chunk = episodes * 51 * 10 * 8, bytes(1 << 24)
            while left > 0:
                member.write(chunk[:left])
                left -= len(chunk)
    assert path.stat().st_size < 20 * 2**20, "a bomb: small on disk"
    err = refused(
        [*TRAIN, "--algo", "dh2", "--demos", path, "--steps", "200", "--out", tmp_path / "r"], capfd
    )
    assert "zip bomb" in err
    refused(["replay-demos", "--file", path, "--out", tmp_path / "v.mp4"], capfd)
    assert not (tmp_path / "r").exists()


def test_an_npz_whose_header_claims_a_huge_array_is_refused(tmp_path, capfd):
    path = tmp_path / "forged.npz"
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("observation.npy", npy_header((10**6, 10**6)) + bytes(800))
    err = refused(["replay-demos", "--file", path, "--out", tmp_path / "v.mp4"], capfd)
    assert "claims a (1000000, 1000000) array" in err


def test_an_npz_with_an_object_array_is_refused(tmp_path, capfd, demo_arrays):
    path = tmp_path / "objects.npz"
    np.savez(path, **{**demo_arrays, "source": np.array(["scripted", {"evil": 1}], dtype=object)})
    err = refused(["replay-demos", "--file", path, "--out", tmp_path / "v.mp4"], capfd)
    assert "pickled Python objects" in err


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_demonstrations_holding_nan_or_inf_are_refused(tmp_path, capfd, demo_arrays, bad):
    observation = demo_arrays["observation"].copy()
    observation[1, 7, 2] = bad
    path = tmp_path / "bad.npz"
    np.savez(path, **{**demo_arrays, "observation": observation})
    err = refused(
        [*TRAIN, "--algo", "dh2", "--demos", path, "--steps", "200", "--out", tmp_path / "r"], capfd
    )
    assert "NaN or infinite values (first at episode 1, step 7)" in err
    assert not (tmp_path / "r").exists()


def test_random_bytes_as_a_checkpoint_and_as_demonstrations(tmp_path, capfd):
    noise = np.random.default_rng(0).bytes(4096)
    (tmp_path / "noise.pt").write_bytes(noise)
    (tmp_path / "noise.npz").write_bytes(noise)
    refused(["eval", "--checkpoint", tmp_path / "noise.pt"], capfd)
    refused(["replay-demos", "--file", tmp_path / "noise.npz", "--out", tmp_path / "v.mp4"], capfd)


def test_a_checkpoint_with_a_wrong_shape(run, tmp_path, capfd):
    content = torch.load(run / "checkpoint.pt", weights_only=True)
    actor = content["agent"]["actor"]
    first = next(key for key in actor if key.endswith("weight"))
    actor[first] = torch.zeros(actor[first].shape[0], actor[first].shape[1] + 3)
    path = tmp_path / "wrong_shape.pt"
    torch.save(content, path)
    err = refused(["eval", "--checkpoint", path], capfd)
    assert "does not match" in err
    refused(["render", "--checkpoint", path, "--out", tmp_path / "v.mp4", "--size", "32"], capfd)


def test_a_checkpoint_whose_recorded_sizes_are_not_its_task(run, tmp_path, capfd):
    content = torch.load(run / "checkpoint.pt", weights_only=True)
    metadata = json.loads(content["metadata_json"])
    metadata["env_id"] = "FetchPush-v4"  # a Reach agent, labelled as Push
    content["metadata_json"] = json.dumps(metadata)
    path = tmp_path / "relabelled.pt"
    torch.save(content, path)
    err = refused(["eval", "--checkpoint", path, "--episodes", "1"], capfd)
    assert "records sizes" in err


def test_a_checkpoint_with_unreadable_metadata(run, tmp_path, capfd):
    content = torch.load(run / "checkpoint.pt", weights_only=True)
    content["metadata_json"] = "{not json"
    path = tmp_path / "metadata.pt"
    torch.save(content, path)
    err = refused(["eval", "--checkpoint", path], capfd)
    assert "no readable run description" in err


def test_a_replay_buffer_with_a_wrong_shape_is_refused_by_resume(run, tmp_path, capfd):
    import shutil

    copy = tmp_path / "run"
    shutil.copytree(run, copy)
    content = torch.load(copy / "replay_buffer.pt", weights_only=True)
    content["buffer"]["observation"] = torch.zeros(4, 51, 7)
    torch.save(content, copy / "replay_buffer.pt")
    before = {path.name: path.read_bytes() for path in copy.iterdir()}
    err = refused([*TRAIN, "--steps", "400", "--out", copy, "--resume"], capfd)
    assert "cannot resume" in err
    assert {path.name: path.read_bytes() for path in copy.iterdir()} == before


# ----- Files whose sizes, settings or numbers were edited (issue 20): checked before anything is built -----


def edit_metadata(change):
    """An edit of a checkpoint's JSON metadata (its run description)."""

    def edit(content: dict) -> None:
        metadata = json.loads(content["metadata_json"])
        change(metadata)
        content["metadata_json"] = json.dumps(metadata)

    return edit


def set_first(part: str, value: float, key: str = "weight"):
    """An edit putting ``value`` first in the first tensor of ``agent[part]`` whose name ends in ``key``."""

    def edit(content: dict) -> None:
        state = content["agent"][part]
        name = next(name for name in state if name.endswith(key))
        state[name].view(-1)[0] = value

    return edit


def set_adam_moment(content: dict) -> None:
    state = content["agent"]["critic_optimizer"]["state"]
    next(iter(state.values()))["exp_avg"].view(-1)[3] = math.inf


def set_adam_lr(content: dict) -> None:
    content["agent"]["actor_optimizer"]["param_groups"][0]["lr"] = math.nan


HOSTILE_CHECKPOINTS = {
    "env BitFlipping-400000000": (
        edit_metadata(lambda m: m.update(env_id="BitFlipping-400000000")),
        "unknown env 'BitFlipping-400000000'",
    ),
    "hidden 8000x2": (
        edit_metadata(lambda m: m["config"]["algorithm"].update(hidden_sizes=[8000, 8000])),
        "hidden_sizes",
    ),
    "hidden 1e7x2": (
        edit_metadata(lambda m: m["config"]["algorithm"].update(hidden_sizes=[10**7, 10**7])),
        "hidden_sizes",
    ),
    "hidden -4": (edit_metadata(lambda m: m["config"]["algorithm"].update(hidden_sizes=[-4])), "got (-4,)"),
    "hidden a number": (
        edit_metadata(lambda m: m["config"]["algorithm"].update(hidden_sizes=5)),
        "config does not fit",
    ),
    "buffer 1e15": (
        edit_metadata(lambda m: m["config"]["algorithm"].update(buffer_size=10**15)),
        "buffer_size",
    ),
    "actor_lr NaN": (edit_metadata(lambda m: m["config"]["algorithm"].update(actor_lr=math.nan)), "actor_lr"),
    "batch_norm a string": (
        edit_metadata(lambda m: m["config"]["algorithm"].update(batch_norm="yes")),
        "batch_norm",
    ),
    "observation_dim 1e7": (
        edit_metadata(lambda m: m["dimensions"].update(observation_dim=10**7)),
        "observation_dim must be a whole number from 1 to 10000",
    ),
    "horizon 0": (edit_metadata(lambda m: m["dimensions"].update(horizon=0)), "horizon"),
    "goal_dim a float": (edit_metadata(lambda m: m["dimensions"].update(goal_dim=3.0)), "goal_dim"),
    "a size missing": (edit_metadata(lambda m: m["dimensions"].pop("action_dim")), "sizes must be exactly"),
    "metadata nested 100000 deep": (
        lambda content: content.update(metadata_json="[" * 100_000 + "]" * 100_000),
        "no readable run description",
    ),
    "actor weight NaN": (set_first("actor", math.nan), "is not finite"),
    "critic target weight inf": (set_first("critic_target", math.inf), "critic_target."),
    "critic bias -inf": (set_first("critic", -math.inf, "bias"), "critic."),
    "Adam moment inf": (set_adam_moment, "critic_optimizer.state"),
    "Adam learning rate NaN": (set_adam_lr, "actor_optimizer.param_groups"),
    "normaliser sum inf": (
        set_first("goal_normalizer", math.inf, "sum"),
        "goal_normalizer.sum is not finite",
    ),
    "normaliser squares NaN": (
        set_first("observation_normalizer", math.nan, "sum_of_squares"),
        "observation_normalizer.sum_of_squares",
    ),
    "normaliser count -5": (
        lambda content: content["agent"]["observation_normalizer"].update(count=-5),
        "observation_normalizer.count must be a whole number of 0 or more, got -5",
    ),
}
"""name → (an edit of a run's checkpoint.pt, what the one line must say)."""


@pytest.fixture
def nothing_is_built(monkeypatch):
    """Building an agent or an environment fails the test: a refusal must come first."""

    def built(*args, **kwargs):
        raise AssertionError("an agent or an environment was built from a file that should be refused")

    import dh2_lite.run.pretrained
    import dh2_lite.run.trained_policy
    import dh2_lite.run.training_run
    import dh2_lite.tasks.envs

    for module in (dh2_lite.run.trained_policy, dh2_lite.run.pretrained, dh2_lite.run.training_run):
        monkeypatch.setattr(module, "DDPGAgent", built)
    monkeypatch.setattr(dh2_lite.tasks.envs, "make_task_env", built)
    monkeypatch.setattr(dh2_lite.run.training_run, "make_task_env", built)


@pytest.mark.parametrize("name", list(HOSTILE_CHECKPOINTS))
def test_an_edited_checkpoint_is_refused_before_anything_is_built(
    run, tmp_path, capfd, nothing_is_built, name
):
    edit, expected = HOSTILE_CHECKPOINTS[name]
    content = torch.load(run / "checkpoint.pt", weights_only=True)
    edit(content)
    path = tmp_path / "edited.pt"
    torch.save(content, path)
    saved = path.read_bytes()
    for arguments in (
        ["eval", "--checkpoint", path, "--episodes", "1"],
        ["render", "--checkpoint", path, "--out", tmp_path / "v.mp4", "--size", "32"],
    ):
        err = refused(arguments, capfd)
        assert str(path) in err and expected in err, (name, err)
    assert path.read_bytes() == saved and sorted(p.name for p in tmp_path.iterdir()) == ["edited.pt"]


def edit_buffer(change):
    def edit(content: dict) -> None:
        change(content["buffer"])

    return edit


def first_episode_value(key: str, value: float):
    def change(buffer: dict) -> None:
        buffer[key][0, 1, 0] = value

    return change


HOSTILE_BUFFERS = {
    "next_slot 1e9": (edit_buffer(lambda b: b.update(next_slot=10**9)), "next_slot 1000000000"),
    "next_slot -1": (edit_buffer(lambda b: b.update(next_slot=-1)), "next_slot -1"),
    "next_slot a float": (edit_buffer(lambda b: b.update(next_slot=2.5)), "next_slot 2.5"),
    "next_slot not where the ring writes": (edit_buffer(lambda b: b.update(next_slot=1)), "writes next"),
    "more episodes than its capacity": (
        edit_metadata(lambda m: m["config"]["algorithm"].update(buffer_size=100)),  # 2 episodes of 50 steps
        "more than its capacity of 2",
    ),
    "arrays of different lengths": (
        edit_buffer(lambda b: b.update(action=b["action"][:3].clone())),
        "different numbers of episodes",
    ),
    "observation NaN": (edit_buffer(first_episode_value("observation", math.nan)), "buffer.observation"),
    "desired goal inf": (edit_buffer(first_episode_value("desired_goal", math.inf)), "buffer.desired_goal"),
    "action -inf": (edit_buffer(lambda b: b["action"].view(-1).__setitem__(7, -math.inf)), "buffer.action"),
    "its agent's actor NaN": (set_first("actor", math.nan), "agent.actor."),
    "its agent's normaliser count -1": (
        lambda content: content["agent"]["goal_normalizer"].update(count=-1),
        "goal_normalizer.count",
    ),
    "its config's buffer 1e15": (
        edit_metadata(lambda m: m["config"]["algorithm"].update(buffer_size=10**15)),
        "buffer_size",
    ),
    "its metadata nested deep": (
        lambda content: content.update(metadata_json="{" * 50_000 + "}" * 50_000),
        "no readable run description",
    ),
}
"""name → (an edit of a run's replay_buffer.pt, what the one line of ``train --resume`` must say)."""


@pytest.mark.parametrize("name", list(HOSTILE_BUFFERS))
def test_an_edited_replay_buffer_is_refused_by_resume_and_nothing_changes(run, tmp_path, capfd, name):
    import shutil

    edit, expected = HOSTILE_BUFFERS[name]
    copy = tmp_path / "run"
    shutil.copytree(run, copy)
    content = torch.load(copy / "replay_buffer.pt", weights_only=True)
    edit(content)
    torch.save(content, copy / "replay_buffer.pt")
    before = {path.name: path.read_bytes() for path in copy.iterdir()}
    err = refused([*TRAIN, "--steps", "400", "--out", copy, "--resume"], capfd)
    assert "replay_buffer.pt" in err and expected in err, (name, err)
    assert {path.name: path.read_bytes() for path in copy.iterdir()} == before


SHIPPED_POLICY = Path(__file__).resolve().parents[1] / "pretrained" / "FetchReach-v4-ddpg_her.json"


def edit_policy_json(change):
    def edit(json_path: Path) -> None:
        description = json.loads(json_path.read_text())
        change(description)
        json_path.write_text(json.dumps(description))

    return edit


def edit_policy_weights(change):
    def edit(json_path: Path) -> None:
        from safetensors.torch import load, save

        weights = json_path.with_suffix(".safetensors")
        tensors = load(weights.read_bytes())
        change(tensors)
        weights.write_bytes(save(tensors))

    return edit


def first_actor_weight(tensors: dict) -> None:
    name = next(name for name in sorted(tensors) if name.startswith("actor.") and name.endswith("weight"))
    tensors[name].view(-1)[0] = math.nan


HOSTILE_POLICIES = {
    "hidden 8000x2": (edit_policy_json(lambda d: d["config"].update(hidden_sizes=[8000, 8000])), ".json"),
    "hidden 1e7x2": (edit_policy_json(lambda d: d["config"].update(hidden_sizes=[10**7, 10**7])), ".json"),
    "hidden -4": (edit_policy_json(lambda d: d["config"].update(hidden_sizes=[-4])), ".json"),
    "env BitFlipping-400000000": (
        edit_policy_json(lambda d: d.update(env_id="BitFlipping-400000000")),
        ".json",
    ),
    "goal_dim 0": (edit_policy_json(lambda d: d["dimensions"].update(goal_dim=0)), ".json"),
    "observation_dim 1e7": (
        edit_policy_json(lambda d: d["dimensions"].update(observation_dim=10**7)),
        ".json",
    ),
    "bc_weight a word": (edit_policy_json(lambda d: d["config"].update(bc_weight="lots")), ".json"),
    "normaliser count -1": (
        edit_policy_json(lambda d: d["normalizer_counts"].update(goal_normalizer=-1)),
        ".json",
    ),
    "normaliser count Infinity": (
        edit_policy_json(lambda d: d["normalizer_counts"].update(observation_normalizer=math.inf)),
        ".json",
    ),
    "nested 100000 deep, a list": (lambda p: p.write_text("[" * 100_000 + "]" * 100_000), ".json"),
    "nested 100000 deep, an object": (
        lambda p: p.write_text('{"a":' * 100_000 + "1" + "}" * 100_000),
        ".json",
    ),
    "actor weight NaN": (edit_policy_weights(first_actor_weight), ".safetensors"),
    "normaliser sum -inf": (
        edit_policy_weights(lambda t: t["observation_normalizer.sum"].view(-1).__setitem__(0, -math.inf)),
        ".safetensors",
    ),
}
"""name → (an edit of a copy of a shipped policy, the file the one line must name)."""


@pytest.mark.parametrize("name", list(HOSTILE_POLICIES))
def test_an_edited_shipped_policy_is_refused_before_anything_is_built(
    tmp_path, capfd, nothing_is_built, name
):
    import shutil

    edit, named = HOSTILE_POLICIES[name]
    json_path = tmp_path / SHIPPED_POLICY.name
    shutil.copy(SHIPPED_POLICY, json_path)
    shutil.copy(SHIPPED_POLICY.with_suffix(".safetensors"), json_path.with_suffix(".safetensors"))
    edit(json_path)
    before = {path.name: path.read_bytes() for path in tmp_path.iterdir()}
    for given in (json_path, json_path.with_suffix(".safetensors")):
        err = refused(["eval", "--checkpoint", given, "--episodes", "1"], capfd)
        assert str(json_path.with_suffix(named)) in err, (name, err)
    assert {path.name: path.read_bytes() for path in tmp_path.iterdir()} == before


def test_demonstrations_with_a_damaged_deflate_stream_are_one_line(tmp_path, capfd, reach_demo_file):
    """zlib.error from deep inside the archive: the command line's last net catches it (no traceback)."""
    arrays = dict(np.load(reach_demo_file, allow_pickle=False))
    path = tmp_path / "damaged.npz"
    np.savez_compressed(path, **arrays)
    with zipfile.ZipFile(path) as archive:
        member = archive.getinfo("observation.npy")
    data = bytearray(path.read_bytes())
    start = member.header_offset + 30 + len(member.filename) + member.compress_size // 2
    data[start : start + 64] = bytes(byte ^ 0xFF for byte in data[start : start + 64])
    path.write_bytes(bytes(data))
    err = refused(["replay-demos", "--file", path, "--out", tmp_path / "v.mp4"], capfd)
    assert "damaged" in err or "CRC" in err, err
    refused([*TRAIN, "--algo", "dh2", "--demos", path, "--steps", "200", "--out", tmp_path / "r"], capfd)
    assert not (tmp_path / "r").exists() and not (tmp_path / "v.mp4").exists()


def npy_member(header_text: bytes, magic: bytes = b"\x93NUMPY\x01\x00") -> bytes:
    """An ``.npy`` member with a hand-written version 1.0 header (after its magic), padded like NumPy's."""
    body = header_text + b" " * (-(len(magic) + 2 + len(header_text) + 1) % 64) + b"\n"
    return magic + len(body).to_bytes(2, "little") + body + bytes(80)


MALFORMED_HEADERS = {
    "truncated header": b"\x93NUMPY\x01\x00\x76\x00{'descr': '<f8', 'fo",
    "garbage dict": npy_member(b"{'descr': '<f8', )(]] 'shape': ("),
    "wrong magic": b"\x93NUMPZ\x01\x00" + npy_member(b"{}")[8:],
    "unknown version": npy_member(
        b"{'descr': '<f8', 'fortran_order': False, 'shape': (3,), }", b"\x93NUMPY\x07\x00"
    ),
    "header length past the member": b"\x93NUMPY\x01\x00\xff\xff{'descr'",
    "wrong dtype string": npy_member(b"{'descr': 'zz9', 'fortran_order': False, 'shape': (3,), }"),
    "not a dict literal": npy_member(b"[1, 2, 3]"),
    "an expression, not a literal": npy_member(
        b"{'descr': '<f8', 'fortran_order': False, 'shape': (3+4,), }"
    ),
    "wrong keys": npy_member(b"{'descr': '<f8', 'shape': (3,), }"),
    "negative size": npy_member(b"{'descr': '<f8', 'fortran_order': False, 'shape': (-3,), }"),
    "shape not a tuple": npy_member(b"{'descr': '<f8', 'fortran_order': False, 'shape': 'big', }"),
    "nested too deep": npy_member(b"{'descr': '<f8', 'fortran_order': False, 'shape': " + b"(" * 300 + b"}"),
    "binary garbage": npy_member(bytes(range(256)) * 4),
    "a version 3.0 header (never from np.savez)": b"\x93NUMPY\x03\x00" + npy_member(b"{}")[8:],
}
"""One ``observation.npy`` member each: the ``.npy`` headers a damaged or forged demonstration file can
hold. NumPy parses a header with ``ast.literal_eval`` and then ``tokenize``, so some of these raised
``tokenize.TokenError`` through every caller."""


@pytest.mark.parametrize("name", list(MALFORMED_HEADERS))
def test_a_malformed_npy_header_is_one_line_naming_the_file(tmp_path, capfd, name):
    from dh2_lite.demos.demo_file import DemoFileError, load_demonstrations

    path = tmp_path / "damaged.npz"
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("observation.npy", MALFORMED_HEADERS[name])
    err = refused(["replay-demos", "--file", path, "--out", tmp_path / "v.mp4"], capfd)
    assert f"'observation.npy' in {path} has a malformed array header" in err, err
    assert err.endswith("re-record it with python -m dh2_lite demos"), err
    refused([*TRAIN, "--algo", "dh2", "--demos", path, "--steps", "200", "--out", tmp_path / "r"], capfd)
    with pytest.raises(DemoFileError, match="malformed array header"):
        load_demonstrations(path)
    assert not (tmp_path / "r").exists() and not (tmp_path / "v.mp4").exists()


def test_a_huge_shape_in_a_wellformed_header_is_refused_by_its_size(tmp_path, capfd):
    path = tmp_path / "huge.npz"
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("observation.npy", npy_header((10**40,)) + bytes(80))
    err = refused(["replay-demos", "--file", path, "--out", tmp_path / "v.mp4"], capfd)
    assert "claims a (10000000000000000000000000000000000000000,) array" in err


def with_member_method(path: Path, method: int, flags: int = 0) -> Path:
    """A one-member ``.npz`` whose zip entry claims compression ``method`` and general-purpose ``flags``."""
    import struct

    buffer = io.BytesIO()
    np.save(buffer, np.zeros(10))
    archive_bytes = io.BytesIO()
    with zipfile.ZipFile(archive_bytes, "w") as archive:
        archive.writestr("observation.npy", buffer.getvalue())
    data = bytearray(archive_bytes.getvalue())
    struct.pack_into("<HH", data, 6, flags, method)  # the local header
    struct.pack_into("<HH", data, data.index(b"PK\x01\x02") + 8, flags, method)  # the central directory
    path.write_bytes(bytes(data))
    return path


@pytest.mark.parametrize(
    ("name", "method", "flags", "says"),
    [
        ("method 99 (AES)", 99, 0, "zip method 99"),
        ("method 9 (deflate64)", 9, 0, "zip method 9"),
        ("method 12 (bzip2)", 12, 0, "zip method 12"),
        ("encrypted", 0, 1, "is encrypted"),
    ],
)
def test_an_npz_member_numpy_did_not_write_is_one_line(tmp_path, capfd, name, method, flags, says):
    """Python's zipfile raised NotImplementedError (methods 9, 99) or RuntimeError (a password)."""
    path = with_member_method(tmp_path / "odd.npz", method, flags)
    err = refused(["replay-demos", "--file", path, "--out", tmp_path / "v.mp4"], capfd)
    assert says in err and str(path) in err, err
    refused([*TRAIN, "--algo", "dh2", "--demos", path, "--steps", "200", "--out", tmp_path / "r"], capfd)


def special_file(path: Path, kind: str) -> Path:
    """Make ``path`` a named pipe or a folder; ``"device"`` gives ``/dev/zero`` (it never ends)."""
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "folder":
        path.mkdir()
    else:
        return Path("/dev/zero")
    return path


SAYS = {"fifo": "is a named pipe (FIFO)", "folder": "is a folder", "device": "is a character device"}

SPECIAL_FILE_ARGUMENTS = {
    "train --demos": lambda f, t: [*TRAIN, "--algo", "dh2", "--demos", f, "--steps", "200", "--out", t / "r"],
    "replay-demos --file": lambda f, t: ["replay-demos", "--file", f, "--out", t / "v.mp4"],
    "eval --checkpoint (.pt)": lambda f, t: ["eval", "--checkpoint", f],
    "render --checkpoint (.pt)": lambda f, t: ["render", "--checkpoint", f, "--out", t / "v.mp4"],
    "demos --append --out": lambda f, t: (
        ["demos", "--env", "FetchReach-v4", "--episodes", "1", "--append"] + ["--no-progress", "--out", f]
    ),
    "render --out": lambda f, t: ["render", "--checkpoint", t / "missing.pt", "--out", f],
    "grade --csv": lambda f, t: ["grade", "--class", t, "--csv", f],
}
"""Where a file is expected, and the command that reads (or would read) it; ``f`` is the special file.
Each named pipe hung the command forever (it waits for a writer), or was called "no checkpoint"."""

SPECIAL_SUFFIX = {"demos --append --out": ".npz", "render --out": ".mp4", "grade --csv": ".csv"}


FOLDER_ALREADY_REFUSED = ("train --demos", "replay-demos --file", "eval --checkpoint (.pt)")
"""Where a folder was refused in one line already (``test_bad_input``)."""


@pytest.mark.timeout(60)
@pytest.mark.parametrize(
    ("name", "kind"),
    [
        (name, kind)
        for name in SPECIAL_FILE_ARGUMENTS
        for kind in ("fifo", "device", "folder")
        if not (kind == "folder" and name in FOLDER_ALREADY_REFUSED)
    ],
)
def test_a_pipe_device_or_folder_where_a_file_is_expected_is_one_line(tmp_path, capfd, name, kind):
    given = special_file(tmp_path / f"given{SPECIAL_SUFFIX.get(name, '.npz')}", kind)
    err = refused(SPECIAL_FILE_ARGUMENTS[name](given, tmp_path), capfd)
    assert f"{given} {SAYS[kind]}" in err, err
    assert not (tmp_path / "r").exists() and not (tmp_path / "v.mp4").exists()


@pytest.mark.timeout(60)
@pytest.mark.parametrize("kind", ["fifo", "folder"])
@pytest.mark.parametrize("part", [".json", ".safetensors"])
def test_a_pipe_or_folder_as_a_shipped_policy_is_one_line(tmp_path, capfd, kind, part):
    import shutil

    shipped = Path(__file__).resolve().parent.parent / "pretrained" / "FetchReach-v4-ddpg_her.json"
    for suffix in (".json", ".safetensors"):
        if suffix != part:
            shutil.copy(shipped.with_suffix(suffix), tmp_path / f"policy{suffix}")
    given = special_file(tmp_path / f"policy{part}", kind)
    err = refused(["eval", "--checkpoint", tmp_path / "policy.json", "--episodes", "1"], capfd)
    assert f"{given} {SAYS[kind]}" in err, err


@pytest.mark.timeout(120)
@pytest.mark.parametrize("kind", ["fifo", "folder"])
@pytest.mark.parametrize(
    "name", ["checkpoint.pt", "replay_buffer.pt", "replay_buffer.rank1.pt", "metrics.jsonl", "curve.png"]
)
def test_a_run_folder_with_a_pipe_or_folder_for_a_run_file_is_refused_before_training(
    run, tmp_path, capfd, name, kind
):
    """A named pipe hung the resume; a folder for metrics.jsonl or curve.png stopped the run at its first
    write, after the training, and a named train.lock failed with "Illegal seek"."""
    import shutil

    copy = tmp_path / "run"
    shutil.copytree(run, copy, ignore=shutil.ignore_patterns("train.lock"))
    (copy / name).unlink(missing_ok=True)
    special_file(copy / name, kind)
    before = sorted(path.name for path in copy.iterdir())
    checkpoint = (copy / "checkpoint.pt").read_bytes() if name != "checkpoint.pt" else None
    err = refused([*TRAIN, "--steps", "400", "--out", copy, "--resume"], capfd)
    assert f"{copy / name} {SAYS[kind]}, not a file a run writes" in err, err
    assert sorted(path.name for path in copy.iterdir()) == before
    if checkpoint is not None:
        assert (copy / "checkpoint.pt").read_bytes() == checkpoint


@pytest.mark.timeout(60)
def test_a_named_pipe_as_the_lock_file_is_one_line(run, tmp_path, capfd):
    import shutil

    copy = tmp_path / "run"
    shutil.copytree(run, copy, ignore=shutil.ignore_patterns("train.lock"))
    os.mkfifo(copy / "train.lock")
    err = refused([*TRAIN, "--steps", "400", "--out", copy, "--resume"], capfd)
    assert "train.lock is not a regular file" in err and "Illegal seek" not in err, err
    from dh2_lite.run.run_lock import RunLock

    with pytest.raises(Exception, match="is not a regular file"):
        RunLock(copy).__enter__()


@pytest.mark.timeout(60)
def test_a_fresh_run_into_a_folder_whose_metrics_csv_is_a_folder_trains_nothing(tmp_path, capfd):
    out = tmp_path / "r"
    (out / "metrics.csv").mkdir(parents=True)
    err = refused([*TRAIN, "--steps", "200", "--out", out], capfd)
    assert f"{out / 'metrics.csv'} is a folder, not a file a run writes" in err, err
    assert sorted(path.name for path in out.iterdir()) == ["metrics.csv"]


@pytest.mark.timeout(60)
def test_a_named_pipe_as_the_reproduction_table_is_one_line(tmp_path, capfd):
    results = tmp_path / "results"
    results.mkdir()
    os.mkfifo(results / "table1.json")
    arguments = ["reproduce", "--results", results, "--runs", tmp_path / "runs", "--tasks", "FetchReach-v4"]
    err = refused([*arguments, "--algos", "ddpg_her", "--presets", "smoke", "--seconds", "1"], capfd)
    assert f"{results / 'table1.json'} is a named pipe (FIFO)" in err, err


def edited_demos(change):
    """An edit of the reach demonstration arrays (a dict of them), saved as a new ``.npz``."""

    def make(arrays: dict[str, np.ndarray], path: Path) -> Path:
        arrays = {key: value.copy() for key, value in arrays.items()}
        change(arrays)
        np.savez(path, **arrays)
        return path

    return make


def no_episodes(arrays: dict[str, np.ndarray]) -> None:
    for key, value in arrays.items():
        if value.ndim >= 1:
            arrays[key] = value[:0]


def wider_actions(arrays: dict[str, np.ndarray]) -> None:
    arrays["action"] = np.concatenate([arrays["action"], arrays["action"][..., :1]], axis=-1)


HOSTILE_DEMOS = {
    "no episodes": (edited_demos(no_episodes), "holds no episodes"),
    "a negative seed": (edited_demos(lambda a: a["seed"].__setitem__(0, -1)), "'seed' of {path} holds -1"),
    "actions one value too wide": (edited_demos(wider_actions), "'action' in {path} has 5 values per step"),
}
"""Demonstration files whose arrays are well formed but cannot be replayed or learned from. Each gave a
traceback: the demonstration buffer's ValueError, gymnasium's negative seed, MuJoCo's "Action dimension
mismatch" (replay-demos)."""


@pytest.mark.parametrize("name", list(HOSTILE_DEMOS))
def test_demonstrations_that_cannot_be_replayed_or_learned_from(tmp_path, capfd, demo_arrays, name):
    make, says = HOSTILE_DEMOS[name]
    path = make(demo_arrays, tmp_path / "edited.npz")
    err = refused(["replay-demos", "--file", path, "--out", tmp_path / "v.mp4"], capfd)
    assert says.format(path=path) in err, err
    err = refused(
        [*TRAIN, "--algo", "dh2", "--demos", path, "--steps", "200", "--out", tmp_path / "r"], capfd
    )
    if name != "actions one value too wide":  # training names the task's sizes, not the file
        assert says.format(path=path) in err, err
    assert not (tmp_path / "r").exists() and not (tmp_path / "v.mp4").exists()


def test_demonstrations_with_no_episodes_in_memory_are_refused_before_training(tmp_path, reach_demos):
    from dh2_lite.errors import UserError
    from dh2_lite.run.request import TrainRequest
    from dh2_lite.run.training import train

    empty = reach_demos.subset([])
    request = TrainRequest("FetchReach-v4", "dh2", "smoke", steps=100, demos=empty, out_dir=tmp_path / "r")
    with pytest.raises(UserError, match=r"demos=\(in memory\) holds no episodes"):
        train(request, progress=False)
    assert not (tmp_path / "r").exists()


def test_a_snapshots_link_is_refused_before_a_copy_is_written_through_it(run, tmp_path, capfd):
    """``snapshots/`` as a link would put the run's copies wherever it points (issue 38)."""
    import shutil

    out, elsewhere = tmp_path / "run", tmp_path / "elsewhere"
    shutil.copytree(run, out)
    elsewhere.mkdir()
    shutil.rmtree(out / "snapshots", ignore_errors=True)
    (out / "snapshots").symlink_to(elsewhere, target_is_directory=True)
    arguments = ["train", "--env", "FetchReach-v4", "--algo", "ddpg_her", "--preset", "smoke"]
    arguments += ["--steps", "400", "--snapshot-every", "200", "--out", out, "--resume", "--no-progress"]
    error = refused(arguments, capfd)
    assert "snapshots is a link" in error and not any(elsewhere.iterdir()), error


@pytest.mark.parametrize("kind", ["fifo", "folder", "huge"])
def test_a_metrics_file_that_is_not_a_runs_is_one_line_and_never_hangs(tmp_path, kind):
    """``read_metrics`` is the one reader of ``metrics.jsonl`` (progress bars, the Table 1 driver,
    the benches): a pipe would wait for ever, a folder cannot be read, and a file past any run's size
    is refused before it is read into memory."""
    from dh2_lite.errors import UserError
    from dh2_lite.run.folder_layout import METRICS_LIMIT_BYTES, read_metrics

    path = tmp_path / "metrics.jsonl"
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "folder":
        path.mkdir()
    else:
        with open(path, "wb") as file:
            file.truncate(METRICS_LIMIT_BYTES + 1)  # sparse: costs no disk
    with pytest.raises(UserError) as error:
        read_metrics(tmp_path)
    assert "\n" not in str(error.value) and "metrics" in str(error.value), error.value
