"""The process a submission's code runs in while it is graded: it calls, the grader judges.

The grading tests (pytest, the plugin, the report) run in a process that never imports a
submission (``course.remote_module``). For each exercise it starts this worker, which loads the
student's ``exNN_*.py`` by path, afresh for each test, and answers requests, one at a time, on two
pipes:

* ``call``: run one graded function on arguments the grader pickled (the grader is trusted, so
  the worker may unpickle what it sends), and send back, as data only (``course.wire_format``),
  the result, the state every argument was left in (tensors, arrays, a module's parameters and
  buffers and their gradients, an optimiser's state, a generator's state, an object's plain
  attributes), the error it raised, and the library graded functions it ran (the tripwire);
* ``gradient``: the gradient, with respect to the call's inputs that require grad, of a result
  it registered, for an upstream gradient the grader sends: how a loss computed here takes part
  in a ``backward()`` the grader runs;
* ``callback``: the other way round. A function of the test that cannot travel (a closure, a
  method of an environment) is handed over as a stub; calling it here sends its arguments (data)
  to the grader, which runs it and sends back its result.

Whatever this process does, the grader reads only data from it: a submission that rewrites
pytest, the plugin or numpy here changes nothing the grader computes.
"""

from __future__ import annotations

import functools
import os
import pickle
import struct
import sys
import types
from typing import Any, BinaryIO

from dh2_lite.course import wire_format

_LENGTH = struct.Struct("<Q")

_FUNCTION_TYPES = (
    types.FunctionType,
    types.MethodType,
    types.BuiltinFunctionType,
    types.BuiltinMethodType,
    functools.partial,
)


def read_frame(stream: BinaryIO, limit: int = wire_format.MAX_MESSAGE_BYTES) -> bytes:
    """One length-prefixed message from ``stream``; ``EOFError`` when the other end has gone."""
    head = stream.read(8)
    if len(head) < 8:
        raise EOFError("the other process closed its end")
    (length,) = _LENGTH.unpack(head)
    if length > limit:
        raise wire_format.WireError(f"a message of {length:,} bytes: at most {limit:,}")
    body = stream.read(length)
    if len(body) < length:
        raise EOFError("the other process closed its end mid-message")
    return body


def write_frame(stream: BinaryIO, message: bytes) -> None:
    stream.write(_LENGTH.pack(len(message)) + message)
    stream.flush()


class CallbackStub:
    """Stands for a test's function that cannot travel: calling it asks the grader to run it."""

    def __init__(self, number: int, name: str):
        self.number, self.name = number, name

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        return _WORKER.callback(self.number, args, kwargs)

    def __repr__(self) -> str:
        return f"<the grader's {self.name}>"


def leaves_and_objects(value: Any) -> tuple[list, list]:
    """``(tensors that require grad, stateful objects)`` reachable from ``value``, each once, in the
    order met: the grader walks its own arguments the same way, so the two lists line up.

    Walked: lists, tuples (named tuples by field), dicts, ``torch.nn.Module`` (parameters, then
    buffers), optimisers (their parameters), and other objects' attributes (``vars``). Stateful:
    tensors, arrays, modules, optimisers, NumPy and torch generators, and those other objects.
    Functions, classes and the grader's stubs are neither.
    """
    import numpy as np

    torch = sys.modules.get("torch")
    leaves: list = []
    objects: list = []
    seen: set[int] = set()

    def walk(item: Any, depth: int) -> None:
        if item is None or isinstance(item, (bool, int, float, str, bytes, np.number)) or id(item) in seen:
            return
        if depth > 32 or isinstance(item, (type, CallbackStub, *_FUNCTION_TYPES)):
            return
        seen.add(id(item))
        if isinstance(item, (list, tuple)):
            for x in item:
                walk(x, depth + 1)
        elif isinstance(item, dict):
            for x in item.values():
                walk(x, depth + 1)
        elif isinstance(item, (np.ndarray, np.random.Generator)):
            objects.append(item)
        elif torch is not None and isinstance(item, torch.Tensor):
            objects.append(item)
            if item.requires_grad:  # a leaf here; in the grader perhaps a result of its graph
                leaves.append(item)
        elif torch is not None and isinstance(item, torch.Generator):
            objects.append(item)
        elif torch is not None and isinstance(item, torch.nn.Module):
            objects.append(item)
            for tensor in [*item.parameters(), *item.buffers()]:
                walk(tensor, depth + 1)
        elif torch is not None and isinstance(item, torch.optim.Optimizer):
            objects.append(item)
            for group in item.param_groups:
                for tensor in group["params"]:
                    walk(tensor, depth + 1)
        elif isinstance(getattr(item, "__dict__", None), dict):
            objects.append(item)
            for x in vars(item).values():
                walk(x, depth + 1)

    walk(value, 0)
    return leaves, objects


def _copy_of(item: Any) -> Any:
    """What ``_unchanged`` compares ``item`` with after the call: a copy of an array's or a tensor's
    values (and gradient), or ``None`` where the state is sent whatever happened."""
    import numpy as np

    if isinstance(item, np.ndarray):
        return item.copy()
    if type(item).__name__ in ("Tensor", "Parameter"):
        grad = item.grad if item.is_leaf else None
        return (item.detach().clone(), None if grad is None else grad.clone(), item.requires_grad)
    return None


def _unchanged(item: Any, copy: Any) -> bool:
    """Whether the call left ``item`` as ``_copy_of`` found it (so its state need not travel)."""
    import numpy as np

    if copy is None:
        return False
    if isinstance(item, np.ndarray):
        return (
            item.shape == copy.shape
            and item.dtype == copy.dtype
            and np.array_equal(item, copy, equal_nan=True)
        )
    import torch

    values, grad, requires_grad = copy
    now = item.grad if item.is_leaf else None
    same_grad = (now is None and grad is None) or (
        now is not None and grad is not None and now.shape == grad.shape and torch.equal(now, grad)
    )
    return (
        requires_grad == item.requires_grad
        and item.shape == values.shape
        and item.dtype == values.dtype
        and torch.equal(item.detach(), values)
        and same_grad
    )


def state_of(item: Any) -> Any:
    """What ``course.remote_module.apply_state`` writes back into the grader's copy of ``item``."""
    import numpy as np

    torch = sys.modules.get("torch")
    if isinstance(item, np.ndarray):
        return {"array": item}
    if isinstance(item, np.random.Generator):
        return {"numpy_generator": item.bit_generator.state}
    if torch is not None:
        if isinstance(item, torch.Tensor):
            grad = item.grad if item.is_leaf else None
            return {"tensor": item.detach(), "grad": grad, "requires_grad": bool(item.requires_grad)}
        if isinstance(item, torch.Generator):
            return {"torch_generator": item.get_state()}
        if isinstance(item, torch.nn.Module):
            return {"module_training": [module.training for module in item.modules()]}
        if isinstance(item, torch.optim.Optimizer):
            return {"optimizer": item.state_dict()}
    return {"attributes": {k: v for k, v in vars(item).items() if not _synced_in_place(v) and _is_data(v)}}


def _synced_in_place(value: Any) -> bool:
    """A tensor or an array: walked as an object of its own, and written back into the grader's."""
    import numpy as np

    return isinstance(value, np.ndarray) or type(value).__name__ in ("Tensor", "Parameter")


def _is_data(value: Any, depth: int = 0) -> bool:
    """Whether ``value`` can go on the wire as it is (numbers, strings, arrays, tensors, and
    lists, tuples and dicts of them)."""
    import numpy as np

    if depth > 16:
        return False
    if value is None or isinstance(value, (bool, int, float, str, np.ndarray, np.number)):
        return True
    if type(value).__name__ in ("Tensor", "Parameter"):
        return True
    if isinstance(value, (list, tuple)):
        return all(_is_data(x, depth + 1) for x in value)
    if isinstance(value, dict):
        return all(isinstance(k, (str, int)) and _is_data(v, depth + 1) for k, v in value.items())
    return False


def _scalar_gradients(result: Any, leaves: list) -> list | None:
    """A scalar loss's gradients with respect to the inputs, sent with it: the grader's backward then
    scales them by its upstream gradient instead of asking (a loss in a loop costs one round trip,
    not two). ``None`` for anything else, or where the gradient cannot be taken here (the grader's
    ``gradient`` request then raises the error where the test calls ``backward()``)."""
    torch = sys.modules.get("torch")
    if torch is None or not leaves or not isinstance(result, torch.Tensor):
        return None
    if not result.requires_grad or result.numel() != 1:
        return None
    try:
        return list(torch.autograd.grad(result, leaves, retain_graph=True, allow_unused=True))
    except RuntimeError:
        return None


class Worker:
    """Answers the grader's requests: load an exercise module, call its functions, give gradients."""

    def __init__(self, requests: BinaryIO, replies: BinaryIO):
        self.requests, self.replies = requests, replies
        self.module: Any = None
        self.test: str = ""
        self.refused: list[str] = []
        self.results: dict[int, tuple[Any, list]] = {}

    def send(self, value: Any, tensor_handle=None) -> None:
        write_frame(self.replies, wire_format.encode(value, tensor_handle))

    def receive(self) -> dict:
        return pickle.loads(read_frame(self.requests))  # the grader's bytes: trusted

    def serve(self) -> None:
        while True:
            request = self.receive()
            if request["op"] == "load":
                sys.path[:0] = [folder for folder in request.get("path", []) if folder not in sys.path]
                self.load(request["module"], request["impl"], request["check_reference"], request["test"])
            elif request["op"] == "call":
                self.call(request["name"], request["arguments"], request.get("driver"))
            elif request["op"] == "gradient":
                self.gradient(request["handle"], request["upstream"])
            else:
                return

    def load(self, module_name: str, impl: str, check_reference: bool, test: str) -> None:
        """Load ``<impl>/<module_name>.py`` afresh for ``test`` (each test gets its own copy)."""
        from dh2_lite.course.implementation import GRADED_FUNCTIONS, load_module

        self.module, self.results = None, {}
        try:
            module = load_module(module_name, impl)
        except BaseException as error:  # noqa: BLE001  (whatever the file raises is the student's)
            self.send({"loaded": False, "error": error})
            return
        refused: list[str] = []
        if check_reference:
            from dh2_lite.course.reference_check import reference_functions
            from dh2_lite.course.reference_tripwire import note_library_functions, watching

            note_library_functions()
            refused = reference_functions(module, module_name)
            for name in GRADED_FUNCTIONS[module_name]:
                if callable(getattr(module, name, None)) and name not in refused:
                    setattr(module, name, watching(getattr(module, name), module_name, test))
        self.module, self.test, self.refused = module, test, refused
        self.send({"loaded": True})

    def call(self, name: str, arguments: tuple, driver: tuple[str, str] | None = None) -> None:
        """Run graded function ``name`` on ``arguments``, or, given ``driver`` (a module and a
        function the grader names), ``driver(function, *args, **kwargs)``: a test's loop that
        calls the function thousands of times runs here, one round trip in all."""
        import importlib

        from dh2_lite.course.reference_tripwire import reference_runs

        args, kwargs = arguments
        leaves, objects = leaves_and_objects((args, kwargs))
        before = [_copy_of(item) for item in objects]
        reply: dict[str, Any] = {}
        if name in self.refused:
            reply["reference"] = [name]
        else:
            function = getattr(self.module, name, None)
            try:
                if not callable(function):
                    raise AttributeError(f"the submission has no function {name}")
                if driver is not None:
                    args = (function, *args)
                    function = getattr(importlib.import_module(driver[0]), driver[1])
                reply["result"] = function(*args, **kwargs)
            except BaseException as error:  # noqa: BLE001  (sent back as data, raised there)
                reply["error"] = error
            reply["reference"] = reference_runs(self.test)
        reply["states"] = [
            None if _unchanged(item, old) else state_of(item) for item, old in zip(objects, before)
        ]

        def handle(tensor: Any) -> int:
            number = len(self.results) + 1
            self.results[number] = (tensor, leaves)
            return number

        reply["scalar_grads"] = _scalar_gradients(reply.get("result"), leaves)

        try:
            self.send(reply, tensor_handle=handle)
        except wire_format.WireError as error:
            shown = TypeError(f"{name} returned or left something that is not data: {error}")
            self.send({"error": shown, "states": None, "reference": reply["reference"]})

    def gradient(self, handle: int, upstream: Any) -> None:
        """The ``gradient`` request: the call's inputs' gradients for ``upstream``."""
        import torch

        output, leaves = self.results[handle]
        try:
            grads = torch.autograd.grad(output, leaves, upstream, retain_graph=True, allow_unused=True)
            self.send({"grads": list(grads)})
        except BaseException as error:  # noqa: BLE001
            self.send({"error": error})

    def callback(self, number: int, args: tuple, kwargs: dict) -> Any:
        self.send({"callback": number, "args": list(args), "kwargs": kwargs})
        answer = self.receive()
        if "error" in answer:
            raise answer["error"]
        return answer["value"]


_WORKER: Worker


def main(request_fd: int, reply_fd: int) -> None:
    """Serve the grader on two inherited pipes until it closes them or says so. Called in a fork of
    ``course.worker_fork_server``, which imported this module by its name (so the stubs the grader
    pickles find this module, not a second copy of it, as they would under ``python -m``)."""
    global _WORKER
    _WORKER = Worker(os.fdopen(request_fd, "rb"), os.fdopen(reply_fd, "wb"))
    try:
        _WORKER.serve()
    except EOFError:
        pass
