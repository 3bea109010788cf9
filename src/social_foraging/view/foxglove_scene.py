"""A ``Scene`` as a ``foxglove.SceneUpdate``: every item an entity of the ``map`` frame, the last scene's
entities deleted first, so an entity that left (a delivered target, a finished action) leaves the view."""

from __future__ import annotations

import math

from foxglove.messages import (ArrowPrimitive, Color, CylinderPrimitive, LinePrimitive, LinePrimitiveLineType, Point3,
                               Pose, Quaternion, SceneEntity, SceneEntityDeletion, SceneEntityDeletionType, SceneUpdate,
                               TextPrimitive, Timestamp, Vector3)

from social_foraging.view.scene import NS_PER_S, RGBA, Arrow, Disc, Item, Label, Polyline, Scene

FRAME = "map"


def timestamp(stamp_ns: int) -> Timestamp:
    """A sim-time stamp in ns as Foxglove's Timestamp."""
    return Timestamp(sec=stamp_ns // NS_PER_S, nsec=stamp_ns % NS_PER_S)


def _color(rgba: RGBA) -> Color:
    return Color(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])


def _pose(x: float, y: float, z: float = 0.0, yaw: float = 0.0) -> Pose:
    return Pose(position=Vector3(x=x, y=y, z=z),
                orientation=Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2.0), w=math.cos(yaw / 2.0)))


def _cylinder(disc: Disc) -> CylinderPrimitive:
    return CylinderPrimitive(pose=_pose(disc.x, disc.y, disc.z + disc.thickness / 2.0),
                             size=Vector3(x=2 * disc.radius, y=2 * disc.radius, z=disc.thickness),
                             bottom_scale=1.0, top_scale=1.0, color=_color(disc.color))


def _line(line: Polyline) -> LinePrimitive:
    kind = (LinePrimitiveLineType.LineList if line.pairs
            else LinePrimitiveLineType.LineLoop if line.closed else LinePrimitiveLineType.LineStrip)
    return LinePrimitive(type=kind, pose=_pose(0.0, 0.0), thickness=line.width, scale_invariant=False,
                         points=[Point3(x=x, y=y, z=0.03) for x, y in line.points], color=_color(line.color))


def _arrow(arrow: Arrow) -> ArrowPrimitive:
    return ArrowPrimitive(pose=_pose(arrow.x, arrow.y, arrow.z, arrow.yaw), shaft_length=0.7 * arrow.length,
                          shaft_diameter=0.06, head_length=0.3 * arrow.length, head_diameter=0.15,
                          color=_color(arrow.color))


def _text(label: Label) -> TextPrimitive:
    return TextPrimitive(pose=_pose(label.x, label.y, label.z), billboard=True, font_size=label.size,
                         scale_invariant=False, color=_color(label.color), text=label.text)


def scene_entity(item: Item, stamp_ns: int) -> SceneEntity:
    """One scene item as a Foxglove entity of the map frame."""
    return SceneEntity(timestamp=timestamp(stamp_ns), frame_id=FRAME, id=item.id,
                       cylinders=[_cylinder(d) for d in item.discs], lines=[_line(p) for p in item.lines],
                       arrows=[_arrow(a) for a in item.arrows], texts=[_text(t) for t in item.labels])


def scene_update(scene: Scene) -> SceneUpdate:
    """The whole scene, replacing the previous one."""
    return SceneUpdate(deletions=[SceneEntityDeletion(timestamp=timestamp(scene.stamp_ns),
                                                      type=SceneEntityDeletionType.All)],
                       entities=[scene_entity(item, scene.stamp_ns) for item in scene.items])
