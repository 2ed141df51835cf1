"""What a call of a student's function costs when the grader runs it in a worker process.

Since the grading harness left the student's process (``dh2_lite.course.remote_module``), every
call of a graded function is a round trip: the arguments pickled to the worker, the result and the
arguments' states read back as data. This prints the mean time of one call, for a small NumPy
call (exercise 1's ``q_learning_update`` on a 30 × 4 table, as its convergence test makes about
9,000 of) and a small torch one (exercise 2's ``critic_loss`` with its backward):

    python bench/bench_remote_calls.py            # 2,000 calls each
    python bench/bench_remote_calls.py --calls 500
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from dh2_lite.course.remote_module import RemoteModule, WorkerProcess

SOLUTIONS = Path(__file__).resolve().parent.parent / "solutions"


def per_call_seconds(module_name: str, name: str, call, calls: int) -> float:
    """Mean seconds of ``call(function)`` over ``calls`` calls, after 50 to warm up."""
    worker = WorkerProcess(preload_torch=module_name != "ex01_bellman")
    try:
        worker.load(module_name, str(SOLUTIONS), False, "bench", [])
        function = getattr(RemoteModule(worker, module_name, (name,), lambda used: None), name)
        for _ in range(50):
            call(function)
        started = time.perf_counter()
        for _ in range(calls):
            call(function)
        return (time.perf_counter() - started) / calls
    finally:
        worker.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=2000)
    args = parser.parse_args()
    table = np.zeros((30, 4))
    numpy_s = per_call_seconds(
        "ex01_bellman", "q_learning_update", lambda f: f(table, 1, 2, -1.0, 3, False, 0.5, 1.0), args.calls
    )
    import torch

    q, target = torch.randn(64, requires_grad=True), torch.randn(64)
    torch_s = per_call_seconds("ex02_ddpg", "critic_loss", lambda f: f(q, target).backward(), args.calls)
    print("| call | µs per call |\n|---|---|")
    print(f"| ex01 `q_learning_update`, a 30 × 4 table | {numpy_s * 1e6:.0f} |")
    print(f"| ex02 `critic_loss` of 64 rows, and its backward | {torch_s * 1e6:.0f} |")


if __name__ == "__main__":
    main()
