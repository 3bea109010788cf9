"""Both environments pass PettingZoo's AEC API test, Parallel API test and seed test."""

from __future__ import annotations

import pytest
from pettingzoo.test import api_test, parallel_api_test, seed_test

from social_foraging.envs import foraging_v0, physical_v0

# PettingZoo suggests Box or Discrete observations; ours is the Dict its own masked environments use.
pytestmark = pytest.mark.filterwarnings("ignore:Observation")
ENVIRONMENTS = pytest.mark.parametrize("module", [foraging_v0, physical_v0], ids=["foraging_v0", "physical_v0"])


@ENVIRONMENTS
def test_aec_api(module):
    env = module.env(seed=3)
    api_test(env, num_cycles=1000)
    assert env.possible_agents == [f"robot_{i}" for i in range(1, 6)]      # scenario 2's five robots


@ENVIRONMENTS
def test_parallel_api(module):
    env = module.parallel_env(seed=3)
    parallel_api_test(env, num_cycles=1000)
    assert env.possible_agents == [f"robot_{i}" for i in range(1, 6)]


@ENVIRONMENTS
def test_seed_determinism(module):
    seed_test(lambda: module.env(seed=2, scenario="scenario_1"), num_cycles=500)
