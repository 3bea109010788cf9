"""view: the team live in Foxglove, from what the world and the robots already publish.

Run (``run_team.py --view [PORT]`` starts it)::

    python -m social_foraging.nodes.view --ros-args -p scenario_file:=FILE [-p port:=8765] [-p max_rate:=30.0]

It runs at niceness 10, so that on a busy machine the team's processes go first, and reads
``/world/tick`` (the team's pose snapshot, best effort and raw, decoded only when a scene is due: it is
no part of the lockstep handshake, and the world never waits for it), ``/world/entities``, ``/world/trial`` and every robot's
``role`` and ``action``; never the per-robot pose topics, whose publication a subscriber would turn
on. It folds them into a ``view.scene.TeamState`` and serves, on a Foxglove WebSocket server on
localhost (``view.server``): the scene of the latest tick, at most ``max_rate`` times per wall second
(0 = every tick) and only while a client subscribes to it, and every role, action and trial record.
Every ``markers_period`` sim seconds, but at most ``markers_rate`` times per wall second, while someone
subscribes (the recorder, RViz), it publishes the same scene as ``/view/markers`` (``nodes/markers.py``),
which the bag then holds: building a marker array costs about 2 ms of Python, which at the lockstep's
50 ticks of sim time per wall second would take a tenth of a core from the team.

Parameters: ``scenario_file`` (the field, the robots and their ranks), ``port`` (8765), ``max_rate``
(30 scenes per wall s), ``markers_period`` (1.0 sim s), ``markers_rate`` (2 per wall s), ``executor``
(``events``). A port that is taken
or out of range: one line, exit code 2.
"""

from __future__ import annotations

import os
import sys
import time

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.executors import ExternalShutdownException
from rclpy.serialization import deserialize_message
from social_foraging_interfaces.msg import ActionState, EntityArray, RoleState, TrialEvent, WorldTick
from visualization_msgs.msg import MarkerArray

from social_foraging.errors import EXIT_BAD_INPUT, InputError
from social_foraging.nodes import qos
from social_foraging.nodes.executors import EXECUTORS, check_executor
from social_foraging.nodes.lean_node import LeanNode
from social_foraging.nodes.markers import scene_markers
from social_foraging.nodes.spin import init_rclpy, make_executor, spin_until
from social_foraging.scenario_file import load_scenario_parameter
from social_foraging.shutdown import bounded_teardown
from social_foraging.view.scene import (SceneLayout, TeamState, apply_action, apply_entities, apply_role, apply_tick,
                                        apply_trial, build_scene)
from social_foraging.view.port import DEFAULT_PORT, check_port
from social_foraging.view.server import ViewServer

MARKERS_TOPIC = "/view/markers"
NICENESS = 10


class TeamView(LeanNode):
    """Subscribes to what the team publishes for people and serves it to Foxglove."""

    def __init__(self) -> None:
        super().__init__("view")

        def param(name, default, description):
            return self.declare_parameter(name, default, ParameterDescriptor(description=description,
                                                                             read_only=True)).value

        scenario_file = param("scenario_file", "", "scenario YAML: the field, the robots and their ranks")
        port = param("port", DEFAULT_PORT, "TCP port of the Foxglove WebSocket server on localhost")
        self.max_rate = float(param("max_rate", 30.0, "scenes per wall second at most (0 = every tick)"))
        self.markers_period = float(param("markers_period", 1.0, "sim s between /view/markers arrays"))
        self.markers_rate = float(param("markers_rate", 2.0, "/view/markers arrays per wall second at most"))
        self.executor_kind = param("executor", "events", f"rclpy executor: {' or '.join(EXECUTORS)}")
        source = "view parameters"
        check_executor(source, self.executor_kind)
        for name, value, low in (("max_rate", self.max_rate, 0.0), ("markers_period", self.markers_period, 1e-9),
                                 ("markers_rate", self.markers_rate, 1e-9)):
            if not value >= low:
                raise InputError(source, name, f"must be {'>= 0' if low == 0 else 'positive'}, got {value}")
        scenario = load_scenario_parameter(scenario_file)
        self.layout = SceneLayout.from_scenario(scenario)
        self.state = TeamState.for_layout(self.layout)
        robot_ids = [r.id for r in scenario.robots]
        self.server = ViewServer(check_port(port, source, "port"), robot_ids, source=source, option="port")
        self.markers_pub = self.create_publisher(MarkerArray, MARKERS_TOPIC, qos.VISUALIZATION)
        self.last_scene_wall = 0.0
        self.last_markers_wall = 0.0
        self.last_markers_ns: int | None = None
        # Raw: a tick is decoded only when a scene or a marker array is due (a few in a hundred).
        self.create_subscription(WorldTick, "/world/tick", self._on_tick, qos.WATCH, raw=True)
        self.create_subscription(EntityArray, "/world/entities", lambda m: apply_entities(self.state, m),
                                 qos.LATEST_STATE)
        self.create_subscription(TrialEvent, "/world/trial", self._on_trial, qos.EVENT_LOG)
        for rid in robot_ids:
            self.create_subscription(RoleState, f"/robot_{rid}/role", self._on_role, qos.EVENT_LOG)
            self.create_subscription(ActionState, f"/robot_{rid}/action", self._on_action, qos.EVENT_LOG)
        self.get_logger().info(f"view: Foxglove WebSocket server on ws://localhost:{self.server.port}")

    def _on_tick(self, data: bytes) -> None:
        now = time.monotonic()
        scene_due = (self.max_rate == 0 or now - self.last_scene_wall >= 1 / self.max_rate) and self.server.wants_scene()
        markers_due = (now - self.last_markers_wall >= 1 / self.markers_rate
                       and self.markers_pub.get_subscription_count() > 0)
        if not (scene_due or markers_due):
            return
        apply_tick(self.state, deserialize_message(data, WorldTick))
        markers_due = markers_due and (self.last_markers_ns is None
                                       or self.state.stamp_ns - self.last_markers_ns >= self.markers_period * 1e9)
        scene = build_scene(self.layout, self.state)
        if scene_due:
            self.last_scene_wall = now
            self.server.publish_scene(scene)
        if markers_due:
            self.last_markers_ns, self.last_markers_wall = scene.stamp_ns, now
            self.markers_pub.publish(scene_markers(scene))

    def _on_trial(self, event: TrialEvent) -> None:
        apply_trial(self.state, event)
        self.server.publish_trial(event)

    def _on_role(self, role: RoleState) -> None:
        apply_role(self.state, role)
        self.server.publish_role(role)

    def _on_action(self, action: ActionState) -> None:
        apply_action(self.state, action)
        self.server.publish_action(action)

    def close(self) -> None:
        """Stop the server."""
        self.server.close()


def main(args: list[str] | None = None) -> int:
    """Serve the view until shut down (SIGINT/SIGTERM)."""
    # A watcher yields the CPU: on a busy machine the team's processes, whose lockstep waits on each other,
    # go first. Before rclpy starts, so that every thread (DDS's, the server's) inherits it.
    os.nice(NICENESS)
    init_rclpy(args)
    node = None
    code = 0
    try:
        node = TeamView()
        spin_until(make_executor(node.executor_kind), node)
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        code = EXIT_BAD_INPUT
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.close()
        with bounded_teardown(code):
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
