"""physical_v0: the same spaces as foraging_v0, its episodes on the pymunk world, timeout, rendering, bad input."""

from __future__ import annotations

import numpy as np
import pytest

from social_foraging.envs import foraging_v0, physical_v0
from social_foraging.envs.arguments import EnvArgumentError
from social_foraging.envs.policies import GreedyClosestPolicy, run_trial
from social_foraging.envs.spaces import WAIT

pytestmark = pytest.mark.filterwarnings("ignore:Observation")


def test_same_agents_and_spaces_as_the_abstract_task():
    physical = physical_v0.raw_env(positions=True)
    abstract = foraging_v0.raw_env(positions=True)
    assert physical.possible_agents == abstract.possible_agents == [f"robot_{k}" for k in range(1, 6)]
    for agent in physical.possible_agents:
        assert physical.observation_space(agent) == abstract.observation_space(agent)
        assert physical.action_space(agent) == abstract.action_space(agent)


def test_a_greedy_team_completes_a_trial_and_each_reward_is_a_duration():
    env = physical_v0.raw_env(scenario="scenario_1", seed=5)
    env.reset()
    last_time = {}
    rewards = []
    for agent in env.agent_iter():
        obs, reward, terminated, truncated, info = env.last()
        if terminated or truncated:
            assert terminated
            env.step(None)
            continue
        if agent in last_time:
            assert -(info["time"] - last_time[agent]) - 1e-6 <= reward < 0.0
            rewards.append(reward)
        last_time[agent] = info["time"]
        assert obs["action_mask"][WAIT] == (not obs["action_mask"][:WAIT].any())
        env.step(GreedyClosestPolicy().act(0, obs, reward, info))
    assert len(rewards) >= env.scenario.entities.count // 2
    record = env.task.sequencer.records[-1]
    assert record.completed and record.delivered == record.entities


def test_truncated_at_the_timeout():
    outcome = run_trial(physical_v0.raw_env(scenario="scenario_1", seed=5, timeout=30.0), GreedyClosestPolicy())
    assert not outcome.completed and outcome.time == pytest.approx(30.0, abs=0.25)


def test_render_draws_the_field():
    env = physical_v0.raw_env(render_mode="rgb_array", seed=1)
    env.reset()
    image = env.render()
    assert image.shape == (400, 400, 3) and len(np.unique(image.reshape(-1, 3), axis=0)) >= 4


@pytest.mark.parametrize("kwargs, field", [
    ({"scenario": "nope"}, "scenario"),
    ({"condition": "Social"}, "condition"),
    ({"control_period": 0}, "control_period"),
])
def test_bad_arguments_give_one_clear_error(kwargs, field):
    with pytest.raises(EnvArgumentError, match=rf"^physical_v0: {field}: [^\n]+$"):
        physical_v0.env(**kwargs)


def test_an_action_outside_the_mask_is_refused():
    env = physical_v0.env(seed=1)
    env.reset()
    agent = env.agent_selection
    refused = int(np.flatnonzero(env.observe(agent)["action_mask"] == 0)[0])
    with pytest.raises(EnvArgumentError, match=rf"^physical_v0: {agent}: action {refused} .* not available now"):
        env.step(refused)
