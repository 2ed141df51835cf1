"""Executing a lesson without a browser (the notebook tests, ``bench/run_notebooks_full.py``).

nbclient's ``NotebookClient``, with one race worked around. While a cell runs, nbclient waits
for the kernel's ``execute_reply`` with one poll of the shell socket that lasts the whole cell
timeout. When the cell drives an ipywidgets ``Output`` widget (``interact`` does), nbclient
syncs that widget's state back to the kernel by *sending* on the same shell socket from its
output handler, while the poll is pending. A send on a ZeroMQ socket can consume the
socket's edge-triggered wake-up, so a reply that arrives then is never announced: the poll
sleeps until its timeout, and only its last check finds the reply, so the cell "succeeds"
after exactly the timeout (lesson 01's slider cell took 120 s now and then, the tests'
timeout; ipykernel fixed the same race on its side, ipython/ipykernel#1529). Waiting in
slices of a second instead ends every slice with a fresh check of the socket, so such a
reply is read within a second.
"""

from __future__ import annotations

import time
from queue import Empty
from typing import Any

import nbclient
from nbclient.util import run_hook
from nbformat import NotebookNode

SLICE_S = 1.0
"""The longest one poll of the shell socket waits before it looks at the socket again."""


def notebook_client(notebook: NotebookNode, **options: Any) -> nbclient.NotebookClient:
    """An nbclient ``NotebookClient`` for ``notebook`` (``options`` as nbclient takes them)
    whose waits for a cell's reply are sliced (see the module docstring)."""
    client = nbclient.NotebookClient(notebook, **options)
    started = client.on_notebook_start

    async def slice_then_start(**hook: Any) -> None:
        assert client.kc is not None  # nbclient runs this hook once its kernel client is up
        slice_shell_polls(client.kc.shell_channel)
        if started is not None:
            await run_hook(started, **hook)

    client.on_notebook_start = slice_then_start
    return client


def slice_shell_polls(channel: Any, slice_s: float = SLICE_S) -> None:
    """Make ``channel.get_msg(timeout)`` wait in polls of at most ``slice_s`` seconds, up to the
    same ``timeout`` (None: for ever), raising ``queue.Empty`` only when all of it has passed."""
    get_msg = channel.get_msg

    async def sliced_get_msg(timeout: float | None = None) -> dict[str, Any]:
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            left = slice_s if deadline is None else max(0.0, deadline - time.monotonic())
            try:
                return await get_msg(timeout=min(slice_s, left))
            except Empty:
                if deadline is not None and time.monotonic() >= deadline:
                    raise

    channel.get_msg = sliced_get_msg
