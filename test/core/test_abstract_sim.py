"""Abstract simulator and trainer: conservation, determinism, fast == plain, condition effects."""

from pathlib import Path

import numpy as np
import pytest

from social_foraging.core.learners import table_arrays
from social_foraging.core.q_table import CHOSEN, ETA, PATH_Q
from social_foraging.core.scenario import place_entities
from social_foraging.core.condition import COMPONENTS
from social_foraging.core.trainer import Condition, run_experiment, start_positions
from social_foraging.scenario_file import load_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "config" / "scenarios"


def snapshot(tables):
    """Every robot's (states, rows), comparable with assert_array_equal."""
    return [np.concatenate([states[:, None], rows], axis=1) for states, rows in map(table_arrays, tables)]


def assert_same_tables(a, b):
    for robot_a, robot_b in zip(snapshot(a), snapshot(b), strict=True):
        np.testing.assert_array_equal(robot_a, robot_b)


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
    for name in ("completion_time", "min_value", "distinct_states", "robot_state_actions", "role_counts"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert_same_tables(a.tables, b.tables)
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
                 "aborted_actions", "robot_states", "robot_state_actions", "role_counts", "action_counts",
                 "last_trial_deliveries"):
        np.testing.assert_array_equal(getattr(fast, name), getattr(plain, name), err_msg=name)
    assert_same_tables(fast.tables, plain.tables)


def test_outputs_are_consistent(scenario2, placement2):
    result = run_experiment(scenario2, Condition.social_default(), placement2, 200, np.random.default_rng(2))
    assert np.all(np.diff(result.distinct_states) >= 0)
    assert np.all(result.distinct_state_actions >= result.distinct_states)
    assert np.all(result.min_value < 0)  # rewards are non-positive
    assert result.role_counts.shape == (200, 5, 2)
    assert result.role_counts[:, :3, 1].sum() == 0  # P2 robots never sweep
    assert result.role_counts[:, 3:, :].sum() > 0
    assert result.conflicts_avoided.sum() > 0
    # Each robot's table holds a row exactly for each state it decided in, and its chosen actions.
    rows = snapshot(result.tables)
    assert result.robot_states[-1] == sum(len(r) for r in rows)
    assert result.robot_state_actions[-1] == sum(bin(int(c)).count("1") for r in rows for c in r[:, 1 + CHOSEN])
    union = set().union(*(r[:, 0].astype(int).tolist() for r in rows))
    assert result.distinct_states[-1] == len(union)
    assert result.distinct_states[-1] <= result.robot_states[-1]


def test_non_social_has_no_social_effects(scenario2, placement2):
    result = run_experiment(scenario2, Condition.non_social(), placement2, 100, np.random.default_rng(2))
    assert result.conflicts_avoided.sum() == 0
    rows = np.concatenate(snapshot(result.tables))
    chosen = rows[:, 1 + CHOSEN].astype(int)
    assert not np.any(chosen & 0b100100)  # no leader actions (2, 5) taken
    assert np.all(rows[:, 1 + PATH_Q + 2] == rows[:, 1 + PATH_Q + 2].min())
    assert np.all(rows[:, 1 + ETA + 2] == -1)
    # mu is always 0: only even state indices (mu is the lowest digit) are ever visited
    assert len(rows) and np.all(rows[:, 0].astype(int) % 2 == 0)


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
    before = snapshot(learned.tables)

    def times_on(tables):
        return [completion_time_on_tables(scenario2, condition, placement2, tables, 300, np.random.default_rng([9, k]))
                for k in range(4)]

    times = times_on(learned.tables)
    for robot_before, robot_after in zip(before, snapshot(learned.tables), strict=True):
        np.testing.assert_array_equal(robot_before, robot_after, err_msg="the tables must not change")
    assert times == times_on(learned.tables)
    assert all(t > 0 for t in times)
    # Acting greedily on learned tables beats the mean first trial of learning from scratch.
    assert np.mean(times) <= learned.completion_time[:20].mean() * 1.05
