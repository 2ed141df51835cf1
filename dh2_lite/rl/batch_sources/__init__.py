"""Where each update's minibatch comes from: one object per sampling scheme, chosen once per run.

A *batch source* holds the replay buffers a run learns from and hands the agent
one ``Batch`` per update; after the update it takes the rows' TD errors back
(what a prioritised scheme needs for its new priorities). The training loop
only asks and answers::

    batch = source.sample(rng, updates)                       # before the update
    result = agent.update(batch.rows, batch.is_demo, batch.weights)
    source.after_update(batch, result["td_errors"])           # after it

A run without demonstrations learns from ``AgentBatches`` (DDPG, DDPG + HER). A run with them
mixes them in as its ``AlgorithmConfig.demo_sampling`` names, a key of ``DEMO_SAMPLINGS``:

===============  ===========================  ==================================================
``uniform``      ``DemoMixBatches``           a fixed number of demonstration rows per batch,
                                              drawn uniformly: the DH² paper's buffer (§4.1)
``prioritized``  ``PrioritizedDemoBatches``   those rows drawn by priority, with importance
                                              weights (``rl.prioritized``; the paper's §6)
``ddpgfd``       ``DDPGfDBatches``            every row from one prioritised pool of agent and
                                              demonstration transitions (Vecerik et al. 2017)
===============  ===========================  ==================================================

Adding a scheme is one file beside these (a class with ``from_parts`` and the ``BatchSource``
methods) and one line in ``DEMO_SAMPLINGS``.
"""

from __future__ import annotations

from collections.abc import Callable

from dh2_lite.rl.batch_sources.agent_replay import AgentBatches
from dh2_lite.rl.batch_sources.ddpgfd import DDPGfDBatches
from dh2_lite.rl.batch_sources.demo_mix import DemoMixBatches
from dh2_lite.rl.batch_sources.prioritized_demos import PrioritizedDemoBatches
from dh2_lite.rl.batch_sources.protocol import Batch, BatchSource, MixBatches, SourceParts

DEMO_SAMPLINGS: dict[str, Callable[[SourceParts], BatchSource]] = {
    "uniform": DemoMixBatches.from_parts,
    "prioritized": PrioritizedDemoBatches.from_parts,
    "ddpgfd": DDPGfDBatches.from_parts,
}
"""``AlgorithmConfig.demo_sampling`` → the scheme's ``from_parts``."""


def make_batch_source(parts: SourceParts) -> BatchSource:
    """The run's sampling scheme: the agent's replay alone without demonstrations, else the scheme
    ``parts.config.demo_sampling`` names."""
    if parts.demos is None:
        return AgentBatches.from_parts(parts)
    return DEMO_SAMPLINGS[parts.config.demo_sampling](parts)


__all__ = [
    "DEMO_SAMPLINGS",
    "AgentBatches",
    "Batch",
    "BatchSource",
    "DemoMixBatches",
    "MixBatches",
    "PrioritizedDemoBatches",
    "SourceParts",
    "make_batch_source",
]
