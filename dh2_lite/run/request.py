"""What one training run is asked to do, as one frozen value checked once.

The command line (``train``), its ``--workers`` launcher and a notebook's
``train(TrainRequest(...))`` all build a ``TrainRequest``; ``check`` refuses
whatever cannot work before anything is made or written, and its messages
name the request's fields (``demos=FILE`` in a notebook, ``--demos FILE`` on
the command line: ``dh2_lite.errors``). The checkpoint records the request,
with the package versions that ran it, so a resumed run can refuse to become
another one.
"""

from __future__ import annotations

import dataclasses
import importlib.metadata
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from dh2_lite.checks import check_at_least, check_fraction, check_positive, check_seed
from dh2_lite.choices import check_choice
from dh2_lite.errors import UserError
from dh2_lite.rl.config import ALGORITHMS, DEMONSTRATION_ALGORITHMS, settings_for
from dh2_lite.run.overrides import apply_overrides
from dh2_lite.run.settings import TrainConfig, preset
from dh2_lite.tasks.envs import check_env_id

if TYPE_CHECKING:
    from dh2_lite.demos.demo_file import Demonstrations

RECORDED_PACKAGES = ("dh2-lite", "torch", "numpy", "gymnasium", "gymnasium-robotics", "mujoco")
"""The packages whose versions a checkpoint records: the ones a refusal may need to name."""


def package_versions() -> dict[str, str | None]:
    """``{"torch": "2.13.0+cpu", ...}`` for ``RECORDED_PACKAGES``, read without importing them."""
    versions: dict[str, str | None] = {}
    for name in RECORDED_PACKAGES:
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            versions[name] = None
    return versions


def default_device() -> str:
    """CUDA when present, the CPU otherwise."""
    import torch  # here, not at the top: a refused command answers without loading torch

    return "cuda" if torch.cuda.is_available() else "cpu"


@dataclass(frozen=True)
class TrainRequest:
    """One training run: which task and method, which settings, how long, where to.

    The budgets count the whole run, resumes included; the run stops at
    whichever comes first. Settings are a preset (``run.settings.PRESETS``) and
    the fields it changes (``overrides``, as ``train --set`` gives them).
    """

    env_id: str
    """A Fetch task (``FetchPush-v4``...) or ``BitFlipping-N``."""
    algo: str = "ddpg_her"
    """``ddpg``, ``ddpg_her``, ``dh2`` or ``dh2_bc`` (``rl.config.ALGORITHMS``)."""
    preset: str = "fast"
    """The named settings the run starts from: ``paper``, ``fast`` or ``smoke``."""
    overrides: Mapping[str, Any] = field(default_factory=dict)
    """Fields of the preset to replace, e.g. ``{"her_k": 8.0, "hidden_sizes": (64, 64)}``."""
    seconds: float | None = None
    """Wall-clock budget of the whole run."""
    steps: int | None = None
    """Environment-step budget of the whole run."""
    target_success: float | None = None
    """Stop once the test success rate reaches this (and, with ``confirm_episodes``, a second test
    confirms it)."""
    confirm_episodes: int | None = None
    """With ``target_success``: when a test reaches it, test the same policy again on this many
    further episodes (``run.collection.CONFIRM_SEED`` + i, apart from the tests' and the held-out
    ones) and stop only if that test reaches it too. The first test to cross a threshold is the
    luckiest of many noisy ones (a winner's curse); the confirmation is not chosen by crossing."""
    seed: int = 0
    """Seeds the episodes, the exploration and the networks' initial weights."""
    demos: str | Path | Demonstrations | None = None
    """For ``dh2``: a demonstration file, or ``Demonstrations`` already in memory."""
    out_dir: Path | None = None
    """The run's folder (checkpoints, metrics, curve); None writes nothing."""
    resume: bool = False
    """Continue the run saved in ``out_dir``."""
    device: str | None = None
    """``cpu``, ``cuda`` or ``cuda:N``; None picks CUDA when present."""
    demos_file: str | None = None
    """Set by ``check``: the file ``demos`` was read from (None for demonstrations handed over in
    memory), which the checkpoint records with the content's hash."""
    snapshot_every: int | None = None
    """Keep ``checkpoint.pt`` as it was every this many env steps, in ``out_dir/snapshots/``: a long
    run's later moments are not always its best, and a policy is chosen among them afterwards, on
    test episodes of their own (``bench/make_pretrained.py --from-run``). None keeps none."""

    def __post_init__(self) -> None:
        if self.out_dir is not None and not isinstance(self.out_dir, Path):
            object.__setattr__(self, "out_dir", Path(self.out_dir))
        object.__setattr__(self, "overrides", dict(self.overrides))

    def config(self) -> TrainConfig:
        """The preset with the overrides applied, checked (``TrainConfig.validate``), as ``algo``
        trains with it (``rl.config.settings_for``: ``dh2`` clones nothing)."""
        settings = apply_overrides(preset(self.preset), dict(self.overrides))
        return dataclasses.replace(settings, algorithm=settings_for(self.algo, settings.algorithm))

    @property
    def device_name(self) -> str:
        return self.device or default_device()

    def check(self) -> CheckedRequest:
        """Refuse, in one line, what cannot work; return the request checked, with its settings built
        and its demonstrations read (a ``CheckedRequest``, which ``check`` returns as it is).

        Nothing is made or written: a typo in the last argument costs nothing.
        The run folder is checked by ``run.run_folder.RunFolder`` once its lock is held.
        """
        if isinstance(self, CheckedRequest):
            return self
        check_env_id(self.env_id)
        check_choice("algorithm", self.algo, ALGORITHMS)
        if self.algo in DEMONSTRATION_ALGORITHMS and self.demos is None:
            raise UserError(
                f"[[algo {self.algo}]] learns from demonstrations: pass [[demos FILE]] (record one with "
                "python -m dh2_lite demos --env ENV --episodes 100 --out FILE)"
            )
        if self.algo not in DEMONSTRATION_ALGORITHMS and self.demos is not None:
            raise UserError(
                f"[[demos]] is only used by [[algo dh2]] and [[algo dh2_bc]], not {self.algo}; drop "
                "[[demos]] or use one of those"
            )
        if self.seconds is None and self.steps is None and self.target_success is None:
            raise UserError("give a budget: [[seconds S]], [[steps N]] or [[target_success X]]")
        check_positive("[[seconds]]", self.seconds)
        check_at_least("[[steps]]", self.steps, 1)
        check_at_least("[[snapshot_every]]", self.snapshot_every, 1)
        if self.snapshot_every is not None and self.out_dir is None:
            raise UserError("[[snapshot_every]] keeps copies in the run's folder: give [[out_dir]] too")
        check_fraction("[[target_success]]", self.target_success)
        check_at_least("[[confirm_episodes]]", self.confirm_episodes, 1, 10_000)
        if self.confirm_episodes is not None and self.target_success is None:
            raise UserError("[[confirm_episodes]] confirms a [[target_success]]: give that too")
        check_seed("[[seed]]", self.seed)
        settings = self.config()  # an unknown preset or a bad override, before anything is built
        if not self.resume:  # a resumed run keeps the settings it was started with: checked then
            check_confirmable(self.confirm_episodes, settings)
        _check_device(self.device)
        shown = str(self.demos) if isinstance(self.demos, (str, Path)) else self.demos_file
        values = {name.name: getattr(self, name.name) for name in dataclasses.fields(TrainRequest)}
        values.update(demos=self._read_demos(), demos_file=shown)
        return CheckedRequest(**values, settings=settings)

    def _read_demos(self) -> Demonstrations | None:
        demos = self.demos
        if isinstance(demos, (str, Path)):
            from dh2_lite.demos.demo_file import load_demonstrations

            demos = load_demonstrations(demos, env_id=self.env_id)
        if demos is not None and demos.num_episodes == 0:  # the demo buffer would refuse it, in a traceback
            from dh2_lite.demos.demo_file import NO_EPISODES

            shown = self.demos if isinstance(self.demos, (str, Path)) else "(in memory)"
            raise UserError(f"[[demos {shown}]] holds no episodes to learn from; {NO_EPISODES}")
        return demos

    def to_dict(self) -> dict:
        """The request as JSON-able values, for the checkpoint: the demonstrations by the file they
        were read from (or their size, when handed over in memory) and, once read, ``demos_sha256``,
        the hash of their content (``demos.provenance``)."""
        demos, fingerprint = self.demos, None
        if demos is not None and not isinstance(demos, (str, Path)):
            from dh2_lite.demos.provenance import content_sha256

            fingerprint = content_sha256(demos)
            demos = self.demos_file or f"{demos.num_episodes} episodes in memory"
        values = {name.name: getattr(self, name.name) for name in dataclasses.fields(self)}
        values.update(
            demos=None if demos is None else str(demos),
            demos_sha256=fingerprint,
            out_dir=None,
            overrides=dict(self.overrides),
        )
        del values["demos_file"]  # said by "demos"
        values.pop("settings", None)  # a checked request's: the checkpoint keeps them as "config"
        values["overrides"] = {
            key: list(value) if isinstance(value, tuple) else value for key, value in self.overrides.items()
        }
        if self.seconds is not None and not math.isfinite(self.seconds):
            values["seconds"] = None
        return values


@dataclass(frozen=True)
class CheckedRequest(TrainRequest):
    """A ``TrainRequest`` that ``check`` accepted: its settings built once (``config()`` returns them)
    and its demonstrations read. ``train`` takes it as it is; build one with ``TrainRequest.check``."""

    settings: TrainConfig | None = None
    """The preset with the overrides applied, as ``algo`` trains with it."""

    def config(self) -> TrainConfig:
        """The settings ``check`` built (not built again)."""
        assert self.settings is not None, "a CheckedRequest comes from TrainRequest.check"
        return self.settings


def _check_device(device: str | None) -> None:
    if device is None:
        return
    if device != "cpu" and not re.fullmatch(r"cuda(:\d+)?", device):
        raise UserError(f"[[device]] must be cpu or cuda (or cuda:N), got {device!r}")
    import torch

    if device.startswith("cuda") and not torch.cuda.is_available():
        raise UserError(
            f"[[device {device}]]: this machine has no GPU that torch can use; use [[device cpu]]"
        )


def check_confirmable(confirm_episodes: int | None, settings: TrainConfig) -> None:
    """Refuse a confirmation test with the pipelined loop, whose policy has moved on when a test
    comes back: a fresh run's settings are checked in ``check``, a resumed run's once they are read."""
    if confirm_episodes is not None and settings.loop.pipelined:
        raise UserError(
            "[[confirm_episodes]] tests the policy that reached the target, which the pipelined "
            "loop has moved past when its test comes back: add the override pipelined=false"
        )
