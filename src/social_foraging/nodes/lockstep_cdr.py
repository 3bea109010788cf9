"""The lockstep's messages as CDR bytes: ``/world/tick`` (WorldTick with its TeamPoses snapshot and entity list),
``/robot_N/step_ack`` (StepAck with its GripperCommands) and ``/world/commands`` (TeamCommands), written by
their publishers and read by their subscribers without rclpy's Python messages. The bytes are those rclpy's
serializer makes of the same message (``test/ros/test_lockstep_cdr.py``), so ``ros2 topic echo``, the
recorder and the bag's readers see the standard types.

Readers return None for bytes that are not a whole message of the type; the values' own checks (finite
numbers, known ids) stay with the node that uses them.
"""

from __future__ import annotations

import functools
import math
import struct
from dataclasses import dataclass

from social_foraging.nodes.cdr import ENCAPSULATION_LE, NS_PER_S, CdrError, CdrReader, CdrWriter
from social_foraging.nodes.convert import read_entities, write_entities
from social_foraging.robot.pose_math import as_received
from social_foraging.world.entity_view import EntityView

FRAME = "map"
_MAX_STAMP_NS = 2**31 * NS_PER_S      # a stamp whose seconds fit the header's int32
Pose = tuple[float, float, float]


@dataclass(frozen=True)
class GripperRequest:
    """One GripperCommand of an ack: the robot it names, the command and the entities concerned."""

    robot_id: int
    command: int
    entity_ids: tuple[int, ...]


@dataclass(frozen=True)
class Ack:
    """A StepAck's content."""

    stamp_ns: int
    robot_id: int
    tick: int
    linear: float
    angular: float
    gripper: tuple[GripperRequest, ...]


@dataclass(frozen=True)
class Tick:
    """A WorldTick's content; ``poses`` (robot id, (x, y, yaw)) in the snapshot's order, None when the
    snapshot is unusable: arrays of unequal length, a repeated id or a number not finite. ``entities``: the
    entity list stamped ``entities_stamp_ns`` when the tick carries it (the tick at which it changed), ``()``
    when it carries none, None when the one it carries is unusable (a position not finite, an unknown state,
    an id 0 or repeated)."""

    stamp_ns: int
    trial_index: int
    tick: int
    entities_stamp_ns: int
    active_ids: tuple[int, ...]
    trial_running: bool
    poses_stamp_ns: int
    poses: tuple[tuple[int, Pose], ...] | None
    entities: tuple[EntityView, ...] | None = ()


# A StepAck with frame '' and no GripperCommand, the ack of nearly every tick, in one struct: the stamp
# (sec, nanosec), the frame's length 1 and its NUL, padding, robot_id, padding to 8, tick, linear, angular and
# the empty gripper sequence's length. ``step_ack_cdr`` writes, and ``step_ack_from_cdr`` reads, the same bytes
# field by field for every other ack (a test compares the two).
_PLAIN_ACK = struct.Struct("<4siIIx3xI4xQddI")


def step_ack_cdr(stamp_ns: int, robot_id: int, tick: int, linear: float, angular: float,
                 gripper: list[tuple[int, tuple[int, ...]]]) -> bytes:
    """A StepAck stamped ``stamp_ns`` (frame ''), each (command, entity ids) of ``gripper`` a
    GripperCommand of this robot with the same stamp."""
    if not gripper and 0 <= stamp_ns < _MAX_STAMP_NS:
        return _PLAIN_ACK.pack(ENCAPSULATION_LE, stamp_ns // NS_PER_S, stamp_ns % NS_PER_S, 1, robot_id, tick,
                               linear, angular, 0)
    out = CdrWriter()
    out.header(stamp_ns, "")
    out.pack("I", 4, robot_id)
    out.pack("Qdd", 8, tick, linear, angular)
    out.pack("I", 4, len(gripper))
    for command, entity_ids in gripper:
        _gripper_command(out, stamp_ns, robot_id, command, entity_ids)
    return out.bytes()


def _gripper_command(out: CdrWriter, stamp_ns: int, robot_id: int, command: int, entity_ids) -> None:
    """A GripperCommand of ``robot_id`` stamped ``stamp_ns`` (frame ''), as a StepAck and a TeamCommands carry it."""
    out.header(stamp_ns, "")
    out.pack("IB", 4, robot_id, command)
    out.sequence("I", 4, entity_ids)


def step_ack_from_cdr(data: bytes) -> Ack | None:
    """The content of a serialized StepAck; None when the bytes are not a whole StepAck."""
    if len(data) == _PLAIN_ACK.size and data[:4] == ENCAPSULATION_LE:
        _encapsulation, sec, nanosec, frame_length, robot_id, tick, linear, angular, count = _PLAIN_ACK.unpack(data)
        if frame_length == 1 and data[16] == 0 and count == 0:
            return Ack(sec * NS_PER_S + nanosec, robot_id, tick, linear, angular, ())
    try:
        read = CdrReader(data)
        stamp, _frame = read.header()
        (robot_id,) = read.unpack("I", 4)
        tick, linear, angular = read.unpack("Qdd", 8)
        (count,) = read.unpack("I", 4)
        if count > read.remaining():          # each request takes more than a byte
            return None
        gripper = []
        for _ in range(count):
            read.header()
            request_robot, command = read.unpack("IB", 4)
            gripper.append(GripperRequest(request_robot, command, read.sequence("I", 4)))
    except CdrError:
        return None
    return Ack(stamp, robot_id, tick, linear, angular, tuple(gripper))


def team_commands_cdr(stamp_ns: int, tick: int, robot_ids: list[int], commands: dict[int, tuple[float, float]],
                      requests: dict[int, list[tuple[int, tuple[int, ...]]]]) -> bytes:
    """``/world/commands``: the commands and gripper requests the world applied at the tick stamped ``stamp_ns``
    (frame ``map``), for ``robot_ids`` in that order; each request a GripperCommand of its robot with the same stamp."""
    out = CdrWriter()
    out.header(stamp_ns, FRAME)
    out.pack("Q", 8, tick)
    out.sequence("I", 4, robot_ids)
    out.sequence("d", 8, [float(commands[rid][0]) for rid in robot_ids])
    out.sequence("d", 8, [float(commands[rid][1]) for rid in robot_ids])
    applied = [(rid, command, entity_ids) for rid in robot_ids for command, entity_ids in requests[rid]]
    out.pack("I", 4, len(applied))
    for rid, command, entity_ids in applied:
        _gripper_command(out, stamp_ns, rid, command, entity_ids)
    return out.bytes()


def _team_poses(out: CdrWriter, stamp_ns: int, robot_ids, poses: dict[int, Pose]) -> None:
    """A TeamPoses of ``robot_ids`` (in that order), each pose as its PoseStamped topic is received."""
    received = [as_received(*poses[rid]) for rid in robot_ids]
    out.header(stamp_ns, FRAME)
    out.sequence("I", 4, robot_ids)
    for k in range(3):
        out.sequence("d", 8, [pose[k] for pose in received])


def team_poses_cdr(stamp_ns: int, poses: dict[int, Pose], robot_ids) -> bytes:
    """``/world/team_poses``: the snapshot of ``robot_ids`` at ``stamp_ns``, as the tick carries it."""
    out = CdrWriter()
    _team_poses(out, stamp_ns, robot_ids, poses)
    return out.bytes()


def world_tick_cdr(stamp_ns: int, trial_index: int, tick: int, entities_stamp_ns: int, active_ids,
                   trial_running: bool, poses: dict[int, Pose], entities=()) -> bytes:
    """``/world/tick``: the tick, in frame ``map``, with the snapshot of the active robots' poses and the entity
    views ``entities`` (the list stamped ``entities_stamp_ns``, at the tick that changed it; else none)."""
    out = CdrWriter()
    out.header(stamp_ns, FRAME)
    out.pack("I", 4, trial_index)
    out.pack("Qq", 8, tick, entities_stamp_ns)
    out.sequence("I", 4, active_ids)
    out.pack("?", 1, trial_running)
    _team_poses(out, stamp_ns, active_ids, poses)
    write_entities(out, entities)
    return out.bytes()


@functools.lru_cache(maxsize=4)
def world_tick_from_cdr(data: bytes) -> Tick | None:
    """The content of a serialized WorldTick; None when the bytes are not a whole WorldTick. Robots sharing
    a process each receive the same bytes: the result (immutable) of the last few is kept, so the process
    reads each tick once."""
    try:
        read = CdrReader(data)
        stamp, _frame = read.header()
        (trial_index,) = read.unpack("I", 4)
        tick, entities_stamp = read.unpack("Qq", 8)
        active = read.sequence("I", 4)
        (running,) = read.unpack("B", 1)
        poses_stamp, _frame = read.header()
        ids, xs, ys, yaws = (read.sequence(code, size) for code, size in (("I", 4), ("d", 8), ("d", 8), ("d", 8)))
        entities = read_entities(read)
    except CdrError:
        return None
    return Tick(stamp, trial_index, tick, entities_stamp, active, running != 0, poses_stamp,
                _snapshot(ids, xs, ys, yaws), entities)


def _snapshot(ids, xs, ys, yaws) -> tuple[tuple[int, Pose], ...] | None:
    """(id, pose) pairs of a TeamPoses' arrays; None for unequal lengths, a repeated id or a non-finite number."""
    if not len(ids) == len(xs) == len(ys) == len(yaws) or len(set(ids)) != len(ids):
        return None
    if not all(map(math.isfinite, xs)) or not all(map(math.isfinite, ys)) or not all(map(math.isfinite, yaws)):
        return None
    return tuple(zip(ids, zip(xs, ys, yaws)))
