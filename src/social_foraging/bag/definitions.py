"""Message definitions and type hashes of installed ROS interfaces, without rclpy.

rosbag2 (Jazzy) stores, for each message type, the full text of its ``.msg`` definition followed
by every type it depends on, each once, after a line of 80 ``=`` and ``MSG: pkg/Type``. Readers
that were not built with the type (``rosbags``, ``mcap_ros2``, Foxglove) decode the messages from
that text alone. This module rebuilds the same text from the ``share/<pkg>/msg/*.msg`` files of
the installed interfaces, and reads the RIHS01 type hash from the ``.json`` type description that
rosidl installs next to them.
"""

from __future__ import annotations

import json
import os
import re
import sys
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

DEFINITION_SEPARATOR = "=" * 80

# A field's type at the start of a line ("foo_msgs/Bar" in "foo_msgs/Bar[<=3] bar"): the same
# pattern rosbag2's local message definition source uses, so dependencies come out identically.
_MSG_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_IDL_INCLUDE = re.compile(r"(?:^|\n)#include\s+(?:\"|<)([a-zA-Z0-9_/]+)\.idl(?:\"|>)")
_PRIMITIVE_TYPES = frozenset(
    {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
     "uint32", "int64", "uint64", "string"}
)
_ROS_NAME = r"[a-zA-Z][a-zA-Z0-9_]*"
_TYPE_NAME = re.compile(rf"^({_ROS_NAME})/(?:({_ROS_NAME})/)?({_ROS_NAME})$")
_MAX_DEPTH = 50


class DefinitionNotFound(LookupError):
    """No installed definition file for a message type."""


@dataclass(frozen=True)
class MessageDefinition:
    """A type's schema as rosbag2 stores it: encoding ``ros2msg``/``ros2idl`` and full text."""

    type_name: str
    encoding: str
    text: str


def split_type_name(type_name: str) -> tuple[str, str, str]:
    """``pkg/msg/Type`` or ``pkg/Type`` -> (package, namespace, name); ValueError otherwise."""
    match = _TYPE_NAME.match(type_name)
    if not match:
        raise ValueError(f"not a ROS interface type name: {type_name!r}")
    package, namespace, name = match.groups()
    return package, namespace or "msg", name


def interface_prefixes() -> list[Path]:
    """Install prefixes searched for ``share/<pkg>``: AMENT_PREFIX_PATH, then this interpreter's.

    The pip-installed ROS wheels put their share directories under ``sys.prefix`` without
    setting AMENT_PREFIX_PATH, so the interpreter's prefix is always searched too.
    """
    prefixes: list[Path] = []
    for entry in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if entry:
            prefixes.append(Path(entry))
    for entry in (sys.prefix, sys.base_prefix):
        path = Path(entry)
        if path not in prefixes:
            prefixes.append(path)
    return prefixes


def find_interface_file(type_name: str, extension: str) -> Path:
    """The installed ``share/<pkg>/<ns>/<Type>.<extension>`` of a type; DefinitionNotFound if none."""
    package, namespace, name = split_type_name(type_name)
    for prefix in interface_prefixes():
        candidate = prefix / "share" / package / namespace / f"{name}.{extension}"
        if candidate.is_file():
            return candidate
    raise DefinitionNotFound(f"{type_name}: no share/{package}/{namespace}/{name}.{extension}")


def _dependencies(text: str, package: str, encoding: str) -> list[str]:
    """Sorted dependency names as written (rosbag2 keeps them in a std::set)."""
    found: set[str] = set()
    if encoding == "ros2msg":
        for field_type in _MSG_FIELD_TYPE.findall(text):
            if field_type in _PRIMITIVE_TYPES:
                continue
            found.add(field_type if "/" in field_type else f"{package}/{field_type}")
    else:
        found.update(_IDL_INCLUDE.findall(text))
    return sorted(found)


def _full_text(type_name: str, encoding: str) -> str:
    extension = "msg" if encoding == "ros2msg" else "idl"
    label = "MSG" if encoding == "ros2msg" else "IDL"
    seen: set[str] = set()

    def append(name: str, depth: int) -> str:
        if depth <= 0:
            raise DefinitionNotFound(f"{type_name}: dependency chain deeper than {_MAX_DEPTH}")
        text = find_interface_file(name, extension).read_text(encoding="utf-8")
        result = text
        for dependency in _dependencies(text, split_type_name(name)[0], encoding):
            if dependency not in seen:
                seen.add(dependency)
                result += f"\n{DEFINITION_SEPARATOR}\n{label}: {dependency}\n"
                result += append(dependency, depth - 1)
        return result

    if encoding == "ros2msg":
        return append(type_name, _MAX_DEPTH)
    return f"{DEFINITION_SEPARATOR}\n{label}: {type_name}\n" + append(type_name, _MAX_DEPTH)


@lru_cache(maxsize=None)
def message_definition(type_name: str) -> MessageDefinition:
    """The concatenated definition of ``pkg/msg/Type`` as rosbag2 writes it into a bag.

    Falls back to the ``.idl`` files (encoding ``ros2idl``) when a ``.msg`` is missing, as
    rosbag2 does; raises DefinitionNotFound when neither is installed.
    """
    try:
        return MessageDefinition(type_name, "ros2msg", _full_text(type_name, "ros2msg"))
    except DefinitionNotFound:
        return MessageDefinition(type_name, "ros2idl", _full_text(type_name, "ros2idl"))


@lru_cache(maxsize=None)
def type_description_hash(type_name: str) -> str:
    """The RIHS01 hash of an installed type from its ``.json`` description; '' if unavailable."""
    package, namespace, name = split_type_name(type_name)
    full_name = f"{package}/{namespace}/{name}"
    try:
        path = find_interface_file(type_name, "json")
        description = json.loads(path.read_text(encoding="utf-8"))
    except (DefinitionNotFound, OSError, ValueError):
        return ""
    for entry in description.get("type_hashes", []):
        if entry.get("type_name") == full_name:
            return str(entry.get("hash_string", ""))
    return ""
