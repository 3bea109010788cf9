"""Deterministic, fully populated samples of every custom message, for round-trip tests.

Every field, nested ones included, gets a value that differs from its default, so a field that a
transport drops or mangles makes the comparison fail.
"""

from __future__ import annotations

import importlib
import pathlib

from rosidl_parser.definition import (
    AbstractNestedType,
    BasicType,
    BoundedString,
    NamespacedType,
    UnboundedString,
)

MSG_DIR = pathlib.Path(__file__).resolve().parents[2] / "msg"
PACKAGE = "social_foraging_interfaces"


def message_names() -> list[str]:
    """Names of every .msg file in the project's msg/ folder."""
    return sorted(p.stem for p in MSG_DIR.glob("*.msg"))


def message_class(name: str, package: str = PACKAGE):
    """The generated Python class of ``package/msg/name``."""
    return getattr(importlib.import_module(f"{package}.msg"), name)


def _value(slot_type, seed: int):
    if isinstance(slot_type, AbstractNestedType):
        return [_value(slot_type.value_type, seed + k) for k in range(2)]
    if isinstance(slot_type, (UnboundedString, BoundedString)):
        return f"sample-{seed}"
    if isinstance(slot_type, NamespacedType):
        return sample(message_class(slot_type.name, slot_type.namespaces[0]), seed)
    assert isinstance(slot_type, BasicType), slot_type
    t = slot_type.typename
    if t == "boolean":
        return seed % 2 == 1
    if t in ("float", "double"):
        return 0.25 + seed   # exactly representable in float32 and float64
    if t in ("octet", "char", "uint8", "int8"):
        return (seed * 7 + 3) % 100
    return seed * 1013 + 17


def sample(cls, seed: int = 1):
    """An instance of ``cls`` whose every field is set from ``seed``."""
    msg = cls()
    for k, (name, slot_type) in enumerate(zip(cls.__slots__, cls.SLOT_TYPES)):
        value = _value(slot_type, seed + k + 1)
        if isinstance(slot_type, AbstractNestedType) and isinstance(slot_type.value_type, BasicType):
            if slot_type.value_type.typename in ("float", "double"):
                value = [float(v) for v in value]
        setattr(msg, name.lstrip("_"), value)
    return msg
