"""Trained policies that ship with the course: the actor and its normalisers, as safetensors plus JSON.

A teacher with a projector should not have to train for twenty minutes before
showing anything, so ``pretrained/`` holds, per task and algorithm, the one
thing a trained agent needs to act: the actor μ and the two input normalisers.
Each policy is two files, side by side:

* ``pretrained/<env_id>-<algo>.safetensors``: the actor's weights (float16, to
  keep the repository small) and the normalisers' running sums. safetensors
  holds tensors only, so loading it runs no code (no pickle);
* ``pretrained/<env_id>-<algo>.json``: what the policy is (env, algo, preset,
  seed, the training config), how it was made (env steps, wall time, the
  command that reproduces it) and how good it was (the success rate measured
  on fresh episodes with these very float16 weights). Its ``config`` is
  ``run.settings.TrainConfig``'s dict (the algorithm's settings, which the
  policy is built from, and the loop's it was trained with); the policies
  shipped before the settings were split keep one flat dict, which loads too.

``load_policy`` checks both files and says in one line, naming the file, what
is wrong with a damaged or hand-edited one.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import torch

from dh2_lite.atomic_files import atomic_write_bytes
from dh2_lite.checks import check_regular_file
from dh2_lite.errors import UserError, first_line
from dh2_lite.json_output import to_json
from dh2_lite.rl.agent import DDPGAgent
from dh2_lite.rl.config import algorithm_of
from dh2_lite.run.checkpoint import check_finite, check_run_description
from dh2_lite.run.settings import TrainConfig
from dh2_lite.shipped_files import POLICY_FOLDER, shipped_root

FORMAT_VERSION = 1

REQUIRED_FIELDS: dict[str, type | tuple[type, ...]] = {
    "format_version": int,
    "env_id": str,
    "algo": str,
    "preset": str,
    "seed": int,
    "env_steps": int,
    "wall_seconds": (int, float),
    "success_rate": (int, float),
    "success_episodes": int,
    "command": str,
    "config": dict,
    "dimensions": dict,
    "normalizer_counts": dict,
}
"""Every field a shipped policy's JSON must hold, with its type."""

RANGE_FIELDS = ("selection_seeds", "selection_success", "report_seeds")
"""How a shipped policy was chosen and how it is reported, when its JSON says (every policy shipped
since the Table 1 issue): the test episodes it was chosen on, ``selection_seeds`` ``[first, end)``,
and its success there; the disjoint episodes ``report_seeds`` that give ``success_rate``. A policy
chosen as the best on the episodes that then report it overstates itself."""

NORMALIZERS = ("observation_normalizer", "goal_normalizer")
"""The agent's two input normalisers, whose sums and counts ship with the actor."""

RESTORE = "restore it with git checkout"


def pretrained_dir() -> Path:
    """``<repo>/pretrained``, or its copy inside an installed wheel: where the shipped policies live."""
    return shipped_root() / POLICY_FOLDER


def shipped_policy(env_id: str, algo: str) -> Path:
    """The JSON file of the shipped ``algo`` policy for ``env_id`` (it may not exist)."""
    return pretrained_dir() / f"{env_id}-{algo}.json"


def is_policy_file(path: str | os.PathLike) -> bool:
    """Whether ``path`` names a shipped policy (its ``.json`` or its ``.safetensors``) rather than a run."""
    return Path(path).suffix in (".json", ".safetensors")


def export_policy(agent: DDPGAgent, metadata: dict, path: str | os.PathLike) -> Path:
    """Write ``agent``'s actor and normalisers to ``path`` (``.json``) and its ``.safetensors`` twin.

    ``metadata`` gives the descriptive fields of ``REQUIRED_FIELDS`` (env_id,
    algo, preset, seed, env_steps, wall_seconds, success_rate,
    success_episodes, command) and, optionally, the run's ``config`` (a checkpoint's, either
    form), whose loop settings the JSON records; the rest is taken from the agent, the
    algorithm's settings among it.
    """
    from safetensors.torch import save

    json_path = Path(path).with_suffix(".json")
    tensors = {  # float weights as float16; integer buffers (batch norm's counter) keep their type
        f"actor.{name}": value.detach().to(torch.float16) if value.dtype.is_floating_point else value
        for name, value in agent.actor.state_dict().items()
    }
    counts = {}
    for name in NORMALIZERS:
        normalizer = getattr(agent, name)
        tensors[f"{name}.sum"] = torch.as_tensor(normalizer.sum)
        tensors[f"{name}.sum_of_squares"] = torch.as_tensor(normalizer.sum_of_squares)
        counts[name] = int(normalizer.count)
    description = {
        "format_version": FORMAT_VERSION,
        **{key: metadata[key] for key in REQUIRED_FIELDS if key in metadata},
        **{key: metadata[key] for key in RANGE_FIELDS if key in metadata},
        "config": _policy_settings(agent, metadata.get("config")),
        "dimensions": vars(agent.dimensions),
        "normalizer_counts": counts,
    }
    missing = sorted(set(REQUIRED_FIELDS) - set(description))
    if missing:
        raise ValueError(f"export_policy needs metadata fields {missing}")
    atomic_write_bytes(
        json_path.with_suffix(".safetensors"), save({k: v.contiguous() for k, v in tensors.items()})
    )
    atomic_write_bytes(json_path, (to_json(description, indent=1) + "\n").encode())
    return json_path


def _policy_settings(agent: DDPGAgent, run_config: dict | None) -> dict:
    """The ``config`` a policy's JSON keeps: the agent's algorithm settings, with the loop's of the run
    that trained it when ``run_config`` (its saved settings) is given; the algorithm's alone if not."""
    if run_config is None:
        return {"algorithm": agent.config.to_dict()}
    return TrainConfig(agent.config, TrainConfig.from_dict(run_config).loop).to_dict()


def read_description(json_path: Path) -> dict:
    """A shipped policy's JSON, checked field by field (one line naming the file for any damage),
    without loading its weights."""
    check_regular_file(json_path, "a shipped policy", "pass a pretrained/ENV-ALGO.json file")
    if not json_path.is_file():
        raise UserError(f"no shipped policy at {json_path}; see pretrained/ for the ones that exist")
    try:
        description = json.loads(json_path.read_text())
    except RecursionError:
        raise UserError(f"{json_path} nests its JSON too deep to read; {RESTORE}") from None
    except (OSError, UnicodeDecodeError, ValueError) as error:
        detail = first_line(error)
        raise UserError(f"{json_path} is not valid JSON ({detail}); restore it with git checkout") from None
    if not isinstance(description, dict):
        raise UserError(f"{json_path} must hold one JSON object; restore it with git checkout")
    for key, kind in REQUIRED_FIELDS.items():
        if key not in description:
            raise UserError(f"{json_path} lacks the field '{key}'; restore it with git checkout")
        if not isinstance(description[key], kind) or isinstance(description[key], bool) != (kind is bool):
            raise UserError(f"{json_path}: field '{key}' has the wrong type; restore it with git checkout")
    if description["format_version"] != FORMAT_VERSION:
        raise UserError(f"{json_path} has format {description['format_version']}, not {FORMAT_VERSION}")
    if not 0.0 <= description["success_rate"] <= 1.0:
        raise UserError(f"{json_path}: success_rate must lie in [0, 1]; restore it with git checkout")
    return description


def load_policy(path: str | os.PathLike, device: str = "cpu") -> tuple[DDPGAgent, dict]:
    """(agent that can ``act``, description) from a shipped policy's ``.json`` or ``.safetensors``.

    The agent's critic is untrained (it is not shipped): use the result to act,
    evaluate and render, not to continue training.
    """
    from safetensors import SafetensorError
    from safetensors.torch import load

    json_path = Path(path).with_suffix(".json")
    weights_path = json_path.with_suffix(".safetensors")
    description = read_description(json_path)
    # Every size is checked before anything is built: a 1 kB JSON must not allocate gigabytes.
    dimensions, config = check_run_description(
        description["env_id"], description["dimensions"], description["config"], json_path, RESTORE
    )
    description["algo"] = algorithm_of(description["algo"], description["config"])
    counts = description["normalizer_counts"]
    for name in NORMALIZERS:
        count = counts.get(name)
        if not isinstance(count, int) or isinstance(count, bool) or count < 0:
            raise UserError(
                f"{json_path}: normalizer_counts.{name} must be a whole number of 0 or more, "
                f"got {count!r}; {RESTORE}"
            )
    check_regular_file(weights_path, "a shipped policy's weights", RESTORE)
    if not weights_path.is_file():
        raise UserError(f"{weights_path} is missing: a shipped policy is a .json and its .safetensors")
    try:
        tensors = load(weights_path.read_bytes())
    except (SafetensorError, OSError, ValueError) as error:
        raise UserError(f"{weights_path} is not a readable safetensors file ({error}); restore it") from None
    check_finite(tensors, weights_path, RESTORE)
    try:
        agent = DDPGAgent(dimensions, config.algorithm, device, learns=False)  # to play: no optimizers
    except (TypeError, ValueError) as error:
        raise UserError(f"{json_path}: its config or dimensions do not fit ({error}); restore it") from None
    try:
        actor_state = {
            key[len("actor.") :]: value for key, value in tensors.items() if key.startswith("actor.")
        }
        reference = agent.actor.state_dict()
        for name, value in actor_state.items():
            if name in reference and reference[name].dtype.is_floating_point:
                actor_state[name] = value.to(reference[name].dtype)
        agent.actor.load_state_dict(actor_state)
        for name in NORMALIZERS:
            normalizer = getattr(agent, name)
            state = normalizer.state_dict()
            state["sum"] = tensors[f"{name}.sum"].numpy()
            state["sum_of_squares"] = tensors[f"{name}.sum_of_squares"].numpy()
            state["count"] = counts[name]
            if state["sum"].shape != (normalizer.size,) or state["sum_of_squares"].shape != (
                normalizer.size,
            ):
                raise ValueError(f"{name} statistics have the wrong size")
            normalizer.load_state_dict(state)
    except (KeyError, RuntimeError, ValueError) as error:
        detail = first_line(error)
        raise UserError(f"{weights_path} does not match {json_path.name} ({detail}); restore both") from None
    agent.actor.eval()
    return agent, description
