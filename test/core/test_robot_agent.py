"""RobotAgent: the trainer's rules one decision at a time, as the ROS robot node uses them."""

import math
from pathlib import Path

import numpy as np
import pytest

from social_foraging.core.actions import ACTION_NAMES
from social_foraging.core.intent_estimate import IntentEstimator
from social_foraging.core.robot_agent import ENTITY_CARRIED, ENTITY_CLUSTERED, ENTITY_SINGLE, RobotAgent
from social_foraging.core.trainer import Condition, q_floor
from social_foraging.scenario_file import load_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "config" / "scenarios"
ENTITIES = np.array([[3.0, 0.0], [6.0, 0.0], [0.0, -4.0], [0.0, -4.2], [-8.0, 8.0]])
STATES = np.array([ENTITY_SINGLE, ENTITY_SINGLE, ENTITY_CLUSTERED, ENTITY_CLUSTERED, ENTITY_CARRIED])
PARTNER = np.array([-1, -1, 3, 2, -1])


@pytest.fixture(scope="module")
def scenario():
    return load_scenario(SCENARIOS / "scenario_2.yaml")


def decide(agent, rng, now, filtered=None, my_xy=(1.5, 0.0)):
    return agent.decide(entity_xy=ENTITIES, entity_state=STATES, partner=PARTNER, my_xy=my_xy,
                        leader_xy=(0.0, -1.5), filtered=np.zeros(5, bool) if filtered is None else filtered,
                        active_p2=3, active_s_p1=2, higher_rank_competing=True, trial_index=5000, rng=rng, now=now)


def test_decision_targets_and_learning(scenario):
    agent = RobotAgent(scenario, 3, Condition.social_default())  # a P2 robot with leader robot 1
    rng = np.random.default_rng(0)
    decision = decide(agent, rng, 0.0)
    assert decision.role == 0 and decision.abstract_state == (2, 1, 3, 2, True)
    assert decision.state_index == agent.encoding.index(2, 1, 3, 2, True)
    name = ACTION_NAMES[decision.action]
    expected = {"pick_single_closest_to_home": (0, -1), "pick_single_closest_to_me": (0, -1),
                "pick_single_closest_to_leader": (0, -1), "pick_cluster_closest_to_home": (2, 3),
                "pick_cluster_closest_to_me": (2, 3), "pick_cluster_closest_to_leader": (2, 3)}
    assert decision.targets == expected[name]
    reward = agent.end_action(30.0, completed=True)
    assert reward < 0
    decide(agent, rng, 30.0)
    assert agent.path_learner.q[decision.state_index, decision.action] > q_floor(scenario)
    assert agent.path_learner.eta[decision.state_index, decision.action] == 5000
    with pytest.raises(RuntimeError):
        decide(agent, rng, 31.0)


def test_filter_and_give_way_use_the_intent_estimate(scenario):
    agent = RobotAgent(scenario, 5, Condition.social_default())  # rank 4: robots 1, 4, 2 are superiors
    assert sorted(agent.higher_ranked_ids()) == [1, 2, 4]
    estimator = IntentEstimator(max_cross=0.35)
    for step in range(6):  # robot 1 drives from home straight at entity 1 (through entity 0's line)
        estimator.observe(1, 0.1 * step, 0.5 + 0.05 * step, 0.3, 0.0)
    filtered = agent.filtered_by_superiors(estimator, ENTITIES, STATES, PARTNER, 0.5)
    assert filtered.sum() == 1 and not filtered[4]
    assert agent.must_give_way(estimator, (int(np.flatnonzero(filtered)[0]), -1), ENTITIES, STATES, 0.5)
    assert not agent.must_give_way(estimator, (2, 3), ENTITIES, STATES, 0.5)
    no_filter = RobotAgent(scenario, 5, Condition.non_social())
    assert not no_filter.filtered_by_superiors(estimator, ENTITIES, STATES, PARTNER, 0.5).any()


def test_everything_filtered_means_wait(scenario):
    agent = RobotAgent(scenario, 4, Condition.social_default())
    decision = decide(agent, np.random.default_rng(1), 0.0, filtered=np.ones(5, bool))
    assert decision.role == -1 and decision.filtered_by_higher_rank


def test_sweeper_role_probabilities(scenario):
    agent = RobotAgent(scenario, 4, Condition.social_default())  # S_P1, sweeper standing 4.1 vs picker 2.9
    decision = decide(agent, np.random.default_rng(2), 0.0)
    assert decision.role_probabilities.sum() == pytest.approx(1.0)
    np.testing.assert_allclose(decision.role_probabilities, [2.9 / 7.0, 4.1 / 7.0])
    if decision.role == 1:
        assert decision.targets[0] in (0, 1) and decision.targets[1] in (0, 1)
    assert not math.isnan(decision.temperature)
