"""Settings from text: ``train --set FIELD=VALUE`` (and the benches' ``--set``) as typed fields, and
a ``TrainConfig`` with them applied and checked.

Each part reads its own fields (``AlgorithmConfig.from_text``, ``LoopConfig.from_text``); this module
finds the part by the field's name (``run.settings.owner_of``: names are unique across the parts),
so ``--set her_k=8`` and ``--set pipelined=false`` are written alike::

    config = apply_overrides(preset("fast"), parse_overrides(["her_k=8", "hidden_sizes=256,256"]))
"""

from __future__ import annotations

from typing import Any

from dh2_lite.errors import UserError
from dh2_lite.run.settings import PARTS, TrainConfig, owner_of


def field_types() -> dict[str, type]:
    """Each setting's type, the algorithm's fields first: int, float, bool, str, or tuple (of ints)."""
    return {
        name: kind for settings_class in PARTS.values() for name, kind in settings_class.field_types().items()
    }


RENAMED_FIELDS = {"demo_priority": "demo_sampling=prioritized (or uniform)"}
"""Fields of older versions, and what to write now."""


def _unknown_field(name: str, shown: str) -> UserError:
    """The one-line refusal of an unknown field ``name`` (``shown`` as the user wrote it)."""
    if name in RENAMED_FIELDS:
        return UserError(f"{shown}: {name} is now {RENAMED_FIELDS[name]}")
    return UserError(f"{shown}: expected FIELD=VALUE with FIELD one of: {_valid_fields()}")


def _valid_fields() -> str:
    return ", ".join(f"{name} ({kind.__name__})" for name, kind in field_types().items())


def parse_overrides(items: list[str]) -> dict[str, object]:
    """``["FIELD=VALUE", ...]`` (``train --set``) as typed values, e.g. ``{"her_k": 8.0}``.

    Booleans are true/false, tuples of widths ``256,256,256``. Raises UserError, in
    one line listing the valid fields, for an unknown field or a value of the wrong type.
    """
    overrides: dict[str, object] = {}
    for item in items:
        name, equals, text = item.partition("=")
        name = name.strip()
        part = owner_of(name)
        if not equals or part is None:
            raise _unknown_field(name, f"--set {item!r}")
        settings_class = PARTS[part]
        try:
            overrides[name] = settings_class.from_text(name, text)
        except ValueError as error:
            kind = settings_class.field_types()[name]
            raise UserError(
                f"--set {item!r}: {text.strip()!r} is not a valid {kind.__name__} ({error}); "
                f"the fields are: {_valid_fields()}"
            ) from None
    return overrides


def apply_overrides(config: TrainConfig, overrides: dict[str, object]) -> TrainConfig:
    """``config`` with ``overrides`` replaced, each in the part that owns it, checked with ``validate``."""
    types = field_types()
    for name in overrides:
        if name not in types:
            raise _unknown_field(name, f"override {name!r}")
    typed: dict[str, Any] = {
        name: tuple(value) if types[name] is tuple else value  # type: ignore[arg-type]
        for name, value in overrides.items()
    }
    changed = config.replace(**typed)
    changed.validate()
    return changed
