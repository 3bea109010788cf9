"""The YAML texts rosbag2 (Jazzy, bag metadata version 9) puts into an MCAP file.

Two texts: a channel's ``offered_qos_profiles`` (the publishers' QoS, one block per publisher) and
the ``serialized_metadata`` of the ``rosbag2`` metadata record (the ``BagMetadata`` that
``ros2 bag info`` shows). Both are emitted in the block style yaml-cpp produces, and are read back
by ``ros2 bag``, ``rosbags`` and this package's replay.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from typing import Any

import yaml

BAG_METADATA_VERSION = 9
ROS_DISTRO = "jazzy"
# RMW_DURATION_INFINITE, in nanoseconds: {sec: 9223372036, nsec: 854775807} in the YAML.
DURATION_INFINITE_NS = 9223372036854775807

# rmw enum values (rmw/types.h) -> the strings rmw_qos_*_to_str gives; rosbag2 writes
# "unknown" for the UNKNOWN value.
HISTORY_NAMES = {0: "system_default", 1: "keep_last", 2: "keep_all", 3: "unknown"}
RELIABILITY_NAMES = {0: "system_default", 1: "reliable", 2: "best_effort", 3: "unknown",
                     4: "best_available"}
DURABILITY_NAMES = {0: "system_default", 1: "transient_local", 2: "volatile", 3: "unknown",
                    4: "best_available"}
LIVELINESS_NAMES = {0: "system_default", 1: "automatic", 3: "manual_by_topic", 4: "unknown",
                    5: "best_available"}


@dataclass(frozen=True)
class QosProfile:
    """One publisher's offered QoS, with policies named as rosbag2 writes them."""

    history: str = "unknown"
    depth: int = 0
    reliability: str = "reliable"
    durability: str = "volatile"
    deadline_ns: int = DURATION_INFINITE_NS
    lifespan_ns: int = DURATION_INFINITE_NS
    liveliness: str = "automatic"
    liveliness_lease_duration_ns: int = DURATION_INFINITE_NS
    avoid_ros_namespace_conventions: bool = False


@dataclass
class TopicSummary:
    """A topic's entry of the bag metadata."""

    name: str
    type: str
    qos_profiles: list[QosProfile]
    type_hash: str
    message_count: int = 0
    serialization_format: str = "cdr"


@dataclass
class BagSummary:
    """What the ``rosbag2`` metadata record says about a single-file bag."""

    file_name: str
    starting_time_ns: int
    duration_ns: int
    message_count: int
    topics: list[TopicSummary] = field(default_factory=list)
    custom_data: dict[str, str] = field(default_factory=dict)


def _duration(nanoseconds: int) -> dict[str, int]:
    return {"sec": nanoseconds // 1_000_000_000, "nsec": nanoseconds % 1_000_000_000}


def _from_duration(node: Any) -> int:
    return int(node["sec"]) * 1_000_000_000 + int(node["nsec"])


def _qos_node(profile: QosProfile) -> dict[str, Any]:
    return {
        "history": profile.history,
        "depth": profile.depth,
        "reliability": profile.reliability,
        "durability": profile.durability,
        "deadline": _duration(profile.deadline_ns),
        "lifespan": _duration(profile.lifespan_ns),
        "liveliness": profile.liveliness,
        "liveliness_lease_duration": _duration(profile.liveliness_lease_duration_ns),
        "avoid_ros_namespace_conventions": profile.avoid_ros_namespace_conventions,
    }


_PLAIN = re.compile(r"^[A-Za-z_/][A-Za-z0-9_/.\-]*$")
_RESERVED = {"true", "false", "yes", "no", "on", "off", "null", "~", "y", "n"}


def _scalar(value: Any) -> str:
    if value is None:
        return "~"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    text = str(value)
    if _PLAIN.match(text) and text.lower() not in _RESERVED:
        return text
    return json.dumps(text)  # a double-quoted JSON string is a valid YAML scalar


def _emit(node: Any, indent: int, lines: list[str]) -> None:
    """Block-style emitter shaped like yaml-cpp's output (sequences indented under keys)."""
    pad = " " * indent
    if isinstance(node, dict):
        for key, value in node.items():
            if isinstance(value, dict) and value:
                lines.append(f"{pad}{key}:")
                _emit(value, indent + 2, lines)
            elif isinstance(value, list) and value:
                lines.append(f"{pad}{key}:")
                _emit(value, indent + 2, lines)
            elif isinstance(value, dict):
                lines.append(f"{pad}{key}: ~")
            elif isinstance(value, list):
                lines.append(f"{pad}{key}: []")
            else:
                lines.append(f"{pad}{key}: {_scalar(value)}")
        return
    for item in node:
        if isinstance(item, (dict, list)) and item:
            nested: list[str] = []
            _emit(item, indent + 2, nested)
            nested[0] = f"{pad}- " + nested[0][indent + 2:]
            lines.extend(nested)
        else:
            lines.append(f"{pad}- {_scalar(item)}")


def _dump(node: Any) -> str:
    if isinstance(node, list) and not node:
        return "[]"
    lines: list[str] = []
    _emit(node, 0, lines)
    return "\n".join(lines)


def qos_profiles_yaml(profiles: list[QosProfile]) -> str:
    """The ``offered_qos_profiles`` channel metadata text for the given publishers."""
    return _dump([_qos_node(profile) for profile in profiles])


def parse_qos_profiles_yaml(text: str) -> list[QosProfile]:
    """Read an ``offered_qos_profiles`` text back; ValueError if it is not one."""
    if not text.strip():
        return []
    try:
        nodes = yaml.safe_load(text)
        if nodes is None:
            return []
        return [
            QosProfile(
                history=str(node["history"]),
                depth=int(node["depth"]),
                reliability=str(node["reliability"]),
                durability=str(node["durability"]),
                deadline_ns=_from_duration(node["deadline"]),
                lifespan_ns=_from_duration(node["lifespan"]),
                liveliness=str(node["liveliness"]),
                liveliness_lease_duration_ns=_from_duration(node["liveliness_lease_duration"]),
                avoid_ros_namespace_conventions=bool(node["avoid_ros_namespace_conventions"]),
            )
            for node in nodes
        ]
    except (yaml.YAMLError, KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"not an offered_qos_profiles text: {exc}") from exc


def bag_metadata_yaml(summary: BagSummary) -> str:
    """The ``serialized_metadata`` text of the ``rosbag2`` metadata record (version 9)."""
    node = {
        "version": BAG_METADATA_VERSION,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": summary.duration_ns},
        "starting_time": {"nanoseconds_since_epoch": summary.starting_time_ns},
        "message_count": summary.message_count,
        "topics_with_message_count": [
            {
                "topic_metadata": {
                    "name": topic.name,
                    "type": topic.type,
                    "serialization_format": topic.serialization_format,
                    "offered_qos_profiles": [_qos_node(p) for p in topic.qos_profiles],
                    "type_description_hash": topic.type_hash,
                },
                "message_count": topic.message_count,
            }
            for topic in summary.topics
        ],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [summary.file_name],
        "files": [
            {
                "path": summary.file_name,
                "starting_time": {"nanoseconds_since_epoch": summary.starting_time_ns},
                "duration": {"nanoseconds": summary.duration_ns},
                "message_count": summary.message_count,
            }
        ],
        "custom_data": dict(summary.custom_data),
        "ros_distro": ROS_DISTRO,
    }
    return _dump(node)
