"""A student's exercise module as the grader sees it: functions that run in another process.

``RemoteModule`` stands where the grading tests used to hold the imported submission. Calling
``module.td_target(reward, next_q, 0.9)`` pickles the arguments to a worker process
(``course.submission_worker``) that loaded the student's file, waits for the answer, and reads it
as data (``course.wire_format``): the result, and the state the call left each argument in, which
it writes back into the test's own objects, so ``soft_update_(target, source, tau)`` moves the
test's ``target`` as it would have in one process. A result that requires grad comes back joined
to the test's graph: its ``backward()`` asks the worker for the gradient of the inputs and hands
it on, so ``q.grad`` and a network's ``.grad`` fill as they would. An error raised in the worker
is raised here, under its own type's name, with its message.

The test process never imports the submission, so nothing the student's code does (replacing
pytest, numpy or the plugin, writing to descriptors) reaches the code that decides the grade.
Functions that cannot travel by name (a test's closure, an environment's method) go as stubs that
call back here, with data for arguments and no gradient through them.
"""

from __future__ import annotations

import builtins
import dataclasses
import functools
import io
import os
import pickle
import subprocess
import sys
import types
from collections.abc import Callable
from typing import Any

import numpy as np

from dh2_lite.course import wire_format
from dh2_lite.course.remote_gradient import FromWorker
from dh2_lite.course.submission_worker import (
    CallbackStub,
    leaves_and_objects,
    read_frame,
    write_frame,
)
from dh2_lite.course.worker_fork_server import ForkServer

TRAVELS_BY_NAME = ("dh2_lite", "torch", "numpy", "math", "builtins", "functools", "operator")
"""Packages whose module-level functions the worker can import, so they travel by name."""


class SubmissionError(Exception):
    """An exception the submission raised whose type is not one of Python's own."""


class WorkerGone(RuntimeError):
    """The submission's process ended, or sent something that is not data."""


def _tensor(values: np.ndarray, requires_grad: bool, grad: np.ndarray | None, parameter: bool):
    import torch

    tensor = torch.from_numpy(values)
    if parameter:
        tensor = torch.nn.Parameter(tensor, requires_grad=requires_grad)
    else:
        tensor.requires_grad_(requires_grad)
    if grad is not None:
        tensor.grad = torch.from_numpy(grad)
    return tensor


def _numpy(tensor: Any) -> np.ndarray:
    return tensor.detach().cpu().numpy().copy()


class _ToWorker(pickle.Pickler):
    """Pickles the test's arguments: tensors as arrays (history cut, ``requires_grad`` and ``.grad``
    kept), functions that cannot travel by name as stubs numbered in ``callbacks``."""

    def __init__(self, file: io.BytesIO, callbacks: list[Callable]):
        super().__init__(file, protocol=pickle.HIGHEST_PROTOCOL)
        self.callbacks = callbacks

    def reducer_override(self, obj: Any) -> Any:
        torch = sys.modules.get("torch")
        if torch is not None and isinstance(obj, torch.Tensor):
            grad = _numpy(obj.grad) if obj.is_leaf and obj.grad is not None else None
            parameter = isinstance(obj, torch.nn.Parameter)
            return _tensor, (_numpy(obj), bool(obj.requires_grad), grad, parameter)
        if isinstance(obj, (types.FunctionType, types.MethodType, functools.partial)) and not _by_name(obj):
            self.callbacks.append(obj)
            return CallbackStub, (len(self.callbacks) - 1, getattr(obj, "__name__", "function"))
        return NotImplemented


def _by_name(function: Any) -> bool:
    """Whether ``function`` is a module-level function of a package the worker has."""
    module = getattr(function, "__module__", None) or ""
    name = getattr(function, "__qualname__", "")
    if isinstance(function, (types.MethodType, functools.partial)) or "<" in name:
        return False
    if module.split(".")[0] not in TRAVELS_BY_NAME:
        return False
    owner = sys.modules.get(module)
    return owner is not None and getattr(owner, name, None) is function


def from_wire(value: Any) -> Any:
    """Decoded data as the test expects it: tensors as torch tensors, the rest as decoded."""
    if isinstance(value, wire_format.TensorOnWire):
        import torch

        return torch.from_numpy(value.values).requires_grad_(
            value.requires_grad and value.values.dtype.kind == "f"
        )
    return _rebuilt(value, from_wire)


def _rebuilt(value: Any, convert: Callable[[Any], Any]) -> Any:
    """``value`` with ``convert`` applied to each item of its lists, tuples, dicts and records."""
    if isinstance(value, list):
        return [convert(x) for x in value]
    if isinstance(value, tuple) and hasattr(type(value), "_fields"):
        return type(value)(*(convert(x) for x in value))
    if isinstance(value, tuple):
        return tuple(convert(x) for x in value)
    if isinstance(value, dict):
        return {key: convert(x) for key, x in value.items()}
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return dataclasses.replace(
            value, **{f.name: convert(getattr(value, f.name)) for f in dataclasses.fields(value)}
        )
    return value


def raised(error: Any) -> BaseException:
    """The exception to raise here for one raised in the worker: Python's own type where it is
    one (``ValueError`` stays a ``ValueError``), else a ``SubmissionError`` under its name; for a
    reply whose error is not one, ``WorkerGone``."""
    if not isinstance(error, wire_format.RemoteError):
        return WorkerGone(str(error))
    kind = getattr(builtins, error.type_name, None)
    if isinstance(kind, type) and issubclass(kind, Exception) and kind is not SubmissionError:
        try:
            return kind(error.message)
        except TypeError:
            pass
    name = error.type_name if error.type_name.isidentifier() else "SubmissionError"
    return type(name, (SubmissionError,), {})(error.message)


def apply_state(item: Any, state: Any) -> None:
    """Write a state the worker sent (``submission_worker.state_of``) into the test's ``item``."""
    if not isinstance(state, dict) or len(state) == 0:
        raise WorkerGone("a state that is not one")
    kind = next(iter(state))
    torch = sys.modules.get("torch")
    if kind == "array" and isinstance(item, np.ndarray) and isinstance(state["array"], np.ndarray):
        if state["array"].shape == item.shape and item.flags.writeable:
            item[...] = state["array"]
    elif kind == "numpy_generator" and isinstance(item, np.random.Generator):
        item.bit_generator.state = state["numpy_generator"]
    elif kind == "tensor" and torch is not None and isinstance(item, torch.Tensor):
        _apply_tensor(item, state)
    elif kind == "torch_generator" and torch is not None and isinstance(item, torch.Generator):
        item.set_state(from_wire(state["torch_generator"]))
    elif kind == "module_training" and torch is not None and isinstance(item, torch.nn.Module):
        for module, training in zip(item.modules(), state["module_training"]):
            module.training = bool(training)
    elif kind == "optimizer" and torch is not None and isinstance(item, torch.optim.Optimizer):
        item.load_state_dict(from_wire(state["optimizer"]))
    elif kind == "attributes" and isinstance(state["attributes"], dict):
        for name, value in state["attributes"].items():
            if isinstance(name, str) and not name.startswith("__"):
                current = getattr(item, name, None)
                try:
                    if isinstance(current, list) and isinstance(value, list):
                        current[:] = from_wire(value)  # in place: the test may hold the list itself
                    else:
                        setattr(item, name, from_wire(value))
                except AttributeError:  # a frozen dataclass, a read-only property: the test's stays
                    pass


def _apply_tensor(item: Any, state: dict) -> None:
    import torch

    values = from_wire(state["tensor"]).detach()
    with torch.no_grad():
        if values.shape == item.shape and values.dtype == item.dtype:
            if not torch.equal(values, item.detach()):
                item.copy_(values)
        elif item.is_leaf:
            item.data = values
    if item.is_leaf:
        grad = state.get("grad")
        item.grad = None if grad is None else from_wire(grad).detach()
        if bool(state.get("requires_grad")) != item.requires_grad and item.dtype.is_floating_point:
            item.requires_grad_(bool(state.get("requires_grad")))


class RemoteModule:
    """One exercise module of one implementation, loaded in a worker process, for one test.

    ``module.name(*args)`` runs the graded function ``name`` there. ``reference_sink(names)`` is
    told the library graded functions a call ran (the worker's tripwire)."""

    def __init__(
        self,
        worker: WorkerProcess,
        module_name: str,
        functions: tuple[str, ...],
        reference_sink: Callable[[list[str]], None],
    ):
        self._worker, self._module_name = worker, module_name
        self._functions, self._reference_sink = functions, reference_sink

    def __getattr__(self, name: str) -> Any:
        if name.startswith("_") or name not in self._functions:
            raise AttributeError(f"{self._module_name} has no graded function {name}")
        worker, sink = self._worker, self._reference_sink

        def graded(*args: Any, **kwargs: Any) -> Any:
            return worker.call(name, sink, *args, **kwargs)

        graded.__name__ = graded.__qualname__ = name
        return graded

    def driven(self, name: str, driver: Callable) -> Callable:
        """``driver(<graded function name>, *args, **kwargs)``, run in the worker: for a test's loop
        of thousands of calls, one round trip instead of one each. ``driver`` is a module-level
        function of a module the worker imports by name (the test folder is on its path); what it
        returns is read as data, like any result."""
        if name not in self._functions:
            raise AttributeError(f"{self._module_name} has no graded function {name}")
        worker, sink, where = self._worker, self._reference_sink, (driver.__module__, driver.__qualname__)

        def run(*args: Any, **kwargs: Any) -> Any:
            return worker.call(name, sink, *args, driver=where, **kwargs)

        run.__name__ = run.__qualname__ = name
        return run

    def __repr__(self) -> str:
        return f"<the submission's {self._module_name}, in process {self._worker.process.pid}>"


class WorkerProcess:
    """A worker process, kept for the tests of one exercise while it stays in step with this one."""

    def __init__(self, fork_server: ForkServer):
        grader_reads, worker_writes = os.pipe()
        worker_reads, grader_writes = os.pipe()
        self.process = fork_server.fork(worker_reads, worker_writes)
        os.close(worker_reads)
        os.close(worker_writes)
        self.scalar_gradients: dict[int, list] = {}
        """Result handle → the gradients a scalar loss came with (``gradient``)."""
        self.requests = os.fdopen(grader_writes, "wb")
        self.replies = os.fdopen(grader_reads, "rb")
        self.in_step = True

    def request(self, message: dict, callbacks: list[Callable] | None = None) -> Any:
        """Send ``message``; answer the worker's callbacks; return its decoded reply."""
        buffer = io.BytesIO()
        _ToWorker(buffer, callbacks if callbacks is not None else []).dump(message)
        self.in_step = False  # until its answer is read whole: a timeout in between breaks the pair
        try:
            write_frame(self.requests, buffer.getvalue())
            while True:
                reply = wire_format.decode(read_frame(self.replies))
                if not isinstance(reply, dict):
                    raise WorkerGone("the submission's process sent something that is not a reply")
                if "callback" not in reply:
                    break
                self._answer_callback(reply, callbacks or [])
        except (EOFError, BrokenPipeError, wire_format.WireError) as error:
            raise WorkerGone(self._gone(error)) from None
        self.in_step = True
        return reply

    def _answer_callback(self, reply: dict, callbacks: list[Callable]) -> None:
        number = reply.get("callback")
        if not isinstance(number, int) or not 0 <= number < len(callbacks):
            raise WorkerGone("the submission's process called back a function it was not given")
        try:
            answer: dict = {
                "value": callbacks[number](*from_wire(reply["args"]), **from_wire(reply["kwargs"]))
            }
        except Exception as error:  # the test's own function failed on what the student passed it
            answer = {
                "error": type(error)(*error.args) if _by_name(type(error)) else RuntimeError(str(error))
            }
        buffer = io.BytesIO()
        _ToWorker(buffer, []).dump(answer)
        write_frame(self.requests, buffer.getvalue())

    def _gone(self, error: BaseException) -> str:
        try:
            code = self.process.wait(timeout=5)
        except subprocess.TimeoutExpired:
            return f"the submission's process sent something the grader cannot read ({error})"
        return f"the submission's process ended (exit code {code})"

    def load(self, module_name: str, impl: str, check_reference: bool, test: str, path: list[str]) -> None:
        """Load the student's module afresh in the worker; its import's error is raised here."""
        self.scalar_gradients = {}  # the worker numbers a test's results afresh
        message = {"op": "load", "module": module_name, "impl": impl, "check_reference": check_reference}
        reply = self.request({**message, "test": test, "path": path})
        if not reply.get("loaded"):
            raise raised(reply.get("error"))

    def call(
        self,
        name: str,
        reference_sink: Callable[[list[str]], None],
        *args: Any,
        driver: tuple[str, str] | None = None,
        **kwargs: Any,
    ) -> Any:
        """Run graded function ``name`` in the worker on the test's arguments (see the module), or
        ``driver(function, *args, **kwargs)`` there, ``driver`` a ``(module, name)`` it imports."""
        callbacks: list[Callable] = []
        leaves, objects = leaves_and_objects((args, kwargs))
        message = {"op": "call", "name": name, "arguments": (args, kwargs), "driver": driver}
        reply = self.request(message, callbacks)
        used = reply.get("reference") or []
        if used:
            reference_sink([str(x) for x in used])
        states = reply.get("states")
        if isinstance(states, list) and len(states) == len(objects):
            for item, state in zip(objects, states):
                if state is not None:  # None: the call left it as it was
                    apply_state(item, state)
        elif states is not None:
            raise WorkerGone(
                "the submission's process sent back the state of other arguments than it was given"
            )
        if "error" in reply:
            raise raised(reply.get("error"))
        result, grads = reply.get("result"), reply.get("scalar_grads")
        if isinstance(result, wire_format.TensorOnWire) and result.gradient_handle is not None:
            if isinstance(grads, list) and len(grads) == len(leaves):
                self.scalar_gradients[result.gradient_handle] = [
                    None if g is None else from_wire(g).detach() for g in grads
                ]
        return self._joined(result, leaves)

    def _joined(self, value: Any, leaves: list) -> Any:
        """The result, its tensors that require grad joined to the test's graph through ``leaves``."""
        if isinstance(value, wire_format.TensorOnWire):
            tensor = from_wire(dataclasses.replace(value, requires_grad=False))
            if not value.requires_grad or value.gradient_handle is None:
                return tensor
            if not leaves:
                return tensor.requires_grad_(True)
            return FromWorker.apply(self, value.gradient_handle, tensor, *leaves)
        return _rebuilt(value, lambda x: self._joined(x, leaves))

    def gradient(self, handle: int, upstream: Any) -> list:
        """The gradients of the call's inputs for ``upstream``: scaled from those a scalar loss came
        with, else asked of the worker."""
        if handle in self.scalar_gradients:
            return [None if g is None else upstream.reshape(()) * g for g in self.scalar_gradients[handle]]
        reply = self.request({"op": "gradient", "handle": handle, "upstream": upstream.detach()})
        if "error" in reply:
            raise raised(reply.get("error"))
        return [None if grad is None else from_wire(grad).detach() for grad in reply.get("grads", [])]

    def close(self) -> None:
        """Stop the worker (at once if it is out of step: mid-call when a test timed out)."""
        if self.in_step and self.process.poll() is None:
            try:
                buffer = io.BytesIO()
                pickle.dump({"op": "close"}, buffer)
                write_frame(self.requests, buffer.getvalue())
                self.process.wait(timeout=2)
            except (OSError, subprocess.TimeoutExpired):
                pass
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait()
        for stream in (self.requests, self.replies):
            try:
                stream.close()
            except OSError:
                pass
