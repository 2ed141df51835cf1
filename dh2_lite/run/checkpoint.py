"""Saving and loading runs safely.

* **Atomic**: a file is written to a temporary name beside its target and then
  renamed over it (``os.replace``, see ``dh2_lite.atomic_files``), so a run
  killed mid-write leaves the previous checkpoint intact, never half a file.
* **No unpickling of arbitrary objects**: checkpoints hold only tensors and
  plain Python values, loaded with ``torch.load(weights_only=True)``, whose
  restricted unpickler refuses any other object.
* **Recognised, not guessed**: a file that is not a checkpoint (a text file,
  a demonstration ``.npz``, a run's replay buffer, a bare weights file) is
  named as what it is, in one line.
* **Checked before anything is built**: the task, sizes and settings a file
  records (``check_run_description``), every tensor finite (``check_finite``,
  which ``pretrained`` uses too), a replay buffer's ring within its capacity
  (``check_buffer_slots``); a few edited bytes cost one line, not gigabytes.

A run directory holds two files, each complete in itself:

=================== =============================================== ========================
file                holds                                           written
=================== =============================================== ========================
``checkpoint.pt``   agent (networks, optimisers, normalisers),      at every evaluation
                    counters, config, history, random states
``replay_buffer.pt`` the replay buffer *and* a copy of everything   on its own schedule
                    ``checkpoint.pt`` held at the same moment:      (``training.py``)
                    a consistent pair in one file
=================== =============================================== ========================

``eval`` and ``render`` read ``checkpoint.pt``; ``--resume`` reads
``replay_buffer.pt`` when there is one (``checkpoint.pt`` with an empty buffer
when not), so a resumed run never pairs an agent with a buffer of another
moment (``run_folder.RunFolder.resume_point``). What besides tensors either
file keeps is a ``run_record.RunRecord``; the file names are ``folder_layout``'s.
"""

from __future__ import annotations

import dataclasses
import json
import math
import numbers
import zipfile
from pathlib import Path
from typing import Any, BinaryIO, cast

import numpy as np
import torch

from dh2_lite import atomic_files
from dh2_lite.checks import check_regular_file
from dh2_lite.errors import UserError, first_line
from dh2_lite.json_output import to_json
from dh2_lite.rl.dimensions import EnvDimensions
from dh2_lite.rl.replay_buffer import EPISODE_KEYS
from dh2_lite.rl.tensor_dicts import arrays_to_tensors, tensors_to_arrays
from dh2_lite.run.settings import TrainConfig
from dh2_lite.tasks.envs import check_env_id

CHECKPOINT_VERSION = 1
REPLAY_BUFFER_VERSION = 2
"""Version 2 holds the agent beside the buffer; version 1 files (older runs) held the buffer alone."""

METADATA_KEYS = ("env_id", "algo", "config", "dimensions", "history", "env_steps")
"""Keys every checkpoint's metadata has; a file without them was not written by ``train``."""

TRAIN_HINT = "train one with python -m dh2_lite train ... --out DIR (it writes DIR/checkpoint.pt)"

MAX_DIMENSION = 10_000
"""The largest size a saved agent may record (observation, goal, action, horizon): the Fetch tasks'
are at most 50, a ``BitFlipping-N`` toy's at most N = 1,000."""

FINITE_CHUNK = 1 << 22
"""Values checked for NaN and infinity at a time: a replay buffer's arrays are checked in pieces,
never copied whole."""


def save_torch(obj: dict, path: Path) -> None:
    """``torch.save`` straight into a temporary file beside ``path``, then renamed onto it (atomic).

    Not through memory first: a replay buffer of 1 M transitions is ~150 MB.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_files.atomic_path(path) as temporary, open(temporary, "xb") as file:
        writes = atomic_files.WriteErrors(file)
        try:
            torch.save(obj, cast(BinaryIO, writes))  # it calls write and flush only
        except RuntimeError:
            if writes.error is not None:  # the OSError torch's own message hides (a full disk?)
                raise writes.error from None
            raise


def foreign_kind(path: Path) -> str | None:
    """What ``path`` is when it is plainly not a PyTorch file (``"a text file"``...), else None.

    Read from its first bytes and, for zip archives, its list of members
    (``torch.save`` writes a zip holding ``.../data.pkl``; ``np.savez`` one of ``.npy`` members).
    """
    with open(path, "rb") as file:
        head = file.read(4096)
    if not head:
        return "an empty file"
    if head.startswith(b"\x80"):
        return None  # a pickle: torch.load(weights_only=True) decides, without running it
    if head.startswith(b"PK\x03\x04"):
        try:
            with zipfile.ZipFile(path) as archive:
                names = archive.namelist()
        except (zipfile.BadZipFile, OSError, ValueError):
            return None  # a damaged zip: torch.load says so
        if any(name.endswith("data.pkl") for name in names):
            return None
        if names and all(name.endswith(".npy") for name in names):
            return "a NumPy .npz archive (demonstrations? watch them with python -m dh2_lite replay-demos)"
        return "a zip archive that PyTorch did not write"
    if head.startswith(b"\x93NUMPY"):
        return "a NumPy .npy array"
    if b"\x00" not in head:
        try:
            head.decode("utf-8")
            return "a text file"
        except UnicodeDecodeError:
            pass
    return "a file of unknown format"


def load_torch(path: Path, what: str = "checkpoint") -> object:
    """``torch.load(weights_only=True)`` with one-line errors for missing, foreign or damaged files."""
    path = Path(path)
    if path.is_dir():
        raise UserError(f"{path} is a folder, not a {what}; pass the file, e.g. {path / 'checkpoint.pt'}")
    check_regular_file(path, f"a {what}", TRAIN_HINT)
    if not path.is_file():
        raise UserError(f"no {what} at {path}; {TRAIN_HINT}")
    kind = foreign_kind(path)
    if kind is not None:
        raise UserError(f"{path} is {kind}, not a dh2_lite {what}; {TRAIN_HINT}")
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as error:  # torch raises several types for damaged or foreign files
        raise UserError(
            f"{path} is not a readable dh2_lite {what} (damaged, truncated, or holding objects we "
            f"refuse to unpickle): {first_line(error, 200)}"
        ) from None


def save_checkpoint(path: Path, agent_state: dict, metadata: dict) -> None:
    """Write ``checkpoint.pt``: the agent's tensors plus JSON metadata (config, env, history...)."""
    save_torch(
        {"version": CHECKPOINT_VERSION, "agent": agent_state, "metadata_json": to_json(metadata)}, path
    )


def save_replay_buffer(path: Path, buffer_state: dict, agent_state: dict, metadata: dict) -> None:
    """Write ``replay_buffer.pt``: the buffer with the agent and metadata of the same moment."""
    save_torch(
        {
            "version": REPLAY_BUFFER_VERSION,
            "buffer": arrays_to_tensors(buffer_state),
            "agent": agent_state,
            "metadata_json": to_json(metadata),
        },
        path,
    )


def _metadata(content: dict, path: Path) -> dict:
    """The checked metadata dict of a loaded checkpoint or replay buffer."""
    try:
        metadata = json.loads(content["metadata_json"])
    except (KeyError, TypeError, ValueError, RecursionError):  # RecursionError: JSON nested too deep
        metadata = None
    types = (str, str, dict, dict, list, int)
    if not isinstance(metadata, dict) or any(
        not isinstance(metadata.get(key), kind) for key, kind in zip(METADATA_KEYS, types)
    ):
        raise UserError(f"{path} has no readable run description (damaged or hand-made); {TRAIN_HINT}")
    check_run_description(metadata["env_id"], metadata["dimensions"], metadata["config"], path)
    return metadata


def check_run_description(
    env_id: object, dimensions: object, config: object, path: Path, advice: str = "retrain it"
) -> tuple[EnvDimensions, TrainConfig]:
    """The sizes and settings a saved agent records, checked before any env or network is made.

    A few edited bytes must not cost gigabytes: ``BitFlipping-400000000`` as the task, a width
    of 8,000 or a negative one (``TrainConfig.validate``), a size of 10⁷ are each refused in one
    line naming ``path``. Returns the dimensions and the config (an agent is built from its
    ``algorithm``), in either form ``TrainConfig.from_dict`` reads.
    """
    try:
        if not isinstance(env_id, str):
            raise UserError(f"the task {env_id!r} is not an env id")
        check_env_id(env_id)
        names = [field.name for field in dataclasses.fields(EnvDimensions)]
        if not isinstance(dimensions, dict) or sorted(dimensions) != sorted(names):
            raise UserError(f"its sizes must be exactly {', '.join(names)}")
        for name in names:
            value = dimensions[name]
            if not _whole(value) or not 1 <= value <= MAX_DIMENSION:
                raise UserError(
                    f"size {name} must be a whole number from 1 to {MAX_DIMENSION}, got {value!r}"
                )
        if not isinstance(config, dict):
            raise UserError("its config is not a JSON object")
        try:
            settings = TrainConfig.from_dict(config)
        except TypeError as error:  # e.g. hidden_sizes that is not a list
            raise UserError(f"its config does not fit ({first_line(error)})") from None
        settings.validate()
    except UserError as error:
        raise UserError(f"{path} is refused before anything is built: {error}; {advice}") from None
    return EnvDimensions(**dimensions), settings


def _whole(value: object) -> bool:
    """An int (not a bool), or a 0-d integer array or tensor."""
    if isinstance(value, (np.ndarray, torch.Tensor)) and value.ndim == 0:
        value = value.item()
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def _all_finite(value: object) -> bool:
    """Whether ``value`` (a tensor, an array or a float; anything else passes) holds no NaN or inf."""
    if isinstance(value, torch.Tensor):
        if not value.is_floating_point() and not value.is_complex():
            return True
        flat = value.detach().reshape(-1)
        return all(
            bool(torch.isfinite(flat[start : start + FINITE_CHUNK]).all())
            for start in range(0, flat.numel(), FINITE_CHUNK)
        )
    if isinstance(value, np.ndarray):
        if not np.issubdtype(value.dtype, np.inexact):
            return True
        values = value.reshape(-1)
        return all(
            bool(np.isfinite(values[start : start + FINITE_CHUNK]).all())
            for start in range(0, values.size, FINITE_CHUNK)
        )
    if isinstance(value, float):
        return math.isfinite(value)
    return True


def check_finite(
    content: object,
    path: Path,
    advice: str = "the run diverged, or the file is damaged or was edited: retrain it",
) -> None:
    """Refuse, in one line naming ``path`` and the entry, any NaN or infinity in what a file held.

    The one check every loader makes (``load_checkpoint``, ``load_replay_buffer``,
    ``pretrained.load_policy``): every tensor, array and float in ``content``, nested in dicts
    and lists (network weights, optimiser moments, normaliser sums, replay buffer arrays).
    Normaliser counts must be whole numbers of 0 or more. A container seen twice is checked
    once, so shared references cannot make the walk explode.
    """
    seen: set[int] = set()
    stack: list[tuple[str, object]] = [("", content)]
    while stack:
        name, value = stack.pop()
        if isinstance(value, (dict, list, tuple)):
            if id(value) in seen:
                continue
            seen.add(id(value))
            items = value.items() if isinstance(value, dict) else enumerate(value)
            named = [(f"{name}.{key}" if name else str(key), item) for key, item in items]
            stack.extend(reversed(named))  # depth first, in the file's order
            if isinstance(value, dict) and name.endswith("normalizer") and "count" in value:
                count = value["count"]
                if not _whole(count) or count < 0:
                    raise UserError(
                        f"{path}: {name}.count must be a whole number of 0 or more, got {count!r}; {advice}"
                    )
        elif not _all_finite(value):
            raise UserError(
                f"{path}: {name or 'its content'} is not finite (it holds NaN or infinity); {advice}"
            )


def _buffer_advice(path: Path) -> str:
    return f"the file is damaged or was edited: remove {path.name} to resume from checkpoint.pt"


def check_buffer_slots(buffer_state: dict, metadata: dict | None, path: Path) -> None:
    """The replay buffer's arrays hold the same number of episodes, within its capacity, and its
    ``next_slot`` lies where the ring would write next (``EpisodeReplayBuffer.add_episodes``).

    The capacity is the one the run's recorded config gives (``metadata``); a version 1 file has
    none, and is checked against its own episodes only.
    """
    advice = _buffer_advice(path)
    counts = {
        key: int(value.shape[0])
        for key, value in buffer_state.items()
        if key in EPISODE_KEYS and isinstance(value, (np.ndarray, torch.Tensor)) and value.ndim >= 1
    }
    if len(set(counts.values())) > 1:
        raise UserError(f"{path}: its arrays hold different numbers of episodes ({counts}); {advice}")
    count = next(iter(counts.values()), 0)
    next_slot: Any = buffer_state.get("next_slot")
    if not _whole(next_slot) or not 0 <= next_slot <= count:
        raise UserError(f"{path}: next_slot {next_slot!r} lies outside its {count} stored episodes; {advice}")
    if metadata is None:
        return
    config = TrainConfig.from_dict(metadata["config"])  # checked by _metadata
    capacity = max(1, config.algorithm.buffer_size // metadata["dimensions"]["horizon"])
    if count > capacity:
        raise UserError(f"{path} holds {count} episodes, more than its capacity of {capacity}; {advice}")
    if next_slot >= capacity or (count < capacity and next_slot != count):
        raise UserError(
            f"{path}: next_slot {next_slot} is not where a ring of {capacity} episodes holding {count} "
            f"writes next; {advice}"
        )


def describe_torch_content(content: object) -> str:
    """What a loaded PyTorch file is, in words (for refusing the wrong kind)."""
    if isinstance(content, dict) and content.get("version") == CHECKPOINT_VERSION and "agent" in content:
        return "a dh2_lite checkpoint"
    if isinstance(content, dict) and ("buffer" in content or "next_slot" in content):
        return "a run's replay buffer (what --resume reads), not its checkpoint; pass checkpoint.pt beside it"
    if isinstance(content, dict) and content and all(isinstance(v, torch.Tensor) for v in content.values()):
        return "bare network weights (a state_dict, as in a pretrained/ download), not a run's checkpoint"
    return f"a PyTorch file holding a {type(content).__name__}, not a dh2_lite checkpoint"


def load_checkpoint(path: Path) -> tuple[dict, dict]:
    """Read ``checkpoint.pt`` → (agent state dict, metadata dict)."""
    content = load_torch(path)
    kind = describe_torch_content(content)
    if kind != "a dh2_lite checkpoint" or not isinstance(content, dict):
        raise UserError(
            f"{path} is {kind}"
            + ("" if "checkpoint.pt" in kind else "; point --checkpoint at DIR/checkpoint.pt of a run")
        )
    if not isinstance(content["agent"], dict):
        raise UserError(f"{path} holds no agent state (damaged or hand-made); {TRAIN_HINT}")
    metadata = _metadata(content, path)
    check_finite(content["agent"], path)
    return content["agent"], metadata


def load_replay_buffer(path: Path) -> tuple[dict, dict | None, dict | None]:
    """Read ``replay_buffer.pt`` → (buffer state, agent state, metadata).

    Agent and metadata are None for a version 1 file, written by an older
    dh2_lite together with its ``checkpoint.pt``, which then pairs with it.
    """
    content = load_torch(path, what="replay buffer")
    if not isinstance(content, dict):
        raise UserError(f"{path} is {describe_torch_content(content)}, not a run's replay buffer")
    if "next_slot" in content and "action" in content:  # version 1: the buffer's state dict itself
        check_finite(content, path, _buffer_advice(path))
        check_buffer_slots(content, None, path)
        return tensors_to_arrays(content), None, None
    if content.get("version") != REPLAY_BUFFER_VERSION or not isinstance(content.get("buffer"), dict):
        raise UserError(f"{path} is {describe_torch_content(content)}, not a run's replay buffer")
    if not isinstance(content.get("agent"), dict):
        raise UserError(f"{path} holds no agent state (damaged or hand-made); {_buffer_advice(path)}")
    metadata = _metadata(content, path)
    check_finite({"buffer": content["buffer"], "agent": content["agent"]}, path, _buffer_advice(path))
    check_buffer_slots(content["buffer"], metadata, path)
    return tensors_to_arrays(content["buffer"]), content["agent"], metadata
