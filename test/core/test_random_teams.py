"""Teams of any size: over random valid scenarios (1-50 robots of both types in any mix, 1-200
entities, random ranks, affiliations and kinship) both conditions train without deadlock or error,
every trial delivers every entity exactly once, and the learned tables hold only visited states.

Hypothesis runs derandomized (the same examples every run), so the suite stays deterministic.
"""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from social_foraging.core.abstract_state import state_encoding
from social_foraging.core.scenario import place_entities
from social_foraging.core.trainer import Condition, run_experiment
from social_foraging.experiments.random_scenarios import random_scenario

SETTINGS = settings(derandomize=True, deadline=None, database=None, max_examples=30,
                    suppress_health_check=[HealthCheck.too_slow])


@st.composite
def teams(draw, robots=(1, 50), entities=(1, 200)):
    m = draw(st.integers(*robots))
    n = draw(st.integers(*entities))
    seed = draw(st.integers(0, 2 ** 32 - 1))
    rng = np.random.default_rng(seed)
    scenario = random_scenario(rng, robots=(m, m), entities=(n, n))
    return scenario, place_entities(scenario, rng), seed


@SETTINGS
@given(teams())
def test_both_conditions_train_on_any_valid_team(team):
    scenario, placement, seed = team
    for condition in (Condition.social_default(), Condition.non_social()):
        result = run_experiment(scenario, condition, placement, 100, np.random.default_rng(seed))
        np.testing.assert_array_equal(result.last_trial_deliveries[:, 0], 1.0)   # every entity home once
        assert np.all(result.completion_time > 0) and np.all(np.isfinite(result.min_value))
        # Sparse tables: one row per state a robot decided in, never the dense eq. 6 index.
        assert result.robot_states[-1] == sum(len(t) for t in result.tables)
        assert result.distinct_states[-1] <= result.robot_states[-1] <= scenario.n_robots * result.decisions.sum()
        assert result.robot_states[-1] < scenario.n_robots * state_encoding(scenario).size


@SETTINGS
@given(teams(robots=(7, 50), entities=(20, 200)))
def test_large_social_teams_never_wait_with_work_left(team):
    """The deadlock of teams of 7+ (all robots yielding to superiors whose approaches had ended) is gone:
    every trial ends with every entity delivered, and decisions stay far below the simulator's cap."""
    scenario, placement, seed = team
    result = run_experiment(scenario, Condition.social_default(), placement, 100, np.random.default_rng(seed))
    np.testing.assert_array_equal(result.last_trial_deliveries[:, 0], 1.0)
    assert result.decisions.max() < 100 * scenario.entities.count
