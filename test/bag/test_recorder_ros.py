"""The recorder node over real DDS: no loss, readable by foreign readers, clean and crash stops,
a killed recorder's bag repaired for every reader, and the loss it counts.

The peer process ``team_traffic.py`` publishes the team's topics with the team's QoS
(social_foraging.nodes.qos) and writes how many messages it published on each topic;
``burst_publisher.py`` makes the recorder miss messages.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time

import pytest
import yaml
from bag_samples import complete_chunks
from burst_publisher import recorded
from foreign_readers import counts, mcap_decoded, node_read, rosbags_decoded
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from ros_processes import REPO, ros_env, start, start_recorder, stop, wait_for
from rosbags.highlevel import AnyReader
from team_traffic import completion_time, topic_types

from social_foraging.bag.analysis import recorder_loss
from social_foraging.bag.bag_index import index_path
from social_foraging.bag.definitions import type_description_hash
from social_foraging.bag.reader import read_bag
from social_foraging.bag.repair import repair_bag
from social_foraging.bag.rosbag2_yaml import parse_qos_profiles_yaml
from social_foraging.errors import InputError

pytestmark = pytest.mark.ros
TRAFFIC = str(REPO / "test" / "bag" / "team_traffic.py")
BURST = str(REPO / "test" / "bag" / "burst_publisher.py")
ANALYZE = str(REPO / "scripts" / "analyze_bag.py")


def _record(tmp_path, domain_id, *, trials, robots, steps, rate, stop_signal=signal.SIGINT):
    bag = tmp_path / "run.mcap"
    counts_file = tmp_path / "counts.json"
    recorder = start_recorder(bag, domain_id, tmp_path / "recorder.log")
    try:
        traffic = subprocess.run(
            [sys.executable, TRAFFIC, str(counts_file), "--trials", str(trials), "--robots",
             str(robots), "--steps", str(steps), "--rate", str(rate)],
            env=ros_env(domain_id), capture_output=True, text=True,
            timeout=120)
        assert traffic.returncode == 0, traffic.stderr
    finally:
        code = stop(recorder, stop_signal)
    assert code == 0, (tmp_path / "recorder.log").read_text()
    return bag, json.loads(counts_file.read_text())


def _bag_counts(bag):
    contents = read_bag(bag)
    counts: dict[str, int] = {}
    for message in contents.messages:
        counts[message.topic] = counts.get(message.topic, 0) + 1
    return contents, counts


def test_no_message_lost_and_foreign_readers_decode_everything(tmp_path, domain_id):
    rate = 2000
    # 2000 msg/s sustained is twice what the lockstepped 5-robot team produces on this machine
    # (~1000 msg/s, measured on a run_team.py bag of scenario 2). With the team's QoS, /clock is
    # depth 1: on a machine loaded far beyond its 2 cores DDS may drop /clock samples at higher
    # rates before they reach any subscriber (see the report to the lead).
    trials, robots, steps = 3, 5, 200
    bag, published = _record(tmp_path, domain_id, trials=trials, robots=robots, steps=steps,
                             rate=rate)
    contents, recorded = _bag_counts(bag)
    assert contents.complete
    for topic, count in published["counts"].items():
        assert recorded.get(topic, 0) == count, topic

    # Sequence numbers of the publisher: no gaps on any topic.
    for topic in published["counts"]:
        sequences = [m.sequence for m in contents.messages_on(topic)]
        assert sorted(sequences) == list(range(1, len(sequences) + 1)), topic

    team_topics = set(topic_types(robots))
    with AnyReader([bag]) as reader:
        decoded = [(c.topic, reader.deserialize(raw, c.msgtype))
                   for c, _, raw in reader.messages() if c.topic in team_topics]
    assert len(decoded) == sum(published["counts"].values())
    events = [m for topic, m in decoded if topic == "/world/trial"]
    assert [(e.trial_index, e.event) for e in events] == [(k, ev) for k in range(trials) for ev in (0, 1)]
    entities = next(m for topic, m in decoded if topic == "/world/entities")
    assert len(entities.entities) == 20 and entities.header.frame_id == "map"

    with open(bag, "rb") as handle:
        reader = make_reader(handle, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert sum(1 for _ in reader.iter_decoded_messages(topics=sorted(team_topics))) == len(decoded)
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    channels = {c.topic: c for c in summary.channels.values()}
    trial_qos = parse_qos_profiles_yaml(channels["/world/trial"].metadata["offered_qos_profiles"])
    assert [(q.reliability, q.durability) for q in trial_qos] == [("reliable", "transient_local")]
    pose_qos = parse_qos_profiles_yaml(channels["/robot_1/pose"].metadata["offered_qos_profiles"])
    assert pose_qos[0].durability == "volatile"
    assert channels["/world/trial"].metadata["topic_type_hash"] == type_description_hash(
        "social_foraging_interfaces/msg/TrialEvent")
    bag_metadata = yaml.safe_load(metadata["rosbag2"]["serialized_metadata"])
    assert bag_metadata["message_count"] == summary.statistics.message_count

    loss = recorder_loss(contents)
    assert loss["scope"] == "whole recording"
    for topic, count in published["counts"].items():
        assert loss["topics"][topic] == {"received": count, "missed": 0}, topic
    assert sorted(loss["trials"]) == [str(k) for k in range(trials)]

    trials_read = contents.trial_records()
    assert [t.trial_index for t in trials_read] == list(range(trials))
    assert [t.completion_time for t in trials_read] == pytest.approx(
        [completion_time(k, steps) for k in range(trials)])

    # Log time is sim time (the /clock the traffic published); publish time is the wall clock.
    last_sim_ns = int(trials * (steps * 0.1 + 1.0) * 1e9)
    poses = contents.messages_on("/robot_1/pose")
    assert all(0 <= m.log_time_ns <= last_sim_ns for m in poses)
    assert poses[-1].log_time_ns > 0
    now_ns = time.time_ns()
    assert all(now_ns - 300e9 < m.publish_time_ns <= now_ns for m in poses)


def test_sigterm_closes_the_bag_cleanly(tmp_path, domain_id):
    bag, published = _record(tmp_path, domain_id, trials=1, robots=2, steps=50, rate=0,
                             stop_signal=signal.SIGTERM)
    contents, recorded = _bag_counts(bag)
    assert contents.complete
    assert recorded["/clock"] == published["counts"]["/clock"]
    with open(bag, "rb") as handle:
        assert make_reader(handle).get_summary().statistics.message_count == len(contents.messages)


def test_sigkill_mid_trial_keeps_every_complete_chunk_and_repairs_for_every_reader(tmp_path, domain_id):
    bag = tmp_path / "killed.mcap"
    recorder = start_recorder(bag, domain_id, tmp_path / "recorder.log", "max_chunk_age_s:=0.2")
    traffic = start([TRAFFIC, str(tmp_path / "counts.json"), "--trials", "6", "--robots", "2",
                     "--steps", "150", "--rate", "700"], domain_id, tmp_path / "traffic.log")
    try:
        # Kill once two trials are on record (their metadata records follow their messages).
        wait_for(lambda: bag.exists() and len(_trials_on_disk(bag)) >= 2, 60, "two recorded trials")
        recorder.send_signal(signal.SIGKILL)
        recorder.wait(timeout=10)
    finally:
        stop(recorder)
        stop(traffic)
    contents = read_bag(bag)
    assert not contents.complete
    assert contents.chunks_read == complete_chunks(bag) >= 5
    run = subprocess.run([sys.executable, str(REPO / "scripts" / "analyze_bag.py"), str(bag),
                          "--out", str(tmp_path / "report")], capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 0, run.stderr
    assert "cut short" in run.stdout
    report = json.loads((tmp_path / "report" / "analysis.json").read_text())
    assert len(report["trials"]) >= 2
    for trial in report["trials"]:
        assert trial["completion_time"] == pytest.approx(completion_time(trial["trial_index"], 150))
    assert "scripts/repair_bag.py" in run.stdout
    assert report["loss"]["scope"] == "finished trials"
    assert sorted(report["loss"]["trials"]) == [str(t["trial_index"]) for t in report["trials"]]
    assert all(c["missed"] == 0 for c in report["loss"]["topics"].values())
    _repaired_bag_reads_in_every_reader(bag, contents, tmp_path)


def _repaired_bag_reads_in_every_reader(bag, contents, tmp_path):
    """The killed recorder's bag, repaired by its index, in rosbags, mcap and @mcap/core."""
    assert index_path(bag).exists()
    repaired = repair_bag(bag)
    assert repaired.indexed_units > 0 and repaired.trials == [t.trial_index for t in contents.trial_records()]
    scan_copy = tmp_path / "scan" / bag.name
    scan_copy.parent.mkdir()
    scan_copy.write_bytes(bag.read_bytes())
    assert repair_bag(scan_copy).target.read_bytes() == repaired.target.read_bytes()
    # The chunks the tolerant reader read, less one if the kill cut its message indexes off.
    assert repaired.chunks in (contents.chunks_read, contents.chunks_read - 1)
    expected = counts([(m.topic,) for m in read_bag(repaired.target).messages])
    assert sum(expected.values()) == repaired.messages <= len(contents.messages)
    assert counts(rosbags_decoded(repaired.target)) == expected
    assert counts(mcap_decoded(repaired.target)) == expected
    foxglove = node_read(repaired.target)
    assert foxglove["counts"] == expected
    assert [pair for pair in foxglove["trialEvents"] if pair[1] == 1] == [[k, 1] for k in repaired.trials]
    assert foxglove["metadata"][-1] == "rosbag2"


def _trials_on_disk(bag):
    try:
        return read_bag(bag).trial_records()
    except InputError:  # the file may not even have its header yet
        return []


def test_recorder_records_only_the_listed_topics(tmp_path, domain_id):
    bag = tmp_path / "listed.mcap"
    recorder = start_recorder(bag, domain_id, tmp_path / "recorder.log", "topics:=[/clock,/world/trial]")
    try:
        traffic = subprocess.run(
            [sys.executable, TRAFFIC, str(tmp_path / "counts.json"), "--trials", "1", "--robots", "2",
             "--steps", "40", "--wait-for", "/clock", "/world/trial"],
            env=ros_env(domain_id), capture_output=True, text=True, timeout=60)
        assert traffic.returncode == 0, traffic.stderr
    finally:
        assert stop(recorder) == 0
    published = json.loads((tmp_path / "counts.json").read_text())["counts"]
    contents, recorded = _bag_counts(bag)
    assert recorded == {"/clock": published["/clock"], "/world/trial": published["/world/trial"]}


@pytest.mark.parametrize("params, field", [((), "bag_path"),
                                           (("scenario_path:=/no/such/scenario.yaml",), "scenario_path")])
def test_recorder_bad_input_is_one_line_exit_2(tmp_path, domain_id, params, field):
    bag = tmp_path / "exists.mcap"
    if not params:
        bag.write_bytes(b"precious")
    recorder = start_recorder(bag, domain_id, tmp_path / "recorder.log", *params)
    code = recorder.wait(timeout=30)
    stop(recorder)
    log = (tmp_path / "recorder.log").read_text()
    assert code == 2, log
    assert field in log and "Traceback" not in log
    assert (bag.read_bytes() == b"precious") if not params else not bag.exists()


def test_recorder_counts_the_messages_it_missed(tmp_path, domain_id):
    bag = tmp_path / "lossy.mcap"
    recorder = start_recorder(bag, domain_id, tmp_path / "recorder.log", "topics:=[/burst]",
                              "qos_depth:=1", "max_chunk_age_s:=0.1")
    try:
        burst = subprocess.run(
            [sys.executable, BURST, str(tmp_path / "published.json"), "--recorder-pid",
             str(recorder.pid), "--bag", str(bag)],
            env=ros_env(domain_id), capture_output=True, text=True, timeout=180)
        assert burst.returncode == 0, burst.stderr
    finally:
        recorder.send_signal(signal.SIGCONT)
        code = stop(recorder)
    assert code == 0, (tmp_path / "recorder.log").read_text()
    published = json.loads((tmp_path / "published.json").read_text())["published"]
    contents = read_bag(bag)
    # Each publisher's messages say whose they are and their number: its gaps, worked out here.
    taken = recorded(bag)
    assert sorted(taken) == [0, 1]
    received = sum(len(ks) for ks in taken.values())
    gaps = sum(b - a - 1 for ks in taken.values() for a, b in zip(ks, ks[1:]))
    for publisher, ks in taken.items():
        assert ks == sorted(ks) and ks[-1] == published[publisher] - 1
    assert gaps > 0 and received == len(contents.messages_on("/burst"))
    loss = recorder_loss(contents)
    assert loss["scope"] == "whole recording"
    assert loss["topics"] == {"/burst": {"received": received, "missed": gaps}}
    run = subprocess.run([sys.executable, ANALYZE, str(bag), "--out", str(tmp_path / "report")],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert (f"recorder loss (whole recording): {gaps} missed, {received} received on 1 topic\n"
            in run.stdout)
    assert f"\n  /burst: {gaps} missed, {received} received\n" in run.stdout
