"""What a replay publishes and when: selection, trial start and timing, without ROS.

``scripts/replay_bag.py`` publishes the plan's messages at ``wall_offset_s`` after it starts.
Timing follows the log time (receive time) of the recording, as ``ros2 bag play`` does, divided
by the rate.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass

from social_foraging.bag.definitions import DefinitionNotFound, message_definition
from social_foraging.bag.reader import BagContents, BagMessage
from social_foraging.bag.recording import EVENT_START
from social_foraging.bag.rosbag2_yaml import QosProfile, parse_qos_profiles_yaml
from social_foraging.errors import InputError

CLOCK_TOPIC = "/clock"
TRIAL_TOPIC = "/world/trial"


@dataclass(frozen=True)
class ReplayTopic:
    """A topic to republish: its type, and the QoS to offer (the first recorded publisher's)."""

    name: str
    type: str
    offer: QosProfile
    definition_matches: bool


@dataclass(frozen=True)
class ReplayPlan:
    """The messages to publish in order, each with its delay from the start of playback."""

    topics: dict[str, ReplayTopic]
    messages: list[BagMessage]
    wall_offsets_s: list[float]


def select_topics(contents: BagContents, requested: list[str] | None) -> dict[str, ReplayTopic]:
    """Topics to replay: the requested ones (all by default) plus ``/clock`` when recorded.

    InputError when a requested topic is not in the bag.
    """
    types = contents.topic_types()
    if requested:
        missing = [name for name in requested if name not in types]
        if missing:
            raise InputError(str(contents.path), "--topics", f"not in the bag: {', '.join(missing)}")
        names = set(requested) | ({CLOCK_TOPIC} & set(types))
    else:
        names = set(types)
    topics = {}
    for name in sorted(names):
        channel = contents.channel_for(name)
        try:
            offers = parse_qos_profiles_yaml(channel.metadata.get("offered_qos_profiles", ""))
        except ValueError:
            offers = []
        schema = contents.schemas[channel.schema_id]
        topics[name] = ReplayTopic(name, types[name], offers[0] if offers else QosProfile(),
                                   _same_definition(types[name], schema.data))
    return topics


def _same_definition(type_name: str, recorded: bytes) -> bool:
    try:
        return message_definition(type_name).text.encode("utf-8") == recorded
    except (DefinitionNotFound, ValueError):
        return False


def trial_start_time_ns(contents: BagContents, trial_index: int) -> int:
    """Log time of trial ``trial_index``'s START event; InputError if the bag has none."""
    for message, event in contents.decoded(TRIAL_TOPIC):
        if event.event == EVENT_START and int(event.trial_index) == trial_index:
            return message.log_time_ns
    raise InputError(str(contents.path), "--start-trial", f"no START of trial {trial_index} in the bag")


def make_plan(contents: BagContents, requested: list[str] | None = None, rate: float = 1.0,
              start_trial: int | None = None) -> ReplayPlan:
    """The replay of a bag: selected topics from the start (or a trial's START), paced by ``rate``."""
    if not rate > 0:
        raise InputError(str(contents.path), "--rate", f"must be positive, got {rate}")
    topics = select_topics(contents, requested)
    start_ns = trial_start_time_ns(contents, start_trial) if start_trial is not None else None
    messages = [m for m in contents.messages if m.topic in topics
                and (start_ns is None or m.log_time_ns >= start_ns)]
    if not messages:
        raise InputError(str(contents.path), "", "no messages to replay")
    origin = messages[0].log_time_ns
    offsets = [(m.log_time_ns - origin) * 1e-9 / rate for m in messages]
    return ReplayPlan(topics, messages, offsets)


def message_class(type_name: str):
    """The installed Python class of ``pkg/msg/Type``; ImportError/AttributeError if missing."""
    package, namespace, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.{namespace}"), name)
