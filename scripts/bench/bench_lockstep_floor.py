#!/usr/bin/env python3
"""Benchmark: the ceiling that the lockstep itself puts on the ROS team (not a timed test).

    python scripts/bench/bench_lockstep_floor.py --robots 5,20 [--robots-per-process K] [--entity-list tick|topic]

For each size, robot nodes that do nothing but answer the tick: a WorldTick (with a pose snapshot of the
team) in, a StepAck out, with the robot node's QoS, LeanNode and EventsExecutor, one process per robot or
K robot nodes per process (as run_team groups them). They read and write the messages as the robot nodes do:
the tick taken as bytes and read once per process (``world_tick_from_cdr``), the acks written as bytes and
published together once every robot of the process has answered (``AckBatch``). A driver plays the world:
it publishes the next tick, as bytes, once every robot acked the last one. No physics and no learning, so
ticks/s here bounds what run_team can reach with that grouping on this machine; the real-time factor is that
rate times the default control period (0.25 s).

``--entity-list`` adds an entity list of ``--entities`` (default 200, as team_50 has) at 5 of every 12 ticks (about
as often as team_50's list changes): carried in the tick, as the world sends it (``tick``), or as its own message on
``/world/entities`` that every echo node takes and reads before it answers (``topic``).
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time

from social_foraging.errors import InputError, run_cli

CONTROL_PERIOD = 0.25      # sim s per tick, run_team's default
DISCOVERY_TIMEOUT = 60.0   # wall s for every echo to match the driver
ENTITIES = 200             # entities in an --entity-list list, as team_50 has


def _echo_node(robot_id: int, batch, entity_topic: bool):
    """A robot node that only answers ticks; its answers go out with its process's (``batch``, an AckBatch), as
    a robot process's do; ``entity_topic``: it also takes and reads every list on /world/entities."""
    from social_foraging_interfaces.msg import StepAck, WorldTick
    from social_foraging.nodes import qos
    from social_foraging.nodes.lean_node import LeanNode
    from social_foraging.nodes.lockstep_cdr import step_ack_cdr, world_tick_from_cdr
    node = LeanNode("robot", namespace=f"/robot_{robot_id}")
    ack_pub = node.create_publisher(StepAck, "step_ack", qos.LOCKSTEP)

    def on_tick(data: bytes) -> None:
        tick = world_tick_from_cdr(data)
        batch.add(tick.tick, ack_pub, step_ack_cdr(tick.stamp_ns, robot_id, tick.tick, 0.0, 0.0, []))

    node.create_subscription(WorldTick, "/world/tick", on_tick, qos.LOCKSTEP, raw=True)
    if entity_topic:
        from social_foraging_interfaces.msg import EntityArray
        from social_foraging.nodes.convert import entities_from_cdr
        node.create_subscription(EntityArray, "/world/entities", entities_from_cdr, qos.LATEST_STATE, raw=True)
    return node


def echo(robot_ids: list[int], entity_topic: bool) -> None:
    """Robot nodes that only answer ticks, sharing this process, until SIGTERM."""
    import rclpy
    from rclpy.experimental import EventsExecutor
    rclpy.init()
    from social_foraging.nodes.robot import AckBatch
    executor = EventsExecutor()
    batch = AckBatch(len(robot_ids))
    for robot_id in robot_ids:
        executor.add_node(_echo_node(robot_id, batch, entity_topic))
    signal.signal(signal.SIGTERM, lambda *_: rclpy.try_shutdown())
    try:
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except Exception:  # noqa: BLE001 - the context goes away under the spin at SIGTERM
        pass


def measure(robots: int, ticks: int, per_process: int = 1, entity_list: str = "none",
            entities: int = ENTITIES) -> float:
    """Ticks per wall second of a lockstep of ``robots`` echo nodes, ``per_process`` to a process; ``entity_list``
    none, tick or topic: where a list of ``entities`` goes at 5 of every 12 ticks."""
    import rclpy
    from rclpy.experimental import EventsExecutor
    from social_foraging_interfaces.msg import EntityArray, StepAck, WorldTick
    from social_foraging.nodes import qos
    from social_foraging.nodes.convert import entity_array_cdr
    from social_foraging.nodes.lean_node import LeanNode
    from social_foraging.nodes.lockstep_cdr import step_ack_from_cdr, world_tick_cdr
    from social_foraging.world.entity_view import EntityView
    from social_foraging.team.placement import robot_process_groups
    groups = robot_process_groups(list(range(1, robots + 1)), per_process)
    children = [subprocess.Popen([sys.executable, __file__, "--echo", ",".join(map(str, ids)), entity_list])
                for ids in groups.values()]
    try:
        rclpy.init()
        node = LeanNode("world_sim")
        tick_pub = node.create_publisher(WorldTick, "/world/tick", qos.LOCKSTEP)
        ids = list(range(1, robots + 1))
        state = {"tick": 0, "acked": set()}

        poses = {rid: (1.0, 2.0, 0.0) for rid in ids}
        entities_pub = node.create_publisher(EntityArray, "/world/entities", qos.LATEST_STATE)

        def publish_tick() -> None:
            stamp = state["tick"] * round(CONTROL_PERIOD * 1e9)
            views = ()
            if entity_list != "none" and state["tick"] % 12 < 5:      # a new list, as the world makes one
                views = tuple(EntityView(k, 0.1 * k, 1e-3 * state["tick"], 0, 0, 0) for k in range(1, entities + 1))
                if entity_list == "topic":
                    entities_pub.publish(entity_array_cdr(stamp, 0, views))
            tick_pub.publish(world_tick_cdr(stamp, 0, state["tick"], stamp, ids, True, poses,
                                            views if entity_list == "tick" else ()))

        def on_ack(data: bytes) -> None:
            ack = step_ack_from_cdr(data)
            if ack.tick == state["tick"]:
                state["acked"].add(ack.robot_id)
                if len(state["acked"]) == robots:
                    state["acked"] = set()
                    state["tick"] += 1
                    publish_tick()

        for rid in ids:
            node.create_subscription(StepAck, f"/robot_{rid}/step_ack", on_ack, qos.LOCKSTEP, raw=True)
        executor = EventsExecutor()
        executor.add_node(node)
        deadline = time.monotonic() + DISCOVERY_TIMEOUT
        while tick_pub.get_subscription_count() < robots or any(
                node.count_publishers(f"/robot_{rid}/step_ack") == 0 for rid in ids):
            if time.monotonic() > deadline:
                raise RuntimeError(f"the {robots} echo processes did not match within {DISCOVERY_TIMEOUT:g} s")
            executor.spin_once(timeout_sec=0.1)
        time.sleep(1.0)      # the last endpoints settle
        publish_tick()
        started = time.perf_counter()
        while state["tick"] < ticks:
            executor.spin_once(timeout_sec=0.1)
        rate = ticks / (time.perf_counter() - started)
        node.destroy_node()
        rclpy.try_shutdown()
        return rate
    finally:
        for child in children:
            child.terminate()
        for child in children:
            try:
                child.wait(timeout=10)
            except subprocess.TimeoutExpired:
                child.kill()


def main() -> int:
    if "--echo" in sys.argv:
        at = sys.argv.index("--echo")
        echo([int(v) for v in sys.argv[at + 1].split(",")], sys.argv[at + 2] == "topic")
        return 0
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", default="5,20", help="comma-separated team sizes (default 5,20)")
    parser.add_argument("--ticks", type=int, default=2000, help="ticks measured per size (default 2000)")
    parser.add_argument("--robots-per-process", type=int, default=1, help="robot nodes per process (default 1)")
    parser.add_argument("--domain-id", type=int, default=None, help="ROS_DOMAIN_ID (default: a free one)")
    parser.add_argument("--entity-list", choices=("none", "tick", "topic"), default="none",
                        help="an entity list at 5 of every 12 ticks, in the tick or on /world/entities (default none)")
    parser.add_argument("--entities", type=int, default=ENTITIES, help=f"entities in that list (default {ENTITIES})")
    args = parser.parse_args()
    try:
        sizes = [int(v) for v in args.robots.split(",")]
    except ValueError:
        raise InputError("command line", "--robots", f"expected comma-separated integers, got {args.robots!r}") from None
    if not sizes or min(sizes) < 1 or args.ticks < 1:
        raise InputError("command line", "--robots", "team sizes and --ticks must be >= 1")
    if args.robots_per_process < 1:
        raise InputError("command line", "--robots-per-process", "must be >= 1")
    if args.entities < 1:
        raise InputError("command line", "--entities", "must be >= 1")
    from social_foraging.team.processes import claim_domain
    domain, lock = claim_domain(args.domain_id)
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    try:
        for robots in sizes:
            # Each size in a fresh process: rclpy initialises once per process.
            out = subprocess.run([sys.executable, __file__, "--one", str(robots), str(args.ticks),
                                  str(args.robots_per_process), args.entity_list, str(args.entities)],
                                 capture_output=True, text=True, check=False)
            sys.stdout.write(out.stdout)
            if out.returncode != 0:
                sys.stderr.write(out.stderr)
                return 1
    finally:
        lock.close()
    return 0


if __name__ == "__main__":
    if "--one" in sys.argv:
        at = sys.argv.index("--one")
        robots, ticks, per_process = (int(v) for v in sys.argv[at + 1:at + 4])
        extra = sys.argv[at + 4:at + 6]      # bench_team.py passes the first three alone
        entity_list, entities = (extra[0], int(extra[1])) if len(extra) == 2 else ("none", ENTITIES)
        rate = measure(robots, ticks, per_process, entity_list, entities)
        listed = "" if entity_list == "none" else f", {entities} entities by {entity_list}"
        print(f"robots {robots:3d}, {per_process} per process{listed}: {rate:7.0f} ticks/s, real-time factor "
              f"{rate * CONTROL_PERIOD:5.1f} (control period {CONTROL_PERIOD:g} s), nothing computed")
        sys.exit(0)
    run_cli(main)
