"""robot: one team member as a ROS 2 node (run one process per robot, namespace ``/robot_<id>``).

Subscribes only to what a robot can observe: the lockstep ``/world/tick``, which carries the entity list
whenever it changes (a robot that joined later takes the latest from ``/world/entities`` once), and the
robots' poses. The poses come from the snapshot that each tick carries (parameter ``pose_source:
team_poses``, the default: one message per robot per tick) or from every robot's ``/robot_<j>/pose``
(``pose_topics``, e.g. where each robot's pose comes from its own localisation or motion capture).
The tick is the robot's clock (its stamp is sim time, and every output carries it), so a robot does not
subscribe to ``/clock`` and run_team leaves its ``use_sim_time`` false: with rclpy's /clock
subscription each robot would wake twice per tick instead of once. It never subscribes to another robot's role,
action, command or gripper topic (indirect communication, Sec. IV). Each tick it builds an
:class:`~social_foraging.robot.agent.Observation`, calls the agent (the core's learners and
rules, the same code as the trainer) and publishes, relative to its namespace: ``cmd_vel``
(geometry_msgs/Twist), ``gripper`` (GripperCommand), ``role`` (RoleState), ``action`` (ActionState)
and, last, ``step_ack`` (StepAck), which carries the tick's command and requests: in lockstep the
world applies those alone.

In lockstep the tick is computed only once every active robot's pose with the tick's stamp and the
entity snapshot the tick names have arrived, so the command is a function of message content alone.
Messages with non-finite numbers, unknown robots or stamps older than what was seen are ignored with
a throttled warning.
"""

from __future__ import annotations

import json
import math
import sys
import time
import traceback
from dataclasses import asdict, dataclass, replace

import numpy as np
import rclpy
from geometry_msgs.msg import PoseStamped, Twist
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException
from rclpy.task import Future
from social_foraging_interfaces.msg import (ActionState, EntityArray, GripperCommand, RoleState, StepAck, TrialEvent,
                                            WorldTick)

from social_foraging.atomic_write import write_text_atomic
from social_foraging.core.abstract_state import state_encoding
from social_foraging.core.policy_table import PolicyTables, check_trained_on, load_policy, save_policy
from social_foraging.core.q_table import PATH_Q
from social_foraging.core.refcounts import use_plain_refcounts
from social_foraging.core.scenario import Scenario, ScheduleSpec, scenario_hash
from social_foraging.core.condition import CONDITIONS
from social_foraging.core.learners import QTable, SharedPoses
from social_foraging.errors import EXIT_BAD_INPUT, EXIT_CRASH, InputError
from social_foraging.memo import last_call
from social_foraging.nodes import qos
from social_foraging.nodes.convert import entities_from_cdr, pose_from_msg, stamp_ns, time_msg, twist_msg
from social_foraging.nodes.executors import EXECUTORS, check_executor
from social_foraging.nodes.lean_node import LeanNode
from social_foraging.nodes.lockstep_cdr import Tick, step_ack_cdr, world_tick_from_cdr
from social_foraging.nodes.spin import init_rclpy, make_executor, spin_until
from social_foraging.robot.go_to_goal import ControllerGains
from social_foraging.robot.agent import Observation, RobotAgent, StepOutput, robot_noise
from social_foraging.scenario_file import load_scenario_parameter
from social_foraging.shutdown import bounded_teardown

POSE_SOURCES = ("team_poses", "pose_topics")
WARN_PERIOD = 2.0   # s between repeats of the same warning
# A pose or entity list stamped further than this past the next tick is not from this world: taken
# as the newest it would make every real message look old and stall the robot.
AHEAD_LIMIT_NS = 1_000_000_000


def _declare(node: LeanNode, name: str, default, description: str):
    return node.declare_parameter(name, default, ParameterDescriptor(description=description, read_only=True)).value


class RobotNode(LeanNode):
    """A robot of the team: observations in, commands and decision records out."""

    def __init__(self, namespace: str | None = None, run_over: Future | None = None,
                 shared_poses: SharedPoses | None = None, ack_batch: AckBatch | None = None) -> None:
        """``namespace``: ``/robot_<id>`` when several robots share a process (else the ``__ns`` remap);
        ``run_over``: completed when the world's run is over (its announcement, or its silence);
        ``shared_poses``: the pose histories of the process's robots, used in lockstep on the tick's snapshot,
        where every robot of the process computes each tick from the same poses;
        ``ack_batch``: the process's robots' acks, published together in lockstep (else each at once)."""
        super().__init__("robot", namespace=namespace)
        source = f"{self.get_namespace()}/robot parameters"
        self.robot_id = _declare(self, "robot_id", 0, "robot id in the scenario (1..m)")
        scenario_file = _declare(self, "scenario_file", "", "scenario YAML the team runs")
        robot_type = _declare(self, "type", "", "robot type, must match the scenario (P2 or S_P1)")
        rank = _declare(self, "rank", 0, "task-force rank (1 = highest), must match the scenario's social structure")
        affiliation = _declare(self, "affiliation", "", "coalition label, must match the scenario")
        alpha = _declare(self, "alpha", 0.99, "learning rate alpha of Table I")
        gamma = _declare(self, "gamma", 0.9, "discount factor gamma of Table I")
        temperature_initial = _declare(self, "temperature_initial", 5.0, "Boltzmann temperature at trial 0")
        temperature_final = _declare(self, "temperature_final", 0.05, "Boltzmann temperature after the decay")
        temperature_decay = _declare(self, "temperature_decay_trials", 2000, "trials of the temperature decay")
        self.policy_file = _declare(self, "policy_file", "", "Q tables to start from ('' = fresh tables)")
        team_hash = _declare(self, "scenario_hash", "", "scenario_hash of the scenario content the team runs "
                                                        "(run_team writes it; '' = the scenario file's own)")
        force_policy = _declare(self, "force_policy", False, "run a policy trained on other scenario content")
        self.learn = _declare(self, "learn", False, "keep learning online (else act on the tables as they are)")
        self.save_policy_file = _declare(self, "save_policy_file", "", "where to save this robot's tables ('' = no)")
        condition_name = _declare(self, "condition", "social", "social or non_social")
        self.seed = _declare(self, "seed", 0, "experiment seed; the robot's generator is seeded (seed, robot_id)")
        self.lockstep = _declare(self, "lockstep", True, "wait for every pose of a tick before computing it")
        self.ack_batch = ack_batch if self.lockstep else None
        pose_source = _declare(self, "pose_source", "team_poses",
                               "team_poses (the snapshot /world/tick carries) or pose_topics (/robot_<j>/pose)")
        control_period = _declare(self, "control_period", 0.25, "sim s per tick (as world_sim's)")
        self.executor_kind = check_executor(source, _declare(
            self, "executor", "events", f"rclpy executor that spins this node: {' or '.join(EXECUTORS)}"))
        self.summary_file = _declare(self, "summary_file", "", "JSON of per-trial tallies ('' = none)")
        silence_timeout = _declare(self, "world_silence_timeout", 0.0,
                                   "wall s without a tick, once the world was heard, before the robot exits "
                                   "(0 = wait for the world's end-of-run announcement only)")

        scenario = load_scenario_parameter(scenario_file)
        if not 1 <= self.robot_id <= scenario.n_robots:
            raise InputError(source, "robot_id", f"must be in 1..{scenario.n_robots}, got {self.robot_id}")
        if pose_source not in POSE_SOURCES:
            raise InputError(source, "pose_source", f"must be {' or '.join(POSE_SOURCES)}, got {pose_source!r}")
        if condition_name not in CONDITIONS:
            raise InputError(source, "condition", f"must be social or non_social, got {condition_name!r}")
        spec = scenario.robots[self.robot_id - 1]
        if robot_type != spec.type:
            raise InputError(source, "type", f"robot {self.robot_id} is a {spec.type} in {scenario_file}, "
                                             f"got {robot_type!r}")
        if affiliation != spec.affiliation:
            raise InputError(source, "affiliation", f"robot {self.robot_id} is '{spec.affiliation}' in "
                                                    f"{scenario_file}, got {affiliation!r}")
        for name, value, low, high in (("alpha", alpha, 1e-12, 1.0), ("gamma", gamma, 0.0, 0.999999),
                                       ("temperature_initial", temperature_initial, 1e-9, math.inf),
                                       ("temperature_final", temperature_final, 1e-9, math.inf),
                                       ("control_period", control_period, 1e-6, math.inf)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and low <= value <= high):
                raise InputError(source, name, f"must be in [{low:g}, {high:g}], got {value!r}")
        if temperature_decay < 0:
            raise InputError(source, "temperature_decay_trials", f"must be >= 0, got {temperature_decay}")
        learning = replace(scenario.learning, alpha=float(alpha), gamma=float(gamma),
                           temperature=ScheduleSpec(float(temperature_initial), float(temperature_final),
                                                    int(temperature_decay)))
        self.scenario = replace(scenario, learning=learning)
        self.condition = CONDITIONS[condition_name]()
        self.scenario_hash = scenario_hash(scenario)
        if team_hash and team_hash != self.scenario_hash:
            raise InputError(source, "scenario_hash", f"{scenario_file} has scenario hash {self.scenario_hash[:12]}, "
                                                      f"the team runs {team_hash[:12]} (the file changed)")
        table, trial_offset = self._load_table(scenario, bool(force_policy))
        same_poses = self.lockstep and pose_source == "team_poses"
        self.agent = RobotAgent(self.scenario, self.robot_id, np.random.default_rng([int(self.seed), self.robot_id]),
                                self.condition, bool(self.learn), ControllerGains(control_period=control_period),
                                trial_offset, table, robot_noise(int(self.seed), self.robot_id, scenario.n_robots),
                                shared_poses if same_poses else None)
        if rank != self.agent.rank:
            raise InputError(source, "rank", f"robot {self.robot_id} has task-force rank {self.agent.rank} in "
                                             f"{scenario_file}, got {rank}")
        self.robot_type = spec.type
        self.n_robots = scenario.n_robots

        self.cmd_pub = self.create_publisher(Twist, "cmd_vel", qos.COMMAND)
        self.gripper_pub = self.create_publisher(GripperCommand, "gripper", qos.COMMAND)
        self.role_pub = self.create_publisher(RoleState, "role", qos.EVENT_LOG)
        self.action_pub = self.create_publisher(ActionState, "action", qos.EVENT_LOG)
        self.ack_pub = self.create_publisher(StepAck, "step_ack", qos.LOCKSTEP)
        # Raw: the tick, with the entity list when it changed, is read from its bytes (once per process for all its
        # robots), not built as a Python message first; the ack goes out as bytes too (nodes/lockstep_cdr.py).
        self.create_subscription(WorldTick, "/world/tick", self._on_tick, qos.LOCKSTEP, raw=True)
        # /world/entities only for a robot that lacks the list a tick names (it joined after the tick that carried
        # it): otherwise each list would reach every robot twice.
        self.entities_sub = None
        self._end_with_the_world(run_over or Future(), silence_timeout, source)
        self.pose_source = pose_source
        # Each pose topic warns on a logger of its own: rclpy throttles per logger and call site, so one robot's bad
        # poses would otherwise hide another's.
        self.pose_logs = {}
        if pose_source == "pose_topics":
            for robot in scenario.robots:
                self.pose_logs[robot.id] = self.get_logger().get_child(f"pose_{robot.id}")
                self.create_subscription(PoseStamped, f"/robot_{robot.id}/pose",
                                         lambda msg, rid=robot.id: self._on_pose(rid, msg), qos.POSE_STREAM)

        self.poses: dict[int, tuple[int, tuple[float, float, float]]] = {}
        self.entities: tuple = ()
        self.entities_stamp = -1
        # The world always lists every entity of the trial (delivered ones included), ids 1..n.
        self.entity_count = scenario.entities.count
        self.pending_tick: Tick | None = None
        self.done_tick = -1
        self.latest_tick_ns = 0
        self.period_ns = round(control_period * 1e9)
        self.last_ack = b""                # the answer to done_tick (a StepAck's bytes), re-sent with the tick
        self.trials_closed: set[int] = set()
        self.trial_index = 0
        self.crash: dict | None = None
        self.get_logger().info(f"robot {self.robot_id} ({spec.type}, rank {self.agent.rank}, {condition_name}, "
                               f"{'learning' if self.learn else 'fixed tables'}"
                               f"{', policy ' + self.policy_file if self.policy_file else ''}) ready")

    def _load_table(self, scenario: Scenario, force_policy: bool) -> tuple[QTable | None, int]:
        """This robot's table from ``policy_file`` and the trials it was trained for ((None, 0): fresh tables)."""
        if not self.policy_file:
            return None, 0
        # Only this robot's arrays are read from the team's file.
        policy = load_policy(self.policy_file, scenario_name=scenario.name, encoding=state_encoding(scenario),
                             robot_ids=[self.robot_id])
        warning = check_trained_on(policy, self.scenario_hash, self.policy_file, force_policy, "force_policy")
        if warning:
            self.get_logger().warning(warning)
        return policy.robot(self.robot_id), policy.next_trial_index

    # -- input -------------------------------------------------------------------------------
    def _on_pose(self, robot_id: int, msg: PoseStamped) -> None:
        pose = pose_from_msg(msg)
        if pose is None:
            self.pose_logs[robot_id].warning(f"/robot_{robot_id}/pose: non-finite or invalid pose ignored",
                                             throttle_duration_sec=WARN_PERIOD)
            return
        if self._take_pose(robot_id, stamp_ns(msg.header.stamp), pose):
            self._try_compute()

    def _take_snapshot(self, tick: Tick) -> bool:
        """Take the pose snapshot of a tick; False (warned about, throttled) when unusable.

        No ahead-of-time check: the tick is the robot's clock, and its snapshot carries its stamp. In
        lockstep the tick's own snapshot is all a robot reads (``TickFacts``); free-running, each pose is
        kept as that robot's latest."""
        if not tick_facts(tick, self.n_robots).usable:
            self.get_logger().warning("/world/tick: pose snapshot with a non-finite number, unknown or repeated "
                                      "robot id, arrays of unequal length or another stamp than the tick's ignored",
                                      throttle_duration_sec=WARN_PERIOD)
            return False
        if not self.lockstep:
            self._store_poses(tick.stamp_ns, tick.poses)
        return True

    def _take_pose(self, robot_id: int, stamp: int, pose: tuple[float, float, float]) -> bool:
        """Keep robot ``robot_id``'s ``pose`` stamped ``stamp`` unless it lies ahead of the ticks or behind the last
        one (False, warned about, throttled)."""
        log, topic = self.pose_logs[robot_id], f"/robot_{robot_id}/pose"
        if self._ahead_of_time(stamp):
            log.warning(f"{topic}: stamp ahead of the sim clock ignored", throttle_duration_sec=WARN_PERIOD)
            return False
        if robot_id in self.poses and stamp < self.poses[robot_id][0]:
            log.warning(f"{topic}: stamp older than the last one ignored", throttle_duration_sec=WARN_PERIOD)
            return False
        self._store_poses(stamp, ((robot_id, pose),))
        return True

    def _store_poses(self, stamp: int, poses) -> None:
        """Keep each (robot id, pose) of ``poses`` as that robot's latest, stamped ``stamp``."""
        for rid, pose in poses:
            self.poses[rid] = (stamp, pose)

    def _on_entities(self, data: bytes) -> None:
        decoded = entities_from_cdr(data)
        if decoded is None:
            self._bad_entities("/world/entities")
        elif self._take_entities("/world/entities", *decoded):
            self._try_compute()

    def _bad_entities(self, topic: str) -> None:
        self.get_logger().warning(f"{topic}: entity list with a non-finite position, unknown state or repeated id "
                                  "ignored", throttle_duration_sec=WARN_PERIOD)

    def _take_entities(self, topic: str, stamp: int, views: tuple) -> bool:
        """Keep the entity list ``views`` stamped ``stamp`` unless its ids are not 1..n, or it lies ahead of the
        ticks or behind the last list (False, warned about, throttled)."""
        # One warning call per problem: rclpy throttles per call site, so a steady stream of one kind of bad list
        # would otherwise hide the others.
        log = self.get_logger()
        if not lists_ids_1_to(views, self.entity_count):
            log.warning(f"{topic}: entity list with unknown or missing entity ids ignored",
                        throttle_duration_sec=WARN_PERIOD)
        elif self._ahead_of_time(stamp):
            log.warning(f"{topic}: entity list stamped ahead of the sim clock ignored",
                        throttle_duration_sec=WARN_PERIOD)
        elif stamp < self.entities_stamp:
            log.warning(f"{topic}: entity list older than the last one ignored", throttle_duration_sec=WARN_PERIOD)
        else:
            self.entities = views
            self.entities_stamp = stamp
            return True
        return False

    def _take_carried_entities(self, tick: Tick) -> None:
        """Take the entity list a tick carries, checked on its own as on its own topic (a tick refused for its
        snapshot may still carry a good list)."""
        if tick.entities is None:
            self._bad_entities("/world/tick")
        elif tick.entities:
            self._take_entities("/world/tick", tick.entities_stamp_ns, tick.entities)

    def _ahead_of_time(self, stamp: int) -> bool:
        """A stamp more than AHEAD_LIMIT_NS past the next tick's (the latest tick's plus a control period)."""
        return stamp > self.latest_tick_ns + self.period_ns + AHEAD_LIMIT_NS

    def _end_with_the_world(self, run_over: Future, silence_timeout: float, source: str) -> None:
        """Complete ``run_over`` when the world announces the end of its run, or (``silence_timeout`` > 0)
        when it has sent no tick for that many wall seconds since the last: a robot on another host
        then exits by itself."""
        if not (math.isfinite(silence_timeout) and silence_timeout >= 0):
            raise InputError(source, "world_silence_timeout", f"must be >= 0 s, got {silence_timeout!r}")
        self.run_over = run_over
        self.last_heard: float | None = None        # monotonic s of the last tick (None: not heard yet)
        self.create_subscription(TrialEvent, "/world/trial", self._on_trial_event, qos.EVENT_LOG)
        if silence_timeout > 0:
            self.silence_timeout = silence_timeout
            self.create_timer(min(1.0, silence_timeout / 4), self._check_silence,
                              clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _on_trial_event(self, msg: TrialEvent) -> None:
        if msg.event == TrialEvent.EVENT_RUN_END and not self.run_over.done():
            self.get_logger().info(f"the world's run is over ({msg.trial_index} trials); exiting")
            self.run_over.set_result(0)

    def _check_silence(self) -> None:
        if (self.last_heard is not None and not self.run_over.done()
                and time.monotonic() - self.last_heard > self.silence_timeout):
            self.get_logger().warning(f"no tick from the world for {self.silence_timeout:g} s; exiting")
            self.run_over.set_result(0)

    def _on_tick(self, data: bytes) -> None:
        self.last_heard = time.monotonic()
        tick = world_tick_from_cdr(data)
        if tick is None:
            self.get_logger().warning("/world/tick: bytes that are not a whole WorldTick ignored",
                                      throttle_duration_sec=WARN_PERIOD)
            return
        if tick.tick < self.done_tick:
            return
        if tick.tick == self.done_tick:
            # A re-sent tick: the same answer again, compute nothing; a batch still held (one of the process's
            # robots missed the tick) goes out first.
            if self.ack_batch is not None:
                self.ack_batch.flush()
            self.ack_pub.publish(self.last_ack)
            return
        self._take_carried_entities(tick)
        if self.pose_source == "team_poses" and not self._take_snapshot(tick):
            return
        self.latest_tick_ns = max(self.latest_tick_ns, tick.stamp_ns)
        if self.entities_stamp != tick.entities_stamp_ns and self.entities_sub is None:
            # It joined after the tick that carried the list this one names: /world/entities keeps the latest.
            self.entities_sub = self.create_subscription(EntityArray, "/world/entities", self._on_entities,
                                                         qos.LATEST_STATE, raw=True)
        self.pending_tick = tick
        self.trial_index = tick.trial_index
        self._try_compute()

    # -- the tick ----------------------------------------------------------------------------
    def _ready(self, tick: Tick) -> bool:
        """Lockstep: the tick's entity list and every active robot's pose stamped with the tick are here."""
        if self.entities_stamp != tick.entities_stamp_ns:
            return False
        if self.pose_source == "team_poses":
            return tick_facts(tick, self.n_robots).complete
        return all(rid in self.poses and self.poses[rid][0] == tick.stamp_ns for rid in tick.active_ids)

    def _try_compute(self) -> None:
        tick = self.pending_tick
        if tick is None or (self.lockstep and not self._ready(tick)):
            return
        self.pending_tick = None
        facts = tick_facts(tick, self.n_robots)
        active = facts.active
        if self.lockstep and self.pose_source == "team_poses":
            poses = facts.poses      # every pose is this tick's (``_ready``)
        else:
            poses = {rid: self.poses[rid][1] for rid in active if rid in self.poses}
        obs = Observation(tick.stamp_ns / 1e9, tick.trial_index, tick.trial_running, active, poses, self.entities)
        out = self.agent.step(obs) if self.robot_id in active else StepOutput()
        gripper = self._publish(tick, out)
        self.done_tick = tick.tick
        # The tick's command and requests, which are all the world applies in lockstep.
        self.last_ack = step_ack_cdr(tick.stamp_ns, self.robot_id, tick.tick, float(out.linear), float(out.angular),
                                     gripper)
        if self.ack_batch is None:
            self.ack_pub.publish(self.last_ack)
        else:
            self.ack_batch.add(tick.tick, self.ack_pub, self.last_ack)
        if not tick.trial_running and tick.trial_index not in self.trials_closed:
            self.trials_closed.add(tick.trial_index)
            self._write_outputs()

    def _publish(self, tick: Tick, out: StepOutput) -> list[tuple[int, tuple[int, ...]]]:
        """Publish the tick's command, requests and records; return the requests as (command, entity ids)
        (the ack carries them)."""
        # cmd_vel and gripper are volatile copies of what the ack carries, for the bag and for people: with no
        # subscriber (lockstep, recorder off) they are not built at all, which a large team notices.
        if self.cmd_pub.get_subscription_count() > 0:
            self.cmd_pub.publish(twist_msg(out.linear, out.angular))
        gripper = [(int(command), tuple(int(e) for e in entity_ids)) for command, entity_ids in out.gripper]
        if gripper and self.gripper_pub.get_subscription_count() > 0:
            for command, entity_ids in gripper:
                msg = GripperCommand()
                msg.header.stamp = time_msg(tick.stamp_ns)
                msg.robot_id = self.robot_id
                msg.command = command
                msg.entity_ids = list(entity_ids)
                self.gripper_pub.publish(msg)
        for record in out.roles:
            msg = RoleState()
            msg.header.stamp = time_msg(round(record.now * 1e9))
            msg.header.frame_id = "map"
            msg.robot_id = self.robot_id
            msg.robot_type = self.robot_type
            msg.rank = self.agent.rank
            msg.role = record.role
            msg.role_names = ["picker", "sweeper"]
            msg.role_q_values = list(record.q_values)
            msg.role_probabilities = list(record.probabilities)
            msg.temperature = record.temperature
            msg.singles, msg.clusters = record.singles, record.clusters
            msg.active_p2, msg.active_s_p1 = record.active_p2, record.active_s_p1
            msg.higher_rank_competing = record.mu
            msg.state_index = record.state_index
            self.role_pub.publish(msg)
        for record in out.actions:
            msg = ActionState()
            msg.header.stamp = time_msg(round(record.now * 1e9))
            msg.header.frame_id = "map"
            msg.robot_id = self.robot_id
            msg.role = record.role
            msg.action = record.action
            msg.target_ids = [int(e) for e in record.target_ids]
            msg.episode_index = record.episode_index
            msg.trial_index = record.trial_index
            msg.status = record.status
            msg.last_reward = float(record.last_reward)
            msg.filtered_by_higher_rank = record.filtered_by_higher_rank
            msg.aborted_by_higher_rank = record.aborted_by_higher_rank
            self.action_pub.publish(msg)
        return gripper

    # -- outputs -----------------------------------------------------------------------------
    def _write_outputs(self) -> None:
        """After each trial: the tallies for run_team and, when learning, this robot's tables (atomic)."""
        if self.summary_file:
            summary = {"robot_id": self.robot_id, "type": self.robot_type, "rank": self.agent.rank,
                       "trials": {str(k): asdict(v) for k, v in sorted(self.agent.tallies.items())},
                       "crash": self.crash}
            _write_json(self.summary_file, summary)
        if self.learn and self.save_policy_file:
            table = self.agent.table
            tables = PolicyTables(self.scenario.name, self.agent.encoding.describe(), self.condition.as_dict(),
                                  float(table.fresh[PATH_Q]), {self.robot_id: table},
                                  self.agent.trial_offset + max(self.agent.trial_index, 0) + 1, self.scenario_hash)
            save_policy(self.save_policy_file, tables)

    def record_crash(self, exc: BaseException) -> None:
        """Note an unexpected exception (trial, sim time of the latest tick, error) for the summary."""
        self.crash = {"trial_index": self.trial_index, "sim_time": self.latest_tick_ns / 1e9,
                      "error": f"{type(exc).__name__}: {exc}"}

    def shutdown_outputs(self) -> None:
        """Write the tallies and tables once more at shutdown."""
        self._write_outputs()


class AckBatch:
    """The acks of one process's robots to one tick, published together once all of them have answered it.

    The world steps only when every robot has answered, so holding a process's early acks until its last
    one costs the lockstep nothing, while each ack published at once woke the world amid the process's
    remaining robots, two processes taking turns on a core per ack. A batch still held when another tick
    arrives, or when a tick is re-sent (a robot of the process missed it), is published then."""

    def __init__(self, size: int) -> None:
        """``size``: the robots of the process."""
        self.size = size
        self.tick = -1
        self.held: list[tuple] = []      # (publisher, ack bytes) in the order the robots answered

    def add(self, tick: int, publisher, ack: bytes) -> None:
        """Hold ``ack`` (to ``tick``), publishing the batch once it has every robot's."""
        if tick != self.tick:
            self.flush()
            self.tick = tick
        self.held.append((publisher, ack))
        if len(self.held) >= self.size:
            self.flush()

    def flush(self) -> None:
        """Publish every held ack."""
        held, self.held = self.held, []
        for publisher, ack in held:
            publisher.publish(ack)


@dataclass(frozen=True)
class TickFacts:
    """What every robot of a process derives alike from a tick (``tick_facts``).

    ``usable``: the snapshot names only robots 1..m and carries the tick's stamp; ``complete``: it also has a
    pose for every active id; ``active``: the active ids of robots 1..m; ``poses``: their snapshot poses, in
    ``active``'s order (never changed once made)."""

    usable: bool
    complete: bool
    active: tuple[int, ...]
    poses: dict[int, tuple[float, float, float]]


# The robots of a process receive one decoded tick (``world_tick_from_cdr`` keeps it), so what they derive from it
# alike is made once per tick, not once per robot: at 50 robots to a process of 13 these checks and copies of the
# 50-pose snapshot cost each robot more than its ack's publish. Sharing the pose dict also lets an agent's pose table
# be made once per tick.
@last_call
def tick_facts(tick: Tick, n_robots: int) -> TickFacts:
    """The ``TickFacts`` of ``tick`` in a team of ``n_robots``; the same object for the same tick."""
    active = tuple(r for r in tick.active_ids if 1 <= r <= n_robots)
    usable = (tick.poses is not None and tick.poses_stamp_ns == tick.stamp_ns
              and all(1 <= rid <= n_robots for rid, _pose in tick.poses))
    snapshot = dict(tick.poses) if usable else {}
    return TickFacts(usable, usable and all(rid in snapshot for rid in tick.active_ids), active,
                     {rid: snapshot[rid] for rid in active if rid in snapshot})


# The robots of a process receive one decoded entity list (``world_tick_from_cdr`` keeps the tick), so its ids are
# checked once per list, not once per robot: the check of 200 ids took each robot 14 us per list (timeit).
@last_call
def lists_ids_1_to(views: tuple, count: int) -> bool:
    """Whether the entity views ``views`` have the ids 1..``count``, each once; the same answer for the same
    tuple object."""
    return sorted(view.entity_id for view in views) == list(range(1, count + 1))


def _write_json(path: str, data: dict) -> None:
    write_text_atomic(path, json.dumps(data, indent=1))


def group_ids(argv: list[str]) -> list[int] | None:
    """The robot ids of ``--robots 1,2,3`` before ``--ros-args`` (None: one robot, namespaced by remap)."""
    own = argv[:argv.index("--ros-args")] if "--ros-args" in argv else argv
    if "--robots" not in own:
        return None
    index = own.index("--robots")
    try:
        ids = [int(v) for v in own[index + 1].split(",")]
    except (IndexError, ValueError):
        raise InputError("command line", "--robots", "expected comma-separated robot ids, e.g. --robots 1,2,3") from None
    if not ids or min(ids) < 1 or len(set(ids)) != len(ids):
        raise InputError("command line", "--robots", f"expected distinct robot ids >= 1, got {own[index + 1]}")
    return ids


def main(args: list[str] | None = None) -> None:
    """Run one robot node, or several (``--robots 1,2,3``), until shut down.

    Several robots in one process are several RobotNodes, each with its own namespace, parameters,
    learners and generator, spun by one executor on one context, so they share one DDS participant
    (as rclcpp components in a container do); they still learn about each other only from the world's
    topics.
    """
    use_plain_refcounts()
    argv = sys.argv if args is None else args
    init_rclpy(argv)
    nodes: list[RobotNode] = []
    code = 0
    run_over = Future()           # the world's run is over: every robot of the process exits 0
    shared_poses = SharedPoses()
    try:
        ids = group_ids(argv)
        if ids is None:
            nodes.append(RobotNode(run_over=run_over))
        else:
            ack_batch = AckBatch(len(ids))
            nodes.extend(RobotNode(namespace=f"/robot_{rid}", run_over=run_over, shared_poses=shared_poses,
                                   ack_batch=ack_batch) for rid in ids)
        spin_until(make_executor(nodes[0].executor_kind), nodes, run_over)
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        code = EXIT_BAD_INPUT
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception as exc:   # noqa: BLE001 - every crash is named in the summary and the exit status
        traceback.print_exc()
        code = EXIT_CRASH
        for node in nodes:       # the process ends for all of them: each summary names the error
            node.record_crash(exc)
    finally:
        for node in nodes:
            node.shutdown_outputs()
        with bounded_teardown(code):
            for node in nodes:
                node.destroy_node()
            rclpy.try_shutdown()
    sys.exit(code)


if __name__ == "__main__":
    main()
