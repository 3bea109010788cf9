"""world_sim: the pymunk field as a ROS 2 node, and the team's only clock.

Each control tick (``control_period`` of sim time, ``control_period / physics_dt`` physics substeps)
it applies every robot's latest ``cmd_vel`` and pending gripper requests, steps the PhysicsWorld,
then publishes ``/clock``, every active robot's ``pose``, ``/world/entities`` (when they changed, and
at ``entities_period`` while a single is being pushed), ``/world/markers`` (every ``markers_period``)
and last ``/world/tick``.

Lockstep (default): the next tick is computed only when every active robot has answered the current
tick with a ``step_ack`` whose counts show that all of its commands for the tick have arrived. A robot
that has not answered within ``step_timeout`` wall seconds is stopped (what it carries is dropped where
it stands), reported, and left out of later ticks. Free-running: ticks follow a steady wall timer at
``real_time_factor``.
"""

from __future__ import annotations

import json
import math
import os
import sys
from dataclasses import dataclass, field

import numpy as np
import rclpy
from geometry_msgs.msg import Point, PoseStamped, Twist
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.task import Future
from rosgraph_msgs.msg import Clock as ClockMsg
from social_foraging_interfaces.msg import EntityArray, GripperCommand, StepAck, TrialEvent, WorldTick
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from social_foraging.errors import EXIT_BAD_INPUT, InputError
from social_foraging.nodes import qos
from social_foraging.nodes.convert import (entity_array_msg, pose_msg, time_msg, twist_from_msg)
from social_foraging.nodes.team_setup import experiment_placement, load_team_scenario
from social_foraging.world.physics_world import (CARRIED, CLUSTERED, DELIVERED, SINGLE, PhysicsWorld,
                                                 start_poses, world_from_scenario)

AFFILIATION_COLORS = {"blue": (0.2, 0.4, 1.0), "red": (1.0, 0.25, 0.2), "yellow": (1.0, 0.85, 0.1),
                      "green": (0.2, 0.8, 0.3)}
ENTITY_COLORS = {SINGLE: (0.1, 0.8, 0.2), CLUSTERED: (1.0, 0.6, 0.0), CARRIED: (0.7, 0.2, 0.9)}


@dataclass
class _RobotLink:
    """The world's bookkeeping of one robot's topics."""

    robot_id: int
    pose_pub: object
    cmd_received: int = 0
    grip_received: int = 0
    latest_cmd: tuple[float, float] = (0.0, 0.0)
    grip_queue: list[GripperCommand] = field(default_factory=list)
    ack_tick: int = -1
    ack_cmd_count: int = 0
    ack_grip_count: int = 0


def _param(node: Node, name: str, default, description: str, read_only: bool = True):
    """Declare a typed parameter with a descriptor and return its value."""
    return node.declare_parameter(name, default, ParameterDescriptor(description=description,
                                                                     read_only=read_only)).value


class WorldSim(Node):
    """The physical world node: steps the PhysicsWorld and publishes what robots observe."""

    def __init__(self) -> None:
        super().__init__("world_sim")
        self.scenario_file = _param(self, "scenario_file", "", "scenario YAML (config/scenarios/...)")
        self.seed = _param(self, "seed", 0, "experiment seed: the entity placement of every trial")
        self.trials = _param(self, "trials", 3, "trials to run, then exit (0 = until shut down)")
        self.lockstep = _param(self, "lockstep", True, "advance only when every active robot answered the tick")
        self.real_time_factor = _param(self, "real_time_factor", 1.0, "free-running speed (sim s per wall s)")
        self.control_period = _param(self, "control_period", 0.25, "sim seconds per control tick")
        self.physics_dt = _param(self, "physics_dt", 0.05, "physics substep, sim seconds (constant)")
        self.step_timeout = _param(self, "step_timeout", 5.0, "wall s a robot may take to answer a tick")
        self.startup_timeout = _param(self, "startup_timeout", 120.0, "wall s robots may take to answer tick 0")
        self.resend_period = _param(self, "resend_period", 0.5, "wall s between re-sends of an unanswered tick")
        self.trial_timeout = _param(self, "trial_timeout", 3600.0, "sim s after which a trial ends incomplete")
        self.entities_period = _param(self, "entities_period", 1.0, "sim s between entity updates while pushing")
        self.markers_period = _param(self, "markers_period", 1.0, "sim s between marker updates")
        self.max_angular_speed = _param(self, "max_angular_speed", math.pi, "rad/s yaw-rate limit of every robot")
        self.summary_file = _param(self, "summary_file", "", "JSON written after every trial ('' = none)")

        self.scenario = load_team_scenario(self.scenario_file)
        self._check_numbers()
        self.world: PhysicsWorld = world_from_scenario(self.scenario, self.physics_dt, self.max_angular_speed)
        self.dt_ns = round(self.physics_dt * 1e9)
        self.substeps_per_tick = max(1, round(self.control_period / self.physics_dt))
        self.placement = experiment_placement(self.scenario, self.seed)
        self.affiliation = {r.id: r.affiliation for r in self.scenario.robots}

        self.clock_pub = self.create_publisher(ClockMsg, "/clock", qos.CLOCK)
        self.entities_pub = self.create_publisher(EntityArray, "/world/entities", qos.LATEST_STATE)
        self.trial_pub = self.create_publisher(TrialEvent, "/world/trial", qos.EVENT_LOG)
        self.markers_pub = self.create_publisher(MarkerArray, "/world/markers", qos.VISUALIZATION)
        self.tick_pub = self.create_publisher(WorldTick, "/world/tick", qos.LOCKSTEP)
        self.links: dict[int, _RobotLink] = {}
        for robot in self.scenario.robots:
            ns = f"/robot_{robot.id}"
            link = _RobotLink(robot.id, self.create_publisher(PoseStamped, f"{ns}/pose", qos.POSE_STREAM))
            self.links[robot.id] = link
            self.create_subscription(Twist, f"{ns}/cmd_vel", lambda m, l=link: self._on_cmd_vel(l, m), qos.COMMAND)
            self.create_subscription(GripperCommand, f"{ns}/gripper", lambda m, l=link: self._on_gripper(l, m),
                                     qos.COMMAND)
            self.create_subscription(StepAck, f"{ns}/step_ack", lambda m, l=link: self._on_ack(l, m), qos.LOCKSTEP)

        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.tick = 0
        self.trial_index = 0
        self.trial_running = False
        self.finished = False
        self.done = Future()
        self.exit_code = 0
        self.entities_version_sent = -1
        self.entities_stamp = 0
        self.last_entities_ns = 0
        self.last_markers_ns = -(10 ** 18)
        self.tick_sent_at = self.steady.now()
        self.last_resend_at = self.tick_sent_at
        self.wall_start = None
        self.sim_seconds_stepped = 0.0
        self.trial_records: list[dict] = []
        self.faults: list[dict] = []
        self.trial_rejections = 0
        self.trial_wall_start = self.steady.now()

        self._begin_trial()
        self._publish_tick()
        if self.lockstep:
            self.create_timer(0.05, self._watchdog, clock=self.steady)
        else:
            wall_period = self.control_period / max(self.real_time_factor, 1e-6)
            self.create_timer(wall_period, self._advance, clock=self.steady)
        self.get_logger().info(
            f"world_sim: {self.scenario.name}, seed {self.seed}, {self.trials or 'unlimited'} trials, "
            f"{'lockstep' if self.lockstep else f'free-running x{self.real_time_factor:g}'}, "
            f"tick {self.control_period:g} s = {self.substeps_per_tick} x {self.physics_dt:g} s")

    def _check_numbers(self) -> None:
        source = "world_sim parameters"
        for name in ("control_period", "physics_dt", "step_timeout", "startup_timeout", "resend_period",
                     "trial_timeout", "entities_period", "markers_period", "max_angular_speed", "real_time_factor"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise InputError(source, name, f"must be a positive number, got {value!r}")
        if self.trials < 0:
            raise InputError(source, "trials", f"must be >= 0, got {self.trials}")

    # -- robot input -------------------------------------------------------------------------
    def _on_cmd_vel(self, link: _RobotLink, msg: Twist) -> None:
        link.cmd_received += 1
        command = twist_from_msg(msg)
        if command is None:
            self.get_logger().warning(f"robot_{link.robot_id}/cmd_vel: non-finite command ignored",
                                      throttle_duration_sec=2.0)
            return
        link.latest_cmd = command
        if not self.lockstep:
            self.world.set_command(link.robot_id, *command)

    def _on_gripper(self, link: _RobotLink, msg: GripperCommand) -> None:
        link.grip_received += 1
        if msg.robot_id != link.robot_id or msg.command > GripperCommand.PUSH_END:
            self.get_logger().warning(f"robot_{link.robot_id}/gripper: request with robot_id {msg.robot_id} "
                                      f"command {msg.command} ignored", throttle_duration_sec=2.0)
            return
        link.grip_queue.append(msg)

    def _on_ack(self, link: _RobotLink, msg: StepAck) -> None:
        if msg.robot_id != link.robot_id:
            self.get_logger().warning(f"robot_{link.robot_id}/step_ack: ack of robot {msg.robot_id} ignored",
                                      throttle_duration_sec=2.0)
            return
        if msg.tick != self.tick:
            return
        link.ack_tick = int(msg.tick)
        link.ack_cmd_count = int(msg.cmd_vel_count)
        link.ack_grip_count = int(msg.gripper_count)
        if self.lockstep and self._all_answered():
            self._advance()

    def _answered(self, link: _RobotLink) -> bool:
        return (link.ack_tick == self.tick and link.cmd_received >= link.ack_cmd_count
                and link.grip_received >= link.ack_grip_count)

    def _all_answered(self) -> bool:
        return all(self._answered(self.links[rid]) for rid in self.world.active_robot_ids())

    def _watchdog(self) -> None:
        """Lockstep: re-send an unanswered tick, stop robots that stay silent past their timeout."""
        if self.finished:
            return
        now = self.steady.now()
        waited = (now - self.tick_sent_at).nanoseconds / 1e9
        limit = self.startup_timeout if self.tick == 0 else self.step_timeout
        if waited > limit:
            silent = [rid for rid in self.world.active_robot_ids() if not self._answered(self.links[rid])]
            for rid in silent:
                self._stop_robot(rid, f"no answer to tick {self.tick} within {limit:g} s")
            if silent:
                if self.world.active_robot_ids():
                    self._advance()
                else:
                    self._finish(1, "every robot stopped")
                return
        if (now - self.last_resend_at).nanoseconds / 1e9 > self.resend_period:
            self.last_resend_at = now
            self._publish_tick(resend=True)

    def _stop_robot(self, robot_id: int, reason: str) -> None:
        event = self.world.stop_robot(robot_id, reason)
        self.faults.append({"robot_id": robot_id, "sim_time": self.world.time, "trial_index": self.trial_index,
                            "reason": reason, "dropped": list(event.entity_ids)})
        self.get_logger().error(f"robot_{robot_id} stopped at t={self.world.time:.2f} s: {reason}; "
                                f"dropped {list(event.entity_ids)}")

    # -- stepping ----------------------------------------------------------------------------
    def _apply_requests(self) -> None:
        """Commands of the tick, in robot-id order so the outcome does not depend on arrival order."""
        for rid in self.world.active_robot_ids():
            link = self.links[rid]
            if self.lockstep:
                self.world.set_command(rid, *link.latest_cmd)
            queue, link.grip_queue = link.grip_queue, []
            for request in queue:
                if request.command == GripperCommand.GRIP:
                    result = self.world.request_grip(rid, list(request.entity_ids))
                elif request.command == GripperCommand.RELEASE:
                    result = self.world.request_release(rid)
                elif request.command == GripperCommand.PUSH_START:
                    result = self.world.request_push_start(rid, request.entity_ids[0] if request.entity_ids else 0)
                else:
                    result = self.world.request_push_end(rid)
                if result is not None and result.kind == "rejected":
                    self.trial_rejections += 1
                    self.get_logger().debug(f"robot_{rid}: request rejected: {result.detail}")

    def _advance(self) -> None:
        """Compute one control tick and publish its observations."""
        if self.finished:
            return
        if self.wall_start is None:
            self.wall_start = self.steady.now()
        if self.trial_running:
            self._apply_requests()
            self.world.step(self.substeps_per_tick * self.physics_dt)
            self.sim_seconds_stepped += self.substeps_per_tick * self.physics_dt
            trial_time = self.world.time - self.world.trial_start
            if self.world.all_delivered():
                self._end_trial(completed=True)
            elif trial_time >= self.trial_timeout:
                self._end_trial(completed=False)
            elif not self.world.active_robot_ids():
                self._end_trial(completed=False)
        else:
            # The closing tick has been answered by everyone: the run is over.
            self._finish(0 if all(t["completed"] for t in self.trial_records) else 1, "trials done")
            return
        self.tick += 1
        self._publish_tick()

    def _begin_trial(self) -> None:
        self.world.reset(self.placement, start_poses(self.scenario))
        for rid in sorted(r["robot_id"] for r in self.faults):
            # A robot lost in an earlier trial stays out (the team finishes without it).
            if rid in self.world.active_robot_ids():
                self.world.stop_robot(rid, "lost in an earlier trial")
        self.trial_running = True
        self.trial_rejections = 0
        self.trial_wall_start = self.steady.now()
        self._publish_trial_event(TrialEvent.EVENT_START, 0.0, False)

    def _end_trial(self, completed: bool) -> None:
        completion = self.world.last_delivery - self.world.trial_start if completed else \
            self.world.time - self.world.trial_start
        wall = (self.steady.now() - self.trial_wall_start).nanoseconds / 1e9
        self.trial_records.append({
            "trial_index": self.trial_index, "completed": completed, "completion_time": completion,
            "start_time": self.world.trial_start, "wall_seconds": wall,
            "distance": {str(rid): self.world.distance_travelled(rid) for rid in self.links},
            "active_robot_ids": self.world.active_robot_ids(), "rejected_requests": self.trial_rejections,
            "delivered": sum(1 for e in self.world.entity_views() if e.state == DELIVERED),
            "entities": len(self.world.entities)})
        self._publish_trial_event(TrialEvent.EVENT_END, completion, completed)
        self.get_logger().info(f"trial {self.trial_index} {'completed' if completed else 'ended incomplete'} "
                               f"in {completion:.2f} s sim ({wall:.1f} s wall)")
        self._write_summary()
        self.trial_index += 1
        if self.trials and self.trial_index >= self.trials:
            self.trial_running = False
        else:
            self._begin_trial()

    def _finish(self, code: int, why: str) -> None:
        self.finished = True
        self.exit_code = code
        self._write_summary()
        self.done.set_result(code)
        self.get_logger().info(f"world_sim done: {why}")

    def _publish_trial_event(self, event: int, completion: float, completed: bool) -> None:
        msg = TrialEvent()
        msg.header.stamp = time_msg(self.world.substeps * self.dt_ns)
        msg.header.frame_id = "map"
        msg.experiment = f"{self.scenario.name} seed {self.seed}"
        msg.trial_index = self.trial_index
        msg.event = event
        msg.start_time = self.world.trial_start
        msg.completion_time = float(completion)
        msg.completed = completed
        msg.active_robot_ids = self.world.active_robot_ids()
        self.trial_pub.publish(msg)

    def _publish_tick(self, resend: bool = False) -> None:
        stamp = self.world.substeps * self.dt_ns
        if not resend:
            self.clock_pub.publish(ClockMsg(clock=time_msg(stamp)))
        for rid in self.world.active_robot_ids():
            self.links[rid].pose_pub.publish(pose_msg(stamp, *self.world.robot_pose(rid)))
        pushing = any(self.world.pushing(rid) for rid in self.world.active_robot_ids())
        if (self.world.version != self.entities_version_sent
                or (pushing and stamp - self.last_entities_ns >= self.entities_period * 1e9)):
            self.entities_version_sent = self.world.version
            self.entities_stamp = stamp
            self.last_entities_ns = stamp
            self.entities_pub.publish(entity_array_msg(stamp, self.trial_index, self.world.entity_views()))
        elif resend:
            self.entities_pub.publish(entity_array_msg(self.entities_stamp, self.trial_index,
                                                       self.world.entity_views()))
        if not resend and stamp - self.last_markers_ns >= self.markers_period * 1e9:
            self.last_markers_ns = stamp
            self.markers_pub.publish(self._markers(stamp))
        tick = WorldTick()
        tick.header.stamp = time_msg(stamp)
        tick.header.frame_id = "map"
        tick.trial_index = self.trial_index
        tick.tick = self.tick
        tick.entities_stamp_ns = self.entities_stamp
        tick.active_robot_ids = self.world.active_robot_ids()
        tick.trial_running = self.trial_running
        self.tick_pub.publish(tick)
        if not resend:
            self.tick_sent_at = self.steady.now()
            self.last_resend_at = self.tick_sent_at

    def _markers(self, stamp: int) -> MarkerArray:
        """Field outline, home disc, robots colored by affiliation, entities colored by state."""
        markers = []

        def marker(ns: str, mid: int, kind: int) -> Marker:
            m = Marker()
            m.header.stamp = time_msg(stamp)
            m.header.frame_id = "map"
            m.ns, m.id, m.type, m.action = ns, mid, kind, Marker.ADD
            m.pose.orientation.w = 1.0
            m.color.a = 1.0
            return m

        f = self.scenario.field
        outline = marker("field", 0, Marker.LINE_STRIP)
        outline.scale.x = 0.05
        outline.color.r = outline.color.g = outline.color.b = 0.8
        for x, y in ((-1, -1), (1, -1), (1, 1), (-1, 1), (-1, -1)):
            outline.points.append(Point(x=x * f.width / 2.0, y=y * f.height / 2.0))
        markers.append(outline)
        home = marker("home", 0, Marker.CYLINDER)
        home.scale.x = home.scale.y = 2.0 * f.home_radius
        home.scale.z = 0.01
        home.color.r, home.color.g, home.color.b, home.color.a = 0.9, 0.9, 0.6, 0.5
        markers.append(home)
        for rid in self.links:
            body = marker("robots", rid, Marker.CYLINDER)
            active = rid in self.world.active_robot_ids()
            x, y, _ = self.world.robot_pose(rid)
            body.pose.position.x, body.pose.position.y, body.pose.position.z = x, y, 0.1
            radius = self.world.robots[rid].spec.radius
            body.scale.x = body.scale.y = 2.0 * radius
            body.scale.z = 0.2
            r, g, b = AFFILIATION_COLORS.get(self.affiliation[rid], (0.6, 0.6, 0.6)) if active else (0.3, 0.3, 0.3)
            body.color.r, body.color.g, body.color.b = r, g, b
            markers.append(body)
        dots = marker("entities", 0, Marker.SPHERE_LIST)
        dots.scale.x = dots.scale.y = dots.scale.z = 2.0 * self.scenario.entities.radius
        for view in self.world.entity_views():
            if view.state in ENTITY_COLORS:
                dots.points.append(Point(x=view.x, y=view.y, z=0.3 if view.state == CARRIED else 0.1))
                r, g, b = ENTITY_COLORS[view.state]
                dots.colors.append(ColorRGBA(r=r, g=g, b=b, a=1.0))
        markers.append(dots)
        return MarkerArray(markers=markers)

    def _write_summary(self) -> None:
        if not self.summary_file:
            return
        wall = (self.steady.now() - self.wall_start).nanoseconds / 1e9 if self.wall_start else 0.0
        summary = {"scenario": self.scenario.name, "seed": self.seed, "lockstep": self.lockstep,
                   "control_period": self.control_period, "physics_dt": self.physics_dt,
                   "trials": self.trial_records, "faults": self.faults, "sim_seconds": self.sim_seconds_stepped,
                   "wall_seconds": wall, "finished": self.finished, "exit_code": self.exit_code}
        directory = os.path.dirname(os.path.abspath(self.summary_file))
        tmp = os.path.join(directory, f".{os.path.basename(self.summary_file)}.tmp")
        with open(tmp, "w", encoding="utf-8") as handle:
            json.dump(summary, handle, indent=1)
        os.replace(tmp, self.summary_file)


def main(args: list[str] | None = None) -> None:
    """Run world_sim until its trials are done or it is shut down."""
    rclpy.init(args=args)
    node = None
    code = 0
    try:
        node = WorldSim()
        rclpy.spin_until_future_complete(node, node.done)
        code = node.exit_code
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        code = EXIT_BAD_INPUT
    except (KeyboardInterrupt, ExternalShutdownException):
        code = 130 if node is None or not node.finished else node.exit_code
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    sys.exit(code)


if __name__ == "__main__":
    main()
