"""``social-foraging bag replay`` (``scripts/replay_bag.py``): a recorded bag republished with its timing."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from social_foraging.errors import InputError
from social_foraging.shutdown import bounded_teardown
from social_foraging.view.port import DEFAULT_PORT as DEFAULT_VIEW_PORT

DESCRIPTION = """Republish a recorded bag with its original timing, /clock included.

Messages go out in log-time order, spaced by their recorded log times divided by R, so
'ros2 topic echo', RViz and Foxglove (with use_sim_time) see the trial again. --topics
limits the topics (/clock is always replayed when recorded); --start-trial K starts at the
START event of trial K; --loop repeats until Ctrl-C. Each topic is offered with the QoS of its
first recorded publisher (reliability, durability) and a deep queue. Types come from the bag's
schemas; publishing needs the type installed (its schema is compared with the installed one and a
mismatch is reported). With --view [PORT] it publishes nothing over ROS: it reads the bag directly and
serves the team's scene, role, action and trial records to Foxglove on ws://localhost:PORT (default
8765), as the live view does, once a client subscribes to the scene; --rate and --start-trial pace and
seek it, --loop repeats it (needs the 'view' extra). Bad input: one line on stderr, exit code 2."""
EXAMPLE = "social-foraging bag replay bags/run.mcap --rate 2 --start-trial 1"

QUEUE_DEPTH = 1000


def _publishers(node, plan, bag: Path) -> dict:
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    from social_foraging.bag.replay import message_class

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


def _play(plan, publishers: dict, progress) -> None:
    started = time.monotonic()
    for message, offset in zip(plan.messages, plan.wall_offsets_s):
        delay = started + offset - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        publishers[message.topic].publish(message.data)
        progress.update(1)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """BAG [--rate R] [--topics T ...] [--start-trial K] [--loop] [--delay S]."""
    parser.add_argument("bag", type=Path)
    parser.add_argument("--rate", type=float, default=1.0, help="playback speed factor (default 1)")
    parser.add_argument("--topics", nargs="+", help="topics to replay (default: all)")
    parser.add_argument("--start-trial", type=int, help="start at the START event of this trial")
    parser.add_argument("--loop", action="store_true", help="repeat until interrupted")
    parser.add_argument("--delay", type=float, default=1.0,
                        help="wall seconds to wait after creating the publishers (discovery); with "
                             "--wait-for-subscribers, the most to wait")
    parser.add_argument("--wait-for-subscribers", action="store_true",
                        help="start as soon as every replayed topic has a subscriber (at most --delay s)")
    parser.add_argument("--view", type=int, nargs="?", const=DEFAULT_VIEW_PORT, metavar="PORT",
                        help=f"serve the bag to Foxglove on ws://localhost:PORT instead (default {DEFAULT_VIEW_PORT}); "
                             "no ROS")


def run(args: argparse.Namespace) -> int:
    """Build the replay plan, publish it (repeatedly with --loop)."""
    from social_foraging.bag.reader import read_bag
    from social_foraging.bag.repair import cut_bag_notice
    from social_foraging.bag.replay import make_plan
    if args.delay < 0:
        raise InputError("command line", "--delay", "must not be negative")
    if args.view is not None:
        return _serve_view(args)
    contents = read_bag(args.bag)
    if not contents.complete:
        print(cut_bag_notice(args.bag, contents.chunks_read, contents.chunks_damaged), file=sys.stderr)
    plan = make_plan(contents, args.topics, args.rate, args.start_trial)
    _publish(plan, args)
    print(f"replayed {len(plan.messages)} messages on {len(plan.topics)} topics")
    return 0


def _serve_view(args: argparse.Namespace) -> int:
    """The bag's scene through the live view's Foxglove server, once a client subscribes to it."""
    from tqdm import tqdm

    from social_foraging.view.port import check_port, check_view_installed
    if not args.rate > 0:
        raise InputError("command line", "--rate", f"must be positive, got {args.rate}")
    check_view_installed()
    check_port(args.view)
    from social_foraging.view.bag_source import BagTimeline, read_scene_bag, serve_bag
    from social_foraging.view.server import ViewServer
    timeline = BagTimeline(read_scene_bag(args.bag))
    if args.start_trial is not None:
        timeline.trial(args.start_trial, "--start-trial")
    server = ViewServer(args.view, sorted(timeline.layout.robots))
    try:
        print(f"view: open ws://localhost:{server.port} in Foxglove (Open connection); waiting for it", flush=True)
        while not server.wants_scene():
            time.sleep(0.1)
        with tqdm(unit="tick", desc="replay", file=sys.stderr) as progress:
            sent = serve_bag(timeline, server, args.rate, args.start_trial, args.loop, progress)
        time.sleep(0.5)          # the last scenes are still on their way to the client
    except KeyboardInterrupt:
        sent = 0
    finally:
        server.close()
    print(f"served {sent} scenes of {args.bag} on ws://localhost:{args.view}")
    return 0


def _publish(plan, args: argparse.Namespace) -> None:
    """Publish the plan over ROS (until Ctrl-C with --loop)."""
    import rclpy
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions
    from tqdm import tqdm

    # Ctrl-C stays a KeyboardInterrupt: the context must outlive the publish in progress.
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = Node("bag_replay")
    try:
        publishers = _publishers(node, plan, args.bag)
        if args.wait_for_subscribers:
            _wait_for_subscribers(publishers, args.delay)
        else:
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
        # a teardown that blocks ends the command with status 0 (its messages are out), stacks on stderr.
        with bounded_teardown(0):
            node.destroy_node()
            rclpy.try_shutdown()
            rclpy.get_default_context().destroy()


def _wait_for_subscribers(publishers: dict, limit: float) -> None:
    """Return once every publisher has a subscriber, or after ``limit`` wall seconds (naming the topics still
    without one): a message published before a subscriber matched never reaches it."""
    deadline = time.monotonic() + limit
    while True:
        missing = [name for name, publisher in publishers.items() if publisher.get_subscription_count() == 0]
        if not missing:
            return
        if time.monotonic() >= deadline:
            print(f"warning: no subscriber after {limit:g} s on {', '.join(sorted(missing))}; replaying anyway",
                  file=sys.stderr)
            return
        time.sleep(0.05)


def main(argv: list[str] | None = None) -> int:
    """``python scripts/replay_bag.py BAG [options]``."""
    from social_foraging.cli import run_command
    return run_command(__name__, "replay_bag.py", argv)
