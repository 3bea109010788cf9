"""Bad and foreign messages injected by a test publisher on the team's topics during a lockstep run
(issues 6 and 11).

NaN and infinite poses, acks carrying NaN or infinite commands (of two robots, each warned about), acks with
gripper requests naming unknown entities or another robot, ticks carrying an entity list with unknown ids, the
world's first entity list replayed later (back in time) and stamped far ahead (forward in time), a finite pose
stamped far ahead, a pose and an ack from a robot that does not exist. No node crashes; each input is ignored
with a throttled warning, each kind (and each robot's) throttled on its own; every trial completes. Read from
every robot's pose topic, each topic's bad poses are warned about on their own too.

Foreign but well-formed commands: a steady stream of valid ``cmd_vel`` and gripper requests on
robot 1's topics, and well-formed acks of robot 1 for ticks other than the current one. They cannot
move the robot or count toward the handshake: the trials equal the in-process team's exactly.
"""

from __future__ import annotations

import json
import math
import os
import re
import signal
import time

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("social_foraging_interfaces.msg")

from fault_support import Probe, TeamRun, free_domain  # noqa: E402
from team_support import local_completion_times  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow]
INJECT_PERIOD = 0.05        # s between bursts: each kind ~20 times a second
WARN_PERIOD = 2.0           # the nodes' throttle period
ROGUE_TICK = 10 ** 9        # the tick number of injected ticks


def _tick_carrying(entities, entities_stamp_ns: int):
    """A tick from no world carrying the entity list ``entities`` stamped ``entities_stamp_ns``; its snapshot names
    a robot that does not exist, so no robot takes the tick itself, while each checks the list it carries."""
    from social_foraging_interfaces.msg import TeamPoses, WorldTick
    rogue = WorldTick(tick=ROGUE_TICK, active_robot_ids=[2], trial_running=True, entities_stamp_ns=entities_stamp_ns,
                      poses=TeamPoses(robot_ids=[9], x=[1.0], y=[1.0], yaw=[0.0]), entities=list(entities))
    rogue.header.stamp.sec = rogue.poses.header.stamp.sec = 10 ** 6
    return rogue


def _injector(probe: Probe):
    """Publishers of every bad message kind, and a function publishing one burst of them."""
    from geometry_msgs.msg import Twist
    from social_foraging_interfaces.msg import Entity, EntityArray, GripperCommand, StepAck, TeamPoses, WorldTick
    from social_foraging.nodes import qos
    node = probe.node
    pubs = {
        "tick": node.create_publisher(WorldTick, "/world/tick", qos.LOCKSTEP),
        "cmd": node.create_publisher(Twist, "/robot_1/cmd_vel", qos.COMMAND),
        "gripper": node.create_publisher(GripperCommand, "/robot_1/gripper", qos.COMMAND),
        "ack": node.create_publisher(StepAck, "/robot_1/step_ack", qos.LOCKSTEP),
        "ack_2": node.create_publisher(StepAck, "/robot_2/step_ack", qos.LOCKSTEP),
        "ghost_ack": node.create_publisher(StepAck, "/robot_9/step_ack", qos.LOCKSTEP),
    }
    count = {"bursts": 0}
    seen = {"first": None, "latest_ns": 0, "tick": 0}

    def on_tick(msg):
        if msg.tick < ROGUE_TICK:       # the world's ticks, not the injected ones
            seen["tick"] = max(seen["tick"], msg.tick)

    node.create_subscription(WorldTick, "/world/tick", on_tick, qos.LOCKSTEP)

    def on_entities(msg):
        # The world's own lists: every entity id (the injected lists with unknown ids are not).
        if sorted(e.id for e in msg.entities) == [1, 2, 3, 4]:
            seen["first"] = seen["first"] or msg
            seen["latest_ns"] = max(seen["latest_ns"], msg.header.stamp.sec * 10 ** 9 + msg.header.stamp.nanosec)

    node.create_subscription(EntityArray, "/world/entities", on_entities, qos.LATEST_STATE)

    def burst():
        k = count["bursts"]
        count["bursts"] += 1
        # Ticks from no world, far ahead (their tick number too): none may become a robot's clock or tick.
        for poses in (TeamPoses(robot_ids=[2], x=[math.nan if k % 2 else math.inf], y=[0.0], yaw=[0.0]),
                      TeamPoses(robot_ids=[9], x=[1.0], y=[1.0], yaw=[0.0]),      # no such robot
                      TeamPoses(robot_ids=[2, 2], x=[1.0, 1.0], y=[1.0, 1.0], yaw=[0.0, 0.0]),
                      TeamPoses(robot_ids=[2], x=[1.0], y=[1.0, 2.0], yaw=[0.0])):
            rogue = WorldTick(tick=ROGUE_TICK, active_robot_ids=[2], trial_running=True, poses=poses)
            rogue.header.stamp.sec = rogue.poses.header.stamp.sec = 10 ** 6
            pubs["tick"].publish(rogue)
        ahead = WorldTick(tick=ROGUE_TICK, active_robot_ids=[2], trial_running=True,   # snapshot stamped unlike the tick
                          poses=TeamPoses(robot_ids=[2], x=[2.0], y=[0.0], yaw=[0.0]))
        ahead.header.stamp.sec = 10 ** 6
        pubs["tick"].publish(ahead)
        if seen["first"] is not None:      # the world's list, stamped far ahead
            pubs["tick"].publish(_tick_carrying(seen["first"].entities, 10 ** 15))
        # Foreign, well-formed commands for robot 1: full speed ahead, a grip and a release.
        cmd = Twist()
        cmd.linear.x, cmd.angular.z = 0.5, 1.0
        pubs["cmd"].publish(cmd)
        pubs["gripper"].publish(GripperCommand(robot_id=1, command=GripperCommand.GRIP, entity_ids=[1 + k % 4]))
        pubs["gripper"].publish(GripperCommand(robot_id=1, command=GripperCommand.RELEASE))
        # Well-formed acks of robot 1 for ticks other than the current one: stale (the world is at the
        # latest tick seen or later) and far ahead. (An ack of the current tick with robot 1's id would
        # be robot 1's answer by every field: DDS does not authenticate senders.)
        tick = seen["tick"]
        for other in (tick - 1, tick - 2, tick + 10 ** 6):
            if other >= 0:
                pubs["ack"].publish(StepAck(robot_id=1, tick=other, linear=0.5, angular=1.0, gripper=[
                    GripperCommand(robot_id=1, command=GripperCommand.RELEASE)]))
        # Malformed acks of robot 1: a non-finite command, requests naming an unknown entity or another robot; and
        # robot 2's non-finite command right after robot 1's, which must not hide it (each robot's warnings are
        # throttled on their own).
        pubs["ack"].publish(StepAck(robot_id=1, tick=tick, linear=math.inf if k % 2 else math.nan))
        pubs["ack_2"].publish(StepAck(robot_id=2, tick=tick, angular=math.nan))
        pubs["ack"].publish(StepAck(robot_id=1, tick=tick, gripper=[
            GripperCommand(robot_id=1, command=GripperCommand.GRIP, entity_ids=[999])]))
        pubs["ack"].publish(StepAck(robot_id=1, tick=tick, gripper=[
            GripperCommand(robot_id=7, command=GripperCommand.RELEASE)]))
        unknown = [Entity(id=1, state=Entity.STATE_SINGLE), Entity(id=555, state=Entity.STATE_SINGLE)]
        pubs["tick"].publish(_tick_carrying(unknown, 0))
        if seen["first"] is not None and seen["latest_ns"] > 0:      # the world's first list again: back in time
            first = seen["first"]
            pubs["tick"].publish(_tick_carrying(first.entities, first.header.stamp.sec * 10 ** 9
                                                + first.header.stamp.nanosec))
        pubs["ack"].publish(StepAck(robot_id=9, tick=k))
        pubs["ghost_ack"].publish(StepAck(robot_id=9, tick=k))

    return burst, count


def _warnings(log: str, text: str) -> int:
    return len(re.findall(re.escape(text), log))


EXPECTED = [("robot_1", "/world/tick: pose snapshot with a non-finite number"),
            ("robot_3", "/world/tick: pose snapshot with a non-finite number"),
            ("robot_1", "/world/tick: entity list older than the last one ignored"),
            ("robot_2", "/world/tick: entity list with unknown or missing entity ids ignored"),
            ("robot_3", "/world/tick: entity list stamped ahead of the sim clock ignored"),
            ("world_sim", "/robot_1/step_ack: non-finite command ignored"),
            ("world_sim", "/robot_2/step_ack: non-finite command ignored"),
            ("world_sim", "/robot_1/step_ack: request with robot_id 7"),
            ("world_sim", "/robot_1/step_ack: ack of robot 9 ignored"),
            # Requests naming entities the world does not have are warned about (a robot's own requests
            # may be refused for a taken entity; an unknown id is a bad message).
            ("world_sim", "request naming unknown entities [999] ignored")]


def test_injected_bad_messages_are_ignored_with_throttled_warnings_and_the_trials_complete(fault_team, tmp_path):
    """The team runs more trials than it can finish while the injector works, and is stopped by Ctrl-C once
    every kind of bad message was warned about: how fast the team is never decides what it was shown."""
    scenario, policy = fault_team
    domain = free_domain()
    run_dir = tmp_path / "run"
    probe = Probe(domain)
    burst, _ = _injector(probe)
    probe.node.create_timer(INJECT_PERIOD, burst)
    team = TeamRun(["--scenario", str(scenario), "--policy", str(policy), "--trials", "100000", "--no-record"],
                   run_dir, domain)
    started = time.monotonic()

    def logs() -> dict[str, str]:
        return {name: (run_dir / f"{name}.log").read_text() if (run_dir / f"{name}.log").exists() else ""
                for name in ("world_sim", "robot_1", "robot_2", "robot_3")}

    def everything_warned() -> bool:
        now = logs()
        trials = (team.world_summary() or {"trials": []})["trials"]
        return len(trials) >= 2 and all(_warnings(now[name], text) for name, text in EXPECTED)

    try:
        team.wait_until(everything_warned, 90, "a warning for every kind of bad message, and two trials")
        os.killpg(team.child.pid, signal.SIGINT)
        team.wait(timeout=60)
    finally:
        duration = time.monotonic() - started
        probe.close()
        team.close()
    assert "problem: interrupted by signal 2" in team.stdout, team.stdout + team.stderr
    summary = json.loads((run_dir / "world.json").read_text())
    trials = summary["trials"]
    assert len(trials) >= 2 and all(t["completed"] for t in trials)
    # The foreign commands changed nothing: the same trials as the team stepped in one process.
    assert [t["completion_time"] for t in trials] == local_completion_times(policy, len(trials), scenario_file=scenario)
    assert summary["faults"] == [] and all(t["active_robot_ids"] == [1, 2, 3] for t in trials)
    final = logs()
    for name, log in final.items():
        assert "Traceback" not in log, name
    # The nodes lived for at most ``duration`` s; a throttled warning repeats at most every 2 s.
    most = math.ceil(duration / WARN_PERIOD) + 1
    for name, text in EXPECTED:
        assert 1 <= _warnings(final[name], text) <= most, (name, text, _warnings(final[name], text), most)
    # Robot 2's bad acks follow robot 1's in every burst: throttled on their own, they are warned about as often.
    one, two = (_warnings(final["world_sim"], f"/robot_{rid}/step_ack: non-finite command ignored") for rid in (1, 2))
    assert abs(one - two) <= 1, (one, two)


def test_bad_poses_on_two_pose_topics_are_each_warned_about(fault_team, tmp_path):
    """With the poses read from every /robot_<j>/pose: non-finite poses of robot 1 twenty times a second and of
    robot 2 about three times a second. A robot warns about robot 2's topic at least half as often as about robot
    1's, because each topic's warnings are throttled on their own (each about once per WARN_PERIOD; robot 2's a
    little less often, its first bad pose after a period coming up to 0.35 s late); throttled together, robot 1's
    stream would take nearly every slot (robot 2's a slot in about seven)."""
    from geometry_msgs.msg import PoseStamped
    from social_foraging.nodes import qos
    scenario, policy = fault_team
    domain = free_domain()
    run_dir = tmp_path / "run"
    probe = Probe(domain)
    pubs = [probe.node.create_publisher(PoseStamped, f"/robot_{rid}/pose", qos.POSE_STREAM) for rid in (1, 2)]
    count = {"bursts": 0}

    def burst():
        bad = PoseStamped()
        bad.header.frame_id = "map"
        bad.pose.position.x = math.nan
        pubs[0].publish(bad)
        if count["bursts"] % 7 == 0:
            pubs[1].publish(bad)
        count["bursts"] += 1

    probe.node.create_timer(INJECT_PERIOD, burst)
    team = TeamRun(["--scenario", str(scenario), "--policy", str(policy), "--trials", "100000", "--no-record",
                    "--pose-source", "pose_topics"], run_dir, domain)
    texts = [f"/robot_{rid}/pose: non-finite or invalid pose ignored" for rid in (1, 2)]

    def log() -> str:
        path = run_dir / "robot_3.log"
        return path.read_text() if path.exists() else ""

    try:
        team.wait_until(lambda: _warnings(log(), texts[0]) >= 4, 60, "robot 3 warning four times about robot 1's poses")
        os.killpg(team.child.pid, signal.SIGINT)
        team.wait(timeout=60)
    finally:
        probe.close()
        team.close()
    final = log()
    assert "Traceback" not in final
    one, two = (_warnings(final, text) for text in texts)
    assert two >= 2 and 2 * two >= one, (one, two)
