"""experiments.learning_gain: the window statistics of an experiment, and the report of every variant."""

from __future__ import annotations

import numpy as np
import pytest

from social_foraging.core.scenario import place_entities
from social_foraging.core.trainer import Condition, run_experiment
from social_foraging.errors import InputError
from social_foraging.experiments.learning_gain import ALPHAS, EXPLORATIONS, learning_gain_study, window_stats
from social_foraging.resources import shipped_scenario
from social_foraging.scenario_file import load_scenario


def test_window_stats_average_the_trials_of_the_window():
    scenario = load_scenario(shipped_scenario("scenario_1"))
    result = run_experiment(scenario, Condition.social_default(), place_entities(scenario, np.random.default_rng(0)),
                            6, np.random.default_rng(1))
    stats = window_stats(result, slice(2, 6))
    assert stats["completion"] == pytest.approx(result.completion_time[2:6].mean())
    assert stats["aborts"] == pytest.approx(result.aborted_actions[2:6].mean())
    assert stats["actions"].sum() == pytest.approx(1.0) and np.all(stats["actions"] >= 0)
    assert 0.0 <= stats["sweeper_share"] <= 1.0


def test_the_report_has_a_line_per_exploration_and_condition_in_both_tables():
    text = learning_gain_study("scenario_1", experiments=2, trials=4, window=2)
    lines = text.splitlines()
    assert "scenario_1, 2 experiments x 4 trials; first / last 2 trials" in lines
    changes = [line for line in lines if " -> " in line]
    by_alpha = [line for line in lines if line.count("alpha ") == len(ALPHAS)]
    assert len(changes) == len(by_alpha) == 2 * len(EXPLORATIONS)
    assert [line.split()[:2] for line in changes] == [line.split()[:2] for line in by_alpha] == [
        [e, c] for e in EXPLORATIONS for c in ("social", "non_social")]


@pytest.mark.parametrize(("experiments", "trials", "window"), [(1, 4, 2), (2, 3, 2), (2, 4, 0)])
def test_sizes_that_leave_no_two_windows_are_bad_input(experiments, trials, window):
    with pytest.raises(InputError, match="--experiments/--trials/--window"):
        learning_gain_study("scenario_1", experiments, trials, window)
