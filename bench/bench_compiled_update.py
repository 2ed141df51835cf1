"""Does ``torch.compile`` make one update cheaper on this CPU? Milliseconds per update, eager and compiled.

Issue 19 asks to adopt what gives at least 1.2x without changing results beyond
float noise. Measured here, one thread, the ``fast`` preset's networks and batch:

* ``agent``: ``DDPGAgent.update`` as training calls it (HER-sampled batch included);
* ``agent, compiled networks``: the same, with the actor, critic and their target copies
  wrapped by ``torch.compile`` (the graded losses stay eager Python: a student's code);
* ``bare`` and ``bare, compiled step``: the least an update must do (two MLPs forward and
  backward, two fused Adam steps), eager and as one compiled function.

    python bench/bench_compiled_update.py [--updates 300] [--batch 512]

Compiling takes tens of seconds, once; it is not counted in the per-update time, but it is
printed, since a short lesson run would pay it every time.
"""

from __future__ import annotations

import argparse
import time

import torch
from bench_updates import agent_update_step, bare_update_step  # the same updates bench_updates times

from dh2_lite.run.settings import preset


def timed(step, updates: int) -> tuple[float, float]:
    """(seconds of the first call, compilation included; ms per update over the next ``updates``)."""
    started = time.perf_counter()
    step()
    first = time.perf_counter() - started
    for _ in range(10):  # warm caches and any recompilation
        step()
    started = time.perf_counter()
    for _ in range(updates):
        step()
    return first, (time.perf_counter() - started) / updates * 1000


def agent_step(batch: int, compiled: bool):
    torch.manual_seed(0)
    agent, step = agent_update_step(batch, preset("fast").algorithm.hidden_sizes)
    if compiled:
        for name in ("actor", "critic", "actor_target", "critic_target"):
            setattr(agent, name, torch.compile(getattr(agent, name)))
    return step


def bare_step(batch: int, compiled: bool):
    torch.manual_seed(0)
    step = bare_update_step(batch, preset("fast").algorithm.hidden_sizes)
    return torch.compile(step) if compiled else step


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--updates", type=int, default=300)
    parser.add_argument("--batch", type=int, default=512)
    args = parser.parse_args()
    torch.set_num_threads(1)
    print(f"one thread, batch {args.batch}, networks {preset('fast').algorithm.hidden_sizes}")
    print(f"{'update':>28} {'first call s':>13} {'ms / update':>12}")
    results = {}
    for name, make, compiled in (
        ("agent", agent_step, False),
        ("agent, compiled networks", agent_step, True),
        ("bare", bare_step, False),
        ("bare, compiled step", bare_step, True),
    ):
        try:
            first, ms = timed(make(args.batch, compiled), args.updates)
        except Exception as error:  # noqa: BLE001 - a backend that cannot compile here is a result too
            print(f"{name:>28} failed: {type(error).__name__}: {str(error).splitlines()[0][:120]}")
            continue
        results[name] = ms
        print(f"{name:>28} {first:>13.2f} {ms:>12.2f}")
    for eager, compiled in (("agent", "agent, compiled networks"), ("bare", "bare, compiled step")):
        if eager in results and compiled in results:
            print(f"{compiled}: {results[eager] / results[compiled]:.2f}x the eager speed")


if __name__ == "__main__":
    main()
