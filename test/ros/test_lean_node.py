"""LeanNode: the team's nodes walk no QoS event handlers on every executor wake-up (nodes/lean_node.py)."""

from __future__ import annotations

import pytest

rclpy = pytest.importorskip("rclpy")

from geometry_msgs.msg import PoseStamped, Twist  # noqa: E402
from rclpy.event_handler import SubscriptionEventCallbacks  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from social_foraging.nodes import qos  # noqa: E402
from social_foraging.nodes.lean_node import QOS_EVENTS_ENV, LeanNode  # noqa: E402


def _node_with_endpoints(context, name: str) -> LeanNode:
    """A node like a robot: sim time (a /clock subscription made by rclpy), a publisher, a subscription."""
    node = LeanNode(name, context=context, parameter_overrides=[Parameter("use_sim_time", value=True)])
    node.create_publisher(Twist, "cmd_vel", qos.COMMAND)
    node.create_subscription(PoseStamped, "pose", lambda _msg: None, qos.POSE_STREAM)
    return node


def test_a_lean_node_has_no_event_handlers_not_even_on_the_endpoints_rclpy_makes(context, monkeypatch):
    monkeypatch.delenv(QOS_EVENTS_ENV, raising=False)
    node = _node_with_endpoints(context, "lean")
    try:
        assert node.get_parameter("use_sim_time").value is True
        assert len(list(node.subscriptions)) == 2            # ours and rclpy's /clock
        assert list(node.waitables) == []
    finally:
        node.destroy_node()


def test_the_environment_switch_brings_rclpys_default_handlers_back(context, monkeypatch):
    monkeypatch.setenv(QOS_EVENTS_ENV, "1")
    node = _node_with_endpoints(context, "default_events")
    try:
        # publishers: /parameter_events and cmd_vel; subscriptions: /clock and pose; one or two handlers each
        assert len(list(node.waitables)) >= 4
    finally:
        node.destroy_node()


def test_handlers_given_explicitly_are_kept(context, monkeypatch):
    monkeypatch.delenv(QOS_EVENTS_ENV, raising=False)
    node = LeanNode("explicit", context=context)
    try:
        node.create_subscription(PoseStamped, "pose", lambda _msg: None, qos.POSE_STREAM,
                                 event_callbacks=SubscriptionEventCallbacks(incompatible_qos=lambda _event: None))
        # rclpy's own rule for a given SubscriptionEventCallbacks: the named handler plus its default
        # incompatible-type handler (use_default_callbacks stays True); a lean replacement would give 0.
        assert len(list(node.waitables)) == 2
    finally:
        node.destroy_node()
