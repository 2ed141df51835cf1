"""The loop's and the system's settings: how many episodes a cycle plays, how many updates follow,
how often the run tests, how many threads torch takes, and whether a second process plays the
episodes, in one frozen dataclass, ``LoopConfig``.

The algorithm never reads them (``rl/`` does not import ``run/``): they are the training loop's
(``run.training_run``, ``run.collection``, ``run.collector``). ``run.settings.TrainConfig`` composes
them with the algorithm's (``rl.config.AlgorithmConfig``); ``LoopConfig.from_text`` reads one field
from text (``train --set pipelined=false``, routed here by ``run.overrides``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from dh2_lite.rl import config_fields

INT_RANGES: dict[str, tuple[int, int | None]] = {
    "episodes_per_cycle": (1, 256),
    "updates_per_cycle": (1, 100_000),
    "cycles_per_epoch": (1, 100_000),
    "eval_episodes": (1, 10_000),
    "torch_threads": (1, 256),
}
"""The whole-number fields' accepted ranges, [low, high]. Each upper bound is far past any setting the
course trains with, and keeps that field's own cost within a 2-core laptop: 256 environments step
side by side, and a typo is refused in one line instead of starting a run that never ends."""

BOOL_FIELDS = ("updates_times_workers", "pipelined")
"""The true-or-false fields."""


@dataclass(frozen=True)
class LoopConfig:
    """How a run alternates playing and learning, and on what."""

    episodes_per_cycle: int = 4
    """Episodes collected (one per parallel environment) before each round of updates."""
    updates_per_cycle: int = 40
    """Gradient updates after each collection (in a run of one worker; see ``updates_times_workers``)."""
    updates_times_workers: bool = True
    """With N workers (``train --workers N``) a cycle collects N times the episodes, and each rank
    makes N × ``updates_per_cycle`` updates, each averaging N ranks' minibatches: the run keeps the
    preset's updates per environment step. False is baselines' MPI HER choice, the same updates per
    cycle whatever N (N times fewer per step). Which learns faster is measured by
    ``bench/bench_workers.py`` (``docs/results.md``)."""
    cycles_per_epoch: int = 10
    """Cycles between evaluations (and checkpoints): 2,000 environment steps with the defaults."""
    eval_episodes: int = 10
    """Deterministic test episodes per evaluation."""
    torch_threads: int = 1
    """Threads torch may use on the CPU. One is the robust choice on a 2-core laptop, where a second
    thread competes with the environments (``bench/bench_updates.py``; ``docs/results.md``)."""
    pipelined: bool = True
    """Play the next cycle's episodes in a second process while this one makes the updates
    (``run.collector``): both cores of a laptop on one run. The episodes are played by the policy of
    one cycle before (40 updates older with the defaults). False: collect, then update, in one
    process, as the loop was before."""

    def updates_per_rank_cycle(self, world_size: int) -> int:
        """Gradient updates each rank makes per cycle in a data-parallel run of ``world_size`` ranks."""
        return self.updates_per_cycle * (world_size if self.updates_times_workers else 1)

    def validate(self) -> None:
        """Raise UserError, in one line naming the field, its value and the range accepted
        (``INT_RANGES``), on settings that cannot work."""
        config_fields.check_fields(self, INT_RANGES, {}, BOOL_FIELDS)

    @classmethod
    def field_types(cls) -> dict[str, type]:
        """Each field's type: int or bool."""
        return config_fields.field_types(cls)

    @classmethod
    def from_text(cls, name: str, text: str) -> object:
        """Field ``name`` written as ``text`` (``--set pipelined=false``), typed; ValueError if it is not
        one."""
        return config_fields.value_from_text(cls.field_types()[name], text)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, values: dict) -> LoopConfig:
        """The settings ``values`` holds; a field left out takes its default (a version before it),
        except ``pipelined``: a run saved before the pipelined loop was serial. An unknown field is
        refused in one line (a version after this one wrote it)."""
        unknown = config_fields.unknown_fields(cls, values)
        if unknown:
            raise config_fields.written_by_another_version(unknown)
        return cls(**{"pipelined": False, **values})
