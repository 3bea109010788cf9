"""The lockstep's messages written and read as CDR bytes (nodes/lockstep_cdr.py, and the entity list of
nodes/convert.py): what the team's publishers write is what rclpy's serializer makes of the same message (the
padding aside, which rclpy leaves as it finds it in memory), and the readers give back the message's content
from rclpy's bytes; anything else is refused whole."""

from __future__ import annotations

import math
import os
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

rclpy = pytest.importorskip("rclpy")

import rclpy.executors  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from social_foraging_interfaces.msg import GripperCommand, StepAck, TeamCommands, TeamPoses, WorldTick  # noqa: E402
from test_convert_entities import entity_array_msg, random_views  # noqa: E402

from ros_domains import DomainClaim  # noqa: E402
from social_foraging.nodes import qos  # noqa: E402
from social_foraging.nodes.convert import entities_from_cdr, entity_array_cdr, time_msg  # noqa: E402
from social_foraging.nodes.lockstep_cdr import (Ack, GripperRequest, step_ack_cdr, step_ack_from_cdr,  # noqa: E402
                                                team_commands_cdr, team_poses_cdr, world_tick_cdr,
                                                world_tick_from_cdr)
from social_foraging.robot.pose_math import as_received  # noqa: E402
from social_foraging.world.entity_view import EntityView  # noqa: E402


def same_but_padding(ours: bytes, theirs: bytes) -> bool:
    """Whether every byte of ``ours`` is that of ``theirs`` or padding we wrote as 0 (which rclpy's serializer
    leaves as it finds it in memory)."""
    return len(ours) <= len(theirs) and all(b == 0 for a, b in zip(theirs, ours) if a != b)


def assert_same_cdr(ours: bytes, msg) -> None:
    """``ours`` is what rclpy's serializer makes of ``msg``: the same message read back, the same bytes but for
    padding. rclpy's buffer can be longer: its length is the size Fast DDS estimates, which counts alignment
    after an empty sequence that is not written (on the wire, the sample is the bytes written:
    test_the_bytes_are_those_rclpy_publishes)."""
    assert deserialize_message(ours, type(msg)) == msg
    assert same_but_padding(ours, serialize_message(msg))


def _ack_msg(stamp: int, robot_id: int, tick: int, linear: float, angular: float, gripper) -> StepAck:
    msg = StepAck(robot_id=robot_id, tick=tick, linear=linear, angular=angular)
    msg.header.stamp = time_msg(stamp)
    msg.gripper = [GripperCommand(header=msg.header, robot_id=robot_id, command=command, entity_ids=list(ids))
                   for command, ids in gripper]
    return msg


ACKS = [(0, 1, 0, 0.0, 0.0, []),
        (12_250_000_000, 3, 49, 0.3, -0.1, [(GripperCommand.GRIP, (5, 7))]),
        (987_654_321_000, 50, 2**40, -1e-300, 3.14, [(GripperCommand.GRIP, (1,)), (GripperCommand.RELEASE, ()),
                                                     (GripperCommand.PUSH_START, (199, 200, 3))])]


@pytest.mark.parametrize("ack", ACKS)
def test_an_ack_is_written_as_rclpy_serializes_it_and_read_back(ack):
    stamp, robot_id, tick, linear, angular, gripper = ack
    msg = _ack_msg(*ack)
    assert_same_cdr(step_ack_cdr(*ack), msg)
    expected = Ack(stamp, robot_id, tick, linear, angular,
                   tuple(GripperRequest(robot_id, command, ids) for command, ids in gripper))
    assert step_ack_from_cdr(serialize_message(msg)) == expected


@settings(max_examples=200, deadline=None)
@given(stamp=st.integers(0, 2**31 * 10**9 - 1), robot_id=st.integers(0, 2**32 - 1), tick=st.integers(0, 2**64 - 1),
       linear=st.floats(allow_nan=False), angular=st.floats(allow_nan=False))
def test_an_ack_without_requests_in_one_struct_is_what_rclpy_serializes(stamp, robot_id, tick, linear, angular):
    """The ack of nearly every tick is packed and read in one struct: the same message, and what the field-by-field
    reader makes of rclpy's bytes."""
    msg = _ack_msg(stamp, robot_id, tick, linear, angular, [])
    data = step_ack_cdr(stamp, robot_id, tick, linear, angular, [])
    assert_same_cdr(data, msg)
    assert step_ack_from_cdr(data) == step_ack_from_cdr(serialize_message(msg)) == Ack(stamp, robot_id, tick, linear,
                                                                                         angular, ())


def test_an_ack_of_the_plain_length_with_a_frame_is_read_field_by_field():
    """An ack whose frame is not empty but whose bytes have the one-struct length is read as what it is."""
    msg = _ack_msg(7, 2, 3, 0.5, 0.25, [])
    msg.header.frame_id = "abc"               # its NUL ends where the empty frame's padding does
    data = serialize_message(msg)
    assert len(data) == len(step_ack_cdr(7, 2, 3, 0.5, 0.25, []))
    assert step_ack_from_cdr(data) == Ack(7, 2, 3, 0.5, 0.25, ())


def test_an_ack_keeps_what_the_world_checks():
    """A foreign request's robot id, an unknown command and a non-finite command are read as sent."""
    msg = _ack_msg(5, 1, 2, math.nan, math.inf, [(9, (4,))])
    msg.gripper[0].robot_id = 7
    read = step_ack_from_cdr(serialize_message(msg))
    assert math.isnan(read.linear) and read.angular == math.inf
    assert read.gripper == (GripperRequest(7, 9, (4,)),)


def _poses(ids, rng) -> dict[int, tuple[float, float, float]]:
    return {rid: (float(rng.uniform(-20, 20)), float(rng.uniform(-20, 20)), float(rng.uniform(-math.pi, math.pi)))
            for rid in ids}


def _team_poses_msg(stamp: int, poses, ids) -> TeamPoses:
    msg = TeamPoses(robot_ids=list(ids))
    msg.header.stamp, msg.header.frame_id = time_msg(stamp), "map"
    received = [as_received(*poses[rid]) for rid in ids]
    msg.x, msg.y, msg.yaw = ([p[k] for p in received] for k in range(3))
    return msg


def _views(count: int, rng) -> tuple[EntityView, ...]:
    return tuple(random_views(count, rng))


@pytest.mark.parametrize("ids", [(), (1,), (2, 5), tuple(range(1, 51))])
@pytest.mark.parametrize("running", [True, False])
@pytest.mark.parametrize("entities", [0, 1, 3])
def test_a_tick_is_written_as_rclpy_serializes_it_and_read_back(ids, running, entities):
    """With the entity list or without, whichever alignment the snapshot's length leaves its first entity."""
    rng = np.random.default_rng([len(ids), running, entities])
    poses = _poses(ids, rng)
    views = _views(entities, rng)
    stamp = 1_234_500_000_000 + len(ids)
    msg = WorldTick(trial_index=3, tick=4_937, entities_stamp_ns=stamp - 250_000_000, active_robot_ids=list(ids),
                    trial_running=running, poses=_team_poses_msg(stamp, poses, ids),
                    entities=entity_array_msg(0, 0, views).entities)
    msg.header.stamp, msg.header.frame_id = time_msg(stamp), "map"
    ours = world_tick_cdr(stamp, 3, 4_937, stamp - 250_000_000, ids, running, poses, views)
    assert_same_cdr(ours, msg)
    assert_same_cdr(team_poses_cdr(stamp, poses, ids), msg.poses)
    read = world_tick_from_cdr(serialize_message(msg))
    assert (read.stamp_ns, read.trial_index, read.tick, read.entities_stamp_ns, read.active_ids,
            read.trial_running, read.poses_stamp_ns) == (stamp, 3, 4_937, stamp - 250_000_000, ids, running, stamp)
    assert read.poses == tuple((rid, as_received(*poses[rid])) for rid in ids)
    assert read.entities == views


def test_a_tick_with_an_unusable_entity_list_is_read_with_none_for_it():
    views = (EntityView(1, math.nan, 0.0, 0, 0, 0), EntityView(2, 1.0, 1.0, 0, 0, 0))
    read = world_tick_from_cdr(world_tick_cdr(5, 0, 1, 5, (1,), True, {1: (0.0, 0.0, 0.0)}, views))
    assert read.entities is None and read.poses == ((1, (0.0, 0.0, 0.0)),)
    repeated = (EntityView(1, 0.0, 0.0, 0, 0, 0), EntityView(1, 1.0, 1.0, 0, 0, 0))
    assert world_tick_from_cdr(world_tick_cdr(5, 0, 1, 5, (1,), True, {1: (0.0, 0.0, 0.0)}, repeated)).entities is None


@pytest.mark.parametrize("change", ["nan", "inf", "repeat", "short"])
def test_an_unusable_snapshot_is_read_as_none(change):
    poses = _poses((1, 2, 3), np.random.default_rng(4))
    msg = WorldTick(tick=1, active_robot_ids=[1, 2, 3], poses=_team_poses_msg(5, poses, (1, 2, 3)))
    if change == "nan":
        msg.poses.x[1] = math.nan
    elif change == "inf":
        msg.poses.yaw[2] = -math.inf
    elif change == "repeat":
        msg.poses.robot_ids[2] = 1
    else:
        msg.poses.y = msg.poses.y[:2]
    read = world_tick_from_cdr(serialize_message(msg))
    assert read is not None and read.poses is None and read.tick == 1


def test_the_same_tick_bytes_are_read_once():
    """Robots sharing a process each receive the tick: equal bytes give the same (immutable) content."""
    data = world_tick_cdr(5, 0, 1, 0, (1, 2), True, _poses((1, 2), np.random.default_rng(5)))
    assert world_tick_from_cdr(bytes(data)) is world_tick_from_cdr(bytes(data))


def test_cut_or_foreign_bytes_are_refused():
    tick = serialize_message(WorldTick(active_robot_ids=[1, 2], poses=TeamPoses(robot_ids=[1, 2], x=[0.0, 1.0],
                                                                                 y=[0.0, 1.0], yaw=[0.0, 1.0])))
    ack = serialize_message(_ack_msg(*ACKS[2]))
    for data, read in ((tick, world_tick_from_cdr), (ack, step_ack_from_cdr)):
        assert read(data[:-8]) is None
        assert read(data[:6]) is None
        assert read(b"\x07\x07" + data[2:]) is None          # no CDR encapsulation
    huge = bytearray(ack)
    huge[-16:-12] = (2**31).to_bytes(4, "little")             # a request's entity count past the end
    assert step_ack_from_cdr(bytes(huge)) is None


# (stamp, tick, robot ids, {id: (linear, angular)}, {id: [(command, entity ids)]})
COMMANDS = [(0, 0, [], {}, {}),
            (12_250_000_000, 49, [2, 5], {2: (0.3, -0.1), 5: (0.0, 0.0)}, {2: [], 5: []}),
            (987_654_321_000, 2**40, [1, 3, 50], {1: (-1e-300, 3.14), 3: (0.5, 0.0), 50: (0.1, 0.2)},
             {1: [(GripperCommand.GRIP, (1,))], 3: [], 50: [(GripperCommand.RELEASE, ()),
                                                         (GripperCommand.PUSH_START, (199, 200, 3))]})]


def _commands_msg(stamp: int, tick: int, ids, commands, requests) -> TeamCommands:
    msg = TeamCommands(tick=tick, robot_ids=list(ids), linear=[commands[r][0] for r in ids],
                       angular=[commands[r][1] for r in ids])
    msg.header.stamp, msg.header.frame_id = time_msg(stamp), "map"
    for rid in ids:
        for command, entity_ids in requests[rid]:
            request = GripperCommand(robot_id=rid, command=command, entity_ids=list(entity_ids))
            request.header.stamp = time_msg(stamp)
            msg.gripper.append(request)
    return msg


@pytest.mark.parametrize("commands", COMMANDS)
def test_the_applied_commands_are_written_as_rclpy_serializes_them(commands):
    assert_same_cdr(team_commands_cdr(*commands), _commands_msg(*commands))


@pytest.mark.parametrize("count", [0, 1, 2, 200])
def test_the_entity_list_is_written_as_rclpy_serializes_it(count):
    views = _views(count, np.random.default_rng(count))
    ours = entity_array_cdr(7_000_000_001, 4, views)
    assert_same_cdr(ours, entity_array_msg(7_000_000_001, 4, views))
    assert entities_from_cdr(ours) == (7_000_000_001, views)


def _published_raw(samples: list, deadline_s: float = 60.0) -> list[bytes]:
    """The bytes a raw subscriber receives (over Fast DDS, in this process) of each rclpy message of
    ``samples``, published on a topic of its type with the team's lockstep QoS."""
    claim = DomainClaim()
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=claim.domain)
    try:
        node = rclpy.create_node("cdr_probe", context=context)
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(node)
        received: dict[int, list[bytes]] = {}
        publishers = []
        for k, msg in enumerate(samples):
            received[k] = []
            node.create_subscription(type(msg), f"/cdr_probe_{k}", received[k].append, qos.LOCKSTEP, raw=True)
            publishers.append(node.create_publisher(type(msg), f"/cdr_probe_{k}", qos.LOCKSTEP))
        end = time.monotonic() + deadline_s
        while not all(p.get_subscription_count() for p in publishers) and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.1)
        for publisher, msg in zip(publishers, samples):
            publisher.publish(msg)
        while not all(received.values()) and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.1)
        assert all(received.values()), "a sample did not arrive within the deadline"
        node.destroy_node()
        return [received[k][0] for k in range(len(samples))]
    finally:
        rclpy.try_shutdown(context=context)
        claim.release()


def test_the_bytes_are_those_rclpy_publishes():
    """On the wire, what rclpy publishes of each message is exactly as long as ours and equal but for padding:
    ``ros2 topic echo``, the recorder and the bag's readers cannot tell the two publishers apart."""
    rng = np.random.default_rng(9)
    ids = tuple(range(1, 21))
    poses = _poses(ids, rng)
    tick = WorldTick(trial_index=1, tick=77, entities_stamp_ns=5, active_robot_ids=list(ids), trial_running=True,
                     poses=_team_poses_msg(19_250_000_000, poses, ids))
    tick.header.stamp, tick.header.frame_id = time_msg(19_250_000_000), "map"
    empty = WorldTick(tick=3, poses=_team_poses_msg(0, {}, ()))
    empty.header.frame_id = "map"
    views = tuple(EntityView(k + 1, float(k), -float(k), k % 4, 0, k % 3) for k in range(200))
    tick.entities = entity_array_msg(0, 0, views).entities
    ours = [world_tick_cdr(19_250_000_000, 1, 77, 5, ids, True, poses, views),
            world_tick_cdr(0, 0, 3, 0, (), False, {}),
            step_ack_cdr(*ACKS[2]), step_ack_cdr(*ACKS[0]), team_poses_cdr(19_250_000_000, poses, ids),
            entity_array_cdr(8, 2, views), team_commands_cdr(*COMMANDS[2]), team_commands_cdr(*COMMANDS[0])]
    samples = [tick, empty, _ack_msg(*ACKS[2]), _ack_msg(*ACKS[0]), tick.poses, entity_array_msg(8, 2, views),
               _commands_msg(*COMMANDS[2]), _commands_msg(*COMMANDS[0])]
    for mine, wire in zip(ours, _published_raw(samples)):
        assert len(mine) == len(wire) and same_but_padding(mine, wire)
