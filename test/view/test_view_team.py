"""The live view of a real team (run_team.py --view over real DDS), the same view of its bag, a video of
one of its trials.

A Foxglove WebSocket client (``foxglove_client``: the ``websockets`` package speaking Foxglove's protocol)
checks the advertised channels and schemas, subscribes to the scene and decodes it with protobuf from
the advertised descriptor. Every robot of a scene stands where the tick with the scene's sim-time stamp
put it, as the bag (which keeps every tick in lockstep) says once the run is over. The bag is read by
mcap's own ROS 2 reader and by rosbags, replayed through the view, and rendered into a video.
"""

from __future__ import annotations

import json
import math
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

rclpy = pytest.importorskip("rclpy")
pytest.importorskip("social_foraging_interfaces.msg")
pytest.importorskip("foxglove")

from rclpy._rclpy_pybind11 import NodeNameNonExistentError  # noqa: E402
from foxglove_client import FoxgloveClient, protobuf_class  # noqa: E402
from ros_domains import DomainClaim  # noqa: E402
from team_support import REPO, RUN_TEAM, SMALL_SCENARIO, ros_env, train_small_policy  # noqa: E402

pytestmark = pytest.mark.ros

ROBOTS = (1, 2, 3)
SCENES = 15
NS = 1_000_000_000
REPLAY = REPO / "scripts" / "replay_bag.py"
ANALYZE = REPO / "scripts" / "analyze_bag.py"


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


class GraphProbe:
    """A node of this process, spun in a thread, that reads the ROS graph of the team's domain."""

    def __init__(self, domain: int) -> None:
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node("view_test_graph", context=self.context)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.stopping = False
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self) -> None:
        while self.context.ok() and not self.stopping:
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception:      # noqa: BLE001 - the context shut down under the spin
                if self.context.ok():
                    raise
                return

    def view_subscriptions(self, deadline: float = 60.0) -> set[str]:
        """The topics the view node subscribes to, as the graph says, once it shows the view's tick subscription."""
        end = time.monotonic() + deadline
        while True:
            try:
                topics = {name for name, _ in self.node.get_subscriber_names_and_types_by_node("view", "/")}
            except NodeNameNonExistentError:       # not discovered yet
                topics = set()
            if "/world/tick" in topics:
                return topics
            assert time.monotonic() < end, f"the view's subscriptions not discovered: {topics}"
            time.sleep(0.1)

    def close(self) -> None:
        self.stopping = True          # the spin loop ends within one spin_once, then the node goes
        self.thread.join(timeout=5)
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def _stop(child: subprocess.Popen) -> None:
    if child.poll() is None:
        os.killpg(child.pid, signal.SIGINT)
        try:
            child.wait(timeout=15)
        except subprocess.TimeoutExpired:
            os.killpg(child.pid, signal.SIGKILL)
            child.wait()


@pytest.fixture(scope="module")
def team(tmp_path_factory):
    """A team of three on its own domain, run by run_team.py --view, recording, and what a Foxglove client
    and the ROS graph showed while it ran (read here: a short run may be over before a later test looks)."""
    root = tmp_path_factory.mktemp("view_team")
    policy = train_small_policy(root / "policy.npz")
    claim = DomainClaim()
    port = free_port()
    bag = root / "team.mcap"
    argv = [sys.executable, str(RUN_TEAM), "--no-progress", "--domain-id", str(claim.domain), "--scenario",
            str(SMALL_SCENARIO), "--trials", "10", "--policy", str(policy), "--bag", str(bag), "--run-dir",
            str(root / "run"), "--view", str(port)]
    graph = GraphProbe(claim.domain)
    child = subprocess.Popen(argv, env=ros_env(claim.domain), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                             text=True, cwd=REPO, start_new_session=True)
    client = None
    try:
        client = FoxgloveClient(port, deadline=120)
        channels = client.wait_for_channels(["/scene", "/world/trial", *(f"/robot_{r}/{t}" for r in ROBOTS
                                                                           for t in ("role", "action"))], deadline=60)
        client.subscribe("/robot_1/role")
        client.subscribe("/scene")
        seen = {"channels": channels, "view_topics": graph.view_subscriptions(),
                # Scenes of the stepping (the view also shows the field before the first tick, at time 0).
                "scenes": client.messages(SCENES, accept=lambda topic, log_time, _: topic == "/scene" and log_time > 0),
                "role": client.messages(1, accept=lambda topic, *_: topic == "/robot_1/role")[0],
                "times": list(client.times)}
        client.close()
        client = None
        yield {"child": child, "bag": bag, "root": root, **seen}
    finally:
        if client is not None:
            client.close()
        _stop(child)
        graph.close()
        claim.release()


def _robot_poses(update) -> dict[int, tuple[float, float, float]]:
    """Robot id -> (x, y, yaw) of a decoded SceneUpdate (the body's centre, the heading arrow's yaw)."""
    poses = {}
    for entity in update.entities:
        if entity.id.startswith("robot_"):
            body, arrow = entity.cylinders[0].pose, entity.arrows[0].pose.orientation
            poses[int(entity.id[len("robot_"):])] = (body.position.x, body.position.y,
                                                     2.0 * math.atan2(arrow.z, arrow.w))
    return poses


def _same_yaw(a: float, b: float) -> bool:
    return abs(math.remainder(a - b, 2 * math.pi)) < 1e-9


def test_the_live_scene_follows_the_tick_snapshot_tick_by_tick(team):
    channels = team["channels"]
    scene = channels["/scene"]
    assert (scene["encoding"], scene["schemaName"], scene["schemaEncoding"]) == ("protobuf", "foxglove.SceneUpdate",
                                                                                 "protobuf")
    role = channels["/robot_1/role"]
    assert (role["encoding"], role["schemaEncoding"]) == ("json", "jsonschema")
    assert "role_q_values" in role["schema"] and "temperature" in role["schema"]
    decode = protobuf_class(scene)
    team["child"].wait(timeout=180)
    recorded = _bag_poses(team["bag"])
    stamps = []
    for _, log_time, payload in team["scenes"]:
        update = decode.FromString(payload)
        robot = next(e for e in update.entities if e.id.startswith("robot_"))
        stamp = robot.timestamp.seconds * NS + robot.timestamp.nanos
        assert stamp == log_time
        stamps.append(stamp)
        snapshot = recorded[stamp]
        shown = _robot_poses(update)
        assert set(shown) == set(snapshot)
        for rid, (x, y, yaw) in snapshot.items():
            assert shown[rid][:2] == (x, y) and _same_yaw(shown[rid][2], yaw), (stamp, rid)
        assert {"field", "home", "parking", "entities", "clock"} <= {e.id for e in update.entities}
    assert stamps == sorted(set(stamps)), "scenes go forward in sim time, one per tick shown"
    assert team["times"] and team["times"][-1] >= stamps[0]           # the server's clock is the sim clock
    # The view reads the snapshot, never the per-robot pose topics (which its subscription would turn on).
    subscribed = team["view_topics"]
    assert "/world/tick" in subscribed and not [t for t in subscribed if t.endswith("/pose")], subscribed


def test_the_role_records_reach_the_client_with_their_values(team):
    _, log_time, payload = team["role"]
    record = json.loads(payload)
    assert record["robot_id"] == 1 and record["role"] in ("picker", "sweeper")
    assert set(record["q"]) == {"picker", "sweeper"} and math.isclose(sum(record["probabilities"].values()), 1.0)
    assert log_time == record["header"]["stamp"]["sec"] * NS + record["header"]["stamp"]["nanosec"]


def test_the_run_ends_and_its_bag_holds_the_views_markers_for_any_reader(team):
    child = team["child"]
    output, _ = child.communicate(timeout=180)
    assert child.returncode == 0, output
    assert "view: open ws://localhost:" in output
    from rosbags.highlevel import AnyReader
    with AnyReader([team["bag"]]) as reader:
        connections = [c for c in reader.connections if c.topic == "/view/markers"]
        assert connections and all(c.msgtype == "visualization_msgs/msg/MarkerArray" for c in connections)
        arrays = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(connections=connections)]
    assert arrays and any(any(m.ns == "targets" for m in a.markers) for a in arrays)
    labels = [m.text for a in arrays for m in a.markers if m.ns == "robots" and m.text]
    assert any(label.startswith("R1 #") for label in labels)


def _bag_poses(bag: Path) -> dict[int, dict[int, tuple[float, float, float]]]:
    """stamp -> robot -> (x, y, yaw) of every /world/tick's pose snapshot, by mcap's ROS 2 reader."""
    poses: dict[int, dict[int, tuple[float, float, float]]] = {}
    for _, tick in _decoded(bag, ["/world/tick"]):
        stamp = tick.header.stamp.sec * NS + tick.header.stamp.nanosec
        p = tick.poses
        poses[stamp] = {int(r): (x, y, yaw) for r, x, y, yaw in zip(p.robot_ids, p.x, p.y, p.yaw)}
    return poses


def _decoded(bag: Path, topics: list[str]):
    """(channel, message) of the topics, decoded by mcap's reader with mcap_ros2's decoder."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    with open(bag, "rb") as handle:
        for _, channel, _, message in make_reader(handle, decoder_factories=[DecoderFactory()]) \
                .iter_decoded_messages(topics=topics):
            yield channel, message


def test_a_replayed_bag_serves_the_same_scene(team):
    team["child"].wait(timeout=180)
    bag, port = team["bag"], free_port()
    child = subprocess.Popen([sys.executable, str(REPLAY), str(bag), "--view", str(port), "--rate", "20",
                              "--start-trial", "9"], env=ros_env(0), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True, cwd=REPO, start_new_session=True)
    try:
        client = FoxgloveClient(port, deadline=60)
        channels = client.wait_for_channels(["/scene", "/world/trial"])
        decode = protobuf_class(channels["/scene"])
        client.subscribe("/scene")
        recorded = _bag_poses(bag)
        for _, log_time, payload in client.messages(SCENES):
            shown = _robot_poses(decode.FromString(payload))
            assert {rid: p[:2] for rid, p in shown.items()} == {rid: p[:2] for rid, p in recorded[log_time].items()}, \
                log_time
        client.close()
        stdout, stderr = child.communicate(timeout=60)
        assert child.returncode == 0, stderr
        assert stdout.strip().splitlines()[-1].startswith("served ")
    finally:
        _stop(child)


def test_a_video_of_a_trial_has_a_frame_per_step_at_the_frames_size(team):
    team["child"].wait(timeout=180)
    from PIL import Image
    import imageio.v2 as imageio
    from social_foraging.view.bag_source import BagTimeline, read_scene_bag
    from social_foraging.view.video import DEFAULT_FPS, frame_size, write_video
    bag, speed = team["bag"], 10.0
    end = next(event for _, event in _decoded(bag, ["/world/trial"]) if event.event == 1 and event.trial_index == 1)
    duration = end.header.stamp.sec + end.header.stamp.nanosec / NS - end.start_time
    expected = math.floor(duration * DEFAULT_FPS / speed + 1e-9) + 1
    mp4 = team["root"] / "trial1.mp4"
    done = subprocess.run([sys.executable, str(ANALYZE), str(bag), "--out", str(team["root"] / "analysis"),
                           "--video", str(mp4), "--trial", "1", "--speed", str(speed)],
                          env=ros_env(0), capture_output=True, text=True, cwd=REPO, timeout=120)
    assert done.returncode == 0, done.stderr
    timeline = BagTimeline(read_scene_bag(bag))
    width, height = frame_size(timeline.layout)
    reader = imageio.get_reader(mp4)
    frames = [frame.shape for frame in reader]
    assert len(frames) == expected and set(frames) == {(height, width, 3)}
    assert reader.get_meta_data()["fps"] == DEFAULT_FPS
    gif = team["root"] / "trial1.gif"
    assert write_video(timeline, gif, trial=1, speed=speed, progress=False) == expected
    with Image.open(gif) as image:
        assert image.n_frames == expected and image.size == (width, height)
