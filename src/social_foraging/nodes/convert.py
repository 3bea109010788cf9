"""Message <-> plain-value conversion shared by the team's nodes.

Readers return None for a message that carries a non-finite number or an impossible value, so a node
can ignore it (with a throttled warning) instead of feeding it to the core.
"""

from __future__ import annotations

import math

from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped, Twist
from social_foraging_interfaces.msg import Entity, EntityArray, TeamPoses

from social_foraging.robot.pose_math import as_received, quaternion_yaw, yaw_quaternion
from social_foraging.world.entity_view import EntityView

NS_PER_S = 1_000_000_000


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


def team_poses_msg(stamp: int, poses: dict[int, tuple[float, float, float]], robot_ids) -> TeamPoses:
    """TeamPoses of ``robot_ids`` (in that order) at ``stamp``, each pose as its PoseStamped topic is received."""
    msg = TeamPoses()
    msg.header.stamp = time_msg(stamp)
    msg.header.frame_id = "map"
    received = [as_received(*poses[rid]) for rid in robot_ids]
    msg.robot_ids = [int(rid) for rid in robot_ids]
    msg.x = [p[0] for p in received]
    msg.y = [p[1] for p in received]
    msg.yaw = [p[2] for p in received]
    return msg


def team_poses_from_msg(msg: TeamPoses) -> dict[int, tuple[float, float, float]] | None:
    """{robot id: (x, y, yaw)} of a TeamPoses, or None when the arrays differ in length, an id repeats
    or a number is not finite."""
    ids, xs, ys, yaws = msg.robot_ids, msg.x, msg.y, msg.yaw
    if not len(ids) == len(xs) == len(ys) == len(yaws) or len(set(ids)) != len(ids):
        return None
    if not all(map(math.isfinite, xs)) or not all(map(math.isfinite, ys)) or not all(map(math.isfinite, yaws)):
        return None
    return {int(rid): (float(x), float(y), float(yaw)) for rid, x, y, yaw in zip(ids, xs, ys, yaws)}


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


def entity_array_msg(stamp: int, trial_index: int, views: list[EntityView]) -> EntityArray:
    """EntityArray of the world's entity views."""
    msg = EntityArray()
    msg.header.stamp = time_msg(stamp)
    msg.header.frame_id = "map"
    msg.trial_index = int(trial_index)
    entities = []
    for view in views:
        entity = Entity()
        entity.id = view.entity_id
        entity.position.x = view.x
        entity.position.y = view.y
        entity.state = view.state
        entity.cluster_id = view.cluster_id
        entity.carrier_id = view.carrier_id
        entities.append(entity)
    msg.entities = entities
    return msg


def entities_from_msg(msg: EntityArray) -> list[EntityView] | None:
    """The entity views of an EntityArray, or None when a position is not finite, a state is unknown
    or an id repeats."""
    views = []
    seen = set()
    for entity in msg.entities:
        if not (math.isfinite(entity.position.x) and math.isfinite(entity.position.y)):
            return None
        if entity.state > Entity.STATE_DELIVERED or entity.id in seen or entity.id == 0:
            return None
        seen.add(entity.id)
        views.append(EntityView(int(entity.id), float(entity.position.x), float(entity.position.y), int(entity.state),
                                int(entity.cluster_id), int(entity.carrier_id)))
    return views
