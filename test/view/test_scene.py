"""The scene from the team's messages (real message classes, no processes), and its three drawings'
inputs: the Foxglove SceneUpdate (decoded by protobuf from the SDK's own descriptor), the markers, the
JSON records; the shipped Foxglove layout against the channels the server offers."""

from __future__ import annotations

import json
import pathlib
import math
import socket

import pytest

pytest.importorskip("social_foraging_interfaces.msg")
pytest.importorskip("foxglove")

from geometry_msgs.msg import PoseStamped  # noqa: E402
from social_foraging_interfaces.msg import ActionState, Entity, EntityArray, RoleState, TrialEvent, WorldTick  # noqa: E402
from visualization_msgs.msg import Marker  # noqa: E402

from foxglove_client import protobuf_class  # noqa: E402
from social_foraging.errors import InputError  # noqa: E402
from social_foraging.nodes.markers import scene_markers  # noqa: E402
from social_foraging.resources import scenario_path  # noqa: E402
from social_foraging.scenario_file import load_scenario  # noqa: E402
from social_foraging.view import scene as sc  # noqa: E402
from social_foraging.view.palette import ENTITY_COLORS, ROLE_COLORS, STOPPED_COLOR  # noqa: E402
from social_foraging.view.port import check_port  # noqa: E402
from social_foraging.view.records import role_record  # noqa: E402

REPO = pathlib.Path(__file__).resolve().parents[2]
SCENARIO = load_scenario(scenario_path("scenario_2"))


def _stamp(msg, seconds: float):
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(seconds), round((seconds % 1) * 1e9)
    return msg


def _tick(seconds: float, poses: dict, active=None) -> WorldTick:
    tick = _stamp(WorldTick(), seconds)
    tick.trial_running = True
    tick.trial_index = 2
    tick.active_robot_ids = sorted(active if active is not None else poses)
    tick.poses.robot_ids = sorted(poses)
    tick.poses.x, tick.poses.y, tick.poses.yaw = ([poses[r][k] for r in sorted(poses)] for k in range(3))
    return tick


def _entities(seconds: float, entities: dict) -> EntityArray:
    msg = _stamp(EntityArray(), seconds)
    for eid, (x, y, state) in entities.items():
        e = Entity(id=eid, state=state)
        e.position.x, e.position.y = x, y
        msg.entities.append(e)
    return msg


@pytest.fixture()
def watched():
    """A state folded from a trial start, a tick, the entity list, one role and one action."""
    layout = sc.SceneLayout.from_scenario(SCENARIO)
    state = sc.TeamState.for_layout(layout)
    start = _stamp(TrialEvent(event=TrialEvent.EVENT_START, trial_index=2, start_time=10.0), 10.0)
    start.active_robot_ids = [r.id for r in SCENARIO.robots]
    sc.apply_trial(state, start)
    poses = {r.id: (0.5 * r.id, -1.0, 0.1 * r.id) for r in SCENARIO.robots}
    sc.apply_tick(state, _tick(12.5, poses))
    sc.apply_entities(state, _entities(12.5, {1: (3.0, 4.0, Entity.STATE_SINGLE), 2: (-2.0, 1.0, Entity.STATE_CLUSTERED),
                                              3: (0.0, 0.0, Entity.STATE_DELIVERED)}))
    role = _stamp(RoleState(robot_id=1, role="sweeper", role_names=["picker", "sweeper"],
                            role_q_values=[-40.0, -35.5], role_probabilities=[0.2, 0.8], temperature=0.5), 12.5)
    sc.apply_role(state, role)
    sc.apply_action(state, _stamp(ActionState(robot_id=1, action="sweep_closest_to_me", target_ids=[1, 2],
                                              status=ActionState.STATUS_STARTED), 12.5))
    return layout, state, poses, role


def _items(scene):
    return {item.id: item for item in scene.items}


def test_the_scene_shows_poses_roles_labels_targets_and_the_trial_clock(watched):
    layout, state, poses, _ = watched
    scene = sc.build_scene(layout, state)
    items = _items(scene)
    assert scene.stamp_ns == 12_500_000_000 and scene.trial_index == 2 and scene.trial_seconds == pytest.approx(2.5)
    for rid, (x, y, yaw) in poses.items():
        robot = items[f"robot_{rid}"]
        assert (robot.discs[0].x, robot.discs[0].y) == (x, y) and robot.arrows[0].yaw == yaw
        assert robot.labels[0].text.startswith(f"R{rid} #{layout.robots[rid].rank}")
    assert items["robot_1"].discs[0].color == ROLE_COLORS["sweeper"]
    assert "sweep closest to me" in items["robot_1"].labels[0].text
    assert items["robot_2"].discs[0].color != ROLE_COLORS["sweeper"]           # no role chosen yet
    # A line from robot 1 to each of its targets; the delivered entity is off the field.
    assert items["target_1"].lines[0].points == ((0.5, -1.0), (3.0, 4.0), (0.5, -1.0), (-2.0, 1.0))
    assert "target_2" not in items
    assert [d.color for d in items["entities"].discs] == [ENTITY_COLORS[Entity.STATE_SINGLE],
                                                          ENTITY_COLORS[Entity.STATE_CLUSTERED]]
    assert items["parking"].lines[0].points[0][0] == pytest.approx(layout.home_x + layout.park_radius)
    assert "trial 2" in items["clock"].labels[0].text and "2.5 s" in items["clock"].labels[0].text


def test_a_stopped_robot_is_grey_and_an_ended_action_loses_its_target_line(watched):
    layout, state, poses, _ = watched
    sc.apply_tick(state, _tick(12.75, poses, active=[r for r in poses if r != 3]))
    sc.apply_action(state, _stamp(ActionState(robot_id=1, status=ActionState.STATUS_ABORTED), 12.75))
    items = _items(sc.build_scene(layout, state))
    assert items["robot_3"].discs[0].color == STOPPED_COLOR and "stopped" in items["robot_3"].labels[0].text
    assert "target_1" not in items


def test_a_bag_pose_folds_like_the_tick_snapshot(watched):
    layout, state, _, _ = watched
    pose = _stamp(PoseStamped(), 13.0)
    pose.pose.position.x, pose.pose.position.y = 1.25, 2.5
    pose.pose.orientation.z, pose.pose.orientation.w = math.sin(0.35), math.cos(0.35)
    sc.apply_pose(state, 4, pose)
    assert state.robots[4].pose == pytest.approx((1.25, 2.5, 0.7)) and state.stamp_ns == 13_000_000_000


def test_the_scene_update_decodes_with_the_sdks_own_descriptor(watched):
    from foxglove.channels import SceneUpdateChannel
    import base64
    import foxglove
    from social_foraging.view.foxglove_scene import scene_update
    layout, state, poses, _ = watched
    scene = sc.build_scene(layout, state)
    schema = SceneUpdateChannel("/scene", context=foxglove.Context()).schema()
    decoded = protobuf_class({"schema": base64.b64encode(schema.data).decode(), "schemaName": schema.name}) \
        .FromString(scene_update(scene).encode())
    entities = {e.id: e for e in decoded.entities}
    assert set(entities) == {item.id for item in scene.items}
    assert decoded.deletions[0].type == 1                                       # ALL: the scene replaces the last
    robot = entities["robot_2"]
    assert (robot.cylinders[0].pose.position.x, robot.cylinders[0].pose.position.y) == poses[2][:2]
    assert robot.timestamp.seconds == 12 and robot.timestamp.nanos == 500_000_000
    assert robot.texts[0].text == _items(scene)["robot_2"].labels[0].text


def test_the_markers_replace_the_last_array_and_carry_every_shape(watched):
    layout, state, _, _ = watched
    scene = sc.build_scene(layout, state)
    markers = scene_markers(scene).markers
    assert markers[0].action == Marker.DELETEALL
    shapes = sum(len(i.discs) + len(i.lines) + len(i.arrows) + len(i.labels) for i in scene.items)
    assert len(markers) == 1 + shapes
    texts = [m.text for m in markers if m.type == Marker.TEXT_VIEW_FACING]
    assert any("sweep closest to me" in t for t in texts)
    assert len({(m.ns, m.id) for m in markers[1:]}) == shapes


def test_a_role_record_keeps_the_message_fields_and_names_the_values(watched):
    record = role_record(watched[3])
    assert record["role_q_values"] == [-40.0, -35.5] and record["q"] == {"picker": -40.0, "sweeper": -35.5}
    assert record["header"]["stamp"] == {"sec": 12, "nanosec": 500_000_000} and record["temperature"] == 0.5
    json.dumps(record)


def test_the_shipped_layout_shows_what_the_view_serves():
    from social_foraging.view.server import SCENE_TOPIC
    from social_foraging.nodes.view import MARKERS_TOPIC
    layout = json.loads((REPO / "config" / "foxglove" / "team.json").read_text())
    panels = layout["configById"]
    topics = panels["3D!scene"]["topics"]
    assert topics[SCENE_TOPIC]["visible"] and topics[MARKERS_TOPIC]["visible"]
    paths = [p["value"] for panel in panels.values() for p in panel.get("paths", [])]
    role = role_record(RoleState(role_names=["picker", "sweeper"], role_q_values=[0.0, 0.0]))
    for path in paths:
        topic, field = path.split(".", 1)
        assert topic.split("/")[-1] in ("role", "action")
        name = field.split("[")[0]
        assert name in role or name in ActionState.get_fields_and_field_types(), path


def test_a_bad_or_taken_port_is_one_line_of_bad_input():
    with pytest.raises(InputError, match="port must be in 1..65535"):
        check_port(70000)
    with socket.socket() as held:
        held.bind(("127.0.0.1", 0))
        held.listen()
        with pytest.raises(InputError, match="already in use"):
            check_port(held.getsockname()[1])
