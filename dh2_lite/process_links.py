"""A child process tied to its parent's life, and one closed to the other processes of its user.

Both are Linux's ``prctl`` and do nothing where the C library has none. Used as ``preexec_fn`` (in
the child, before it runs) or at the start of a forked child:

* ``die_with_parent``: SIGKILL when the parent dies, even by SIGKILL (``PR_SET_PDEATHSIG``): a
  collector, a submission's worker, a grading process, none outlives what started it;
* ``stop_with_parent``: SIGTERM instead, which a training run answers by saving and stopping: the
  Table 1 drivers' cells;
* ``set_dumpable(False)``: no ``ptrace`` and no ``/proc/<pid>/fd`` or ``/proc/<pid>/mem`` of this
  process for the others of its user (``PR_SET_DUMPABLE``): the grader, kept from its workers.
"""

from __future__ import annotations

import ctypes
import signal

_PR_SET_PDEATHSIG = 1
_PR_SET_DUMPABLE = 4


def _prctl(option: int, value: int) -> None:
    try:
        ctypes.CDLL(None).prctl(option, value, 0, 0, 0)
    except (OSError, AttributeError):
        pass


def die_with_parent() -> None:
    """SIGKILL when the parent dies."""
    _prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL))


def stop_with_parent() -> None:
    """SIGTERM when the parent dies: a training run saves, then stops."""
    _prctl(_PR_SET_PDEATHSIG, int(signal.SIGTERM))


def set_dumpable(dumpable: bool) -> None:
    """Open (``True``, as every process starts) or closed to the other processes of its user."""
    _prctl(_PR_SET_DUMPABLE, int(dumpable))
