"""The world's ``/world/markers`` as CDR bytes: rclpy's message, and what the world draws."""

from __future__ import annotations

import math
import os
from pathlib import Path

import pytest

rclpy = pytest.importorskip("rclpy")

from geometry_msgs.msg import Point  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from std_msgs.msg import ColorRGBA  # noqa: E402
from test_lockstep_cdr import same_but_padding  # noqa: E402
from visualization_msgs.msg import Marker, MarkerArray  # noqa: E402

from ros_domains import DomainClaim  # noqa: E402
from social_foraging.nodes.convert import time_msg  # noqa: E402
from social_foraging.nodes.marker_cdr import MarkerSpec, marker_array_cdr  # noqa: E402
from social_foraging.view.palette import ENTITY_COLORS  # noqa: E402
from social_foraging.world.entity_view import CARRIED  # noqa: E402

SCENARIO = Path(__file__).resolve().parents[2] / "config" / "scenarios" / "team_20.yaml"
SPECS = [MarkerSpec("field", 0, Marker.LINE_STRIP, scale=(0.05, 0.0, 0.0), color=(0.8, 0.8, 0.8, 1.0),
                    points=[(-10.0, -7.5, 0.0), (10.0, -7.5, 0.0), (10.0, 7.5, 0.0)]),
         MarkerSpec("home", 0, Marker.CYLINDER, scale=(3.0, 3.0, 0.01), color=(0.9, 0.9, 0.6, 0.5)),
         MarkerSpec("robots", 17, Marker.CYLINDER, position=(1.25, -3.5, 0.1), scale=(0.5, 0.5, 0.2),
                    color=(0.1, 0.2, 0.3, 1.0)),
         MarkerSpec("entities", 0, Marker.SPHERE_LIST, scale=(0.2, 0.2, 0.2),
                    points=[(1.0, 2.0, 0.1), (-3.0, 4.5, 0.3)], colors=[(0.1, 0.5, 0.9, 1.0), (1.0, 0.0, 0.25, 0.75)]),
         MarkerSpec("entities", 1, Marker.SPHERE_LIST)]


def _message(stamp_ns: int, specs: list[MarkerSpec]) -> MarkerArray:
    """The same array built as rclpy messages."""
    array = MarkerArray()
    for spec in specs:
        m = Marker()
        m.header.stamp, m.header.frame_id = time_msg(stamp_ns), "map"
        m.ns, m.id, m.type, m.action = spec.ns, spec.marker_id, spec.kind, Marker.ADD
        m.pose.position.x, m.pose.position.y, m.pose.position.z = spec.position
        m.pose.orientation.w = 1.0
        m.scale.x, m.scale.y, m.scale.z = spec.scale
        m.color.r, m.color.g, m.color.b, m.color.a = spec.color
        m.points = [Point(x=x, y=y, z=z) for x, y, z in spec.points]
        m.colors = [ColorRGBA(r=r, g=g, b=b, a=a) for r, g, b, a in spec.colors]
        array.markers.append(m)
    return array


@pytest.mark.parametrize("specs", [SPECS, [], SPECS[2:3]])
def test_a_marker_array_is_written_as_rclpy_serializes_it(specs):
    theirs = serialize_message(_message(98_765_000_123, specs))
    ours = marker_array_cdr(98_765_000_123, "map", specs)
    assert deserialize_message(ours, MarkerArray) == deserialize_message(theirs, MarkerArray)
    assert same_but_padding(ours, theirs)


def test_the_world_draws_its_robots_where_they_are_and_its_entities_by_state():
    """The world's array after a few ticks: the field and home, every robot at its pose, a dot per entity on the
    field or carried, in the view's palette."""
    from social_foraging.nodes.world_sim import WorldSim
    claim = DomainClaim()
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    rclpy.init(domain_id=claim.domain, args=["world_sim", "--ros-args", "-p", f"scenario_file:={SCENARIO}"])
    try:
        world = WorldSim()
        for _ in range(3):
            world._advance()
        array = deserialize_message(world._markers(world.frame), MarkerArray)
        world.destroy_node()
    finally:
        rclpy.try_shutdown()
        claim.release()
    by_ns = {}
    for m in array.markers:
        by_ns.setdefault(m.ns, []).append(m)
        assert m.header.frame_id == "map" and m.header.stamp == time_msg(world.frame.stamp_ns)
    assert [m.type for m in by_ns["field"] + by_ns["home"]] == [Marker.LINE_STRIP, Marker.CYLINDER]
    assert sorted(m.id for m in by_ns["robots"]) == sorted(world.links)
    for m in by_ns["robots"]:
        x, y, _ = world.world.robot_pose(m.id)
        assert (m.pose.position.x, m.pose.position.y) == (x, y)
    (dots,) = by_ns["entities"]
    shown = [v for v in world.world.entity_views() if v.state in ENTITY_COLORS]
    assert len(dots.points) == len(dots.colors) == len(shown) > 0
    for point, color, view in zip(dots.points, dots.colors, shown):
        assert (point.x, point.y, point.z) == (view.x, view.y, 0.3 if view.state == CARRIED else 0.1)
        assert all(math.isclose(got, want, rel_tol=1e-6)
                   for got, want in zip((color.r, color.g, color.b, color.a), ENTITY_COLORS[view.state]))
