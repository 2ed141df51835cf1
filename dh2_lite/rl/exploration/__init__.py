"""How the behaviour policy explores around the deterministic actor: one part, chosen by name.

An *exploration* turns the actor's deterministic actions μ(s, g) into the
actions the episodes are played with. Every kind follows the small protocol of
``protocol.Exploration`` (``epsilon`` at a step count, ``reset`` at the start of
the episodes, ``act``), is built once from the settings (``AlgorithmConfig.make_exploration``)
and is a plain frozen value, so it travels to the collector process as it is.

========================  =====================================================
``gaussian``              HER's: Gaussian noise on each action, and with
                          probability ε a uniformly random action (the default)
``ornstein_uhlenbeck``    DDPG's original (Lillicrap et al. 2016, §7): noise
                          correlated in time, and the same ε random actions
========================  =====================================================

Adding a kind is one file beside these and one line in ``EXPLORATIONS``.
"""

from __future__ import annotations

from dh2_lite.rl.exploration.gaussian import GaussianExploration, explore
from dh2_lite.rl.exploration.ornstein_uhlenbeck import OrnsteinUhlenbeckExploration
from dh2_lite.rl.exploration.protocol import EpsilonSchedule, Exploration, linear_epsilon

EXPLORATIONS: dict[str, type] = {
    "gaussian": GaussianExploration,
    "ornstein_uhlenbeck": OrnsteinUhlenbeckExploration,
}
"""``AlgorithmConfig.exploration`` → its class, made as ``cls(noise_scale, schedule=...)``."""


def make_exploration(name: str, noise_scale: float, schedule: EpsilonSchedule) -> Exploration:
    """The exploration called ``name`` (a key of ``EXPLORATIONS``), with its noise's scale (the
    Gaussian's std, or the Ornstein–Uhlenbeck σ) and its ε schedule. ``AlgorithmConfig.make_exploration``
    calls it with a run's settings."""
    return EXPLORATIONS[name](noise_scale, schedule=schedule)


__all__ = [
    "EXPLORATIONS",
    "EpsilonSchedule",
    "Exploration",
    "GaussianExploration",
    "OrnsteinUhlenbeckExploration",
    "explore",
    "linear_epsilon",
    "make_exploration",
]
