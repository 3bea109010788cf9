"""The fixed closed-loop navigation layer below the path level (Sec. III.C: "either a learned or
fixed closed-loop policy for navigation"): drive a unicycle to a point, steering around other robots.

Pure functions of the current poses, so a robot's command is a function of what it observes.
Avoidance follows the team's rank (the social convention of right of way): a robot gives way to a
higher-ranked robot close ahead by waiting, and steers around lower-ranked ones, passing on the side
away from them. The deflection depends only on where the other robot stands relative to the line to
the goal, not on the robot's own yaw, so it does not flip back and forth while the robot turns.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple


ARRIVAL_MARGIN = 0.02   # m


@dataclass(frozen=True)
class ControllerGains:
    """Gains and ranges of the go-to-goal controller."""

    heading_gain: float = 3.0        # rad/s per rad of heading error
    max_angular: float = math.pi     # rad/s, the world's yaw-rate limit
    avoid_range: float = 0.5         # m of free gap below which a robot ahead deflects the path
    yield_gap: float = 0.25          # m of free gap at which a robot waits for a higher-ranked one ahead
    cone: float = math.radians(70.0)  # half-angle around the goal direction in which robots count as ahead
    control_period: float = 0.25     # s between commands: speed is cut so one tick never overshoots


class Neighbour(NamedTuple):
    """Another robot as the controller sees it (a named tuple: a robot builds a few every tick, and a frozen
    dataclass took 2.5 times as long to build)."""

    x: float
    y: float
    radius: float
    has_right_of_way: bool           # higher-ranked than the controlled robot


def wrap_angle(angle: float) -> float:
    """Angle wrapped to (-pi, pi]."""
    return math.atan2(math.sin(angle), math.cos(angle))


def arrived(x: float, y: float, goal_x: float, goal_y: float, stop_distance: float) -> bool:
    """Whether the robot at (x, y) stands within ``stop_distance`` of the goal: ``go_to_goal`` then commands
    (0, 0) and reads none of the other robots, which a caller need not work out."""
    return math.hypot(goal_x - x, goal_y - y) <= stop_distance


def go_to_goal(x: float, y: float, yaw: float, radius: float, goal_x: float, goal_y: float, stop_distance: float,
               speed_limit: float, others: list[Neighbour], gains: ControllerGains) -> tuple[float, float]:
    """(linear, angular) command that brings the robot within ``stop_distance`` of the goal.

    Linear speed falls with the heading error (turning in place beyond 90 degrees) and is cut so that
    one control period never carries the robot past the stop distance.
    """
    if arrived(x, y, goal_x, goal_y, stop_distance):
        return 0.0, 0.0
    dx, dy = goal_x - x, goal_y - y
    distance = math.hypot(dx, dy)
    goal_heading = math.atan2(dy, dx)
    deflection = 0.0
    wait = False
    for other in others:
        ox, oy = other.x - x, other.y - y
        centre = math.hypot(ox, oy)
        gap = centre - radius - other.radius
        if gap >= gains.avoid_range or centre < 1e-9 or centre > distance + other.radius:
            continue
        bearing = wrap_angle(math.atan2(oy, ox) - goal_heading)
        if abs(bearing) > gains.cone:
            continue
        if other.has_right_of_way and gap <= gains.yield_gap:
            wait = True
            continue
        closeness = (gains.avoid_range - max(gap, 0.0)) / gains.avoid_range
        turn = -math.copysign(closeness * math.pi / 2.0, bearing if bearing != 0.0 else 1.0)
        if abs(turn) > abs(deflection):
            deflection = turn
    error = wrap_angle(goal_heading + deflection - yaw)
    # Never turn more than the error within one control period (a longer period would overshoot).
    gain = min(gains.heading_gain, 1.0 / gains.control_period)
    angular = max(-gains.max_angular, min(gains.max_angular, gain * error))
    if wait or abs(error) >= math.pi / 2.0:
        return 0.0, angular
    linear = speed_limit * math.cos(error)
    # Aim a little inside the stop distance so the approach ends instead of creeping up to it.
    linear = min(linear, (distance - stop_distance + ARRIVAL_MARGIN) / gains.control_period)
    return max(linear, 0.0), angular


def turn_to(yaw: float, heading: float, gains: ControllerGains, tolerance: float = 0.05) -> tuple[float, bool]:
    """Angular command turning in place to ``heading``; True once within ``tolerance`` rad."""
    error = wrap_angle(heading - yaw)
    if abs(error) <= tolerance:
        return 0.0, True
    angular = max(-gains.max_angular, min(gains.max_angular, error / gains.control_period))
    return angular, False
