"""Abstract simulator and trainer: conservation, determinism, fast == plain, condition effects."""

from pathlib import Path

import numpy as np
import pytest

from social_foraging.core.scenario import place_entities
from social_foraging.core.trainer import COMPONENTS, Condition, run_experiment, start_positions
from social_foraging.scenario_file import load_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "config" / "scenarios"


@pytest.fixture(scope="module")
def scenario2():
    return load_scenario(SCENARIOS / "scenario_2.yaml")


@pytest.fixture(scope="module")
def placement2(scenario2):
    return place_entities(scenario2, np.random.default_rng(11))


def test_placement_respects_field_home_and_spacing(scenario2):
    positions = place_entities(scenario2, np.random.default_rng(0))
    assert positions.shape == (20, 2)
    assert np.all(np.abs(positions) <= 10.0)
    assert np.all(np.hypot(*positions.T) >= scenario2.field.home_radius)
    d = np.hypot(*(positions[:, None, :] - positions[None, :, :]).transpose(2, 0, 1))
    assert d[np.triu_indices(20, 1)].min() >= scenario2.entities.min_spacing
    np.testing.assert_array_equal(positions, place_entities(scenario2, np.random.default_rng(0)))


@pytest.mark.parametrize("condition", [Condition.social_default(), Condition.non_social()], ids=lambda c: c.label)
def test_every_entity_delivered_once(scenario2, placement2, condition):
    result = run_experiment(scenario2, condition, placement2, 3, np.random.default_rng(5))
    deliveries = result.last_trial_deliveries
    np.testing.assert_array_equal(deliveries[:, 0], np.ones(20))
    assert result.completion_time[-1] == pytest.approx(deliveries[:, 1].max())
    assert set(deliveries[:, 2].astype(int)) <= set(range(5))
    # A delivery cannot happen before the fastest possible round trip to that entity.
    gap = np.hypot(*placement2.T) - 1.5  # robots start on, and deliver to, the home rim
    fastest = gap / 0.6 + 1.5 + gap / 0.5 + 1.0  # best speeds and handling times of the two types
    assert np.all(deliveries[:, 1] >= fastest - 1e-9)
    assert np.all(result.completion_time > 0)


def test_same_seed_same_results_and_different_seed_differs(scenario2, placement2):
    a = run_experiment(scenario2, Condition.social_default(), placement2, 50, np.random.default_rng(9))
    b = run_experiment(scenario2, Condition.social_default(), placement2, 50, np.random.default_rng(9))
    c = run_experiment(scenario2, Condition.social_default(), placement2, 50, np.random.default_rng(10))
    for name in ("completion_time", "min_value", "distinct_states", "q_path", "q_role", "eta", "role_counts"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert not np.array_equal(a.completion_time, c.completion_time)


@pytest.mark.parametrize("scenario_number", [1, 3])
@pytest.mark.parametrize("condition", [Condition.social_default(), Condition.non_social(),
                                       Condition.without("optimistic_update")], ids=lambda c: c.label)
def test_fast_and_plain_agree_trial_by_trial(scenario_number, condition):
    scenario = load_scenario(SCENARIOS / f"scenario_{scenario_number}.yaml")
    placement = place_entities(scenario, np.random.default_rng(4))
    fast = run_experiment(scenario, condition, placement, 12, np.random.default_rng(21), fast=True)
    plain = run_experiment(scenario, condition, placement, 12, np.random.default_rng(21), fast=False)
    for name in ("completion_time", "distinct_states", "distinct_state_actions", "min_value", "conflicts_avoided",
                 "aborted_actions", "role_counts", "action_counts", "q_role", "q_path", "eta", "last_trial_deliveries"):
        np.testing.assert_array_equal(getattr(fast, name), getattr(plain, name), err_msg=name)


def test_outputs_are_consistent(scenario2, placement2):
    result = run_experiment(scenario2, Condition.social_default(), placement2, 200, np.random.default_rng(2))
    assert np.all(np.diff(result.distinct_states) >= 0)
    assert np.all(result.distinct_state_actions >= result.distinct_states)
    assert np.all(result.min_value < 0)  # rewards are non-positive
    assert result.role_counts.shape == (200, 5, 2)
    assert result.role_counts[:, :3, 1].sum() == 0  # P2 robots never sweep
    assert result.role_counts[:, 3:, :].sum() > 0
    assert result.conflicts_avoided.sum() > 0


def test_non_social_has_no_social_effects(scenario2, placement2):
    result = run_experiment(scenario2, Condition.non_social(), placement2, 100, np.random.default_rng(2))
    assert result.conflicts_avoided.sum() == 0
    assert np.all(result.q_path[:, :, [2, 5]] == result.q_path.min())  # no leader actions taken
    # mu is always 0: only even state indices (mu is the lowest digit) are ever visited
    touched = np.flatnonzero((result.q_path > result.q_path.min()).any(axis=(0, 2)))
    assert len(touched) and np.all(touched % 2 == 0)


def test_filtering_reduces_aborts(scenario2, placement2):
    social = run_experiment(scenario2, Condition.social_default(), placement2, 300, np.random.default_rng(3))
    without = run_experiment(scenario2, Condition.without("filtering"), placement2, 300, np.random.default_rng(3))
    assert social.aborted_actions.mean() < 0.7 * without.aborted_actions.mean()


def test_condition_factories():
    assert all(getattr(Condition.social_default(), c) for c in COMPONENTS)
    assert not any(getattr(Condition.non_social(), c) for c in COMPONENTS)
    ablation = Condition.without("filtering")
    assert not ablation.filtering and ablation.social and ablation.optimistic_update
    assert ablation.label == "social_without_filtering"
    with pytest.raises(ValueError):
        Condition.without("telepathy")


def test_start_positions_on_home_rim(scenario2):
    starts = start_positions(scenario2)
    np.testing.assert_allclose(np.hypot(*starts.T), scenario2.field.home_radius)


def test_completion_time_on_tables_acts_on_copies_of_learned_tables(scenario2, placement2):
    from social_foraging.core.trainer import completion_time_on_tables
    condition = Condition.social_default()
    learned = run_experiment(scenario2, condition, placement2, 300, np.random.default_rng(4))
    tables = [learned.q_role.copy(), learned.q_path.copy(), learned.eta.copy()]
    def times_on(tables):
        return [completion_time_on_tables(scenario2, condition, placement2, *tables, 300, np.random.default_rng([9, k]))
                for k in range(4)]

    times = times_on(tables)
    for before, after in zip((learned.q_role, learned.q_path, learned.eta), tables):
        assert np.array_equal(before, after), "the tables must not change"
    assert times == times_on(tables)
    assert all(t > 0 for t in times)
    # Acting greedily on learned tables beats the mean first trial of learning from scratch.
    assert np.mean(times) <= learned.completion_time[:20].mean() * 1.05
