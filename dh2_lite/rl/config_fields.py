"""What every part of a run's settings does with its fields: check them against their ranges, and read
them from text.

The settings come in parts, each a frozen dataclass that knows its own fields: the algorithm's
(``rl.config.AlgorithmConfig``) and the loop's (``run.loop_config.LoopConfig``), composed by
``run.settings.TrainConfig``. The checks and the text parsing are the same for every part, so they
are written once, here, and each part hands over its own ranges (its ``INT_RANGES``...).
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import reprlib
import typing

from dh2_lite.errors import UserError

_SHORT = reprlib.Repr()
_SHORT.maxtuple = _SHORT.maxlist = 10
_SHORT.maxstring = _SHORT.maxother = 60


def shown(value: object) -> str:
    """``repr(value)``, cut short: a hand-edited file may hold a list of a million widths."""
    try:
        return _SHORT.repr(value)
    except ValueError:  # an int of more digits than Python converts to text
        return f"an {type(value).__name__} too long to print"


def is_whole(value: object) -> bool:
    """An int (NumPy's too), not a bool."""
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def is_number(value: object) -> bool:
    """An int or a float (NumPy's too), not a bool."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _range(low: float, high: float, low_included: bool) -> str:
    """``(0, 1]``, ``[0, 64]``, ``greater than 0`` or ``of 0 or more``, in words for a message."""
    if math.isinf(high):
        return f"of {low:g} or more" if low_included else f"greater than {low:g}"
    return f"in {'[' if low_included else '('}{low:g}, {high:g}]"


def check_fields(
    settings: object,
    int_ranges: dict[str, tuple[int, int | None]],
    float_ranges: dict[str, tuple[float, float, bool]],
    bool_fields: tuple[str, ...],
) -> None:
    """Raise UserError, in one line naming the field, its value and the range accepted, unless each
    field of ``settings`` named in the ranges lies in its range (every float finite) and each of
    ``bool_fields`` is true or false."""
    for name in bool_fields:
        if not isinstance(getattr(settings, name), bool):
            raise UserError(
                f"config field {name} must be true or false, got {shown(getattr(settings, name))}"
            )
    for name, (least, most) in int_ranges.items():
        value = getattr(settings, name)
        if not is_whole(value) or value < least or (most is not None and value > most):
            accepted = f"at least {least}" if most is None else f"from {least} to {most}"
            raise UserError(f"config field {name} must be a whole number {accepted}, got {shown(value)}")
    for name, (low, high, low_included) in float_ranges.items():
        value = getattr(settings, name)
        finite = is_number(value) and math.isfinite(value)
        if not (finite and (value >= low if low_included else value > low) and value <= high):
            raise UserError(
                f"config field {name} must be a finite number {_range(low, high, low_included)}, "
                f"got {shown(value)}"
            )


def field_types(settings_class: type) -> dict[str, type]:
    """Each field of the dataclass ``settings_class`` with its type: int, float, bool, str, or tuple."""
    hints = typing.get_type_hints(settings_class)
    return {
        field.name: typing.get_origin(hints[field.name]) or hints[field.name]
        for field in dataclasses.fields(settings_class)
    }


def value_from_text(kind: type, text: str) -> object:
    """``text`` as a value of ``kind`` (a ``field_types`` type); ValueError if it is not one.

    Booleans are true/false (yes/no, 1/0), whole numbers may be written ``1e5`` or ``100_000``, and a
    tuple of widths ``256,256,256`` (or ``256x256``, ``(256, 256)``).
    """
    text = text.strip()
    if kind is bool:
        words = {"true": True, "1": True, "yes": True, "false": False, "0": False, "no": False}
        if text.lower() not in words:
            raise ValueError("expected true or false")
        return words[text.lower()]
    if kind is int:
        number = float(text.replace("_", ""))
        if not number.is_integer():
            raise ValueError("expected a whole number")
        return int(number)
    if kind is float:
        return float(text)
    if kind is tuple:
        widths = [part for part in text.strip("()[] ").replace("x", ",").split(",") if part.strip()]
        return tuple(int(part) for part in widths)
    return text


def unknown_fields(settings_class: type, values: dict) -> list[str]:
    """The keys of ``values`` that are no field of ``settings_class``, sorted."""
    known = {field.name for field in dataclasses.fields(settings_class)}
    return sorted(set(values) - known)


def written_by_another_version(unknown: list[str]) -> UserError:
    """The one-line refusal of saved settings holding fields this version does not have."""
    return UserError(
        f"unknown config fields {unknown}: this checkpoint was written by another version of dh2_lite"
    )
