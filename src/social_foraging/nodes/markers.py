"""A ``view.scene.Scene`` as a ``visualization_msgs/MarkerArray`` (RViz, Foxglove, the bag).

The array begins with DELETEALL, so each one replaces the last on its topic; every shape becomes one
marker, namespaced by its item's group (``robots``, ``targets``, ...) and numbered within it.
"""

from __future__ import annotations

import math

from geometry_msgs.msg import Point
from visualization_msgs.msg import Marker, MarkerArray

from social_foraging.nodes.convert import time_msg
from social_foraging.view.scene import RGBA, Arrow, Disc, Label, Polyline, Scene

FRAME = "map"


def _marker(scene: Scene, ns: str, mid: int, kind: int, rgba: RGBA) -> Marker:
    m = Marker()
    m.header.stamp = time_msg(scene.stamp_ns)
    m.header.frame_id = FRAME
    m.ns, m.id, m.type, m.action = ns, mid, kind, Marker.ADD
    m.pose.orientation.w = 1.0
    m.color.r, m.color.g, m.color.b, m.color.a = rgba
    return m


def _disc(m: Marker, disc: Disc) -> None:
    m.pose.position.x, m.pose.position.y, m.pose.position.z = disc.x, disc.y, disc.z + disc.thickness / 2.0
    m.scale.x = m.scale.y = 2.0 * disc.radius
    m.scale.z = disc.thickness


def _line(m: Marker, line: Polyline) -> None:
    points = list(line.points) + ([line.points[0]] if line.closed and line.points else [])
    m.points = [Point(x=x, y=y, z=0.03) for x, y in points]
    m.scale.x = line.width


def _arrow(m: Marker, arrow: Arrow) -> None:
    m.pose.position.x, m.pose.position.y, m.pose.position.z = arrow.x, arrow.y, arrow.z
    m.pose.orientation.z, m.pose.orientation.w = math.sin(arrow.yaw / 2.0), math.cos(arrow.yaw / 2.0)
    m.scale.x, m.scale.y, m.scale.z = arrow.length, 0.06, 0.15


def _label(m: Marker, label: Label) -> None:
    m.pose.position.x, m.pose.position.y, m.pose.position.z = label.x, label.y, label.z
    m.scale.z = label.size
    m.text = label.text


def scene_markers(scene: Scene, groups: set[str] | None = None) -> MarkerArray:
    """The scene's items of ``groups`` (all when None) as markers, after a DELETEALL."""
    clear = Marker()
    clear.header.stamp = time_msg(scene.stamp_ns)
    clear.header.frame_id = FRAME
    clear.action = Marker.DELETEALL
    markers = [clear]
    counts: dict[str, int] = {}

    def add(ns: str, kind: int, rgba: RGBA) -> Marker:
        counts[ns] = counts.get(ns, 0) + 1
        markers.append(_marker(scene, ns, counts[ns], kind, rgba))
        return markers[-1]

    for item in scene.items:
        if groups is not None and item.group not in groups:
            continue
        for disc in item.discs:
            _disc(add(item.group, Marker.CYLINDER, disc.color), disc)
        for line in item.lines:
            _line(add(item.group, Marker.LINE_LIST if line.pairs else Marker.LINE_STRIP, line.color), line)
        for arrow in item.arrows:
            _arrow(add(item.group, Marker.ARROW, arrow.color), arrow)
        for label in item.labels:
            _label(add(item.group, Marker.TEXT_VIEW_FACING, label.color), label)
    return MarkerArray(markers=markers)
