"""The team's scene as plain shapes: the one builder behind the live view, the bag's view and the video.

``TeamState`` is what a watcher knows at one sim time, folded from the team's messages with the
``apply_*`` functions: the tick's pose snapshot (or, from a bag, each ``/robot_N/pose``), the entity list,
the trial events, and each robot's role and action records. A message is any object with the fields of
its ``.msg`` (an rclpy message or one decoded from a bag), so live and recorded runs fold the same way.
``build_scene`` turns a state into a ``Scene``: the field and home, the parking ring, the entities by
state (single, clustered, carried), each robot with its heading, coloured by role and labelled with id,
rank and current action, a line to each robot's targets, and the trial clock in sim time. Every drawing
of the team (Foxglove, the markers, the video) takes its colours and labels from here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from social_foraging.core.scenario import Scenario
from social_foraging.core.social_structure import build_social_structure
from social_foraging.robot.agent import parking_ring_radius
from social_foraging.robot.pose_math import quaternion_yaw
from social_foraging.view.palette import (ENTITY_COLORS, FIELD_COLOR, HOME_COLOR, NO_ROLE_COLOR, PARKING_COLOR, RGBA,
                                         ROLE_COLORS, STOPPED_COLOR, TEXT_COLOR)
from social_foraging.world.entity_view import CARRIED

NS_PER_S = 1_000_000_000

STATUS_STARTED = 0                                     # ActionState.STATUS_STARTED
EVENT_START, EVENT_END = 0, 1                          # TrialEvent.EVENT_START / EVENT_END
ENTITY_DELIVERED = 3                                   # Entity.STATE_DELIVERED: off the field


# -- the shapes ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Disc:
    """A flat disc (a short cylinder) centred at (x, y), ``z`` its bottom."""

    x: float
    y: float
    radius: float
    color: RGBA
    z: float = 0.0
    thickness: float = 0.02


@dataclass(frozen=True)
class Polyline:
    """Connected segments through ``points`` (closed: back to the first); ``pairs``: separate segments."""

    points: tuple[tuple[float, float], ...]
    color: RGBA
    width: float = 0.04
    closed: bool = False
    pairs: bool = False


@dataclass(frozen=True)
class Arrow:
    """An arrow from (x, y) along ``yaw`` (rad, counter-clockwise from x), ``length`` m long."""

    x: float
    y: float
    yaw: float
    length: float
    color: RGBA
    z: float = 0.0


@dataclass(frozen=True)
class Label:
    """Text anchored at (x, y); ``size`` in m (the height of a line)."""

    x: float
    y: float
    text: str
    color: RGBA = TEXT_COLOR
    size: float = 0.3
    z: float = 0.0


@dataclass(frozen=True)
class Item:
    """One thing in the scene (the field, a robot, its target line ...): ``id`` is stable from scene to
    scene; ``group`` says what kind of thing it is (what the marker namespaces are named after)."""

    id: str
    group: str
    discs: tuple[Disc, ...] = ()
    lines: tuple[Polyline, ...] = ()
    arrows: tuple[Arrow, ...] = ()
    labels: tuple[Label, ...] = ()


@dataclass(frozen=True)
class Scene:
    """What the team looks like at sim time ``stamp_ns``."""

    stamp_ns: int
    trial_index: int
    trial_seconds: float                 # sim s since the trial's start
    items: tuple[Item, ...]


# -- what the scene is drawn on ------------------------------------------------------------------
@dataclass(frozen=True)
class RobotLook:
    """What does not change about a robot: its size, rank, type and affiliation."""

    radius: float
    rank: int
    type: str
    affiliation: str


@dataclass(frozen=True)
class SceneLayout:
    """The scenario's fixed parts: field, home, the parking ring, entity size and the robots."""

    width: float
    height: float
    home_x: float
    home_y: float
    home_radius: float
    park_radius: float
    entity_radius: float
    robots: dict[int, RobotLook]

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> SceneLayout:
        """The layout of a validated scenario (ranks from its social structure, Fig. 2)."""
        ranks = build_social_structure(scenario).rank
        f = scenario.field
        robots = {r.id: RobotLook(scenario.robot_types[r.type].radius, int(ranks[r.id - 1]), r.type, r.affiliation)
                  for r in scenario.robots}
        return cls(f.width, f.height, f.home_x, f.home_y, f.home_radius, parking_ring_radius(scenario),
                   scenario.entities.radius, robots)

    def text_size(self) -> float:
        """Height of a label's line (m): readable on the field's whole width, whatever its size."""
        return max(0.25, 0.025 * max(self.width, self.height))

    def bounds(self, margin: float = 0.5) -> tuple[float, float, float, float]:
        """(x min, x max, y min, y max) of the field plus ``margin``."""
        return (-self.width / 2 - margin, self.width / 2 + margin, -self.height / 2 - margin, self.height / 2 + margin)


# -- what a watcher knows --------------------------------------------------------------------------
@dataclass
class RobotState:
    """One robot as the messages so far describe it."""

    pose: tuple[float, float, float] | None = None    # x, y, yaw (map frame)
    active: bool = True
    role: str = ""
    action: str = ""                                   # the running action ("" = none)
    targets: tuple[int, ...] = ()


@dataclass
class TeamState:
    """The team at the latest message folded in (sim time ``stamp_ns``)."""

    robots: dict[int, RobotState]
    stamp_ns: int = 0
    trial_index: int = 0
    trial_start: float = 0.0                           # sim s
    trial_running: bool = False
    entities: dict[int, tuple[float, float, int]] = field(default_factory=dict)   # id -> x, y, state

    @classmethod
    def for_layout(cls, layout: SceneLayout) -> TeamState:
        """The state before any message: every robot of the scenario, nothing known about it."""
        return cls(robots={rid: RobotState() for rid in layout.robots})


def stamp_of(header) -> int:
    """A message header's stamp in ns."""
    return int(header.stamp.sec) * NS_PER_S + int(header.stamp.nanosec)


def _robot(state: TeamState, robot_id: int) -> RobotState | None:
    return state.robots.get(int(robot_id))


def _advance(state: TeamState, header) -> None:
    state.stamp_ns = max(state.stamp_ns, stamp_of(header))


def apply_tick(state: TeamState, tick) -> None:
    """A ``WorldTick``: the trial, the active robots and their pose snapshot, which set the state's time
    (a record of the next tick may have come first, over another topic)."""
    state.stamp_ns = stamp_of(tick.header)
    state.trial_index = int(tick.trial_index)
    state.trial_running = bool(tick.trial_running)
    active = {int(r) for r in tick.active_robot_ids}
    for rid, robot in state.robots.items():
        robot.active = rid in active
    poses = tick.poses
    for rid, x, y, yaw in zip(poses.robot_ids, poses.x, poses.y, poses.yaw):
        robot = _robot(state, rid)
        if robot is not None and all(map(math.isfinite, (x, y, yaw))):
            robot.pose = (float(x), float(y), float(yaw))


def apply_pose(state: TeamState, robot_id: int, pose) -> None:
    """A ``PoseStamped`` of robot ``robot_id`` (a bag's ``/robot_N/pose``)."""
    robot = _robot(state, robot_id)
    p, q = pose.pose.position, pose.pose.orientation
    if robot is None or not all(map(math.isfinite, (p.x, p.y, q.x, q.y, q.z, q.w))):
        return
    _advance(state, pose.header)
    robot.pose = (float(p.x), float(p.y), quaternion_yaw(q.x, q.y, q.z, q.w))


def apply_entities(state: TeamState, entities) -> None:
    """An ``EntityArray``: every entity still on the field (delivered ones leave the scene)."""
    _advance(state, entities.header)
    state.entities = {int(e.id): (float(e.position.x), float(e.position.y), int(e.state))
                      for e in entities.entities
                      if e.state != ENTITY_DELIVERED and math.isfinite(e.position.x) and math.isfinite(e.position.y)}


def apply_role(state: TeamState, role) -> None:
    """A ``RoleState``: the robot's role choice."""
    robot = _robot(state, role.robot_id)
    if robot is not None:
        _advance(state, role.header)
        robot.role = str(role.role)


def apply_action(state: TeamState, action) -> None:
    """An ``ActionState``: a started action and its targets, or its end."""
    robot = _robot(state, action.robot_id)
    if robot is None:
        return
    _advance(state, action.header)
    if action.status == STATUS_STARTED:
        robot.action, robot.targets = str(action.action), tuple(int(t) for t in action.target_ids)
    else:
        robot.action, robot.targets = "", ()


def apply_trial(state: TeamState, event) -> None:
    """A ``TrialEvent``: a trial starts (its robots active, no action yet) or ends."""
    _advance(state, event.header)
    if event.event == EVENT_START:
        state.trial_index, state.trial_start, state.trial_running = int(event.trial_index), float(event.start_time), True
        active = {int(r) for r in event.active_robot_ids}
        for rid, robot in state.robots.items():
            robot.active = rid in active if active else True
            robot.action, robot.targets = "", ()
    elif event.event == EVENT_END:
        state.trial_running = False
        for robot in state.robots.values():
            robot.action, robot.targets = "", ()


# -- the scene -------------------------------------------------------------------------------------
def robot_color(robot: RobotState) -> RGBA:
    """A robot's colour: its role's, grey before its first choice, dark grey once stopped."""
    if not robot.active:
        return STOPPED_COLOR
    return ROLE_COLORS.get(robot.role, NO_ROLE_COLOR)


def robot_label(robot_id: int, look: RobotLook, robot: RobotState) -> str:
    """``R<id> #<rank>`` and the running action (or the role, or nothing yet)."""
    doing = robot.action.replace("_", " ") if robot.action else (robot.role or "")
    if not robot.active:
        doing = "stopped"
    return f"R{robot_id} #{look.rank}" + (f"\n{doing}" if doing else "")


def _circle(x: float, y: float, radius: float, segments: int = 64) -> tuple[tuple[float, float], ...]:
    return tuple((x + radius * math.cos(2 * math.pi * k / segments), y + radius * math.sin(2 * math.pi * k / segments))
                 for k in range(segments))


def static_items(layout: SceneLayout) -> tuple[Item, ...]:
    """The field's outline, home and the parking ring: the same in every scene."""
    w, h = layout.width / 2, layout.height / 2
    return (Item("field", "field", lines=(Polyline(((-w, -h), (w, -h), (w, h), (-w, h)), FIELD_COLOR, 0.05, True),)),
            Item("home", "home", discs=(Disc(layout.home_x, layout.home_y, layout.home_radius, HOME_COLOR),)),
            Item("parking", "parking", lines=(Polyline(_circle(layout.home_x, layout.home_y, layout.park_radius),
                                                       PARKING_COLOR, 0.02, True),)))


def _entities_item(layout: SceneLayout, state: TeamState) -> Item:
    discs = tuple(Disc(x, y, layout.entity_radius, ENTITY_COLORS[kind], z=0.25 if kind == CARRIED else 0.0,
                       thickness=2 * layout.entity_radius)
                  for _, (x, y, kind) in sorted(state.entities.items()) if kind in ENTITY_COLORS)
    return Item("entities", "entities", discs=discs)


def _robot_items(layout: SceneLayout, state: TeamState) -> list[Item]:
    items = []
    for rid, robot in sorted(state.robots.items()):
        if robot.pose is None:
            continue
        look = layout.robots[rid]
        x, y, yaw = robot.pose
        color = robot_color(robot)
        items.append(Item(f"robot_{rid}", "robots",
                          discs=(Disc(x, y, look.radius, color, thickness=0.2),),
                          arrows=(Arrow(x, y, yaw, 2.0 * look.radius, TEXT_COLOR, z=0.21),),
                          labels=(Label(x, y + look.radius + 0.15, robot_label(rid, look, robot),
                                        size=layout.text_size(), z=0.3),)))
        ends = [state.entities[t][:2] for t in robot.targets if t in state.entities]
        if robot.active and ends:
            points = tuple(p for end in ends for p in ((x, y), end))
            items.append(Item(f"target_{rid}", "targets",
                              lines=(Polyline(points, color[:3] + (0.7,), 0.03, pairs=True),)))
    return items


def _clock_item(layout: SceneLayout, state: TeamState, seconds: float) -> Item:
    text = f"trial {state.trial_index}  t = {seconds:6.1f} s" + ("" if state.trial_running else "  (between trials)")
    x0, _, _, y1 = layout.bounds(margin=0.0)
    size = 1.3 * layout.text_size()
    return Item("clock", "clock", labels=(Label(x0, y1 + 0.1, text, size=size),))


def build_scene(layout: SceneLayout, state: TeamState) -> Scene:
    """The scene of ``state``: fixed parts, entities, robots with their target lines, the trial clock."""
    seconds = max(0.0, state.stamp_ns / NS_PER_S - state.trial_start) if state.trial_running else 0.0
    items = (*static_items(layout), _entities_item(layout, state), *_robot_items(layout, state),
             _clock_item(layout, state, seconds))
    return Scene(state.stamp_ns, state.trial_index, seconds, items)
