"""foraging_v0: the trainer's trials through the environment, its episodes, placement, rendering, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from pettingzoo.test import api_test

from social_foraging.core.learners import tables_equal
from social_foraging.core.scenario import place_entities
from social_foraging.core.trainer import Condition, run_experiment
from social_foraging.envs import foraging_v0
from social_foraging.envs.arguments import EnvArgumentError
from social_foraging.envs.policies import GreedyClosestPolicy, PaperLearners, RandomPolicy, run_trial
from social_foraging.envs.spaces import WAIT

# PettingZoo suggests Box or Discrete observations; ours is the Dict its own masked environments use.
pytestmark = pytest.mark.filterwarnings("ignore:Observation")


def test_api_with_positions_and_non_social():
    api_test(foraging_v0.env(scenario="scenario_1", condition="non_social", positions=True, seed=1), num_cycles=300)


@pytest.mark.parametrize("scenario", ["scenario_1", "scenario_2", "scenario_3"])
@pytest.mark.parametrize("condition", ["social", "non_social"])
def test_paper_learners_through_the_env_give_the_trainers_trials(scenario, condition):
    env = foraging_v0.raw_env(scenario=scenario, condition=condition)
    core_condition = Condition.social_default() if condition == "social" else Condition.non_social()
    placement = place_entities(env.scenario, np.random.default_rng(11))
    trials = 60
    trained = run_experiment(env.scenario, core_condition, placement, trials, np.random.default_rng(5))
    learners = PaperLearners(env.scenario, core_condition, np.random.default_rng(5))
    outcomes = [run_trial(env, learners, options={"placement": placement}) for _ in range(trials)]
    assert all(outcome.completed for outcome in outcomes)
    np.testing.assert_array_equal([outcome.time for outcome in outcomes], trained.completion_time)
    assert tables_equal(learners.tables, trained.tables)
    assert learners.counters[0] == trained.distinct_states[-1]


def test_an_agent_acts_when_its_episode_ends_and_is_rewarded_by_its_duration():
    env = foraging_v0.raw_env(scenario="scenario_1", seed=4)
    env.reset()
    last_time = {}
    turns = 0
    for agent in env.agent_iter():
        obs, reward, terminated, truncated, info = env.last()
        if terminated or truncated:
            env.step(None)
            continue
        turns += 1
        if agent in last_time:
            # The reward is the negated duration of the agent's last action (the leader factor only shrinks it).
            assert -(info["time"] - last_time[agent]) - 1e-9 <= reward <= 0.0
        last_time[agent] = info["time"]
        mask = obs["action_mask"]
        assert mask[WAIT] == (not mask[:WAIT].any())
        env.step(GreedyClosestPolicy().act(0, obs, reward, info))
    assert turns > env.scenario.entities.count / 2


def test_terminated_at_the_trials_end_and_truncated_at_the_timeout():
    complete = run_trial(foraging_v0.raw_env(seed=1), RandomPolicy(np.random.default_rng(0)))
    assert complete.completed
    cut = run_trial(foraging_v0.raw_env(seed=1, timeout=20.0), RandomPolicy(np.random.default_rng(0)))
    assert not cut.completed and cut.time == 20.0 < complete.time


class WaitCounter(GreedyClosestPolicy):
    """Greedy, counting the decisions where only ``wait`` is available while singles lie on the field."""

    waits = 0

    def act(self, i, obs, reward, info):
        self.waits += int(obs["action_mask"][WAIT] and obs["observation"][0] > 0)
        return super().act(i, obs, reward, info)


def test_eq9_filtering_shows_in_the_mask_only_in_the_social_condition():
    def filtered_choices(condition):
        env = foraging_v0.raw_env(condition=condition)
        policy = WaitCounter()
        for seed in range(5):
            run_trial(env, policy, seed=seed)
        return policy.waits
    # Every robot can pick a single: waiting while singles lie on the field means eq. 9 filtered them all out.
    assert filtered_choices("social") > 0
    assert filtered_choices("non_social") == 0


def test_reset_placement_rules():
    env = foraging_v0.raw_env(positions=True, seed=7)
    env.reset()
    first = env.observe(env.agent_selection)["entities"][:, :2].copy()
    env.reset()
    assert np.array_equal(env.observe(env.agent_selection)["entities"][:, :2], first)   # kept without a seed
    env.reset(seed=8)
    assert not np.array_equal(env.observe(env.agent_selection)["entities"][:, :2], first)
    placement = place_entities(env.scenario, np.random.default_rng(7))
    env.reset(options={"placement": placement})
    np.testing.assert_allclose(env.observe(env.agent_selection)["entities"][:, :2], placement, rtol=1e-6)


def test_render_draws_the_field():
    env = foraging_v0.raw_env(render_mode="rgb_array", seed=1)
    env.reset()
    image = env.render()
    assert image.dtype == np.uint8 and image.shape == (400, 400, 3)
    assert len(np.unique(image.reshape(-1, 3), axis=0)) >= 4     # background, home, entities, robots
    assert foraging_v0.raw_env(seed=1).render() is None


@pytest.mark.parametrize("kwargs, field", [
    ({"scenario": "scenario_9"}, "scenario"),
    ({"scenario": "/nonexistent/file.yaml"}, "scenario"),
    ({"condition": "antisocial"}, "condition"),
    ({"render_mode": "human"}, "render_mode"),
    ({"timeout": -1}, "timeout"),
])
def test_bad_arguments_give_one_clear_error(kwargs, field):
    with pytest.raises(EnvArgumentError) as error:
        foraging_v0.parallel_env(**kwargs)
    message = str(error.value)
    assert message.startswith(f"foraging_v0: {field}: ") and "\n" not in message


def test_an_action_outside_the_mask_is_refused():
    env = foraging_v0.env(seed=1)
    env.reset()
    agent = env.agent_selection
    mask = env.observe(agent)["action_mask"]
    refused = int(np.flatnonzero(mask == 0)[0])
    with pytest.raises(EnvArgumentError, match=rf"^foraging_v0: {agent}: action {refused} \(.*\) is not available now"):
        env.step(refused)
    with pytest.raises(EnvArgumentError, match=r"action must be an integer 0-8"):
        env.step(12)
    par = foraging_v0.parallel_env(seed=1)
    obs, _ = par.reset()
    decider = next(a for a in par.agents if obs[a]["action_mask"][:WAIT].any())
    others = [a for a in par.agents if a != decider]
    with pytest.raises(EnvArgumentError, match="is not available now"):
        par.step({decider: int(np.flatnonzero(obs[decider]["action_mask"])[0]), others[0]: 0})
