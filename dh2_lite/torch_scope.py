"""Seed and size torch for one run, and give both back afterwards.

``torch.manual_seed`` and ``torch.set_num_threads`` change the whole process:
a notebook cell that trains would leave every later cell with another thread
count and a moved random stream. A run enters ``seeded_torch`` instead, and
what it changed is restored when it leaves, by ``torch.random.fork_rng``
(torch's own) for the generator and by hand for the thread count.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import torch


@contextlib.contextmanager
def seeded_torch(seed: int, threads: int) -> Iterator[None]:
    """Within the block, torch's CPU generator starts at ``seed`` and torch uses ``threads`` threads."""
    with torch.random.fork_rng(devices=[]), torch_threads(threads):
        torch.manual_seed(seed)
        yield


@contextlib.contextmanager
def torch_threads(threads: int) -> Iterator[None]:
    """Within the block torch uses ``threads`` threads; the count before is restored afterwards."""
    threads_before = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        yield
    finally:
        torch.set_num_threads(threads_before)
