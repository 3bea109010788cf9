"""Synthetic team bags written offline with BagWriter, as the recorder would write them."""

from __future__ import annotations

import pathlib
import shutil
import struct
from collections import Counter

from team_traffic import team_messages, topic_types

from social_foraging.bag.bag_index import index_path
from social_foraging.bag.definitions import type_description_hash
from social_foraging.bag.loss import LossLedger
from social_foraging.bag.reader import MCAP_MAGIC
from social_foraging.bag.rosbag2_yaml import QosProfile
from social_foraging.bag.writer import BagWriter, TopicInfo, TrialRecord

REPO = pathlib.Path(__file__).resolve().parents[2]
TRANSIENT_TOPICS = {"/world/trial", "/world/entities", "/world/markers"}


def write_team_bag(path: pathlib.Path, trials: int = 2, robots: int = 2, steps: int = 60,
                   chunk_size: int = 16 * 1024, scenario: pathlib.Path | None = None,
                   index_copy: pathlib.Path | None = None, drop_every: int = 0):
    """Write the synthetic team traffic as the recorder would; returns the messages written.

    Each topic's messages are numbered 1, 2, ... as a DDS publisher numbers them; with
    ``drop_every`` n, every n-th of each topic but /world/trial is not written (a message the
    recorder missed), and the loss records count it. ``index_copy``: where to copy the bag's index
    (``<bag>.index``) as it is just before the close, when it names every chunk (the close
    removes it).
    """
    from rclpy.serialization import serialize_message

    writer = BagWriter.create(path, chunk_size=chunk_size)
    if scenario is not None:
        writer.write_metadata("social_foraging.scenario",
                              {"path": str(scenario), "yaml": scenario.read_text()})
    ledger = LossLedger()
    for name, type_name in topic_types(robots).items():
        durability = "transient_local" if name in TRANSIENT_TOPICS else "volatile"
        writer.add_topic(TopicInfo(name, type_name, (QosProfile(durability=durability),),
                                   type_description_hash(type_name)))
        ledger.add_topic(name)
    written = []
    sequences: Counter[str] = Counter()
    for k, item in enumerate(team_messages(trials, robots, steps)):
        sequences[item.topic] += 1
        sequence = sequences[item.topic]
        if drop_every and item.topic != "/world/trial" and sequence % drop_every == 0:
            continue
        data = serialize_message(item.message)
        writer.write(item.topic, data, item.sim_time_ns, 1_700_000_000_000_000_000 + k, sequence)
        ledger.on_message(item.topic, item.topic.encode(), sequence)  # one publisher a topic
        written.append((item, data))
        if item.topic == "/world/trial" and item.message.event == 1:
            event = item.message
            writer.write_trial(TrialRecord(event.experiment, event.trial_index, event.start_time,
                                           item.sim_time_ns * 1e-9, event.completion_time,
                                           event.completed), ledger)
    if index_copy is not None:
        writer.flush()
        shutil.copyfile(index_path(path), index_copy)
    writer.close(loss=ledger)
    return written


def complete_chunks(path: pathlib.Path) -> int:
    """Chunk records wholly inside the file, counted by walking the record headers."""
    data = path.read_bytes()
    offset, count = len(MCAP_MAGIC), 0
    while offset + 9 <= len(data):
        opcode, length = struct.unpack_from("<BQ", data, offset)
        if offset + 9 + length > len(data):
            break
        count += opcode == 0x06
        offset += 9 + length
    return count
