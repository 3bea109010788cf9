"""The abstract simulator under partial observability: robots act on what they have seen, trials end, and the
plain and compiled kernels agree draw for draw."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from social_foraging.core import abstract_sim as sim
from social_foraging.core.scenario import ObservationSpec, experiment_placement
from social_foraging.core.trainer import Condition, run_experiment
from social_foraging.envs.foraging_v0 import AbstractTask
from social_foraging.resources import shipped_scenario
from social_foraging.scenario_file import load_scenario

SCENARIO = load_scenario(shipped_scenario("scenario_2"))


def observed(spec: ObservationSpec):
    return dataclasses.replace(SCENARIO, observation=spec)


def fields(result) -> list[np.ndarray]:
    return [result.completion_time, result.robot_state_actions, result.role_counts, result.action_counts,
            result.last_trial_deliveries, result.aborted_actions]


def test_plain_and_compiled_simulators_agree_under_noise_and_limited_range():
    scenario = observed(ObservationSpec(4.0, 6.0, 0.2, True))
    placement = experiment_placement(scenario, 2)
    runs = [run_experiment(scenario, Condition.social_default(), placement, 3, np.random.default_rng(5),
                           fast=fast, observation_seed=8) for fast in (False, True)]
    assert all(np.array_equal(a, b) for a, b in zip(fields(runs[0]), fields(runs[1])))


def test_the_noise_streams_are_the_robots_own():
    scenario = observed(ObservationSpec(math.inf, math.inf, 0.3, True))
    placement = experiment_placement(scenario, 2)
    results = [run_experiment(scenario, Condition.social_default(), placement, 5, np.random.default_rng(5),
                              observation_seed=seed).completion_time for seed in (1, 1, 2)]
    assert np.array_equal(results[0], results[1]) and not np.array_equal(results[0], results[2])


def test_a_robot_only_ever_heads_for_an_entity_it_has_seen():
    scenario = observed(ObservationSpec(3.0, 3.0, 0.1, True))
    task = AbstractTask(scenario, Condition.social_default(), timeout=20_000.0, observation_seed=4)
    rng = np.random.default_rng(0)
    decider = task.reset(experiment_placement(scenario, 3))
    targets = 0
    while decider >= 0:
        mask = task.action_mask
        choice = int(rng.choice(np.flatnonzero(mask))) if mask.any() else sim.WAIT_ACTION
        decider_index = decider
        decider = task.choose(choice)
        rs_i = task.rs_i
        if choice != sim.WAIT_ACTION and rs_i[decider_index, sim.I_PHASE] == sim.APPROACH:
            known = task.state[14][decider_index]
            assert known[rs_i[decider_index, sim.I_T1]], "heads for an entity it does not know of"
            targets += 1
    assert decider == -1 and targets > 0           # the trial ended with every entity home


@settings(max_examples=12, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(entity_range=st.sampled_from([1.0, 2.0, 3.5, 8.0, math.inf]),
       robot_range=st.sampled_from([0.0, 1.0, 4.0, math.inf]),
       pose_noise=st.sampled_from([0.0, 0.05, 0.3, 1.0]), memory=st.booleans(),
       social=st.booleans(), seed=st.integers(0, 50))
def test_every_trial_ends_with_each_entity_delivered_once(entity_range, robot_range, pose_noise, memory, social,
                                                         seed):
    spec = ObservationSpec(entity_range, robot_range, pose_noise, memory)
    scenario = observed(spec) if not spec.full else SCENARIO
    condition = Condition.social_default() if social else Condition.non_social()
    result = run_experiment(scenario, condition, experiment_placement(scenario, seed), 3,
                            np.random.default_rng(seed), observation_seed=seed)
    deliveries = result.last_trial_deliveries
    assert np.all(deliveries[:, 0] == 1.0)                                # each entity home exactly once
    assert np.all(np.isfinite(result.completion_time)) and np.all(result.completion_time > 0)
    assert math.isclose(deliveries[:, 1].max(), result.completion_time[-1])
    assert np.all(np.diff(result.robot_state_actions) >= 0)               # table entries only grow
