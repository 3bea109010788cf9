"""Agents sharing their pose histories (``core.learners.SharedPoses``) act exactly as agents keeping their own."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from social_foraging.core.learners import IntentEstimator, SharedPoses
from social_foraging.robot.agent import RobotAgent
from social_foraging.scenario_file import load_scenario
from social_foraging.core.scenario import experiment_placement
from team_outputs import team_outputs

SCENARIOS = Path(__file__).resolve().parents[2] / "config" / "scenarios"


def _team_outputs(scenario, placement, shared: SharedPoses | None, ticks: int) -> list:
    """Every robot's command and requests at every tick of a team of fresh (exploring) agents."""
    agents = {robot.id: RobotAgent(scenario, robot.id, np.random.default_rng([4, robot.id]), learn=False,
                                   shared_poses=shared)
              for robot in scenario.robots}
    return team_outputs(scenario, placement, agents, 2, ticks)


@pytest.mark.parametrize("name", ["team_20.yaml", "scenario_2.yaml"])
def test_a_team_sharing_its_pose_histories_gives_the_same_commands_tick_by_tick(name):
    scenario = load_scenario(SCENARIOS / name)
    placement = experiment_placement(scenario, 4)
    own = _team_outputs(scenario, placement, None, 700)
    shared = _team_outputs(scenario, placement, SharedPoses(), 700)
    assert own == shared


@settings(max_examples=150, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 2), st.floats(0.05, 0.6), st.booleans()), min_size=1, max_size=40),
       st.integers(0, 2 ** 32 - 1))
def test_a_shared_heading_is_the_one_an_agents_own_history_gives(steps, seed):
    """Ticks (trial, time step, robot 2 seen; time rises within a trial), as an agent records them: its own estimator forgets every robot
    when the trial changes and records its superiors (robots 1 and 2); the shared one records everyone once."""
    rng = np.random.default_rng(seed)
    own, shared = IntentEstimator(), SharedPoses()
    mine = IntentEstimator(shared=shared)
    trial, now = steps[0][0], 0.0
    for new_trial, step, seen in steps:
        if new_trial != trial:
            trial, now = new_trial, 0.0
            for rid in (1, 2, 3):
                own.forget(rid)
        now += step
        poses = {1: tuple(rng.uniform(-3, 3, 3)), 3: tuple(rng.uniform(-3, 3, 3))}
        if seen:
            poses[2] = tuple(rng.uniform(-3, 3, 3))
        own.observe_poses(now, poses, frozenset({1, 2}))
        shared.record(trial, now, poses)
        shared.record(trial, now, poses)          # a second agent of the same tick: nothing more
        for rid in (1, 2):
            assert mine.heading(rid, now) == own.heading(rid, now)
    assert mine.heading(3, now) is not None      # the shared history holds every robot seen
