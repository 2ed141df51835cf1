"""The algorithm's settings: the networks, the optimisation, the inputs, HER, the exploration, the
demonstrations and their priorities, in one frozen dataclass, ``AlgorithmConfig``.

These are what the agent, its losses, its batches and its exploration read (``rl/``); how the run
loops, collects and tests is the loop's (``run.loop_config.LoopConfig``). ``run.settings.TrainConfig``
composes the two, and its presets (``preset("paper")``, ``"fast"``, ``"smoke"``) say where each value
comes from. From text, ``AlgorithmConfig.from_text`` reads one field (``train --set her_k=8``, routed
here by ``run.overrides``)::

    algorithm = dataclasses.replace(preset("fast").algorithm, her_k=8)
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from dh2_lite.choices import check_choice
from dh2_lite.errors import UserError
from dh2_lite.rl import config_fields
from dh2_lite.rl.config_fields import is_number, shown

if TYPE_CHECKING:
    from dh2_lite.rl.exploration import Exploration

ALGORITHMS = ("ddpg", "ddpg_her", "dh2", "dh2_bc")
"""The methods, each named for what it is:

* ``ddpg``: DDPG alone (Lillicrap et al. 2015), no HER, no demonstrations;
* ``ddpg_her``: DDPG + HER (Andrychowicz et al. 2017), the DH² paper's baseline;
* ``dh2``: the DH² paper's method, DDPG + HER with demonstration transitions sampled into
  every minibatch (its §4.1). No cloning loss and no Q-filter: the paper has neither;
* ``dh2_bc``: DH² plus Nair et al. (2018)'s behaviour-cloning loss (weight ``bc_weight``) and
  Q-filter (``q_filter``), which the DH² paper does not use.
"""

DEMONSTRATION_ALGORITHMS = ("dh2", "dh2_bc")
"""The methods that learn from a demonstration buffer."""


MAX_LAYERS = 8
"""Most hidden layers a network may have (``hidden_sizes``)."""
MAX_WIDTH = 4096
"""Widest hidden layer: 4096 × 4096 float32 weights are 64 MB a layer, in four networks, each with
Adam's two moments."""

INT_RANGES: dict[str, tuple[int, int | None]] = {
    "batch_size": (1, 65_536),
    "buffer_size": (1, 10_000_000),
    "demo_batch_size": (1, 65_536),
    "target_update_interval": (1, None),
    "random_eps_decay_steps": (1, None),
    "priority_beta_updates": (1, None),
    "bc_weight_half_life": (0, None),
}
"""The whole-number fields' accepted ranges, [low, high] (None: no upper bound). Each upper bound is
far past any setting the course trains with, and keeps that field's own cost within a 24 GiB, 2-core
laptop: 10 M transitions of FetchPush are ~1.4 GB of float32, and a typo (``buffer_size=1e15``) is
refused in one line instead of exhausting memory."""

FLOAT_RANGES: dict[str, tuple[float, float, bool]] = {
    "actor_lr": (0.0, 1.0, False),
    "critic_lr": (0.0, 1.0, False),
    "clip_observation": (0.0, math.inf, False),
    "normalizer_clip": (0.0, math.inf, False),
    "action_l2": (0.0, math.inf, True),
    "noise_std": (0.0, math.inf, True),
    "bc_weight": (0.0, math.inf, True),
    "her_k": (0.0, 64.0, True),
    "random_eps_start": (0.0, 1.0, True),
    "random_eps_end": (0.0, 1.0, True),
    "priority_alpha": (0.0, 10.0, True),
    "priority_beta0": (0.0, 1.0, True),
    "priority_eps": (0.0, 1.0, False),
}
"""The float fields' accepted ranges, (low, high, whether low itself is accepted); every one must be
finite (``tau`` and ``gamma`` are checked together, in ``AlgorithmConfig.validate``)."""

BOOL_FIELDS = ("batch_norm", "clip_return", "q_filter", "demo_her")
"""The true-or-false fields."""


def settings_for(algo: str, config: AlgorithmConfig) -> AlgorithmConfig:
    """The settings ``algo`` trains with: ``config``, except that ``dh2`` clones nothing.

    ``bc_weight`` and ``q_filter`` belong to ``dh2_bc``; for ``dh2`` they are 0 and off, so
    the checkpoint records what really trained.
    """
    if algo == "dh2":
        return dataclasses.replace(config, bc_weight=0.0, q_filter=False)
    return config


def algorithm_of(algo: str, config: dict) -> str:
    """The name a saved run's method has now: a ``dh2`` run of dh2_lite before the rename cloned
    its demonstrations (``bc_weight`` > 0), which is ``dh2_bc`` today. ``config`` is the saved
    settings, in either form ``run.settings.TrainConfig.from_dict`` reads."""
    algorithm = config.get("algorithm", config)
    if algo == "dh2" and isinstance(algorithm, dict) and float(algorithm.get("bc_weight", 0.0)) > 0:
        return "dh2_bc"
    return algo


@dataclass(frozen=True)
class AlgorithmConfig:
    """Hyperparameters of DDPG + HER + demonstrations."""

    # --- networks (§5.4) ---
    hidden_sizes: tuple[int, ...] = (128, 128, 128)
    """Width of each hidden layer of the actor and of the critic. 3×128 rather than the HER
    literature's 3×256: on one CPU thread it processes ~3.5× more samples per second at
    batch 512-1024 (bench/bench_updates.py), and on FetchPush it learnt faster in wall-clock."""
    batch_norm: bool = False
    """Batch normalisation after every hidden layer (the paper uses it)."""

    # --- optimisation (§5.3) ---
    actor_lr: float = 1e-3
    """Adam learning rate of the actor."""
    critic_lr: float = 1e-3
    """Adam learning rate of the critic."""
    gamma: float = 0.98
    """Discount factor γ."""
    tau: float = 0.05
    """Soft target update rate: θ' ← τθ + (1 − τ)θ' every ``target_update_interval`` updates."""
    target_update_interval: int = 40
    """Updates between soft target updates (1 = after every update, as the paper)."""
    batch_size: int = 512
    """Agent transitions per minibatch (demonstration samples come on top)."""
    buffer_size: int = 1_000_000
    """Replay capacity in transitions."""
    action_l2: float = 1.0
    """Penalty λ on ||μ(s)||² in the actor loss, keeps tanh out of saturation."""
    clip_return: bool = True
    """Clip TD targets to the reachable range [−1/(1 − γ), 0]."""

    # --- inputs ---
    clip_observation: float = 200.0
    """Raw observations and goals are clipped to ±this before normalising."""
    normalizer_clip: float = 5.0
    """Normalised inputs are clipped to ±this."""

    # --- HER ---
    her_strategy: str = "future"
    """Where relabelled goals come from: future, final, episode or random."""
    her_k: float = 4.0
    """Relabelled goals per real one: a share k/(k + 1) of each batch is relabelled."""

    # --- exploration ---
    exploration: str = "gaussian"
    """How the behaviour policy explores (``rl.exploration.EXPLORATIONS``): ``gaussian`` (HER's) or
    ``ornstein_uhlenbeck`` (DDPG's original); both take ``noise_std`` and the ε schedule below."""
    noise_std: float = 0.2
    """Scale of the noise added to the policy's action (actions lie in [-1, 1]): the Gaussian's std,
    or the Ornstein–Uhlenbeck process's σ."""
    random_eps_start: float = 0.3
    """Probability of a uniformly random action at the start of training."""
    random_eps_end: float = 0.3
    """... and after ``random_eps_decay_steps`` environment steps (linear in between)."""
    random_eps_decay_steps: int = 1
    """Environment steps over which the random-action probability decays."""

    # --- demonstrations (dh2) ---
    demo_batch_size: int = 128
    """Demonstration transitions added to every minibatch."""
    bc_weight: float = 100.0
    """Weight of the behaviour-cloning loss in the actor loss (Nair et al. 2018's λ). Large on
    purpose (``bench/bench_time_to_success.py --set bc_weight=...``; ``docs/results.md``): the
    Q-filter switches cloning off wherever the critic rates the policy's action above the
    demonstrated one (which a young critic can misjudge: ``docs/results.md``, why DH² with cloning
    dips)."""
    bc_weight_half_life: int = 0
    """Updates over which the cloning weight halves: λ_n = ``bc_weight`` · 0.5^(n / half-life) at
    update n. 0 keeps it constant, as Nair et al. (2018) do. A geometrically falling weight on the
    demonstrations is DAPG's schedule (Rajeswaran et al. 2018): clone hard while the policy is
    young, and leave the critic in charge once it is not."""
    q_filter: bool = True
    """Clone only where Q(s, a_demo) > Q(s, μ(s)) (Nair et al. 2018)."""
    demo_her: bool = True
    """Relabel demonstration goals with HER too."""
    demo_sampling: str = "uniform"
    """How the demonstrations enter the minibatches (``rl.batch_sources.DEMO_SAMPLINGS``): ``uniform``,
    ``demo_batch_size`` rows drawn uniformly (the DH² paper's §4.1); ``prioritized``, those rows drawn
    by priority, |TD error| + ε, with importance weights on the critic's loss (``rl.prioritized``; the
    paper's §6 future work, as PER within the demonstration buffer). Uniform until another is
    measured better."""
    priority_alpha: float = 0.6
    """α: how strongly priorities skew the draw (0 is uniform; Schaul et al. 2016 used 0.6)."""
    priority_beta0: float = 0.4
    """β at the first update, annealed linearly to 1 over ``priority_beta_updates`` updates."""
    priority_beta_updates: int = 100_000
    """Updates over which β rises from ``priority_beta0`` to 1 (full importance correction)."""
    priority_eps: float = 1e-3
    """ε, added to every |TD error|, so no demonstration is never drawn."""

    def make_exploration(self) -> Exploration:
        """The exploration these settings name (``rl.exploration``), built once per run."""
        from dh2_lite.rl.exploration import EpsilonSchedule, make_exploration

        schedule = EpsilonSchedule(self.random_eps_start, self.random_eps_end, self.random_eps_decay_steps)
        return make_exploration(self.exploration, self.noise_std, schedule)

    def validate(self) -> None:
        """Raise UserError on settings that cannot work, or that a 2-core laptop with 24 GiB cannot hold.

        Each refusal names the field, its value and the range accepted (``INT_RANGES``,
        ``FLOAT_RANGES``, ``MAX_LAYERS`` × ``MAX_WIDTH``); every float must be finite.
        """
        from dh2_lite.rl.batch_sources import DEMO_SAMPLINGS
        from dh2_lite.rl.exploration import EXPLORATIONS
        from dh2_lite.rl.her import GoalStrategy

        strategies = [strategy.value for strategy in GoalStrategy]
        check_choice("HER strategy", self.her_strategy, strategies)
        check_choice("exploration", self.exploration, EXPLORATIONS)
        check_choice("demonstration sampling", self.demo_sampling, DEMO_SAMPLINGS)
        config_fields.check_fields(self, INT_RANGES, {}, BOOL_FIELDS)
        widths = self.hidden_sizes
        if (
            not isinstance(widths, (tuple, list))
            or not 1 <= len(widths) <= MAX_LAYERS
            or not all(config_fields.is_whole(width) and 1 <= width <= MAX_WIDTH for width in widths)
        ):
            raise UserError(
                f"config field hidden_sizes must be 1 to {MAX_LAYERS} layers, each a whole number of "
                f"units from 1 to {MAX_WIDTH}, got {shown(widths)}"
            )
        config_fields.check_fields(self, {}, FLOAT_RANGES, ())
        if not (is_number(self.tau) and 0 < self.tau <= 1 and is_number(self.gamma) and 0 <= self.gamma < 1):
            raise UserError(f"need 0 < tau <= 1 and 0 <= gamma < 1, got tau={self.tau}, gamma={self.gamma}")

    @classmethod
    def field_types(cls) -> dict[str, type]:
        """Each field's type: int, float, bool, str, or tuple (of ints)."""
        return config_fields.field_types(cls)

    @classmethod
    def from_text(cls, name: str, text: str) -> object:
        """Field ``name`` written as ``text`` (``--set her_k=8``), typed; ValueError if it is not one."""
        return config_fields.value_from_text(cls.field_types()[name], text)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, values: dict) -> AlgorithmConfig:
        """The settings ``values`` holds; a field left out takes its default (a version before it),
        an unknown one is refused in one line (a version after this one wrote it)."""
        values = dict(values)
        if "demo_priority" in values:  # saved before the schemes had names (December 2026)
            values.setdefault("demo_sampling", "prioritized" if values.pop("demo_priority") else "uniform")
        unknown = config_fields.unknown_fields(cls, values)
        if unknown:
            raise config_fields.written_by_another_version(unknown)
        values["hidden_sizes"] = tuple(values.get("hidden_sizes", cls.hidden_sizes))
        return cls(**values)
