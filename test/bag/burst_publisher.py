"""Peer of the recorder's loss test: makes the recorder miss messages of ``/burst`` for real.

    python burst_publisher.py OUT.json --recorder-pid PID --bag BAG [--burst N]

Two best-effort publishers (so two gids) share ``/burst``; each message's ``data`` is
``PUBLISHER_STRIDE * publisher + k`` for the publisher's k-th message (k from 0). Each publishes
(again if need be) until the recorder has written one of its messages to BAG; then the recorder is
stopped (SIGSTOP), both publish N messages in turn, and the recorder goes on (SIGCONT). The
recorder subscribes with a queue of one message (``qos_depth:=1``): what its transport could not
hold while it was stopped, and what DDS delivered into that queue faster than it takes them, is
lost, as on a recorder that cannot keep up. Then each publishes until one more of its messages is in
the bag, and it writes how many each publisher published to OUT.json.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import time

import rclpy
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import UInt32

from social_foraging.bag.reader import read_bag
from social_foraging.errors import InputError

TOPIC = "/burst"
PUBLISHER_STRIDE = 1_000_000


def recorded(bag: str) -> dict[int, list[int]]:
    """Publisher -> the k of each of its /burst messages in the bag so far (file order)."""
    try:
        contents = read_bag(bag, [TOPIC])
    except InputError:  # not even the header written yet
        return {}
    decode = contents.decoder(TOPIC) if contents.messages_on(TOPIC) else None
    found: dict[int, list[int]] = {}
    for message in contents.messages_on(TOPIC):
        publisher, k = divmod(decode(message.data).data, PUBLISHER_STRIDE)
        found.setdefault(publisher, []).append(k)
    return found


def _wait(condition, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise SystemExit(f"burst_publisher: timed out waiting for {what}")
        time.sleep(0.05)


def _wait_briefly(condition) -> bool:
    """Wait up to 1 s (several chunk ages) for ``condition``; whether it came true."""
    deadline = time.monotonic() + 1.0
    while not condition():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.05)
    return True


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("out")
    parser.add_argument("--recorder-pid", type=int, required=True)
    parser.add_argument("--bag", required=True)
    parser.add_argument("--burst", type=int, default=1000)
    args = parser.parse_args()
    rclpy.init()
    node = rclpy.create_node("burst_publisher")
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=args.burst,
                     reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE)
    publishers = [node.create_publisher(UInt32, TOPIC, qos) for _ in range(2)]
    published = [0, 0]

    def publish(index: int) -> None:
        publishers[index].publish(UInt32(data=PUBLISHER_STRIDE * index + published[index]))
        published[index] += 1

    def publish_until_recorded(index: int) -> None:
        # Again until the message is in the bag: best effort may drop any of them, and the
        # recorder's subscription may match its publisher a moment after the publisher matched it.
        for _ in range(30):
            publish(index)
            if _wait_briefly(lambda: published[index] - 1 in recorded(args.bag).get(index, [])):
                return
        raise SystemExit(f"burst_publisher: the recorder wrote none of 30 messages of {index}")

    _wait(lambda: all(p.get_subscription_count() > 0 for p in publishers), 30,
          "the recorder's subscription")
    for index in range(2):
        publish_until_recorded(index)
    os.kill(args.recorder_pid, signal.SIGSTOP)
    try:
        for _ in range(args.burst):
            publish(0)
            publish(1)
    finally:
        os.kill(args.recorder_pid, signal.SIGCONT)
    for index in range(2):
        publish_until_recorded(index)
    with open(args.out, "w", encoding="utf-8") as handle:
        json.dump({"published": published}, handle)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
