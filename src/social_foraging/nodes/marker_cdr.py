"""``visualization_msgs/MarkerArray`` written as CDR bytes, for the world's ``/world/markers``.

The world moves the same markers every ``markers_period``: 50 robots and 200 entity points took 0.83 ms to
update as rclpy messages and as long again to serialize, every fourth tick on a machine the lockstep keeps
busy. Written from plain numbers in one pass, the array takes 0.62 ms in all, a third of it reading the
entities; the bytes are those rclpy's serializer makes of the same message (``test/ros/test_marker_cdr.py``).
Only what the world uses is written: a marker's texture, UV coordinates, text and mesh fields are empty, its
lifetime 0 and ``frame_locked`` false.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from social_foraging.nodes.cdr import CdrWriter

Vector = tuple[float, float, float]
Rgba = tuple[float, float, float, float]


@dataclass
class MarkerSpec:
    """One marker's fields (``visualization_msgs/Marker``), its action ADD and orientation the identity."""

    ns: str
    marker_id: int
    kind: int
    position: Vector = (0.0, 0.0, 0.0)
    scale: Vector = (0.0, 0.0, 0.0)
    color: Rgba = (0.0, 0.0, 0.0, 1.0)
    points: list[Vector] = field(default_factory=list)
    colors: list[Rgba] = field(default_factory=list)


def _structs(out: CdrWriter, items: list[tuple], code: str, size: int) -> None:
    """A sequence of structures of one primitive type each (Point: 3 doubles, ColorRGBA: 4 floats)."""
    out.pack("I", 4, len(items))
    if items:
        out.pack(f"{len(items) * len(items[0])}{code}", size, *(v for item in items for v in item))


def _empty_tail() -> bytes:
    """A marker's fields after its colors, all empty: texture_resource, texture (header, format, data),
    uv_coordinates, text, mesh_resource, mesh_file (filename, data), mesh_use_embedded_materials. None is wider
    than 4 bytes and the colors end 4-aligned, so these bytes are the same in every marker."""
    out = CdrWriter()
    out.string("")
    out.header(0, "")
    out.string("")
    out.pack("II", 4, 0, 0)
    out.string("")
    out.string("")
    out.string("")
    out.pack("I?", 4, 0, False)
    return out.bytes()[4:]


_TAIL = _empty_tail()


def _marker(out: CdrWriter, stamp_ns: int, frame_id: str, m: MarkerSpec) -> None:
    out.header(stamp_ns, frame_id)
    out.string(m.ns)
    out.pack("iii", 4, m.marker_id, m.kind, 0)                          # id, type, action ADD
    out.pack("10d", 8, *m.position, 0.0, 0.0, 0.0, 1.0, *m.scale)       # pose (identity orientation), scale
    out.pack("4fiI?", 4, *m.color, 0, 0, False)                         # color, lifetime 0, frame_locked
    _structs(out, m.points, "d", 8)                                      # geometry_msgs/Point[]
    _structs(out, m.colors, "f", 4)                                      # std_msgs/ColorRGBA[]
    out.extend(_TAIL)


def marker_array_cdr(stamp_ns: int, frame_id: str, markers: list[MarkerSpec]) -> bytes:
    """A MarkerArray of ``markers``, every one stamped ``stamp_ns`` in ``frame_id``."""
    out = CdrWriter()
    out.pack("I", 4, len(markers))
    for m in markers:
        _marker(out, stamp_ns, frame_id, m)
    return out.bytes()
