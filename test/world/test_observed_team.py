"""The physical team under partial observability (a scenario's ``observation:`` block), in process: a robot
acts only on entities it has seen, its search ends every trial, and the world's invariants hold."""

from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from social_foraging.core.scenario import experiment_placement, validate_scenario
from social_foraging.envs import physical_v0
from social_foraging.envs.spaces import WAIT
from social_foraging.robot.agent import STARTED, RobotAgent, robot_noise
from social_foraging.team.in_process import drive_team
from social_foraging.world.entity_view import CLUSTERED, SINGLE
from social_foraging.world.sequencer import WorldSequencer

SMALL = Path(__file__).resolve().parents[1] / "ros" / "fixtures" / "team_small.yaml"
RAW = yaml.safe_load(SMALL.read_text(encoding="utf-8"))
GRIP = 0


def observed(block: dict):
    raw = copy.deepcopy(RAW)
    raw["observation"] = block
    return validate_scenario(raw, "team_small with an observation block")


def fresh_team(scenario, seed: int) -> dict[int, RobotAgent]:
    """Non-learning agents on fresh tables (their choices are Boltzmann draws over equal values)."""
    return {robot.id: RobotAgent(scenario, robot.id, np.random.default_rng([seed, robot.id]), learn=False,
                                 noise_rng=robot_noise(seed, robot.id, scenario.n_robots))
            for robot in scenario.robots}


def run_one_trial(scenario, seed: int, observer=None):
    sequencer = WorldSequencer(scenario, experiment_placement(scenario, seed), 1, trial_timeout=2000.0,
                               check_invariants=True)
    drive_team(sequencer, fresh_team(scenario, seed), observer=observer)
    return sequencer.records[0]


def test_a_robot_acts_only_on_entities_it_has_seen():
    """Every target a robot starts an action on, and every entity it asks to grip, lay within its entity
    range (or grip reach) of its true pose at some tick before: computed here from the frames alone."""
    scenario = observed({"entity_range": 2.0, "robot_range": 3.0, "pose_noise": 0.1})
    seen_by = {robot.id: set() for robot in scenario.robots}
    never_seen_at_a_start = []

    def check(frame, outputs):
        for rid, (x, y, _) in frame.poses.items():
            for e in frame.entities:
                if e.state in (SINGLE, CLUSTERED) and math.hypot(e.x - x, e.y - y) <= 2.0:
                    seen_by[rid].add(e.entity_id)
        for rid, out in outputs.items():
            for record in out.actions:
                if record.status == STARTED:
                    assert set(record.target_ids) <= seen_by[rid], (rid, record, seen_by[rid])
                    lying = {e.entity_id for e in frame.entities if e.state in (SINGLE, CLUSTERED)}
                    never_seen_at_a_start.append(len(lying - seen_by[rid]))
            for command, ids in out.gripper:
                if command == GRIP:
                    assert set(ids) <= seen_by[rid], (rid, ids)

    for seed in (0, 1):
        record = run_one_trial(scenario, seed, check)
        assert record.completed and record.delivered == scenario.entities.count
    # The check had something to catch: robots chose while entities lay on the field they had not seen.
    assert max(never_seen_at_a_start) > 0


@settings(max_examples=int(__import__("os").environ.get("OT_EXAMPLES", 8)), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(entity_range=st.floats(1.0, 6.0) | st.just(math.inf),
       robot_range=st.floats(0.0, 8.0) | st.just(math.inf),
       pose_noise=st.sampled_from([0.0, 0.05, 0.3]),
       memory=st.booleans(), seed=st.integers(0, 50))
def test_every_trial_ends_whatever_the_robots_see(entity_range, robot_range, pose_noise, memory, seed):
    """No deadlock at any observation setting: the trial completes, and the world checked its invariants
    before every frame (``check_invariants=True``)."""
    scenario = observed({"entity_range": entity_range, "robot_range": robot_range, "pose_noise": pose_noise,
                         "memory": memory})
    record = run_one_trial(scenario, seed)
    assert record.completed and record.delivered == scenario.entities.count, record


def test_physical_env_observations_count_only_what_the_agent_sees():
    """physical_v0 on a scenario with a short entity range: a decision's g + 2c never exceeds what lies on
    the field, and at the first decisions some agent knows fewer entities than lie there; the trial ends."""
    scenario = observed({"entity_range": 1.5, "robot_range": 2.0})
    env = physical_v0.raw_env(scenario=scenario, seed=3)
    env.reset()
    knew_less = False
    for agent in env.agent_iter():
        obs, _, terminated, truncated, _ = env.last()
        if terminated or truncated:
            assert terminated
            env.step(None)
            continue
        singles, clusters = int(obs["observation"][0]), int(obs["observation"][1])
        lying = sum(e.state in (SINGLE, CLUSTERED) for e in env.task._frame.entities)
        assert singles + 2 * clusters <= lying
        knew_less = knew_less or singles + 2 * clusters < lying
        mask = obs["action_mask"]
        env.step(int(np.flatnonzero(mask[:WAIT])[0]) if mask[:WAIT].any() else WAIT)
    assert knew_less


@pytest.mark.parametrize("block", [{"pose_noise": 0.3}, {"entity_range": 2.0, "pose_noise": 0.1}])
def test_same_seed_same_trial_with_noise(block):
    scenario = observed(block)
    first, second = (run_one_trial(scenario, 4) for _ in range(2))
    assert first.completion_time == second.completion_time and first.distance == second.distance
