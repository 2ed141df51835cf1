"""The notebook client's sliced waits (``lessons.notebook_client``): a reply whose wake-up was lost
is read within a slice, not at the end of the cell's timeout."""

from __future__ import annotations

import asyncio
import time
from queue import Empty

import pytest

from dh2_lite.lessons.notebook_client import slice_shell_polls


class LostWakeUpChannel:
    """A shell channel whose reply is in the socket from ``ready_at`` on, but whose wait is never
    woken for it: like a ZeroMQ poll, a wait sees the reply only when it begins or times out."""

    def __init__(self, ready_in: float):
        self.ready_at = time.monotonic() + ready_in
        self.waits: list[float | None] = []

    async def get_msg(self, timeout: float | None = None) -> dict:
        self.waits.append(timeout)
        if time.monotonic() >= self.ready_at:
            return {"msg_type": "execute_reply"}
        if timeout is None:
            await asyncio.sleep(3600)  # never woken
        await asyncio.sleep(timeout)
        if time.monotonic() >= self.ready_at:  # the poll's last look, at its timeout
            return {"msg_type": "execute_reply"}
        raise Empty


def test_unsliced_the_reply_waits_for_the_whole_timeout_and_sliced_for_one_slice():
    unsliced = LostWakeUpChannel(ready_in=0.05)
    started = time.monotonic()
    asyncio.run(unsliced.get_msg(timeout=1.0))
    assert time.monotonic() - started >= 1.0, "the race the module works around"

    sliced = LostWakeUpChannel(ready_in=0.05)
    slice_shell_polls(sliced, slice_s=0.1)
    started = time.monotonic()
    assert asyncio.run(sliced.get_msg(timeout=5.0)) == {"msg_type": "execute_reply"}
    assert time.monotonic() - started < 0.5
    assert all(wait is not None and wait <= 0.1 for wait in sliced.waits), sliced.waits


def test_a_sliced_wait_still_times_out_when_no_reply_comes_and_never_waits_past_its_timeout():
    channel = LostWakeUpChannel(ready_in=3600)
    slice_shell_polls(channel, slice_s=0.1)
    started = time.monotonic()
    with pytest.raises(Empty):
        asyncio.run(channel.get_msg(timeout=0.35))
    took = time.monotonic() - started
    assert 0.35 <= took < 0.6, took
    assert len(channel.waits) >= 4 and channel.waits[-1] < 0.1, channel.waits


def test_a_sliced_wait_without_a_timeout_keeps_looking():
    channel = LostWakeUpChannel(ready_in=0.25)
    slice_shell_polls(channel, slice_s=0.1)
    assert asyncio.run(channel.get_msg()) == {"msg_type": "execute_reply"}
    assert len(channel.waits) >= 3 and None not in channel.waits
