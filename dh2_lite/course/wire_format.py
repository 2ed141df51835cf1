"""What a submission's process may send the grader: data, never code.

The grading harness (``course.remote_module``) runs a student's functions in a process of their
own (``course.submission_worker``) and reads back what they returned, and what they left in the
arguments, as bytes. Those bytes come from code the grader does not trust, so they are decoded
without ``pickle`` (whose loads run code named by the bytes): a JSON tree of plain values, with
arrays and tensors as typed raw buffers beside it.

A value on the wire is one of: ``None``, ``bool``, ``int``, ``float`` (NaN and infinities
included), ``str``, ``list``, ``tuple``, ``dict`` (keys ``str`` or ``int``), a NumPy array of a
numeric or boolean dtype, a torch tensor (decoded as one, with its ``requires_grad`` flag and, where
the sender registered it, a handle to ask for its gradient), or an error (a type name and a
message). Anything else is refused by the sender; a malformed or oversized message by the reader.
"""

from __future__ import annotations

import dataclasses
import json
import math
import struct
import sys
from dataclasses import dataclass
from typing import Any

import numpy as np

MAX_MESSAGE_BYTES = 512 * 1024 * 1024
"""The most one message may hold: far above any grading test's arrays, far below the machine."""
MAX_DEPTH = 64
"""The deepest nesting a message may have."""

DTYPES = ("bool", "uint8", "int8", "int16", "int32", "int64", "float16", "float32", "float64")
"""The element types an array or tensor may have on the wire."""

_HEADER = struct.Struct("<Q")

_RECORDS: dict[str, type] = {}
"""``"module:qualname"`` → the dataclasses and named tuples a reader rebuilds (``allow_record``)."""


def allow_record(kind: type) -> type:
    """Let ``decode`` rebuild instances of the dataclass or named tuple ``kind`` (usable as a
    class decorator); every other record is refused."""
    if not (dataclasses.is_dataclass(kind) or (issubclass(kind, tuple) and hasattr(kind, "_fields"))):
        raise TypeError(f"{kind.__name__} is neither a dataclass nor a named tuple")
    _RECORDS[f"{kind.__module__}:{kind.__qualname__}"] = kind
    return kind


class WireError(ValueError):
    """A message that is not data of the kinds above, or is malformed."""


@dataclass(frozen=True)
class RemoteError:
    """An exception raised in the submission's process: its type's name and its message."""

    type_name: str
    message: str


@dataclass(frozen=True)
class TensorOnWire:
    """A decoded tensor's parts, before ``course.remote_module`` makes it a tensor again.

    ``values`` is a NumPy array of the tensor's shape; ``gradient_handle`` (or ``None``) names the
    tensor in the sender's process, for a later request of its gradient."""

    values: np.ndarray
    requires_grad: bool
    gradient_handle: int | None


def encode(value: Any, tensor_handle=None) -> bytes:
    """``value`` as bytes: an 8-byte length, a JSON tree, then the arrays' raw bytes.

    ``tensor_handle(tensor) -> int | None`` names a tensor that requires grad, so that its receiver
    can ask for its gradient later (``None``: no handle)."""
    buffers: list[bytes] = []

    def tree(item: Any, depth: int) -> Any:
        if depth > MAX_DEPTH:
            raise WireError(f"nested more than {MAX_DEPTH} deep")
        if item is None or isinstance(item, (bool, str)):
            return item
        if isinstance(item, (int, np.integer)) and not isinstance(item, (bool, np.bool_)):
            return {"int": str(int(item))}
        if isinstance(item, (float, np.floating)):
            number = float(item)
            return number if math.isfinite(number) else {"float": repr(number)}
        if isinstance(item, np.bool_):
            return bool(item)
        kind = type(item)
        if (isinstance(item, tuple) and hasattr(kind, "_fields")) or (
            dataclasses.is_dataclass(item) and not isinstance(item, type)
        ):
            names = kind._fields if isinstance(item, tuple) else [f.name for f in dataclasses.fields(item)]
            fields = [[name, tree(getattr(item, name), depth + 1)] for name in names]
            return {"record": [f"{kind.__module__}:{kind.__qualname__}", fields]}
        if isinstance(item, (list, tuple)):
            return {"list" if isinstance(item, list) else "tuple": [tree(x, depth + 1) for x in item]}
        if isinstance(item, dict):
            if not all(isinstance(key, (str, int)) and not isinstance(key, bool) for key in item):
                raise WireError("a dict whose keys are not all str or int")
            return {"dict": [[key, tree(x, depth + 1)] for key, x in item.items()]}
        if isinstance(item, np.ndarray):
            return {"array": array_entry(item)}
        if isinstance(item, BaseException):
            return {"error": [type(item).__name__, str(item)[:2000]]}
        if type(item).__name__ in ("Tensor", "Parameter") and hasattr(item, "detach"):
            values = item.detach().cpu()
            if str(values.dtype) == "torch.bfloat16":  # NumPy has no bfloat16
                values = values.float()
            handle = tensor_handle(item) if tensor_handle is not None and item.requires_grad else None
            return {
                "tensor": array_entry(values.numpy()),
                "requires_grad": bool(item.requires_grad),
                "handle": handle,
            }
        raise WireError(
            f"a {type(item).__name__} cannot go on the wire: only data (numbers, arrays, tensors)"
        )

    def array_entry(array: np.ndarray) -> dict:
        if array.dtype.name not in DTYPES:
            raise WireError(f"an array of {array.dtype.name}: only {', '.join(DTYPES)}")
        buffers.append(np.ascontiguousarray(array).tobytes())
        return {"buffer": len(buffers) - 1, "dtype": array.dtype.name, "shape": list(array.shape)}

    head = json.dumps(tree(value, 0), allow_nan=False).encode()
    body = _HEADER.pack(len(head)) + head
    lengths = _HEADER.pack(len(buffers)) + b"".join(_HEADER.pack(len(b)) for b in buffers)
    message = body + lengths + b"".join(buffers)
    if len(message) > MAX_MESSAGE_BYTES:
        raise WireError(f"a message of {len(message):,} bytes: at most {MAX_MESSAGE_BYTES:,}")
    return message


def _library_record(name: Any) -> type | None:
    """A dataclass or named tuple of the algorithm (``dh2_lite.rl``) the reader has imported already."""
    if not isinstance(name, str) or not name.startswith("dh2_lite.rl.") or name.count(":") != 1:
        return None
    module_name, qualname = name.split(":")
    kind = getattr(sys.modules.get(module_name), qualname, None)
    if isinstance(kind, type) and (dataclasses.is_dataclass(kind) or hasattr(kind, "_fields")):
        return kind
    return None


def decode(message: bytes) -> Any:
    """The value ``encode`` wrote; ``WireError`` for anything else. Tensors come back as
    ``TensorOnWire`` and errors as ``RemoteError`` (this module does not import torch)."""
    if len(message) > MAX_MESSAGE_BYTES:
        raise WireError("an oversized message")
    try:
        (head_length,) = _HEADER.unpack_from(message, 0)
        head = json.loads(message[8 : 8 + head_length])
        offset = 8 + head_length
        (count,) = _HEADER.unpack_from(message, offset)
        if count > 1_000_000:
            raise WireError("too many arrays")
        lengths = [_HEADER.unpack_from(message, offset + 8 + 8 * i)[0] for i in range(count)]
        offset += 8 + 8 * count
    except (struct.error, ValueError, RecursionError) as error:
        raise WireError(f"a malformed message ({error})") from None
    buffers = []
    for length in lengths:
        if offset + length > len(message):
            raise WireError("a message shorter than its arrays")
        buffers.append(message[offset : offset + length])
        offset += length

    def array(entry: Any) -> np.ndarray:
        if not isinstance(entry, dict) or entry.get("dtype") not in DTYPES:
            raise WireError("an array entry without a known dtype")
        shape, index = entry.get("shape"), entry.get("buffer")
        if not isinstance(shape, list) or not all(isinstance(n, int) and n >= 0 for n in shape):
            raise WireError("an array entry without a shape")
        if not isinstance(index, int) or not 0 <= index < len(buffers):
            raise WireError("an array entry naming no buffer")
        dtype = np.dtype(entry["dtype"])
        if math.prod(shape) * dtype.itemsize != len(buffers[index]):
            raise WireError("an array whose bytes do not fit its shape")
        return np.frombuffer(buffers[index], dtype=dtype).reshape(shape).copy()

    def value(item: Any, depth: int) -> Any:
        if depth > MAX_DEPTH:
            raise WireError(f"nested more than {MAX_DEPTH} deep")
        if item is None or isinstance(item, (bool, str, float)):
            return item
        if not isinstance(item, dict) or len(item) == 0:
            raise WireError(f"an unknown entry {str(item)[:80]}")
        kind = next(iter(item))
        payload = item[kind]
        if kind == "int" and isinstance(payload, str) and len(payload) < 400:
            return int(payload)
        if kind == "float" and payload in ("nan", "inf", "-inf"):
            return float(payload)
        if kind in ("list", "tuple") and isinstance(payload, list):
            items = [value(x, depth + 1) for x in payload]
            return items if kind == "list" else tuple(items)
        if kind == "dict" and isinstance(payload, list):
            pairs = {}
            for pair in payload:
                if not (isinstance(pair, list) and len(pair) == 2 and isinstance(pair[0], (str, int))):
                    raise WireError("a dict entry that is not a key and a value")
                pairs[pair[0]] = value(pair[1], depth + 1)
            return pairs
        if kind == "array":
            return array(payload)
        if kind == "record" and isinstance(payload, list) and len(payload) == 2:
            record = _RECORDS.get(payload[0]) if isinstance(payload[0], str) else None
            record = record or _library_record(payload[0])
            if record is None:
                raise WireError(f"a record of {str(payload[0])[:80]}, which the grader does not rebuild")
            if not isinstance(payload[1], list) or not all(
                isinstance(pair, list) and len(pair) == 2 and isinstance(pair[0], str) for pair in payload[1]
            ):
                raise WireError("a record whose fields are not names and values")
            fields = {name: value(x, depth + 1) for name, x in payload[1]}
            try:
                return record(**fields)
            except TypeError as error:
                raise WireError(f"a record of {record.__name__} with other fields ({error})") from None
        if kind == "error" and isinstance(payload, list) and len(payload) == 2:
            return RemoteError(str(payload[0])[:200], str(payload[1])[:2000])
        if kind == "tensor":
            handle = item.get("handle")
            if not (handle is None or isinstance(handle, int)):
                raise WireError("a tensor entry whose handle is not a number")
            return TensorOnWire(array(payload), bool(item.get("requires_grad")), handle)
        raise WireError(f"an unknown entry kind {kind[:40]!r}")

    return value(head, 0)
