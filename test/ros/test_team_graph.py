"""The real team on DDS: topics and types, indirect communication, bad messages ignored.

world_sim and three robot nodes run as separate processes on domain 14; the test inspects them
through the ROS graph API and injects NaN / infinite poses, commands and entity lists.
"""

from __future__ import annotations

import math
import os
import re
import time

import pytest

rclpy = pytest.importorskip("rclpy")
pytest.importorskip("social_foraging_interfaces.msg")

from rclpy.node import Node  # noqa: E402
from social_foraging_interfaces.msg import Entity, EntityArray, RoleState, StepAck, TeamPoses, WorldTick  # noqa: E402

from ros_domains import DomainClaim  # noqa: E402
from team_support import SMALL_SCENARIO, TeamProcesses, train_small_policy  # noqa: E402

ROBOTS = [1, 2, 3]


def _spin_until(node: Node, executor, predicate, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        executor.spin_once(timeout_sec=0.05)
    return predicate()


@pytest.fixture(scope="module")
def team(tmp_path_factory):
    from social_foraging.scenario_file import load_scenario
    from social_foraging.team.options import TeamOptions
    from social_foraging.team.plan import robot_parameters, world_parameters, write_parameter_file
    run_dir = tmp_path_factory.mktemp("team_graph")
    policy = train_small_policy(run_dir / "policy.npz")
    scenario = load_scenario(SMALL_SCENARIO)
    options = TeamOptions(scenario=SMALL_SCENARIO, trials=1000)
    write_parameter_file(run_dir / "world_sim.yaml", world_parameters(SMALL_SCENARIO, options, run_dir))
    for rid in ROBOTS:
        write_parameter_file(run_dir / f"robot_{rid}.yaml",
                             robot_parameters(scenario, SMALL_SCENARIO, rid, options, policy, run_dir))
    claim = DomainClaim()
    processes = TeamProcesses(run_dir, claim.domain, ROBOTS)
    processes.start()
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=claim.domain)
    node = rclpy.create_node("team_graph_probe", context=context)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    ticks = []
    node.create_subscription(WorldTick, "/world/tick", lambda m: ticks.append(m.tick), 20)
    try:
        assert _spin_until(node, executor, lambda: len(ticks) > 20, 60.0), "the team did not start stepping"
        expected_nodes = {("world_sim", "/")} | {("robot", f"/robot_{rid}") for rid in ROBOTS}
        # Node names travel separately from the topics (ros_discovery_info): wait for all of them.
        assert _spin_until(node, executor, lambda: expected_nodes <= set(node.get_node_names_and_namespaces()), 30.0)
        yield processes, node, executor, ticks
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        processes.stop()
        claim.release()


def test_topics_and_types(team):
    _, node, executor, _ = team
    expected = {
        "/clock": "rosgraph_msgs/msg/Clock",
        "/world/entities": "social_foraging_interfaces/msg/EntityArray",
        "/world/trial": "social_foraging_interfaces/msg/TrialEvent",
        "/world/markers": "visualization_msgs/msg/MarkerArray",
        "/world/tick": "social_foraging_interfaces/msg/WorldTick",
        "/world/team_poses": "social_foraging_interfaces/msg/TeamPoses",
        "/world/commands": "social_foraging_interfaces/msg/TeamCommands",
    }
    for rid in ROBOTS:
        expected.update({
            f"/robot_{rid}/pose": "geometry_msgs/msg/PoseStamped",
            f"/robot_{rid}/cmd_vel": "geometry_msgs/msg/Twist",
            f"/robot_{rid}/gripper": "social_foraging_interfaces/msg/GripperCommand",
            f"/robot_{rid}/role": "social_foraging_interfaces/msg/RoleState",
            f"/robot_{rid}/action": "social_foraging_interfaces/msg/ActionState",
            f"/robot_{rid}/step_ack": "social_foraging_interfaces/msg/StepAck",
        })

    def seen():
        return dict((name, types) for name, types in node.get_topic_names_and_types())

    assert _spin_until(node, executor, lambda: all(t in seen() for t in expected), 20.0), \
        f"missing topics: {sorted(set(expected) - set(seen()))}"
    topics = seen()
    for name, type_name in expected.items():
        assert topics[name] == [type_name], name
    names = node.get_node_names_and_namespaces()
    assert ("world_sim", "/") in names
    for rid in ROBOTS:
        assert ("robot", f"/robot_{rid}") in names
        published = {name for name, _ in node.get_publisher_names_and_types_by_node("robot", f"/robot_{rid}")}
        assert {f"/robot_{rid}/{t}" for t in ("cmd_vel", "gripper", "role", "action", "step_ack")} <= published


def test_robots_communicate_only_through_observation(team):
    """No robot subscribes to another robot's role, action, command, gripper or ack (Sec. IV)."""
    _, node, executor, _ = team
    # The tick carries the pose snapshot and the entity list when it changed, and is the robots' clock: no /clock,
    # no /world/team_poses, no /world/entities (only for a robot that joined after the list it needs was sent).
    # /world/trial tells them when the world's run is over.
    allowed = {"/world/tick", "/world/trial"}
    private = re.compile(r"^/robot_(\d+)/(role|action|cmd_vel|gripper|step_ack)$")
    for rid in ROBOTS:
        def subscriptions():
            return {name for name, _ in node.get_subscriber_names_and_types_by_node("robot", f"/robot_{rid}")}
        _spin_until(node, executor, lambda: allowed <= subscriptions(), 20.0)   # endpoints arrive one by one
        subscribed = subscriptions()
        assert not [t for t in subscribed if private.match(t)], subscribed
        assert subscribed <= allowed, subscribed - allowed
        assert subscribed == allowed, subscribed


def test_roles_can_be_watched(team):
    _, node, executor, _ = team
    roles = []
    subscription = node.create_subscription(RoleState, "/robot_1/role", roles.append,
                                            rclpy.qos.QoSProfile(depth=10, durability=rclpy.qos.DurabilityPolicy.TRANSIENT_LOCAL))
    try:
        assert _spin_until(node, executor, lambda: bool(roles), 20.0)
        assert roles[0].robot_id == 1 and roles[0].role in ("picker", "sweeper")
        assert math.isclose(sum(roles[0].role_probabilities), 1.0)
    finally:
        node.destroy_subscription(subscription)


def test_non_finite_messages_are_ignored_with_throttled_warnings(team):
    processes, node, executor, ticks = team
    from social_foraging.nodes import qos
    tick_pub = node.create_publisher(WorldTick, "/world/tick", qos.LOCKSTEP)
    ack_pub = node.create_publisher(StepAck, "/robot_1/step_ack", qos.LOCKSTEP)
    # Volatile samples published before a robot matched are lost to it: wait until every robot matched.
    assert _spin_until(node, executor, lambda: tick_pub.get_subscription_count() >= len(ROBOTS) + 1   # + our own
                       and ack_pub.get_subscription_count() >= 1, 30.0), "the robots did not match the probe"
    before = len(ticks)
    for k in range(60):
        # A tick from no world, far ahead, whose snapshot is not finite: it must not stall the robots.
        bad_tick = WorldTick(tick=10 ** 9, active_robot_ids=[2], trial_running=True,
                             poses=TeamPoses(robot_ids=[2], x=[math.nan if k % 2 else math.inf], y=[0.0], yaw=[0.0]))
        bad_tick.header.stamp.sec = bad_tick.poses.header.stamp.sec = 10 ** 6
        tick_pub.publish(bad_tick)
        # In lockstep the ack carries the tick's command (a cmd_vel is not read): a NaN one is refused.
        ack_pub.publish(StepAck(robot_id=1, tick=10 ** 9, linear=math.inf if k % 2 else math.nan))
        # A tick from no world carrying an entity list with a NaN position (and a snapshot of no robot).
        bad_list = WorldTick(tick=10 ** 9, active_robot_ids=[2], trial_running=True,
                             poses=TeamPoses(robot_ids=[9], x=[0.0], y=[0.0], yaw=[0.0]), entities=[Entity(id=1)])
        bad_list.header.stamp.sec = bad_list.poses.header.stamp.sec = 10 ** 6
        bad_list.entities[0].position.x = math.nan
        tick_pub.publish(bad_list)
        executor.spin_once(timeout_sec=0.02)
    assert _spin_until(node, executor, lambda: len(ticks) > before + 40, 30.0), "the team stopped stepping"
    for name, child in processes.children.items():
        assert child.poll() is None, f"{name} died"

    def warnings():
        robot_log, world_log = processes.log("robot_1"), processes.log("world_sim")
        return (robot_log.count("/world/tick: pose snapshot with a non-finite number"),
                robot_log.count("/world/tick: entity list with a non-finite position"),
                world_log.count("/robot_1/step_ack: non-finite command ignored"))

    # A reader can match the probe's writer after the writer matched it: wait for the warnings themselves, not
    # for a number of ticks.
    _spin_until(node, executor, lambda: min(warnings()) >= 1, 30.0)
    pose_warnings, entity_warnings, cmd_warnings = warnings()
    # 60 bad messages of each kind within about two seconds: warned about, but throttled.
    assert 1 <= pose_warnings <= 4 and 1 <= entity_warnings <= 4 and 1 <= cmd_warnings <= 4, \
        (pose_warnings, entity_warnings, cmd_warnings)
    for rid in ROBOTS:
        assert "Traceback" not in processes.log(f"robot_{rid}")
    assert "Traceback" not in processes.log("world_sim")
