"""world_sim: the pymunk field as a ROS 2 node, and the team's only clock.

Each control tick (``control_period`` of sim time, ``control_period / physics_dt`` physics substeps)
it applies every robot's latest ``cmd_vel`` and pending gripper requests, steps the PhysicsWorld,
then publishes ``/clock`` (only when subscribed: the tick is the robots' clock), ``/world/entities`` (when
they changed, and at ``entities_period`` while a single is being pushed) and ``/world/tick``, which carries
every active robot's pose and that new entity list; after the tick, while the robots compute, it publishes
what tools and the bag read: each robot's ``pose``, ``/world/team_poses``, ``/world/markers`` (every
``markers_period``; the three only when subscribed) and ``/world/trial`` events.

Lockstep (default): the next tick is computed only when every active robot has answered the current
tick with a ``step_ack``, which carries the robot's velocity command and gripper requests for that tick:
only those are applied, so a command on ``cmd_vel`` or ``gripper`` from anyone cannot move a robot or
count toward the handshake, and the order in which DDS delivers different topics does not matter. A robot
that has not answered within ``step_timeout`` wall seconds is stopped (what it carries is dropped where
it stands), reported, and left out of later ticks. Free-running: ticks follow a steady wall timer at
``real_time_factor`` and apply the latest ``cmd_vel`` and the ``gripper`` requests received since the last tick.
"""

from __future__ import annotations

import json
import math
import sys
import time
import traceback
from dataclasses import asdict, dataclass, field

import rclpy
from geometry_msgs.msg import PoseStamped, Twist
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException
from rclpy.task import Future
from rosgraph_msgs.msg import Clock as ClockMsg
from social_foraging_interfaces.msg import (EntityArray, GripperCommand, StepAck, TeamCommands, TeamPoses, TrialEvent,
                                            WorldTick)
from visualization_msgs.msg import Marker, MarkerArray

from social_foraging.atomic_write import write_text_atomic
from social_foraging.core.refcounts import use_plain_refcounts
from social_foraging.core.scenario import experiment_placement
from social_foraging.errors import EXIT_BAD_INPUT, EXIT_CRASH, EXIT_INTERRUPTED, InputError
from social_foraging.nodes import qos
from social_foraging.nodes.convert import entity_array_cdr, pose_msg, time_msg, twist_from_msg
from social_foraging.nodes.executors import EXECUTORS, check_executor
from social_foraging.nodes.lean_node import LeanNode
from social_foraging.nodes.marker_cdr import MarkerSpec, marker_array_cdr
from social_foraging.nodes.lockstep_cdr import (GripperRequest, step_ack_from_cdr, team_commands_cdr, team_poses_cdr,
                                                world_tick_cdr)
from social_foraging.nodes.spin import init_rclpy, make_executor, spin_until
from social_foraging.scenario_file import load_scenario_parameter
from social_foraging.shutdown import bounded_teardown
from social_foraging.view.palette import AFFILIATION_COLORS, ENTITY_COLORS, NO_ROLE_COLOR, STOPPED_COLOR
from social_foraging.world.entity_view import CARRIED
from social_foraging.world.physics_world import load_kernels
from social_foraging.world.sequencer import TickFrame, TrialEventFrame, WorldSequencer

WARN_PERIOD = 2.0   # s between repeats of the same warning
RUN_END_ACK_TIMEOUT = 2.0   # wall s the world waits for every subscriber to have the end of the run


@dataclass
class _RobotLink:
    """The world's bookkeeping of one robot's topics."""

    robot_id: int
    pose_pub: object
    # This robot's warnings: rclpy throttles per logger and call site, so with one logger for all robots a bad
    # message of one robot would hide the same warning of another for the throttle period.
    log: object
    latest_cmd: tuple[float, float] = (0.0, 0.0)          # free-running: the latest cmd_vel
    grip_queue: list[tuple[int, tuple[int, ...]]] = field(default_factory=list)
    ack_tick: int = -1                                     # lockstep: the tick answered and its commands
    ack_cmd: tuple[float, float] = (0.0, 0.0)
    ack_requests: list[tuple[int, tuple[int, ...]]] = field(default_factory=list)


def _param(node: LeanNode, name: str, default, description: str, read_only: bool = True):
    """Declare a typed parameter with a descriptor and return its value."""
    return node.declare_parameter(name, default, ParameterDescriptor(description=description,
                                                                     read_only=read_only)).value


class WorldSim(LeanNode):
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
        self.executor_kind = _param(self, "executor", "events",
                                    f"rclpy executor that spins this node: {' or '.join(EXECUTORS)}")
        self.recorder_topics = [t for t in _param(
            self, "recorder_topics", "", "comma-separated topics a node named 'recorder' must subscribe to "
            "before tick 0 is left, so the bag misses nothing ('' = do not wait)").split(",") if t]

        self.scenario = load_scenario_parameter(self.scenario_file)
        self._check_numbers()
        self.sequencer = WorldSequencer(self.scenario, experiment_placement(self.scenario, self.seed), self.trials,
                                        self.control_period, self.physics_dt, self.trial_timeout,
                                        self.entities_period, self.max_angular_speed)
        self.world = self.sequencer.world
        load_kernels(self.scenario, self.physics_dt)
        self.affiliation = {r.id: r.affiliation for r in self.scenario.robots}

        self.clock_pub = self.create_publisher(ClockMsg, "/clock", qos.CLOCK)
        self.entities_pub = self.create_publisher(EntityArray, "/world/entities", qos.LATEST_STATE)
        self.team_poses_pub = self.create_publisher(TeamPoses, "/world/team_poses", qos.POSE_STREAM)
        self.trial_pub = self.create_publisher(TrialEvent, "/world/trial", qos.EVENT_LOG)
        self.markers_pub = self.create_publisher(MarkerArray, "/world/markers", qos.VISUALIZATION)
        self.tick_pub = self.create_publisher(WorldTick, "/world/tick", qos.LOCKSTEP)
        self.commands_pub = self.create_publisher(TeamCommands, "/world/commands", qos.COMMAND)
        self.links: dict[int, _RobotLink] = {}
        for robot in self.scenario.robots:
            ns = f"/robot_{robot.id}"
            link = _RobotLink(robot.id, self.create_publisher(PoseStamped, f"{ns}/pose", qos.POSE_STREAM),
                              self.get_logger().get_child(f"robot_{robot.id}"))
            self.links[robot.id] = link
            if self.lockstep:
                # Raw: the ack is read from its bytes, not converted to a Python StepAck first (m per tick).
                self.create_subscription(StepAck, f"{ns}/step_ack", lambda m, l=link: self._on_ack(l, m),
                                         qos.LOCKSTEP, raw=True)
            else:
                self.create_subscription(Twist, f"{ns}/cmd_vel", lambda m, l=link: self._on_cmd_vel(l, m),
                                         qos.COMMAND)
                self.create_subscription(GripperCommand, f"{ns}/gripper", lambda m, l=link: self._on_gripper(l, m),
                                         qos.COMMAND)

        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.finished = False
        self.done = Future()
        self.exit_code = 0
        self.crash: dict | None = None
        self.last_markers_ns = None
        self._marker_cache: tuple[list[MarkerSpec], dict[int, MarkerSpec], MarkerSpec] | None = None
        self.wall_start = None
        self.stepping_started_at = 0.0
        self.trial_wall_start = self.steady.now()
        self.trial_wall: dict[int, float] = {}
        self.frame: TickFrame = self.sequencer.begin()
        # The active robots yet to answer the current tick: counted down per ack, not checked m times per tick.
        self.waiting = set(self.frame.active_ids)
        self.tick_cdr = b""                 # the current tick's bytes, re-sent as they are
        self._publish_frame(self.frame)
        if self.lockstep:
            self.create_timer(0.05, self._watchdog, clock=self.steady)
        else:
            self.create_timer(self.control_period / self.real_time_factor, self._advance, clock=self.steady)
        self.get_logger().info(
            f"world_sim: {self.scenario.name}, seed {self.seed}, {self.trials or 'unlimited'} trials, "
            f"{'lockstep' if self.lockstep else f'free-running x{self.real_time_factor:g}'}, "
            f"tick {self.control_period:g} s = {self.sequencer.substeps} x {self.physics_dt:g} s")

    def _check_numbers(self) -> None:
        source = "world_sim parameters"
        for name in ("control_period", "physics_dt", "step_timeout", "startup_timeout", "resend_period",
                     "trial_timeout", "entities_period", "markers_period", "max_angular_speed", "real_time_factor"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise InputError(source, name, f"must be a positive number, got {value!r}")
        if self.trials < 0:
            raise InputError(source, "trials", f"must be >= 0, got {self.trials}")
        check_executor(source, self.executor_kind)

    # -- robot input -------------------------------------------------------------------------
    def _on_cmd_vel(self, link: _RobotLink, msg: Twist) -> None:
        command = twist_from_msg(msg)
        if command is None:
            link.log.warning(f"/robot_{link.robot_id}/cmd_vel: non-finite command ignored",
                             throttle_duration_sec=WARN_PERIOD)
            return
        link.latest_cmd = command

    def _on_gripper(self, link: _RobotLink, msg: GripperCommand) -> None:
        request = self._gripper_request(
            link, GripperRequest(msg.robot_id, msg.command, tuple(int(e) for e in msg.entity_ids)), "gripper")
        if request is not None:
            link.grip_queue.append(request)

    def _gripper_request(self, link: _RobotLink, msg: GripperRequest, topic: str) -> tuple[int, tuple[int, ...]] | None:
        """(command, entity ids) of a well-formed request of this robot; None (with a warning) otherwise."""
        if msg.robot_id != link.robot_id or msg.command > GripperCommand.PUSH_END:
            link.log.warning(f"/robot_{link.robot_id}/{topic}: request with robot_id {msg.robot_id} "
                             f"command {msg.command} ignored", throttle_duration_sec=WARN_PERIOD)
            return None
        unknown = [e for e in msg.entity_ids if e not in self.world.entities]
        if unknown:
            link.log.warning(f"/robot_{link.robot_id}/{topic}: request naming unknown entities {unknown} "
                             "ignored", throttle_duration_sec=WARN_PERIOD)
            return None
        return msg.command, msg.entity_ids

    def _on_ack(self, link: _RobotLink, data: bytes) -> None:
        msg = step_ack_from_cdr(data)
        if msg is None:
            link.log.warning(f"/robot_{link.robot_id}/step_ack: malformed ack ignored",
                             throttle_duration_sec=WARN_PERIOD)
            return
        if msg.robot_id != link.robot_id:
            link.log.warning(f"/robot_{link.robot_id}/step_ack: ack of robot {msg.robot_id} ignored",
                             throttle_duration_sec=WARN_PERIOD)
            return
        # The content is checked before the tick, so a malformed ack is reported whenever it comes.
        if not (math.isfinite(msg.linear) and math.isfinite(msg.angular)):
            link.log.warning(f"/robot_{link.robot_id}/step_ack: non-finite command ignored",
                             throttle_duration_sec=WARN_PERIOD)
            return
        requests = [self._gripper_request(link, request, "step_ack") for request in msg.gripper]
        if None in requests:
            return
        # Only the first ack of the current tick counts: a re-sent one repeats it, an old one is stale.
        if msg.tick != self.frame.tick or link.ack_tick == self.frame.tick:
            return
        link.ack_tick = msg.tick
        link.ack_cmd = (msg.linear, msg.angular)
        link.ack_requests = requests
        self.waiting.discard(link.robot_id)
        if self._all_answered():
            self._advance()

    def _all_answered(self) -> bool:
        return (not self.waiting
                and (self.frame.tick > 0 or self._recorder_ready()))

    def _recorder_ready(self) -> bool:
        """Whether the recorder subscribes to every topic it was told to (checked until it does)."""
        self.recorder_topics = [t for t in self.recorder_topics
                                if not any(info.node_name == "recorder"
                                           for info in self.get_subscriptions_info_by_topic(t))]
        return not self.recorder_topics

    def _watchdog(self) -> None:
        """Lockstep: re-send an unanswered tick; stop robots that stay silent past their timeout."""
        if self.finished:
            return
        now = self.steady.now()
        waited = (now - self.tick_sent_at).nanoseconds / 1e9
        limit = self.startup_timeout if self.frame.tick == 0 else self.step_timeout
        if self.frame.tick == 0 and self._all_answered():
            self._advance()   # the robots had answered; the recorder has just caught up
            return
        if waited > limit and self.frame.tick == 0 and self.recorder_topics and not self.waiting:
            self.get_logger().error(f"the recorder did not subscribe to {', '.join(self.recorder_topics)} "
                                    f"within {limit:g} s; the team starts without waiting for it")
            self.recorder_topics = []
            self._advance()
            return
        if waited > limit:
            silent = [rid for rid in self.frame.active_ids if rid in self.waiting]
            for rid in silent:
                reason = f"no answer to tick {self.frame.tick} within {limit:g} s"
                self.sequencer.stop_robot(rid, reason)
                self.get_logger().error(f"robot_{rid} stopped at t={self.world.time:.2f} s: {reason}; "
                                        f"dropped {self.sequencer.faults[-1].dropped}")
            if silent:
                self._write_summary()
                self._advance()
            return
        if (now - self.last_resend_at).nanoseconds / 1e9 > self.resend_period:
            self.last_resend_at = now
            self._publish_frame(self.frame, resend=True)

    # -- stepping ----------------------------------------------------------------------------
    def _advance(self) -> None:
        """Compute one control tick from the robots' latest commands and publish its frame."""
        if self.finished:
            return
        if self.wall_start is None:
            self.wall_start = self.steady.now()
            self.stepping_started_at = time.time()   # epoch: run_team measures the team's start-up to here
        commands, requests = {}, {}
        for rid, link in self.links.items():
            if self.lockstep:
                # A robot stopped for silence has no ack of this tick: it stands (the world ignores it anyway).
                answered = link.ack_tick == self.frame.tick
                commands[rid] = link.ack_cmd if answered else (0.0, 0.0)
                requests[rid] = link.ack_requests if answered else []
            else:
                commands[rid] = link.latest_cmd
                requests[rid], link.grip_queue = link.grip_queue, []
        applied_at = self.frame              # the tick these commands answer
        frame = self.sequencer.advance(commands, requests)
        for rejected in self.sequencer.rejection_log:
            self.get_logger().debug(f"robot_{rejected.robot_id}: request rejected: {rejected.detail}")
        self.sequencer.rejection_log.clear()
        if frame is None:
            self._publish_commands(applied_at, commands, requests)
            completed = all(r.completed for r in self.sequencer.records) and len(self.sequencer.records) == self.trials
            self._finish(0 if completed else 1)
            return
        self.frame = frame
        self.waiting = set(frame.active_ids)
        self._publish_frame(frame)
        # After the next tick is out: the robots compute meanwhile.
        self._publish_commands(applied_at, commands, requests)

    def _publish_commands(self, frame: TickFrame, commands: dict, requests: dict) -> None:
        """/world/commands (for the recorder and tools, only when subscribed): the commands and requests the
        world applied at ``frame``'s tick, for every active robot."""
        if self.commands_pub.get_subscription_count() == 0:
            return
        ids = [rid for rid in frame.active_ids if rid in commands]
        self.commands_pub.publish(team_commands_cdr(frame.stamp_ns, frame.tick, ids, commands, requests))

    def _finish(self, code: int) -> None:
        self.finished = True
        self.exit_code = code
        self._write_summary()
        self.get_logger().info(f"world_sim done: {len(self.sequencer.records)} trials, "
                               f"{sum(r.completed for r in self.sequencer.records)} completed")
        self._announce_run_end()
        self.done.set_result(code)

    def _announce_run_end(self) -> None:
        """Say that the run is over, so robots on other hosts end with it; wait (briefly) until every
        subscriber has it, since the world exits right after."""
        records = self.sequencer.records
        msg = TrialEvent()
        msg.header.stamp = time_msg(self.frame.stamp_ns)
        msg.header.frame_id = "map"
        msg.experiment = f"{self.scenario.name} seed {self.seed}"
        msg.trial_index = len(records)
        msg.event = TrialEvent.EVENT_RUN_END
        msg.completed = bool(records) and all(r.completed for r in records)
        self.trial_pub.publish(msg)
        self.trial_pub.wait_for_all_acked(Duration(seconds=RUN_END_ACK_TIMEOUT))

    def _publish_frame(self, frame: TickFrame, resend: bool = False) -> None:
        """Publish a frame: /clock, the entity list (when changed) and the tick with its pose snapshot and
        the changed list, which is all a robot needs; then what tools and the bag read (the per-robot poses, the
        snapshot on /world/team_poses, markers at their rate, trial events), while the robots already compute."""
        # /clock is for tools on sim time and the bag (the tick is the robots' clock): not built for no one.
        if not resend and self.clock_pub.get_subscription_count() > 0:
            self.clock_pub.publish(ClockMsg(clock=time_msg(frame.stamp_ns)))
        # The entity list and the tick go out as their CDR bytes (nodes/lockstep_cdr.py), not built as
        # Python messages first: hundreds of Entity objects and m poses per tick. A changed list also rides in
        # the tick, which is where robots take it: one message per robot per tick. /world/entities stays for the
        # bag, tools and late joiners.
        if frame.entities_changed or resend:
            self.entities_pub.publish(entity_array_cdr(frame.entities_stamp_ns, frame.trial_index, frame.entities))
        if not resend:
            self.tick_cdr = world_tick_cdr(frame.stamp_ns, frame.trial_index, frame.tick, frame.entities_stamp_ns,
                                           frame.active_ids, frame.trial_running, frame.poses,
                                           frame.entities if frame.entities_changed else ())
        self.tick_pub.publish(self.tick_cdr)
        if not resend:
            self.tick_sent_at = self.steady.now()
            self.last_resend_at = self.tick_sent_at
        for rid in frame.active_ids:
            # Robots with pose_source pose_topics wait for these; the others and the bag need them only
            # as a record, so they are not built for no one.
            if self.links[rid].pose_pub.get_subscription_count() > 0:
                self.links[rid].pose_pub.publish(pose_msg(frame.stamp_ns, *frame.poses[rid]))
        if self.team_poses_pub.get_subscription_count() > 0:
            self.team_poses_pub.publish(team_poses_cdr(frame.stamp_ns, frame.poses, frame.active_ids))
        if not resend and (self.last_markers_ns is None
                           or frame.stamp_ns - self.last_markers_ns >= self.markers_period * 1e9):
            self.last_markers_ns = frame.stamp_ns
            if self.markers_pub.get_subscription_count() > 0:     # for RViz, Foxglove and the bag only
                self.markers_pub.publish(self._markers(frame))
        if not resend:
            for event in frame.trial_events:
                self._publish_trial_event(frame.stamp_ns, event)

    def _publish_trial_event(self, stamp: int, event: TrialEventFrame) -> None:
        msg = TrialEvent()
        msg.header.stamp = time_msg(stamp)
        msg.header.frame_id = "map"
        msg.experiment = f"{self.scenario.name} seed {self.seed}"
        msg.trial_index = event.trial_index
        msg.event = event.event
        msg.start_time = event.start_time
        msg.completion_time = float(event.completion_time)
        msg.completed = event.completed
        msg.active_robot_ids = list(event.active_robot_ids)
        self.trial_pub.publish(msg)
        now = self.steady.now()
        if event.event == TrialEvent.EVENT_START:
            self.trial_wall_start = now
        else:
            self.trial_wall[event.trial_index] = (now - self.trial_wall_start).nanoseconds / 1e9
            self.get_logger().info(f"trial {event.trial_index} {'completed' if event.completed else 'ended incomplete'}"
                                   f" in {event.completion_time:.2f} s sim "
                                   f"({self.trial_wall[event.trial_index]:.1f} s wall)")
            self._write_summary()

    def _markers(self, frame: TickFrame) -> bytes:
        """Field outline, home disc, robots colored by affiliation (grey once stopped), entities by state, in
        the view's palette, as a MarkerArray's bytes. Roles, labels and targets are the view's (``/view/markers``):
        the world does not know them. The specs are made once and only moved and recolored."""
        if self._marker_cache is None:
            self._marker_cache = self._make_markers()
        static, bodies, dots = self._marker_cache
        for rid, body in bodies.items():
            x, y, _ = self.world.robot_pose(rid)
            body.position = (x, y, 0.1)
            color = AFFILIATION_COLORS.get(self.affiliation[rid], NO_ROLE_COLOR) if rid in frame.active_ids \
                else STOPPED_COLOR
            body.color = (*color[:3], 1.0)
        dots.points, dots.colors = [], []
        for view in self.world.entity_views():
            if view.state in ENTITY_COLORS:
                dots.points.append((view.x, view.y, 0.3 if view.state == CARRIED else 0.1))
                dots.colors.append(ENTITY_COLORS[view.state])
        return marker_array_cdr(frame.stamp_ns, "map", [*static, *bodies.values(), dots])

    def _make_markers(self) -> tuple[list[MarkerSpec], dict[int, MarkerSpec], MarkerSpec]:
        """The markers of ``_markers``: the static ones (outline, home), one per robot, the entities' list."""
        f = self.scenario.field
        outline = MarkerSpec("field", 0, Marker.LINE_STRIP, scale=(0.05, 0.0, 0.0), color=(0.8, 0.8, 0.8, 1.0),
                             points=[(x * f.width / 2.0, y * f.height / 2.0, 0.0)
                                     for x, y in ((-1, -1), (1, -1), (1, 1), (-1, 1), (-1, -1))])
        home = MarkerSpec("home", 0, Marker.CYLINDER, scale=(2.0 * f.home_radius, 2.0 * f.home_radius, 0.01),
                          color=(0.9, 0.9, 0.6, 0.5))
        bodies = {}
        for rid in self.links:
            diameter = 2.0 * self.world.robots[rid].spec.radius
            bodies[rid] = MarkerSpec("robots", rid, Marker.CYLINDER, position=(0.0, 0.0, 0.1),
                                     scale=(diameter, diameter, 0.2))
        diameter = 2.0 * self.scenario.entities.radius
        dots = MarkerSpec("entities", 0, Marker.SPHERE_LIST, scale=(diameter, diameter, diameter))
        return [outline, home], bodies, dots

    def record_crash(self, exc: BaseException) -> None:
        """Note an unexpected exception (trial, sim time, error) in the summary, with the crash exit code."""
        self.exit_code = EXIT_CRASH
        self.crash = {"trial_index": self.sequencer.trial_index, "tick": self.sequencer.tick,
                      "sim_time": self.world.time, "error": f"{type(exc).__name__}: {exc}"}
        self._write_summary()

    def _write_summary(self) -> None:
        """The run so far as JSON for run_team (atomic: temporary file, then rename)."""
        if not self.summary_file:
            return
        wall = (self.steady.now() - self.wall_start).nanoseconds / 1e9 if self.wall_start else 0.0
        trials = []
        for record in self.sequencer.records:
            entry = asdict(record)
            entry["distance"] = {str(k): v for k, v in record.distance.items()}
            entry["wall_seconds"] = self.trial_wall.get(record.trial_index, 0.0)
            trials.append(entry)
        summary = {"scenario": self.scenario.name, "seed": self.seed, "lockstep": self.lockstep,
                   "control_period": self.control_period, "physics_dt": self.physics_dt, "trials": trials,
                   "faults": [asdict(f) for f in self.sequencer.faults], "sim_seconds": self.sequencer.sim_seconds,
                   "wall_seconds": wall, "stepping_started_at": self.stepping_started_at, "finished": self.finished,
                   "exit_code": self.exit_code, "crash": self.crash}
        write_text_atomic(self.summary_file, json.dumps(summary, indent=1))


def _exit_code(node: WorldSim | None) -> int:
    """The process's code once it stopped: the run's, or 130 when a stop signal came first."""
    return node.exit_code if node is not None and node.finished else EXIT_INTERRUPTED


def main(args: list[str] | None = None) -> None:
    """Run world_sim until its trials are done or it is shut down."""
    use_plain_refcounts()
    init_rclpy(args)
    node = None
    code = 0
    try:
        node = WorldSim()
        spin_until(make_executor(node.executor_kind), node, node.done)
        code = _exit_code(node)
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        code = EXIT_BAD_INPUT
    except (KeyboardInterrupt, ExternalShutdownException):
        code = _exit_code(node)
    except Exception as exc:   # noqa: BLE001 - every crash is named in the summary and the exit status
        traceback.print_exc()
        code = EXIT_CRASH
        if node is not None:
            node.record_crash(exc)
    finally:
        with bounded_teardown(code):
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown()
    sys.exit(code)


if __name__ == "__main__":
    main()
