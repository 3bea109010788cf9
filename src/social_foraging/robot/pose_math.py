"""Planar yaw <-> quaternion, shared by the ROS conversion and the in-process team.

A pose travels as a quaternion; the robots read back ``quaternion_yaw(yaw_quaternion(yaw))``, which
differs from ``yaw`` in the last bits. The in-process team applies the same round trip so that it
reproduces the ROS lockstep run bit for bit.
"""

from __future__ import annotations

import math


def yaw_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation by ``yaw`` about z."""
    return 0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0)


def quaternion_yaw(x: float, y: float, z: float, w: float) -> float:
    """Yaw of a quaternion (rotation about z of its planar part)."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def as_received(x: float, y: float, yaw: float) -> tuple[float, float, float]:
    """A pose as a subscriber reads it after the quaternion round trip."""
    return x, y, quaternion_yaw(*yaw_quaternion(yaw))
