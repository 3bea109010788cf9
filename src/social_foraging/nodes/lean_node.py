"""LeanNode: an rclpy Node whose publishers and subscriptions carry no QoS event handlers.

The Jazzy executor rebuilds its wait set from every entity of the node on every wake-up, in
Python, and by default each publisher and subscription brings two event handlers (incompatible
QoS, incompatible type). A robot then woke about seven times per control tick, so these handlers cost
the team a sixth to a quarter of its real-time factor (``python scripts/bench/bench_team.py --compare-qos-events``).
A QoS mismatch is still reported by the other side (``ros2 topic echo``, RViz); the recorder
matches its requests to what publishers offer. ``SOCIAL_FORAGING_QOS_EVENTS=1`` in a node's
environment brings rclpy's default handlers back, for debugging a mismatch.
"""

from __future__ import annotations

import os

from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.node import Node

QOS_EVENTS_ENV = "SOCIAL_FORAGING_QOS_EVENTS"


def default_qos_events() -> bool:
    """Whether this process asked for rclpy's default QoS event handlers back."""
    return os.environ.get(QOS_EVENTS_ENV, "") not in ("", "0")


class LeanNode(Node):
    """A Node whose endpoints get no default event handlers (those it is given explicitly stay).

    It covers the node's own endpoints and those rclpy creates through it (``/parameter_events``,
    the ``/clock`` subscription of ``use_sim_time``).
    """

    def create_publisher(self, *args, event_callbacks=None, **kwargs):
        if event_callbacks is None and not default_qos_events():
            event_callbacks = PublisherEventCallbacks(use_default_callbacks=False)
        return super().create_publisher(*args, event_callbacks=event_callbacks, **kwargs)

    def create_subscription(self, *args, event_callbacks=None, **kwargs):
        if event_callbacks is None and not default_qos_events():
            event_callbacks = SubscriptionEventCallbacks(use_default_callbacks=False)
        return super().create_subscription(*args, event_callbacks=event_callbacks, **kwargs)
