"""replay_bag.py over real DDS: recorded content, in order, at the requested rate."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from ros_processes import REPO, ros_env
from team_traffic import topic_types

from bag_samples import write_team_bag
from social_foraging.bag.reader import read_bag
from social_foraging.bag.replay import message_class

pytestmark = pytest.mark.ros
REPLAY = str(REPO / "scripts" / "replay_bag.py")


class Listener:
    """Raw subscriptions on the given topics in their own context; keeps bytes and arrival times."""

    def __init__(self, domain_id: int, topics: dict[str, str]) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = Node("replay_listener", context=self.context)
        self.received: list[tuple[str, bytes, float]] = []
        self._lock = threading.Lock()
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        for name, type_name in topics.items():
            self.node.create_subscription(message_class(type_name), name,
                                          self._callback(name), qos, raw=True)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=self.executor.spin, daemon=True)
        self._thread.start()

    def _callback(self, topic: str):
        def on_message(data: bytes) -> None:
            with self._lock:
                self.received.append((topic, data, time.monotonic()))
        return on_message

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=2.0)
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)
        self._thread.join(timeout=5)


def same_payload(received: bytes, recorded: bytes) -> bool:
    """Equal CDR payloads: DDS may pad a sample's serialized payload to a multiple of 4 bytes."""
    return received[: len(recorded)] == recorded and len(received) - len(recorded) in range(4)


def same_sequence(received: list[bytes], recorded: list[bytes]) -> bool:
    """The same payloads, in the same order, none missing."""
    return len(received) == len(recorded) and all(map(same_payload, received, recorded))


def _replay(bag, domain_id, *args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, REPLAY, str(bag), *args], env=ros_env(domain_id),
                          capture_output=True, text=True, timeout=120)


def test_replay_delivers_recorded_content_in_order_at_rate(tmp_path, domain_id):
    bag = tmp_path / "team.mcap"
    write_team_bag(bag, trials=1, robots=2, steps=60)  # 6 s of sim time
    recorded = read_bag(bag)
    topics = topic_types(2)
    listener = Listener(domain_id, topics)
    try:
        run = _replay(bag, domain_id, "--rate", "4", "--wait-for-subscribers", "--delay", "60")
        time.sleep(0.5)
    finally:
        listener.close()
    assert run.returncode == 0, run.stderr
    for topic in topics:
        expected = [m.data for m in recorded.messages_on(topic)]
        got = [data for name, data, _ in listener.received if name == topic]
        assert same_sequence(got, expected), topic
    arrivals = [t for _, _, t in listener.received]
    span = (recorded.messages[-1].log_time_ns - recorded.messages[0].log_time_ns) * 1e-9
    assert arrivals[-1] - arrivals[0] == pytest.approx(span / 4, abs=0.25)
    # Spacing follows the recording: the midpoint of the recording arrives mid-replay.
    clock = [t for name, _, t in listener.received if name == "/clock"]
    assert clock[len(clock) // 2] - clock[0] == pytest.approx((clock[-1] - clock[0]) / 2, abs=0.15)


def test_replay_from_a_trial_with_topic_selection(tmp_path, domain_id):
    bag = tmp_path / "team.mcap"
    write_team_bag(bag, trials=2, robots=2, steps=30)
    recorded = read_bag(bag)
    listener = Listener(domain_id, {"/world/trial": topic_types(2)["/world/trial"],
                             "/clock": "rosgraph_msgs/msg/Clock",
                             "/robot_1/pose": "geometry_msgs/msg/PoseStamped"})
    try:
        run = _replay(bag, domain_id, "--topics", "/world/trial", "--start-trial", "1", "--rate", "10",
                      "--wait-for-subscribers", "--delay", "60")
        time.sleep(0.5)
    finally:
        listener.close()
    assert run.returncode == 0, run.stderr
    events = [data for name, data, _ in listener.received if name == "/world/trial"]
    # trial 1's START and END only
    assert same_sequence(events, [m.data for m in recorded.messages_on("/world/trial")][2:])
    start_ns = recorded.messages_on("/world/trial")[2].log_time_ns
    clocks = [data for name, data, _ in listener.received if name == "/clock"]
    assert same_sequence(
        clocks, [m.data for m in recorded.messages_on("/clock") if m.log_time_ns >= start_ns])
    assert not [1 for name, _, _ in listener.received if name == "/robot_1/pose"]  # not selected


def test_waiting_for_subscribers_names_the_topics_none_joined_and_replays_anyway(tmp_path, domain_id):
    bag = tmp_path / "team.mcap"
    write_team_bag(bag, trials=1, robots=1, steps=10)
    run = _replay(bag, domain_id, "--topics", "/world/trial", "--rate", "100", "--wait-for-subscribers",
                  "--delay", "0.5")       # nothing subscribes on this domain
    assert run.returncode == 0, run.stderr
    assert "no subscriber after 0.5 s on /clock, /world/trial; replaying anyway" in run.stderr
    assert "replayed" in run.stdout


@pytest.mark.parametrize("args, field", [(["--start-trial", "9"], "--start-trial"),
                                         (["--topics", "/nope"], "--topics"),
                                         (["--rate", "0"], "--rate")])
def test_replay_bad_input_is_one_line_exit_2(tmp_path, domain_id, args, field):
    bag = tmp_path / "team.mcap"
    write_team_bag(bag, trials=1, robots=1, steps=10)
    run = _replay(bag, domain_id, *args)
    assert run.returncode == 2
    assert run.stderr.count("\n") == 1 and field in run.stderr and "Traceback" not in run.stderr


def test_loop_repeats_until_interrupted(tmp_path, domain_id):
    bag = tmp_path / "team.mcap"
    write_team_bag(bag, trials=1, robots=1, steps=20)  # 2 s of sim time
    recorded = read_bag(bag).messages_on("/world/trial")
    listener = Listener(domain_id, {"/world/trial": topic_types(1)["/world/trial"]})
    replay = subprocess.Popen([sys.executable, REPLAY, str(bag), "--loop", "--rate", "10",
                               "--delay", "3"], env=ros_env(domain_id), stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        deadline = time.monotonic() + 30
        while len(listener.received) < 4 * len(recorded) and time.monotonic() < deadline:
            time.sleep(0.05)
        replay.send_signal(signal.SIGINT)
        try:
            _, stderr = replay.communicate(timeout=20)
        except subprocess.TimeoutExpired as stuck:
            stderr = f"still running 20 s after SIGINT; its stderr:\n{(stuck.stderr or b'').decode(errors='replace')}"
    finally:
        if replay.poll() is None:
            os.killpg(replay.pid, signal.SIGKILL)
            replay.wait(timeout=10)
        listener.close()
    assert replay.returncode == 0, stderr
    events = [data for _, data, _ in listener.received]
    # Every loop in order: START, END, START, END, ... (from the first START this listener saw).
    first = next(k for k, got in enumerate(events) if same_payload(got, recorded[0].data))
    assert len(events) - first >= 2 * len(recorded)
    assert all(same_payload(got, recorded[k % len(recorded)].data)
               for k, got in enumerate(events[first:]))


@pytest.mark.slow
def test_ctrl_c_ends_a_looping_replay_within_5_s_every_time_beside_a_cpu_hog(tmp_path, domain_id):
    """SIGINT at seeded moments over start-up, discovery and playback: each replay ends within the
    5 s promise, by itself (exit 0 or 130) and never by the watchdog (which dumps the stacks)."""
    import random
    bag = tmp_path / "team.mcap"
    write_team_bag(bag, trials=1, robots=1, steps=20)
    moments = random.Random(21).sample([0.05 * k for k in range(10, 40)], 10)   # from the first import on
    hog = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        for attempt, moment in enumerate(moments):
            log = tmp_path / f"replay_{attempt}.log"
            with open(log, "w") as out:
                replay = subprocess.Popen([sys.executable, REPLAY, str(bag), "--loop", "--rate", "10",
                                           "--delay", "0.3"], env=ros_env(domain_id), stdout=out,
                                          stderr=subprocess.STDOUT, start_new_session=True)
            try:
                time.sleep(moment)
                replay.send_signal(signal.SIGINT)
                sent = time.monotonic()
                try:
                    code = replay.wait(timeout=15)
                except subprocess.TimeoutExpired:
                    code = "still running 15 s after SIGINT"    # the log below names where it stood
                took = time.monotonic() - sent
            finally:
                if replay.poll() is None:
                    os.killpg(replay.pid, signal.SIGKILL)
                    replay.wait(timeout=10)
            output = log.read_text()
            assert code in (0, 130) and "Traceback" not in output, (attempt, moment, code, output[-3000:])
            assert took < 5.0, (attempt, moment, took)
    finally:
        hog.kill()
        hog.wait()
