"""ROS-free rules of the recorder: which topics to record, which QoS to request, trial marks.

The recorder node (``social_foraging.nodes.recorder``) only translates rclpy objects to these
types and back.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable

from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory

from social_foraging.bag.definitions import MessageDefinition
from social_foraging.bag.rosbag2_yaml import QosProfile
from social_foraging.bag.writer import MESSAGE_ENCODING, TrialRecord

TRIAL_EVENT_TYPE = "social_foraging_interfaces/msg/TrialEvent"
EVENT_START = 0
EVENT_END = 1


def is_hidden_topic(name: str) -> bool:
    """Hidden topics (a name token starting with ``_``), which ``ros2 bag record -a`` skips."""
    return any(token.startswith("_") for token in name.split("/") if token)


def topics_to_record(available: Iterable[tuple[str, list[str]]], requested: list[str],
                     already: Iterable[str]) -> tuple[list[tuple[str, str]], list[str]]:
    """New (topic, type) pairs to subscribe to, and the names skipped for having several types.

    ``available`` is the graph's (name, types) list; ``requested`` empty means every visible topic
    (``ros2 bag record -a``), otherwise exactly those names.
    """
    done = set(already)
    wanted = set(requested)
    chosen: list[tuple[str, str]] = []
    ambiguous: list[str] = []
    for name, types in available:
        if name in done or (wanted and name not in wanted) or (not wanted and is_hidden_topic(name)):
            continue
        if len(types) != 1:
            ambiguous.append(name)
            continue
        chosen.append((name, types[0]))
    return chosen, ambiguous


@dataclass(frozen=True)
class RequestedQos:
    """The subscription policies that connect to every offered publisher (as rosbag2 adapts)."""

    reliable: bool
    transient_local: bool


def adapt_request_to_offers(offers: list[QosProfile]) -> RequestedQos:
    """Reliable only if every publisher is, transient-local only if every publisher is.

    A reliable subscription would not match a best-effort publisher, and a transient-local one
    not a volatile publisher, so the request falls back as soon as one publisher offers less.
    """
    if not offers:
        return RequestedQos(reliable=True, transient_local=False)
    return RequestedQos(
        reliable=all(offer.reliability == "reliable" for offer in offers),
        transient_local=all(offer.durability == "transient_local" for offer in offers),
    )


class TrialTracker:
    """Turns the /world/trial events (CDR bytes) into per-trial metadata records."""

    def __init__(self, definition: MessageDefinition) -> None:
        schema = Schema(id=1, name=definition.type_name, encoding=definition.encoding,
                        data=definition.text.encode("utf-8"))
        decode = DecoderFactory().decoder_for(MESSAGE_ENCODING, schema)
        if decode is None:
            raise ValueError(f"{definition.type_name}: cannot decode a {definition.encoding} schema")
        self._decode = decode

    def on_event(self, data: bytes) -> TrialRecord | None:
        """The finished trial's record for an END event, None for any other event."""
        event = self._decode(data)
        if event.event != EVENT_END:
            return None
        stamp = event.header.stamp
        return TrialRecord(
            experiment=event.experiment,
            trial_index=int(event.trial_index),
            start_time=float(event.start_time),
            end_time=stamp.sec + stamp.nanosec * 1e-9,
            completion_time=float(event.completion_time),
            completed=bool(event.completed),
        )
