"""Trials and control ticks over a PhysicsWorld, without ROS.

``world_sim`` publishes what a :class:`WorldSequencer` produces; the in-process team
(``team.in_process``) feeds the same frames straight to the robot agents, so both runs follow one
rule. A tick applies every active robot's command and gripper requests in robot-id order (so the
outcome does not depend on message arrival order), steps the physics ``control_period`` in
constant substeps, and yields the next :class:`TickFrame`. When every entity is home the trial's
closing frame has ``trial_running = False`` (robots see the last delivery and close their
episodes); the next tick resets the field to the experiment's placement for the next trial.

In checking mode (``check_invariants=True``, or ``SOCIAL_FORAGING_CHECK_INVARIANTS=1`` in the
environment, which the test suite sets) every frame is preceded by a check of the world's physical
invariants (``world.invariants``); a violation raises :class:`InvariantViolation`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from social_foraging.core.scenario import Scenario
from social_foraging.world.invariants import InvariantViolation, checks_enabled_by_environment, first_violation
from social_foraging.world.physics_world import DELIVERED, EntityView, WorldEvent, start_poses, world_from_scenario

GRIP, RELEASE, PUSH_START, PUSH_END = 0, 1, 2, 3     # GripperCommand constants
EVENT_START, EVENT_END = 0, 1                        # TrialEvent constants


@dataclass(frozen=True)
class TrialEventFrame:
    """A trial start or end."""

    event: int
    trial_index: int
    start_time: float
    completion_time: float
    completed: bool
    active_robot_ids: tuple[int, ...]


@dataclass(frozen=True)
class TickFrame:
    """Everything observable after a tick."""

    tick: int
    stamp_ns: int
    trial_index: int
    trial_running: bool
    active_ids: tuple[int, ...]
    poses: dict[int, tuple[float, float, float]]
    entities: tuple[EntityView, ...]          # the latest published snapshot
    entities_stamp_ns: int
    entities_changed: bool                    # a new snapshot is published with this frame
    trial_events: tuple[TrialEventFrame, ...] = ()


@dataclass
class TrialRecord:
    """Outcome of one trial."""

    trial_index: int
    completed: bool
    completion_time: float
    start_time: float
    distance: dict[int, float]
    active_robot_ids: list[int]
    rejected_requests: int
    delivered: int
    entities: int


@dataclass
class FaultRecord:
    """A robot taken out of the team."""

    robot_id: int
    sim_time: float
    trial_index: int
    reason: str
    dropped: list[int] = field(default_factory=list)
    during_trial: bool = True     # False: stopped in the pause after trial ``trial_index`` had ended


class WorldSequencer:
    """Runs ``trials`` trials of one experiment (one placement) tick by tick."""

    def __init__(self, scenario: Scenario, placement: np.ndarray, trials: int, control_period: float = 0.25,
                 physics_dt: float = 0.05, trial_timeout: float = 3600.0, entities_period: float = 1.0,
                 max_angular_speed: float = np.pi, check_invariants: bool | None = None) -> None:
        """``trials`` = 0 runs until the caller stops; ``check_invariants`` None = as the environment says."""
        self.scenario = scenario
        self.placement = np.asarray(placement, dtype=float)
        self.trials = int(trials)
        self.world = world_from_scenario(scenario, physics_dt, max_angular_speed)
        self.dt_ns = round(physics_dt * 1e9)
        self.substeps = max(1, round(control_period / physics_dt))
        self.trial_timeout = float(trial_timeout)
        self.entities_period_ns = round(entities_period * 1e9)
        self.tick = 0
        self.trial_index = 0
        self.trial_running = False
        self.finished = False
        self.records: list[TrialRecord] = []
        self.faults: list[FaultRecord] = []
        self.sim_seconds = 0.0
        self.rejections = 0
        self.rejection_log: list[WorldEvent] = []
        self._sent_version = -1
        self._entities: tuple[EntityView, ...] = ()
        self._entities_stamp = 0
        self._lost: set[int] = set()
        self.check_invariants = checks_enabled_by_environment() if check_invariants is None else bool(check_invariants)

    @property
    def stamp_ns(self) -> int:
        """Sim time of the world in integer nanoseconds."""
        return self.world.substeps * self.dt_ns

    def begin(self) -> TickFrame:
        """Reset for the first trial and return tick 0's frame."""
        return self._frame(self._begin_trial())

    def stop_robot(self, robot_id: int, reason: str) -> None:
        """Take an unresponsive robot out for the rest of the experiment (drops its load)."""
        if robot_id in self._lost:
            return
        self._lost.add(robot_id)
        event = self.world.stop_robot(robot_id, reason)
        self.faults.append(FaultRecord(robot_id, self.world.time, self.trial_index, reason, list(event.entity_ids),
                                       self.trial_running))

    def advance(self, commands: dict[int, tuple[float, float]],
                requests: dict[int, list[tuple[int, tuple[int, ...]]]]) -> TickFrame | None:
        """Apply the tick's commands, step, and return the next frame (None once the run is over)."""
        if self.finished:
            return None
        events: list[TrialEventFrame] = []
        if self.trial_running:
            self._apply(commands, requests)
            self.world.step(self.substeps * self.world.physics_dt)
            self.sim_seconds += self.substeps * self.world.physics_dt
            elapsed = self.world.time - self.world.trial_start
            if self.world.all_delivered():
                events.append(self._end_trial(True))
            elif elapsed >= self.trial_timeout or not self.world.active_ids():
                events.append(self._end_trial(False))
        elif self.trials and self.trial_index + 1 >= self.trials or not self.world.active_ids():
            self.finished = True
            return None
        else:
            # One tick passes between trials, so every message of the new trial has a later stamp
            # than the closing tick's: a robot cannot mistake the old field for the new one.
            self.world.pass_time(self.substeps)
            self.trial_index += 1
            events.append(self._begin_trial())
        self.tick += 1
        return self._frame(*events)

    def _apply(self, commands, requests) -> None:
        for rid in self.world.active_ids():
            self.world.set_command(rid, *commands.get(rid, (0.0, 0.0)))
            for command, entity_ids in requests.get(rid, ()):
                if command == GRIP:
                    result = self.world.request_grip(rid, list(entity_ids))
                elif command == RELEASE:
                    result = self.world.request_release(rid)
                elif command == PUSH_START:
                    result = self.world.request_push_start(rid, entity_ids[0] if entity_ids else 0)
                elif command == PUSH_END:
                    result = self.world.request_push_end(rid)
                else:
                    continue
                if result is not None:
                    self.rejections += 1
                    self.rejection_log.append(result)

    def _begin_trial(self) -> TrialEventFrame:
        self.world.reset(self.placement, start_poses(self.scenario))
        for rid in sorted(self._lost):
            self.world.stop_robot(rid, "lost earlier in the experiment")
        self.trial_running = True
        self.rejections = 0
        return TrialEventFrame(EVENT_START, self.trial_index, self.world.trial_start, 0.0, False,
                               self.world.active_ids())

    def _end_trial(self, completed: bool) -> TrialEventFrame:
        start = self.world.trial_start
        completion = (self.world.last_delivery if completed else self.world.time) - start
        views = self.world.entity_views()
        self.records.append(TrialRecord(
            self.trial_index, completed, completion, start,
            {rid: self.world.distance_travelled(rid) for rid in self.world.robots},
            self.world.active_robot_ids(), self.rejections, sum(1 for e in views if e.state == DELIVERED),
            len(views)))
        self.trial_running = False
        return TrialEventFrame(EVENT_END, self.trial_index, start, completion, completed,
                               self.world.active_ids())

    def check(self) -> None:
        """Raise InvariantViolation (invariant, trial, tick) when the world breaks a physical invariant."""
        found = first_violation(self.world)
        if found is not None:
            raise InvariantViolation(found[0], self.trial_index, self.tick, self.world.time, found[1])

    def _frame(self, *events: TrialEventFrame) -> TickFrame:
        if self.check_invariants:
            self.check()
        stamp = self.stamp_ns
        active = self.world.active_ids()
        pushing = any(self.world.pushing(rid) for rid in active)
        changed = self.world.version != self._sent_version or (
            pushing and stamp - self._entities_stamp >= self.entities_period_ns)
        if changed:
            self._sent_version = self.world.version
            self._entities = tuple(self.world.entity_views())
            self._entities_stamp = stamp
        return TickFrame(self.tick, stamp, self.trial_index, self.trial_running, active,
                         {rid: self.world.robot_pose(rid) for rid in active}, self._entities, self._entities_stamp,
                         changed, tuple(events))
