"""What a checkpoint keeps of a run besides its tensors, as one typed, frozen value.

``TrainingRun`` writes a ``RunRecord`` into every checkpoint (``to_dict``: plain JSON values)
and a resumed run reads one back (``from_dict``), so the fields a run saves and the fields it
reads are one list, with their types, instead of string keys spelt in several modules.
``from_dict`` is also the migration: a checkpoint written by an older dh2_lite (no
``pending_test_row``, no ``overrides``, no ``request``, an algorithm under its old name, a
config without today's newer fields, or one flat config from before the settings were split in
two: ``run.settings.TrainConfig.from_dict``) reads as today's record; ``tests/fixtures`` keeps the
record of a run written on 22 December 2026, and a whole run of that day, which every later version
must still read.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from dh2_lite.rl.config import algorithm_of
from dh2_lite.rl.dimensions import EnvDimensions
from dh2_lite.run.settings import TrainConfig


@dataclass(frozen=True)
class RunRecord:
    """One saved moment of a run, without its tensors (the agent, the buffer, torch's generator)."""

    env_id: str
    algo: str
    """Today's name of the method (``rl.config.ALGORITHMS``), older names migrated."""
    seed: int
    config: TrainConfig
    """The settings the run trains with, the algorithm's and the loop's; on resume these win over the
    request's preset."""
    dimensions: EnvDimensions
    history: list[dict]
    """One row per test, as ``metrics.jsonl`` holds them."""
    env_steps: int
    episodes: int
    wall_seconds: float
    numpy_rng: dict[str, Any]
    """The run's NumPy generator state (``bit_generator.state``)."""
    overrides: dict[str, Any] = field(default_factory=dict)
    """The fields of the preset the run was started with changed (``train --set``)."""
    request: dict[str, Any] = field(default_factory=dict)
    """``TrainRequest.to_dict``: what it was asked, with its demonstrations' file and hash."""
    versions: dict[str, str | None] = field(default_factory=dict)
    """The packages that wrote it (``request.package_versions``), for a refusal to name."""
    pending_test_row: dict | None = None
    """The pipelined loop's test in flight: the row it will log (its policy is in the tensors)."""

    @property
    def demos_sha256(self) -> str | None:
        """The hash of the demonstrations it learnt from (``demos.provenance``), if it kept one."""
        return self.request.get("demos_sha256")

    def to_dict(self) -> dict[str, Any]:
        """JSON values, as the checkpoint stores them."""
        return {
            "env_id": self.env_id,
            "algo": self.algo,
            "seed": self.seed,
            "request": self.request,
            "versions": self.versions,
            "config": self.config.to_dict(),
            "overrides": self.overrides,
            "dimensions": vars(self.dimensions),
            "history": self.history,
            "env_steps": self.env_steps,
            "episodes": self.episodes,
            "wall_seconds": self.wall_seconds,
            "numpy_rng": self.numpy_rng,
            "pending_test_row": self.pending_test_row,
        }

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> RunRecord:
        """The record of ``values`` (``to_dict``'s, or an older dh2_lite's); ``KeyError`` or
        ``TypeError`` for one that lacks what a run cannot resume without."""
        config = TrainConfig.from_dict(values["config"])
        return cls(
            env_id=values["env_id"],
            algo=algorithm_of(values["algo"], values["config"]),
            seed=int(values.get("seed", values.get("request", {}).get("seed", 0))),
            config=config,
            dimensions=EnvDimensions(**values["dimensions"]),
            history=list(values["history"]),
            env_steps=int(values["env_steps"]),
            episodes=int(values["episodes"]),
            wall_seconds=float(values["wall_seconds"]),
            numpy_rng=values["numpy_rng"],
            overrides=dict(values.get("overrides") or {}),
            request=dict(values.get("request") or {}),
            versions=dict(values.get("versions") or {}),
            pending_test_row=values.get("pending_test_row"),
        )
