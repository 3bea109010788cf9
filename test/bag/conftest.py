"""Shared fixtures of the bag tests: synthetic team bags written offline with BagWriter."""

from __future__ import annotations

import pathlib
import sys

import pytest

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))

from team_traffic import team_messages, topic_types  # noqa: E402

from social_foraging.bag.definitions import type_description_hash  # noqa: E402
from social_foraging.bag.rosbag2_yaml import QosProfile  # noqa: E402
from social_foraging.bag.writer import BagWriter, TopicInfo, TrialRecord  # noqa: E402

REPO = pathlib.Path(__file__).resolve().parents[2]
TRANSIENT_TOPICS = {"/world/trial", "/world/entities", "/world/markers"}


def write_team_bag(path: pathlib.Path, trials: int = 2, robots: int = 2, steps: int = 60,
                   chunk_size: int = 16 * 1024, scenario: pathlib.Path | None = None):
    """Write the synthetic team traffic as the recorder would; returns the messages written."""
    from rclpy.serialization import serialize_message

    writer = BagWriter.create(path, chunk_size=chunk_size)
    if scenario is not None:
        writer.write_metadata("social_foraging.scenario",
                              {"path": str(scenario), "yaml": scenario.read_text()})
    for name, type_name in topic_types(robots).items():
        durability = "transient_local" if name in TRANSIENT_TOPICS else "volatile"
        writer.add_topic(TopicInfo(name, type_name, (QosProfile(durability=durability),),
                                   type_description_hash(type_name)))
    written = []
    for k, item in enumerate(team_messages(trials, robots, steps)):
        data = serialize_message(item.message)
        writer.write(item.topic, data, item.sim_time_ns, 1_700_000_000_000_000_000 + k, k)
        written.append((item, data))
        if item.topic == "/world/trial" and item.message.event == 1:
            event = item.message
            writer.write_trial(TrialRecord(event.experiment, event.trial_index, event.start_time,
                                           item.sim_time_ns * 1e-9, event.completion_time,
                                           event.completed))
    writer.close()
    return written


@pytest.fixture(scope="session")
def team_bag(tmp_path_factory) -> tuple[pathlib.Path, list]:
    """A complete synthetic bag of 2 trials, 2 robots, with the scenario-1 field stored."""
    path = tmp_path_factory.mktemp("bags") / "team.mcap"
    written = write_team_bag(path, scenario=REPO / "config" / "scenarios" / "scenario_1.yaml")
    return path, written
