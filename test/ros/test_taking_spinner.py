"""TakingSpinner (nodes/raw_take.py): what a node subscribes to while it spins is served, what it destroys is let go."""

from __future__ import annotations

import time

import pytest

rclpy = pytest.importorskip("rclpy")

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from social_foraging.nodes.lean_node import LeanNode  # noqa: E402
from social_foraging.nodes.raw_take import TakingSpinner  # noqa: E402

# Late joiners get what was published before they matched, so no step depends on discovery's timing.
KEPT = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
DEADLINE_S = 20.0


def _serve_until(spinner: TakingSpinner, done) -> None:
    deadline = time.monotonic() + DEADLINE_S
    while not done():
        assert time.monotonic() < deadline, "nothing served within the deadline"
        spinner.spin_once()


def test_a_subscription_made_while_spinning_is_served_and_a_destroyed_one_let_go(context):
    node = LeanNode("taker", context=context)
    spinner = TakingSpinner(node)
    try:
        got = {"a": [], "b": []}
        sub_a = node.create_subscription(String, "a", lambda data, info: got["a"].append((data, info)), KEPT,
                                         raw=True)
        pub_a = node.create_publisher(String, "a", KEPT)
        pub_b = node.create_publisher(String, "b", KEPT)
        pub_a.publish(String(data="first"))
        _serve_until(spinner, lambda: got["a"])
        data, info = got["a"][0]
        assert b"first" in data and len(info["publisher_gid"]) == 16

        # Subscribed between two wake-ups: the next wake-up waits on it too.
        node.create_subscription(String, "b", lambda data, info: got["b"].append(data), KEPT, raw=True)
        pub_b.publish(String(data="second"))
        _serve_until(spinner, lambda: got["b"])
        assert b"second" in got["b"][0]

        # Destroyed between two wake-ups: its handle, held by the spinner, is destroyed at the next one,
        # and nothing published on it afterwards reaches its callback.
        node.destroy_subscription(sub_a)
        pub_a.publish(String(data="third"))
        pub_b.publish(String(data="fourth"))
        _serve_until(spinner, lambda: len(got["b"]) == 2)
        assert sub_a.handle.pointer == 0        # rclpy's mark of a destroyed handle
        assert len(got["a"]) == 1
    finally:
        spinner.close()
        node.destroy_node()
