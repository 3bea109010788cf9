#!/usr/bin/env python3
"""Republish a recorded bag with its original timing, /clock included.

    python scripts/replay_bag.py BAG [--rate R] [--topics T [T ...]] [--start-trial K] [--loop]
                                 [--delay S]

Messages go out in log-time order, spaced by their recorded log times divided by R, so
``ros2 topic echo``, RViz and Foxglove (with ``use_sim_time``) see the trial again. ``--topics``
limits the topics (``/clock`` is always replayed when recorded); ``--start-trial K`` starts at the
START event of trial K; ``--loop`` repeats until Ctrl-C. Each topic is offered with the QoS of its
first recorded publisher (reliability, durability) and a deep queue. Types come from the bag's
schemas; publishing needs the type installed (its schema is compared with the installed one and a
mismatch is reported). Bad input: one line on stderr, exit code 2.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from social_foraging.bag.reader import read_bag  # noqa: E402
from social_foraging.bag.replay import ReplayPlan, make_plan, message_class  # noqa: E402
from social_foraging.errors import InputError, run_cli  # noqa: E402

QUEUE_DEPTH = 1000


def _publishers(node, plan: ReplayPlan, bag: Path) -> dict:
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    publishers = {}
    for name, topic in plan.topics.items():
        try:
            cls = message_class(topic.type)
        except (ImportError, AttributeError, ValueError):
            raise InputError(str(bag), name, f"type {topic.type} is not installed") from None
        if not topic.definition_matches:
            print(f"warning: {name}: the bag's definition of {topic.type} differs from the "
                  "installed one", file=sys.stderr)
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=QUEUE_DEPTH,
            reliability=ReliabilityPolicy.BEST_EFFORT if topic.offer.reliability == "best_effort"
            else ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL
            if topic.offer.durability == "transient_local" else DurabilityPolicy.VOLATILE)
        publishers[name] = node.create_publisher(cls, name, qos)
    return publishers


def _play(plan: ReplayPlan, publishers: dict, progress) -> None:
    started = time.monotonic()
    for message, offset in zip(plan.messages, plan.wall_offsets_s):
        delay = started + offset - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        publishers[message.topic].publish(message.data)
        progress.update(1)


def main() -> int:
    """Parse the command line, build the replay plan, publish it (repeatedly with --loop)."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("bag", type=Path)
    parser.add_argument("--rate", type=float, default=1.0, help="playback speed factor (default 1)")
    parser.add_argument("--topics", nargs="+", help="topics to replay (default: all)")
    parser.add_argument("--start-trial", type=int, help="start at the START event of this trial")
    parser.add_argument("--loop", action="store_true", help="repeat until interrupted")
    parser.add_argument("--delay", type=float, default=1.0,
                        help="wall seconds to wait after creating the publishers (discovery)")
    args = parser.parse_args()
    if args.delay < 0:
        raise InputError("command line", "--delay", "must not be negative")
    plan = make_plan(read_bag(args.bag), args.topics, args.rate, args.start_trial)

    import rclpy
    from rclpy.node import Node
    from tqdm import tqdm

    from rclpy.signals import SignalHandlerOptions

    # Ctrl-C stays a KeyboardInterrupt: the context must outlive the publish in progress.
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = Node("bag_replay")
    try:
        publishers = _publishers(node, plan, args.bag)
        time.sleep(args.delay)
        while True:
            with tqdm(total=len(plan.messages), unit="msg", desc="replay") as progress:
                _play(plan, publishers, progress)
            if not args.loop:
                break
        time.sleep(0.5)  # reliable samples still in flight reach slow subscribers
    except KeyboardInterrupt:
        pass
    finally:
        # The DDS participant goes here, not at interpreter exit (where nothing could report a hang);
        # a teardown that blocks after Ctrl-C is ended by the stop watchdog, stacks on stderr.
        node.destroy_node()
        rclpy.try_shutdown()
        rclpy.get_default_context().destroy()
    print(f"replayed {len(plan.messages)} messages on {len(plan.topics)} topics")
    return 0


if __name__ == "__main__":
    run_cli(main, bound_stop=True)
