"""The team without ROS: the world sequencer and every robot agent stepped in one process.

Same frames, same agents and the same tick rule as the ROS lockstep run (world_sim + robot nodes), so
it predicts that run exactly; tests and quick checks use it to study the physical layer fast.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from social_foraging.core.learners import SharedPoses
from social_foraging.core.policy_table import PolicyTables
from social_foraging.core.scenario import Scenario
from social_foraging.robot.pose_math import as_received
from social_foraging.robot.agent import Observation, RobotAgent, robot_noise
from social_foraging.world.sequencer import TickFrame, TrialRecord, WorldSequencer


@dataclass
class LocalRun:
    """Outcome of an in-process run."""

    records: list[TrialRecord]
    agents: dict[int, RobotAgent]
    ticks: int


def observation(frame: TickFrame) -> Observation:
    """What every robot observes of a frame (poses after the quaternion round trip, as over ROS)."""
    return Observation(frame.stamp_ns / 1e9, frame.trial_index, frame.trial_running, frame.active_ids,
                       {rid: as_received(*pose) for rid, pose in frame.poses.items()}, frame.entities)


def agents_acting_on(scenario: Scenario, tables: PolicyTables, seed: int) -> dict[int, RobotAgent]:
    """One non-learning agent per robot on its learned tables, seeded (seed, robot id) like the robot nodes,
    continuing the trial count where training ended; under partial observability each senses with its own
    noise generator of ``seed`` (``robot_noise``), as a robot node does."""
    agents = {}
    shared = SharedPoses()       # every agent is given the same observation each tick (drive_team)
    for robot in scenario.robots:
        agents[robot.id] = RobotAgent(scenario, robot.id, np.random.default_rng([seed, robot.id]), learn=False,
                                      trial_offset=tables.next_trial_index, table=tables.robot(robot.id),
                                      noise_rng=robot_noise(seed, robot.id, scenario.n_robots), shared_poses=shared)
    return agents


def drive_team(sequencer: WorldSequencer, agents: dict[int, RobotAgent], max_ticks: int | None = None,
               observer=None) -> int:
    """Step the sequencer's trials with the agents, tick by tick, as the ROS lockstep run does; the ticks run.

    The caller keeps the sequencer, so after an exception it can still say which trial and tick failed.
    ``observer(frame, outputs)``, if given, sees every frame with the agents' ``StepOutput`` per robot id.
    """
    frame = sequencer.begin()
    ticks = 0
    while frame is not None and (max_ticks is None or ticks < max_ticks):
        obs = observation(frame)
        outputs = {rid: agents[rid].step(obs) for rid in frame.active_ids}
        if observer is not None:
            observer(frame, outputs)
        frame = sequencer.advance({rid: (out.linear, out.angular) for rid, out in outputs.items()},
                                  {rid: out.gripper for rid, out in outputs.items()})
        ticks += 1
    return ticks


def run_local_team(scenario: Scenario, placement: np.ndarray, agents: dict[int, RobotAgent], trials: int,
                   control_period: float = 0.25, physics_dt: float = 0.05, trial_timeout: float = 3600.0,
                   max_ticks: int | None = None) -> LocalRun:
    """Run ``trials`` trials with the given agents (keyed by robot id) and return the records."""
    sequencer = WorldSequencer(scenario, placement, trials, control_period, physics_dt, trial_timeout)
    ticks = drive_team(sequencer, agents, max_ticks)
    return LocalRun(sequencer.records, agents, ticks)
