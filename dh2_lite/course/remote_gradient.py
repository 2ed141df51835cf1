"""A result computed in a submission's worker process, as a node of the grader's autograd graph.

``course.remote_module`` joins a tensor that requires grad, sent back by the worker, to the test's
graph through the call's inputs that require grad: the test's ``backward()`` reaches this node,
which sends the upstream gradient to the worker (``gradient`` request) and hands the gradients
of those inputs on, so ``q.grad`` and a network's ``.grad`` fill as they would in one process.
Built on first use, so that the grading of the NumPy exercises never imports torch.
"""

from __future__ import annotations

from typing import Any


def _from_worker_function():
    import torch

    class FromWorker(torch.autograd.Function):
        """A result computed in the worker, as a node of the test's graph: its backward asks the
        worker for the gradient of the call's inputs that require grad."""

        @staticmethod
        def forward(ctx, worker, handle, value, *leaves):
            ctx.worker, ctx.handle, ctx.count = worker, handle, len(leaves)
            return value.clone()

        @staticmethod
        def backward(ctx, upstream):
            grads = ctx.worker.gradient(ctx.handle, upstream)
            if len(grads) != ctx.count:
                raise RuntimeError(
                    "the submission's process sent gradients of other inputs than it was given"
                )
            return (None, None, None, *grads)

    return FromWorker


class _LazyFunction:
    """``torch.autograd.Function`` subclass built on first use: this module imports without torch."""

    function: Any = None

    def apply(self, *args: Any) -> Any:
        if self.function is None:
            self.function = _from_worker_function()
        return self.function.apply(*args)


FromWorker = _LazyFunction()
"""``FromWorker.apply(worker, handle, value, *leaves)``: ``value`` as the output of a node whose inputs
are ``leaves`` (the call's arguments that require grad) and whose backward asks ``worker``."""
