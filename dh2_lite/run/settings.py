"""Every setting of a training run, in two parts, composed into named presets.

``TrainConfig`` holds the algorithm's settings (``algorithm``: ``rl.config.AlgorithmConfig``, what
the agent, its losses, batches and exploration read) and the loop's and the system's (``loop``:
``run.loop_config.LoopConfig``, what the training loop reads). Field names are unique across the
parts, so a field is named alone (``train --set her_k=8``, ``--set pipelined=false``) and
``TrainConfig.replace`` or ``run.overrides`` finds the part that owns it.

``preset("paper")`` holds the DH² paper's §5.3–5.4: Adam, actor lr 1e-4, critic lr 1e-3, τ 0.001,
γ 0.99, buffer 1e5, batch 32, "a 4 layer network with 512 hidden units per layer" with batch norm,
and ε = 1 "decreased by a factor of 100000". It reads them one way where the words allow several:
four *hidden* layers; ε as the probability of a random action, linear to 0 over 1e5 steps; τ after
every update; batch norm after every hidden layer, not on the inputs, with the critic's action in
from its first layer (DDPG fed it in at the second, past its batch-normed layers: Lillicrap et al.
2015, §7); §4.1's "N random minibatches" of demonstrations as N = 32 transitions in each minibatch
(N is §4's minibatch size). The rest is the library's: HER's future strategy with k = 4 (the DH²
paper's §3.3 describes final), demonstration goals relabelled too (``demo_her``, the library's
choice: §4.1 does not say), Gaussian noise σ = 0.2 beside ε (§3.2.2 writes 𝒩 with no
distribution), the tanh output (§5.4 names sigmoid), the input normalisers, return clipping, the
action penalty and the loop; no cloning loss and no Q-filter, as the paper has neither.

``preset("fast")`` (the default) is the one that learns fastest in wall-clock time on a 2-core
laptop (``bench/``; the numbers are in ``docs/results.md``); ``preset("smoke")`` is tiny, for
tests and CI. Change a field in code with ``replace``, or from text (the command line's
``train --set FIELD=VALUE``) with ``dh2_lite.run.overrides``::

    config = preset("fast").replace(her_k=8, pipelined=False)

A checkpoint stores ``to_dict()``, ``{"algorithm": {...}, "loop": {...}}``; ``from_dict`` reads that
and the one flat dict of every field that dh2_lite wrote before the split (the runs and the shipped
policies of December 2026 and earlier: ``tests/fixtures/fetchreach_smoke_flat_settings``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from dh2_lite.choices import check_choice
from dh2_lite.errors import UserError
from dh2_lite.rl import config_fields
from dh2_lite.rl.config import AlgorithmConfig
from dh2_lite.run.loop_config import LoopConfig

PARTS: dict[str, type[AlgorithmConfig] | type[LoopConfig]] = {
    "algorithm": AlgorithmConfig,
    "loop": LoopConfig,
}
"""The parts of a run's settings, by the name ``TrainConfig`` (and its saved dict) gives each."""


def owner_of(name: str) -> str | None:
    """The part (a key of ``PARTS``) that has a field ``name``, or None when none has."""
    for part, settings_class in PARTS.items():
        if name in {field.name for field in dataclasses.fields(settings_class)}:
            return part
    return None


@dataclass(frozen=True)
class TrainConfig:
    """The settings of one training run: the algorithm's and the loop's."""

    algorithm: AlgorithmConfig = AlgorithmConfig()
    """What the agent learns with (``rl.config``): networks, optimisation, HER, exploration,
    demonstrations. The agent is handed this part alone."""
    loop: LoopConfig = LoopConfig()
    """How the run plays and learns in turn (``run.loop_config``): cycles, tests, threads, the
    collector process."""

    def validate(self) -> None:
        """Raise UserError, in one line naming the field, on settings that cannot work (each part's
        ``validate``)."""
        self.algorithm.validate()
        self.loop.validate()

    def replace(self, **changes: Any) -> TrainConfig:
        """These settings with ``changes`` (``her_k=8, pipelined=False``), each made in the part that
        owns the field; unchecked (``validate``). A name no part has is refused in one line."""
        by_part: dict[str, dict[str, Any]] = {part: {} for part in PARTS}
        for name, value in changes.items():
            part = owner_of(name)
            if part is None:
                raise UserError(f"no setting is named {name!r}: {', '.join(field_names())} are")
            by_part[part][name] = value
        return TrainConfig(
            dataclasses.replace(self.algorithm, **by_part["algorithm"]),
            dataclasses.replace(self.loop, **by_part["loop"]),
        )

    def to_dict(self) -> dict[str, dict]:
        """``{"algorithm": {...}, "loop": {...}}``, as a checkpoint stores it."""
        return {"algorithm": self.algorithm.to_dict(), "loop": self.loop.to_dict()}

    @classmethod
    def from_dict(cls, values: dict) -> TrainConfig:
        """The settings of a saved dict: ``to_dict``'s, or the flat dict of every field that dh2_lite
        wrote before the settings were split (December 2026), each key routed to the part that owns
        it. A part or a field left out takes its defaults (a version before it; a shipped policy
        keeps the algorithm's alone); an unknown one is refused in one line."""
        if set(values) & set(PARTS):  # today's nested form
            unknown = sorted(set(values) - set(PARTS))
            if unknown:
                raise config_fields.written_by_another_version(unknown)
            parts = {part: values.get(part, {}) for part in PARTS}
            for part, held in parts.items():
                if not isinstance(held, dict):
                    raise UserError(
                        f"config part {part} must be a JSON object, got {config_fields.shown(held)}"
                    )
        else:  # one flat dict, split by field name
            parts = {part: {} for part in PARTS}
            for name, value in values.items():
                parts[owner_of(name) or "algorithm"][name] = value  # (the algorithm's migrates old names)
        return cls(AlgorithmConfig.from_dict(parts["algorithm"]), LoopConfig.from_dict(parts["loop"]))


def field_names() -> list[str]:
    """Every setting's name, the algorithm's first."""
    return [field.name for settings_class in PARTS.values() for field in dataclasses.fields(settings_class)]


PRESETS: dict[str, TrainConfig] = {
    # §5.3–5.4 as the module docstring reads them (four hidden layers of 512, epsilon a
    # random-action probability, tau after every update); everything else, HER's future
    # strategy with k = 4 and the Gaussian noise among it, is the library's.
    "paper": TrainConfig(
        AlgorithmConfig(
            hidden_sizes=(512, 512, 512, 512),
            batch_norm=True,
            actor_lr=1e-4,
            critic_lr=1e-3,
            gamma=0.99,
            tau=0.001,
            target_update_interval=1,
            batch_size=32,
            buffer_size=100_000,
            random_eps_start=1.0,
            random_eps_end=0.0,
            random_eps_decay_steps=100_000,
            # The paper samples demonstrations into every minibatch (§4.1; its "N random
            # minibatches" read as N = 32 transitions) and says nothing of a cloning loss: none here.
            demo_batch_size=32,
            bc_weight=0.0,
            q_filter=False,
        ),
        LoopConfig(),  # the paper states no loop: the library's, as in fast
    ),
    "fast": TrainConfig(),
    "smoke": TrainConfig(
        AlgorithmConfig(
            hidden_sizes=(32, 32),
            batch_size=32,
            buffer_size=10_000,
            demo_batch_size=8,
            target_update_interval=4,
        ),
        LoopConfig(
            episodes_per_cycle=2,
            updates_per_cycle=4,
            cycles_per_epoch=2,
            eval_episodes=2,
            torch_threads=1,
        ),
    ),
}


def preset(name: str) -> TrainConfig:
    """The named preset: ``paper``, ``fast`` or ``smoke`` (``paper``: the paper's settings as the
    module docstring reads them, and the library's wherever the paper is silent)."""
    check_choice("preset", name, PRESETS)
    return PRESETS[name]
