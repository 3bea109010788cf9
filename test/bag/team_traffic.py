"""Synthetic team traffic: the team's topics, types and QoS, with known trials and counts.

``team_messages`` builds the messages (deterministic, numbered) for offline bags; run as a
program it is the peer process of the recorder tests: it publishes the same traffic over DDS,
then writes the per-topic counts it published to a JSON file::

    python team_traffic.py OUT.json [--trials N] [--robots M] [--steps S] [--rate R]

``--rate 0`` publishes as fast as Python can (the team's full speed is lower: it is lockstepped).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from dataclasses import dataclass

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, PoseStamped, Twist
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Header
from social_foraging_interfaces.msg import (
    ActionState,
    Entity,
    EntityArray,
    GripperCommand,
    RoleState,
    TrialEvent,
)
from visualization_msgs.msg import Marker, MarkerArray

EXPERIMENT = "synthetic_seed_7"
STEP_S = 0.1          # sim time per world step
ROLE_PERIOD = 20      # steps between role choices
ACTION_PERIOD = 10    # steps between action starts
ENTITIES_PERIOD = 5   # steps between entity snapshots
MARKERS_PERIOD = 10   # steps between marker arrays
TRIAL_GAP_S = 1.0     # sim time between the END of a trial and the START of the next


@dataclass(frozen=True)
class Outgoing:
    """A message to publish (or write) at a sim time."""

    topic: str
    type: str
    message: object
    sim_time_ns: int


def _stamp(ns: int) -> Time:
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def completion_time(trial: int, steps: int) -> float:
    """The completion time the synthetic world reports for a trial (decreasing: it 'learns')."""
    return round(steps * STEP_S * (1.0 - 0.1 * trial / (trial + 1)), 6)


def topic_types(robots: int) -> dict[str, str]:
    """Every topic of the traffic and its type."""
    types = {
        "/clock": "rosgraph_msgs/msg/Clock",
        "/world/entities": "social_foraging_interfaces/msg/EntityArray",
        "/world/trial": "social_foraging_interfaces/msg/TrialEvent",
        "/world/markers": "visualization_msgs/msg/MarkerArray",
    }
    for robot in range(1, robots + 1):
        types[f"/robot_{robot}/pose"] = "geometry_msgs/msg/PoseStamped"
        types[f"/robot_{robot}/cmd_vel"] = "geometry_msgs/msg/Twist"
        types[f"/robot_{robot}/role"] = "social_foraging_interfaces/msg/RoleState"
        types[f"/robot_{robot}/action"] = "social_foraging_interfaces/msg/ActionState"
        types[f"/robot_{robot}/gripper"] = "social_foraging_interfaces/msg/GripperCommand"
    return types


def robot_position(robot: int, step: int) -> tuple[float, float]:
    """Robot ``robot`` circles the home disc, radius 2 + robot, 0.05 rad per step."""
    angle = 0.05 * step + robot
    return (2.0 + robot) * math.cos(angle), (2.0 + robot) * math.sin(angle)


def team_messages(trials: int = 2, robots: int = 2, steps: int = 60):
    """The traffic of ``trials`` trials of ``steps`` world steps each, in publication order."""
    types = topic_types(robots)
    now = 0
    step_ns = int(STEP_S * 1e9)

    def out(topic: str, message) -> Outgoing:
        return Outgoing(topic, types[topic], message, now)

    for trial in range(trials):
        start_s = now * 1e-9
        yield out("/world/trial", TrialEvent(
            header=_header(now), experiment=EXPERIMENT, trial_index=trial,
            event=TrialEvent.EVENT_START, start_time=start_s, completion_time=0.0, completed=False,
            active_robot_ids=list(range(1, robots + 1))))
        for step in range(steps):
            yield out("/clock", Clock(clock=_stamp(now)))
            for robot in range(1, robots + 1):
                x, y = robot_position(robot, step)
                pose = PoseStamped(header=_header(now))
                pose.pose.position = Point(x=x, y=y, z=0.0)
                yield out(f"/robot_{robot}/pose", pose)
                yield out(f"/robot_{robot}/cmd_vel", Twist())
                if step % ROLE_PERIOD == 0:
                    role = "sweeper" if (step // ROLE_PERIOD + robot) % 2 else "picker"
                    yield out(f"/robot_{robot}/role", RoleState(
                        header=_header(now), robot_id=robot, robot_type="S_P1", rank=robot,
                        role=role, role_names=["picker", "sweeper"], role_q_values=[-1.0, -2.0],
                        role_probabilities=[0.6, 0.4], temperature=1.0, singles=20, clusters=0,
                        active_p2=1, active_s_p1=1, higher_rank_competing=robot > 1,
                        state_index=step))
                if step % ACTION_PERIOD == 0:
                    yield out(f"/robot_{robot}/action", _action(now, robot, trial, step,
                                                                ActionState.STATUS_STARTED))
                    yield out(f"/robot_{robot}/gripper", GripperCommand(
                        header=_header(now), robot_id=robot, command=GripperCommand.GRIP,
                        entity_ids=[step]))
                if step % ACTION_PERIOD == ACTION_PERIOD - 1:
                    status = (ActionState.STATUS_ABORTED if robot == 2 and step % 20 == 19
                              else ActionState.STATUS_COMPLETED)
                    yield out(f"/robot_{robot}/action", _action(now, robot, trial, step, status))
            if step % ENTITIES_PERIOD == 0:
                yield out("/world/entities", EntityArray(header=_header(now), trial_index=trial,
                                                         entities=[_entity(k, step) for k in range(1, 21)]))
            if step % MARKERS_PERIOD == 0:
                yield out("/world/markers", MarkerArray(markers=[
                    Marker(ns="entities", id=k, type=Marker.SPHERE) for k in range(20)]))
            now += step_ns
        yield out("/world/trial", TrialEvent(
            header=_header(now), experiment=EXPERIMENT, trial_index=trial,
            event=TrialEvent.EVENT_END, start_time=start_s,
            completion_time=completion_time(trial, steps), completed=True,
            active_robot_ids=list(range(1, robots + 1))))
        now += int(TRIAL_GAP_S * 1e9)


def _header(ns: int) -> Header:
    return Header(stamp=_stamp(ns), frame_id="map")


def _action(ns: int, robot: int, trial: int, step: int, status: int) -> ActionState:
    return ActionState(
        header=_header(ns), robot_id=robot, role="picker", action="pick_single_closest_to_home",
        target_ids=[step], episode_index=step // ACTION_PERIOD, trial_index=trial, status=status,
        last_reward=-float(step), filtered_by_higher_rank=robot == 2 and status == 0,
        aborted_by_higher_rank=status == ActionState.STATUS_ABORTED)


def _entity(entity_id: int, step: int) -> Entity:
    angle = entity_id * 0.3
    return Entity(id=entity_id, position=Point(x=6.0 * math.cos(angle), y=6.0 * math.sin(angle)),
                  state=Entity.STATE_SINGLE if entity_id > step // 3 else Entity.STATE_DELIVERED)


def _publish(args: argparse.Namespace) -> None:
    import rclpy
    from rclpy.node import Node

    from social_foraging.nodes import qos

    profiles = {"/clock": qos.CLOCK, "/world/entities": qos.LATEST_STATE,
                "/world/trial": qos.EVENT_LOG, "/world/markers": qos.VISUALIZATION}
    rclpy.init()
    node = Node("team_traffic")
    messages = list(team_messages(args.trials, args.robots, args.steps))
    publishers = {}
    for topic, type_name in topic_types(args.robots).items():
        suffix = topic.rsplit("/", 1)[1]
        profile = profiles.get(topic) or {"pose": qos.POSE_STREAM, "cmd_vel": qos.COMMAND,
                                          "gripper": qos.COMMAND}.get(suffix, qos.EVENT_LOG)
        cls = type(next(m.message for m in messages if m.topic == topic))
        publishers[topic] = node.create_publisher(cls, topic, profile)
    deadline = time.monotonic() + args.wait
    awaited = [publishers[t] for t in args.wait_for] if args.wait_for else list(publishers.values())
    while any(p.get_subscription_count() == 0 for p in awaited):
        if time.monotonic() > deadline:
            raise SystemExit("team_traffic: no recorder subscribed in time")
        time.sleep(0.05)
    time.sleep(args.settle)  # the recorder's subscriptions also need their publishers matched
    counts = {topic: 0 for topic in publishers}
    started = time.monotonic()
    for k, item in enumerate(messages):
        if args.rate > 0:
            delay = started + k / args.rate - time.monotonic()
            if delay > 0:
                time.sleep(delay)
        publishers[item.topic].publish(item.message)
        counts[item.topic] += 1
    elapsed = time.monotonic() - started
    time.sleep(args.settle)  # let reliable retransmissions finish before the publishers go
    with open(args.out, "w", encoding="utf-8") as handle:
        json.dump({"counts": counts, "elapsed_s": elapsed, "messages": len(messages)}, handle)
    node.destroy_node()
    rclpy.shutdown()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("out")
    parser.add_argument("--trials", type=int, default=2)
    parser.add_argument("--robots", type=int, default=2)
    parser.add_argument("--steps", type=int, default=60)
    parser.add_argument("--rate", type=float, default=0.0, help="messages per second, 0 = max")
    parser.add_argument("--wait", type=float, default=20.0)
    parser.add_argument("--settle", type=float, default=1.0)
    parser.add_argument("--wait-for", nargs="+", help="topics whose subscriber to wait for (all)")
    _publish(parser.parse_args())


if __name__ == "__main__":
    main()
