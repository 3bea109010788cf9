"""The written file has rosbag2's Jazzy MCAP shape and is read by readers this project did not write."""

from __future__ import annotations

import pathlib

import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from social_foraging.bag.definitions import (
    DEFINITION_SEPARATOR,
    DefinitionNotFound,
    message_definition,
    type_description_hash,
)
from social_foraging.bag.rosbag2_yaml import QosProfile, parse_qos_profiles_yaml, qos_profiles_yaml
from social_foraging.bag.writer import BagWriter
from social_foraging.errors import InputError


def test_definition_is_root_then_each_dependency_once():
    text = message_definition("geometry_msgs/msg/PoseStamped").text
    blocks = text.split(f"\n{DEFINITION_SEPARATOR}\n")
    assert "Pose pose" in blocks[0] and "std_msgs/Header header" in blocks[0]
    names = [block.split("\n", 1)[0] for block in blocks[1:]]
    assert names == ["MSG: geometry_msgs/Pose", "MSG: geometry_msgs/Point",
                     "MSG: geometry_msgs/Quaternion", "MSG: std_msgs/Header",
                     "MSG: builtin_interfaces/Time"]


def test_custom_definition_resolves_package_relative_types():
    text = message_definition("social_foraging_interfaces/msg/EntityArray").text
    assert text.count("MSG: social_foraging_interfaces/Entity\n") == 1
    assert text.count("MSG: geometry_msgs/Point\n") == 1
    assert text.count("MSG: builtin_interfaces/Time\n") == 1


def test_type_hash_is_the_installed_rihs01():
    # The hash rclpy reports for std_msgs/String publishers in Jazzy.
    assert type_description_hash("std_msgs/msg/String") == (
        "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18")
    assert type_description_hash("social_foraging_interfaces/msg/TrialEvent").startswith("RIHS01_")


def test_missing_type_is_reported():
    with pytest.raises(DefinitionNotFound):
        message_definition("no_such_pkg/msg/Nothing")


def test_qos_yaml_is_rosbag2_text_and_round_trips():
    profile = QosProfile(history="keep_last", depth=7, reliability="best_effort",
                         durability="transient_local", deadline_ns=1_500_000_000)
    text = qos_profiles_yaml([profile, QosProfile()])
    assert text.startswith("- history: keep_last\n  depth: 7\n  reliability: best_effort\n")
    assert "  deadline:\n    sec: 1\n    nsec: 500000000\n" in text
    assert "    sec: 9223372036\n    nsec: 854775807" in text
    assert parse_qos_profiles_yaml(text) == [profile, QosProfile()]
    assert qos_profiles_yaml([]) == "[]"


def test_header_schemas_channels_and_metadata(team_bag):
    path, written = team_bag
    with open(path, "rb") as handle:
        reader = make_reader(handle)
        header = reader.get_header()
        summary = reader.get_summary()
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    assert header.profile == "ros2"
    assert all(s.encoding == "ros2msg" for s in summary.schemas.values())
    assert {s.name for s in summary.schemas.values()} >= {
        "social_foraging_interfaces/msg/TrialEvent", "geometry_msgs/msg/PoseStamped"}
    for channel in summary.channels.values():
        assert channel.message_encoding == "cdr"
        assert parse_qos_profiles_yaml(channel.metadata["offered_qos_profiles"])
        schema = summary.schemas[channel.schema_id]
        assert channel.metadata["topic_type_hash"] == type_description_hash(schema.name)
    trial_channel = next(c for c in summary.channels.values() if c.topic == "/world/trial")
    assert "durability: transient_local" in trial_channel.metadata["offered_qos_profiles"]
    assert summary.statistics.message_count == len(written)
    assert summary.statistics.chunk_count > 1 and summary.chunk_indexes
    assert all(index.message_index_length > 0 for index in summary.chunk_indexes)
    bag_metadata = yaml.safe_load(metadata["rosbag2"]["serialized_metadata"])
    assert bag_metadata["version"] == 9 and bag_metadata["storage_identifier"] == "mcap"
    assert bag_metadata["message_count"] == len(written)
    assert bag_metadata["relative_file_paths"] == [path.name]
    counts = {t["topic_metadata"]["name"]: t["message_count"]
              for t in bag_metadata["topics_with_message_count"]}
    assert counts["/robot_1/pose"] == sum(1 for item, _ in written if item.topic == "/robot_1/pose")


def _compare(decoded, original, path="msg"):
    """Field-by-field equality of a decoded message and the rclpy original."""
    if hasattr(original, "get_fields_and_field_types"):
        for name in original.get_fields_and_field_types():
            _compare(getattr(decoded, name), getattr(original, name), f"{path}.{name}")
    elif isinstance(original, (list, tuple)) or hasattr(original, "tolist"):
        original = list(original)
        assert len(decoded) == len(original), path
        for k, (a, b) in enumerate(zip(decoded, original)):
            _compare(a, b, f"{path}[{k}]")
    else:
        assert decoded == original, path


def test_rosbags_reads_every_message_without_type_registration(team_bag):
    path, written = team_bag
    with AnyReader([path]) as reader:
        decoded = [(c.topic, reader.deserialize(raw, c.msgtype))
                   for c, _, raw in reader.messages()]
    assert len(decoded) == len(written)
    by_topic: dict[str, list] = {}
    for topic, message in decoded:
        by_topic.setdefault(topic, []).append(message)
    for topic in by_topic:
        originals = [item.message for item, _ in written if item.topic == topic]
        assert len(by_topic[topic]) == len(originals), topic
        for got, original in zip(by_topic[topic], originals):
            _compare(got, original, topic)


def test_mcap_ros2_decodes_every_message(team_bag):
    path, written = team_bag
    with open(path, "rb") as handle:
        reader = make_reader(handle, decoder_factories=[DecoderFactory()])
        decoded = [(channel.topic, message) for _, channel, _, message in reader.iter_decoded_messages(log_time_order=False)]
    assert len(decoded) == len(written)
    for (topic, got), (item, _) in zip(decoded, written):
        assert topic == item.topic
        _compare(got, item.message, topic)


def test_existing_bag_is_not_overwritten(tmp_path: pathlib.Path):
    path = tmp_path / "exists.mcap"
    path.write_bytes(b"precious")
    with pytest.raises(InputError, match="already exists"):
        BagWriter.create(path)
    assert path.read_bytes() == b"precious"


def test_definitions_are_found_under_ament_prefix_path(tmp_path, monkeypatch):
    share = tmp_path / "share" / "probe_msgs" / "msg"
    share.mkdir(parents=True)
    (share / "Probe.msg").write_text("Part[] parts\nstd_msgs/Header header\n")
    (share / "Part.msg").write_text("float64 weight\n")
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path))
    text = message_definition("probe_msgs/msg/Probe").text
    assert text.startswith("Part[] parts\nstd_msgs/Header header\n")
    assert f"\n{DEFINITION_SEPARATOR}\nMSG: probe_msgs/Part\nfloat64 weight\n" in text
    assert "\nMSG: std_msgs/Header\n" in text and "\nMSG: builtin_interfaces/Time\n" in text
