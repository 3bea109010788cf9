"""The physical team without ROS (world sequencer + robot agents): completes trials, matches the
abstract simulator within 25 %, replays exactly, survives the loss of a robot."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from social_foraging.core.policy_table import tables_from_result
from social_foraging.core.trainer import Condition, run_experiment
from social_foraging.team.in_process import observation, run_local_team
from social_foraging.robot.agent import RobotAgent
from social_foraging.core.scenario import experiment_placement
from social_foraging.scenario_file import load_scenario
from social_foraging.team.report import predict_completion
from social_foraging.world.physics_world import DELIVERED
from social_foraging.world.sequencer import WorldSequencer
from team_outputs import team_outputs

SCENARIOS = Path(__file__).resolve().parents[2] / "config" / "scenarios"
CONDITION = Condition.social_default()


def trained_team(scenario, seed: int, trials: int = 10000):
    placement = experiment_placement(scenario, seed)
    tables = tables_from_result(scenario, CONDITION, run_experiment(scenario, CONDITION, placement, trials,
                                                                     np.random.default_rng(seed)))
    offset = tables.next_trial_index

    def agents():
        return {robot.id: RobotAgent(scenario, robot.id, np.random.default_rng([seed, robot.id]), CONDITION,
                                     learn=False, trial_offset=offset, table=tables.robot(robot.id))
                for robot in scenario.robots}
    return placement, tables, offset, agents


@pytest.fixture(scope="module")
def scenario_2():
    return load_scenario(SCENARIOS / "scenario_2.yaml")


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_physical_completion_time_within_25_percent_of_the_abstract_prediction(scenario_2, seed):
    placement, tables, offset, agents = trained_team(scenario_2, seed)
    run = run_local_team(scenario_2, placement, agents(), 1)
    record = run.records[0]
    assert record.completed and record.delivered == scenario_2.entities.count
    predicted = predict_completion(scenario_2, CONDITION, placement, tables, offset, False, seed)
    assert abs(record.completion_time - predicted) <= 0.25 * predicted, (record.completion_time, predicted)


def test_same_seed_same_trials(scenario_2):
    placement, _, _, agents = trained_team(scenario_2, 3, trials=500)
    first = run_local_team(scenario_2, placement, agents(), 2)
    second = run_local_team(scenario_2, placement, agents(), 2)
    assert [r.completion_time for r in first.records] == [r.completion_time for r in second.records]
    assert [r.distance for r in first.records] == [r.distance for r in second.records]
    assert [a.tallies[0].roles for a in first.agents.values()] == [a.tallies[0].roles for a in second.agents.values()]


def test_team_finishes_without_a_robot_lost_mid_trial(scenario_2):
    placement, _, _, agents = trained_team(scenario_2, 0, trials=500)
    team = agents()
    sequencer = WorldSequencer(scenario_2, placement, 2)
    frame = sequencer.begin()
    seen_active = set()
    while frame is not None:
        obs = observation(frame)
        if frame.trial_index == 0 and frame.stamp_ns == 30 * 10 ** 9:
            sequencer.stop_robot(1, "test: robot 1 lost")     # a P2, probably carrying something
        if frame.stamp_ns > 30 * 10 ** 9:
            seen_active.add(frame.active_ids)
        commands, requests = {}, {}
        for rid in frame.active_ids:
            out = team[rid].step(obs)
            commands[rid] = (out.linear, out.angular)
            requests[rid] = out.gripper
        frame = sequencer.advance(commands, requests)
    assert seen_active == {(2, 3, 4, 5)}
    assert [r.completed for r in sequencer.records] == [True, True]
    assert all(r.active_robot_ids == [2, 3, 4, 5] for r in sequencer.records)
    assert sequencer.faults[0].robot_id == 1
    assert all(e.state == DELIVERED for e in sequencer.world.entity_views())


@pytest.mark.parametrize("name", ["scenario_2", "team_10", "team_20", "team_50"])
def test_parking_slots_leave_room_for_a_carrier_to_reach_home(name):
    """Idle robots park on a ring around home, one slot each; neighbouring slots leave at least two of the
    widest robot's diameters free. At 50 robots a ring 1 m outside the disc left a quarter diameter: the
    idle team fenced home in and the last carriers turned in place until the trial timed out."""
    scenario = load_scenario(SCENARIOS / f"{name}.yaml")
    widest = 2.0 * max(kind.radius for kind in scenario.robot_types.values())
    agents = [RobotAgent(scenario, robot.id, np.random.default_rng(0), CONDITION, learn=False)
              for robot in scenario.robots]
    radius = agents[0].park_radius
    assert all(agent.park_radius == radius for agent in agents)
    field = scenario.field
    assert field.home_radius + 1.0 <= radius <= min(field.width, field.height) / 2.0 - widest
    gap = 2.0 * radius * np.sin(np.pi / scenario.n_robots) - widest       # chord between neighbours, minus a robot
    assert scenario.n_robots == 1 or gap >= 2.0 * widest * 0.99, (name, radius, gap)


class _AlwaysDeciding(RobotAgent):
    """An agent that works out the whole decision at every idle tick, as before ``_no_role_possible``."""

    def _no_role_possible(self, obs, view) -> bool:
        return False


class _CountingSkips(RobotAgent):
    """An agent that counts the decisions it skipped."""

    skips = 0

    def _no_role_possible(self, obs, view) -> bool:
        found = super()._no_role_possible(obs, view)
        _CountingSkips.skips += found
        return found


def test_an_idle_robot_that_skips_a_decision_with_no_role_possible_acts_as_one_that_decides(scenario_2):
    """Two whole trials of exploring agents, command by command: the end of a trial leaves robots that can pick
    only singles beside clusters (a skip that ignored the clusters made them park instead)."""
    scenario = scenario_2
    placement = experiment_placement(scenario, 5)

    def outputs(kind):
        agents = {robot.id: kind(scenario, robot.id, np.random.default_rng([5, robot.id]), CONDITION, learn=False)
                  for robot in scenario.robots}
        return team_outputs(scenario, placement, agents, 2, None)

    _CountingSkips.skips = 0
    assert outputs(_CountingSkips) == outputs(_AlwaysDeciding)
    assert _CountingSkips.skips > 0      # robots met lists with nothing they could do: the shortcut was taken
