"""Message <-> plain-value conversion shared by the team's nodes.

Readers return None for a message that carries a non-finite number or an impossible value, so a node
can ignore it (with a throttled warning) instead of feeding it to the core.
"""

from __future__ import annotations

import functools
import itertools
import math
import struct

from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped, Twist
from social_foraging_interfaces.msg import Entity

from social_foraging.memo import last_call
from social_foraging.nodes.cdr import NS_PER_S, CdrError, CdrReader, CdrWriter
from social_foraging.robot.pose_math import quaternion_yaw, yaw_quaternion
from social_foraging.world.entity_view import EntityView


def time_msg(stamp_ns: int) -> Time:
    """builtin_interfaces/Time of a sim time in integer nanoseconds."""
    return Time(sec=int(stamp_ns // NS_PER_S), nanosec=int(stamp_ns % NS_PER_S))


def stamp_ns(stamp: Time) -> int:
    """Integer nanoseconds of a builtin_interfaces/Time."""
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)


def pose_msg(stamp: int, x: float, y: float, yaw: float) -> PoseStamped:
    """PoseStamped in frame ``map`` of a planar pose."""
    msg = PoseStamped()
    msg.header.stamp = time_msg(stamp)
    msg.header.frame_id = "map"
    msg.pose.position.x = float(x)
    msg.pose.position.y = float(y)
    q = msg.pose.orientation
    q.x, q.y, q.z, q.w = yaw_quaternion(yaw)
    return msg


def pose_from_msg(msg: PoseStamped) -> tuple[float, float, float] | None:
    """(x, y, yaw) of a PoseStamped, or None when a coordinate or the quaternion is not finite/valid."""
    p, q = msg.pose.position, msg.pose.orientation
    values = (p.x, p.y, p.z, q.x, q.y, q.z, q.w)
    if not all(math.isfinite(v) for v in values):
        return None
    norm = math.sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w)
    if norm < 1e-6:
        return None
    return float(p.x), float(p.y), quaternion_yaw(q.x, q.y, q.z, q.w)


def twist_msg(linear: float, angular: float) -> Twist:
    """Twist with forward speed ``linear`` (m/s) and yaw rate ``angular`` (rad/s)."""
    msg = Twist()
    msg.linear.x = float(linear)
    msg.angular.z = float(angular)
    return msg


def twist_from_msg(msg: Twist) -> tuple[float, float] | None:
    """(linear.x, angular.z) of a Twist, or None when any component is not finite."""
    values = (msg.linear.x, msg.linear.y, msg.linear.z, msg.angular.x, msg.angular.y, msg.angular.z)
    if not all(math.isfinite(v) for v in values):
        return None
    return float(msg.linear.x), float(msg.angular.z)


# CDR of an EntityArray: the header's stamp and frame_id, trial_index, the entity count, then the entities.
# An Entity is id (uint32), position (3 float64, 8-aligned), state (uint8), cluster_id and carrier_id
# (uint32): 40 bytes when it starts 4 past an 8-byte boundary (as every entity after the first does), 44
# with the padding before its position otherwise.
_ENTITY_AT_4 = "IdddB3xII"
_ENTITY_AT_0 = "I4xdddB3xII"
_ENTITY_REST_LE = struct.Struct("<" + _ENTITY_AT_4)


def entity_array_cdr(stamp: int, trial_index: int, views) -> bytes:
    """The CDR bytes of the EntityArray of the world's entity views (frame ``map``), as rclpy serializes it:
    the world publishes a list of hundreds almost every tick at 50 robots, and an Entity object each cost
    it more than the whole list's bytes."""
    out = CdrWriter()
    out.header(stamp, "map")
    out.pack("I", 4, trial_index)
    write_entities(out, views)
    return out.bytes()


def write_entities(out: CdrWriter, views) -> None:
    """An ``Entity[]`` of the entity views at the writer's offset (an EntityArray's list, a WorldTick's)."""
    first, rest = _packed_entities(views)
    out.pack("I", 4, len(views))
    if first is not None:
        out.extend(struct.pack("<" + (_ENTITY_AT_0 if out.offset % 8 == 0 else _ENTITY_AT_4), *first))
    out.extend(rest)


@last_call
def _packed_entities(views) -> tuple[tuple | None, bytes]:
    """The first entity's row and the others' bytes (each 4 past an 8-byte boundary, wherever the first falls);
    the world writes the same list into its EntityArray and its tick, so the same tuple is packed once."""
    rows = [(v.entity_id, v.x, v.y, 0.0, v.state, v.cluster_id, v.carrier_id) for v in views]
    if not rows:
        return None, b""
    return rows[0], b"".join(itertools.starmap(_ENTITY_REST_LE.pack, rows[1:]))


@functools.lru_cache(maxsize=4)
def entities_from_cdr(data: bytes) -> tuple[int, tuple[EntityView, ...]] | None:
    """(stamp in ns, entity views) of a serialized EntityArray, read straight from its CDR bytes (a
    robot reads hundreds of entities per update: building a Python message of each cost a tenth of its
    time); None when the bytes are not a whole EntityArray, or a position is not finite, a state is unknown
    or an id is 0 or repeats. Robots sharing a process each receive the same bytes: the immutable result
    of the last few distinct messages is kept, so the process reads each list once."""
    try:
        read = CdrReader(data)
        stamp, _frame = read.header()
        read.unpack("I", 4)         # the trial index
        views = read_entities(read)
    except CdrError:
        return None
    return (stamp, views) if views is not None else None


def read_entities(read: CdrReader) -> tuple[EntityView, ...] | None:
    """The ``Entity[]`` at the reader's offset as views; None when a position is not finite, a state is unknown
    or an id is 0 or repeats (CdrError when the bytes end early)."""
    (count,) = read.unpack("I", 4)
    first = [read.unpack(_ENTITY_AT_0, 4)] if count and read.offset % 8 == 0 else []
    rows = first + read.records(_ENTITY_AT_4, count - len(first))
    return _entity_views(rows)


def _entity_views(rows) -> tuple[EntityView, ...] | None:
    """Views of (id, x, y, z, state, cluster_id, carrier_id) rows; None for a non-finite position, an
    unknown state, id 0 or a repeated id. The checks run on whole columns, then the views are made in one map:
    half the time of checking and making them row by row (131 against 239 us for 200 rows, timeit)."""
    if not rows:
        return ()
    ids, xs, ys, _zs, states, cluster_ids, carrier_ids = zip(*rows)
    if (0 in ids or len(set(ids)) != len(ids) or max(states) > Entity.STATE_DELIVERED
            or not all(map(math.isfinite, xs)) or not all(map(math.isfinite, ys))):
        return None
    return tuple(map(EntityView, ids, xs, ys, states, cluster_ids, carrier_ids))
