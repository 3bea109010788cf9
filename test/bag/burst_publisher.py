"""Peer of the recorder's loss test: makes the recorder miss messages of ``/burst`` for real.

    python burst_publisher.py OUT.json --recorder-pid PID --bag BAG [--burst N]

It publishes a message (again if need be) until the recorder has written one to BAG, then stops the
recorder (SIGSTOP), publishes N messages, lets it go on (SIGCONT) and publishes a last one. The
recorder subscribes with a queue of one message (``qos_depth:=1``), so DDS delivers the burst into
a queue that keeps only the newest sample while the recorder takes them one by one: the samples it
replaces are lost, as on a recorder that cannot keep up. Once the last message is in the bag it
writes how many it published to OUT.json.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import time

import rclpy
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import UInt32

from social_foraging.bag.reader import read_bag
from social_foraging.errors import InputError

TOPIC = "/burst"


def _recorded(bag: str) -> list[int]:
    """Sequence numbers of the /burst messages in the bag so far."""
    try:
        return [m.sequence for m in read_bag(bag, [TOPIC]).messages_on(TOPIC)]
    except InputError:  # not even the header written yet
        return []


def _wait(condition, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise SystemExit(f"burst_publisher: timed out waiting for {what}")
        time.sleep(0.05)


def _wait_briefly(condition) -> None:
    """Wait up to 2 s (a few chunk ages) for ``condition``."""
    deadline = time.monotonic() + 2.0
    while not condition() and time.monotonic() < deadline:
        time.sleep(0.05)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("out")
    parser.add_argument("--recorder-pid", type=int, required=True)
    parser.add_argument("--bag", required=True)
    parser.add_argument("--burst", type=int, default=2000)
    args = parser.parse_args()
    rclpy.init()
    node = rclpy.create_node("burst_publisher")
    # The writer keeps every sample until acknowledged: whatever is lost is lost at the recorder.
    publisher = node.create_publisher(UInt32, TOPIC, QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=args.burst + 10,
        reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE))
    _wait(lambda: publisher.get_subscription_count() > 0, 30, "the recorder's subscription")
    published = 0
    # A first message, again until one is in the bag (the subscription may match a moment late).
    while not _recorded(args.bag):
        if published == 30:
            raise SystemExit("burst_publisher: the recorder wrote none of 30 messages")
        publisher.publish(UInt32(data=published))
        published += 1
        publisher.wait_for_all_acked(Duration(seconds=2))
        _wait_briefly(lambda: _recorded(args.bag))
    os.kill(args.recorder_pid, signal.SIGSTOP)
    try:
        for _ in range(args.burst):
            publisher.publish(UInt32(data=published))
            published += 1
    finally:
        os.kill(args.recorder_pid, signal.SIGCONT)
    publisher.publish(UInt32(data=published))
    published += 1
    publisher.wait_for_all_acked(Duration(seconds=60))
    _wait(lambda: published in _recorded(args.bag), 60, "the last message in the bag")
    with open(args.out, "w", encoding="utf-8") as handle:
        json.dump({"published": published}, handle)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
