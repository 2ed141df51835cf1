"""How the grading tests call a student's code: a raw error becomes a message that names its cause.

A torch or numpy error raised deep inside a student's function ("element 0 of tensors does not
require grad", "low >= high") says nothing about what to fix. Every grading test calls the graded
functions through ``call`` (and runs ``backward`` on the losses they return through ``backward``):
an error fails the test with a sentence that names the function, what the error means where it is
a common one, and what to check. ``NotImplementedError`` (an unwritten stub) passes through as it is.

Not a test module (no ``test_`` prefix): the test files of this folder import it by name, as
pytest puts their folder on ``sys.path``; it does not import torch, which the NumPy exercises'
grading processes never load.
"""

from __future__ import annotations

import re
from typing import Any

import pytest

KNOWN_CAUSES: tuple[tuple[str, str], ...] = (
    (
        r"does not require grad|does not have a grad_fn",
        "the loss has no gradient: something on its way was cut off from the graph (.detach(), "
        "torch.no_grad(), .item(), float() or a trip through numpy)",
    ),
    (
        r"low >= high|high <= 0|low > high",
        "rng.integers(low, high) needs low < high and never returns high itself (its upper bound is "
        "exclusive)",
    ),
    (
        r"must match the size of tensor|could not be broadcast|shapes cannot be multiplied",
        "two arrays of shapes that do not fit were combined: print the shape of each",
    ),
    (
        r"backward through the graph a second time",
        "backward() ran twice through the same graph: compute the loss afresh for each backward()",
    ),
    (
        r"leaf Variable that requires grad is being used in an in-place operation",
        "a parameter was changed in place while autograd records: do it under torch.no_grad()",
    ),
    (
        r"axis \S+ is out of bounds",
        "the array has fewer dimensions than the axis asked for: print its shape",
    ),
    (
        r"out of bounds|index \S+ is out of range",
        "an index past the end of an array (an off-by-one?)",
    ),
)
"""``(pattern of a raw error's message, what it means)`` for the errors students meet most."""


def explain(name: str, error: BaseException, hint: str) -> str:
    """``<name> raised <Type>: <first line>[: what it means]; <hint>``."""
    text = str(error).strip()
    first = text.splitlines()[0] if text else ""
    meaning = next((words for pattern, words in KNOWN_CAUSES if re.search(pattern, text)), None)
    return (
        f"{name} raised {type(error).__name__}: {first}" + (f": {meaning}" if meaning else "") + f"; {hint}"
    )


def _naming_the_cause(name: str, hint: str, function: Any, *args: Any, **kwargs: Any) -> Any:
    """``function(*args, **kwargs)``, which runs graded function ``name``; an error raised inside it
    fails the test, naming the cause (``NotImplementedError`` passes through)."""
    try:
        return function(*args, **kwargs)
    except NotImplementedError:
        raise
    except Exception as error:
        pytest.fail(explain(name, error, hint))


def call(module: Any, name: str, hint: str, *args: Any, **kwargs: Any) -> Any:
    """``module.<name>(*args, **kwargs)``; an error raised inside it fails the test, naming the cause."""
    return _naming_the_cause(name, hint, getattr(module, name), *args, **kwargs)


def drive(module: Any, name: str, driver: Any, hint: str, *args: Any, **kwargs: Any) -> Any:
    """``driver(module.<name>, *args, **kwargs)``, where the student's code runs (a test's loop of
    thousands of calls: ``tabular_runs``); an error raised in it fails the test, naming the cause."""
    driven = getattr(module, "driven", None)  # a plain module (the mutation table's) runs it here
    run = (
        driven(name, driver) if driven is not None else lambda *a, **k: driver(getattr(module, name), *a, **k)
    )
    return _naming_the_cause(name, hint, run, *args, **kwargs)


def descend(parameters: list, lr: float) -> None:
    """One gradient-descent step, ``θ ← θ − lr ∇θ``, then the gradients cleared: ``torch.optim.SGD``'s
    step without momentum, written out, because an optimiser's ``step()`` imports ``torch._dynamo``
    (1.56 s) in a grading process whose exercise steps no optimiser of its own."""
    import torch

    with torch.no_grad():
        for parameter in parameters:
            parameter -= lr * parameter.grad
            parameter.grad = None


def must_raise_value_error(module: Any, name: str, why: str, *args: Any, **kwargs: Any) -> None:
    """``module.<name>(*args)`` must raise ``ValueError``; else the test fails, saying ``why``."""
    function = getattr(module, name)
    try:
        function(*args, **kwargs)
    except ValueError:
        return
    except NotImplementedError:
        raise
    except Exception as error:
        pytest.fail(f"{explain(name, error, why)} (raise ValueError yourself, before anything else fails)")
    pytest.fail(why)


def tensor(value: Any, name: str) -> Any:
    """``value`` if it is a torch tensor; else the test fails, saying what ``name`` returned instead."""
    import torch  # only the exercises that use torch come here

    if not isinstance(value, torch.Tensor):
        pytest.fail(
            f"{name} must return a torch tensor (keep the computation in torch, so gradients can flow), "
            f"got {type(value).__name__}"
        )
    return value


def backward(loss: Any, name: str, hint: str) -> None:
    """``loss.backward()`` on the loss ``name`` returned; a loss with no gradient fails with a message."""
    tensor(loss, name)
    if not loss.requires_grad:
        pytest.fail(
            f"{name} returned a loss with no gradient (requires_grad is False, so backward() has nothing "
            f"to follow): do not .detach() it, compute it under torch.no_grad() or rebuild it from floats "
            f"or numpy; {hint}"
        )
    try:
        loss.backward()
    except Exception as error:
        pytest.fail(explain(f"backward() of {name}'s loss", error, hint))
