"""The exploration readings of the study (docs/model.md, pre-registration): what each one runs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from social_foraging.core.scenario import place_entities
from social_foraging.core.trainer import Condition, run_experiment
from social_foraging.experiments.study import reading_condition, split_reading, with_exploration
from social_foraging.scenario_file import load_scenario

SCENARIO = Path(__file__).resolve().parents[2] / "config" / "scenarios" / "scenario_2.yaml"


def test_paper_table_1_turns_path_exploration_off_and_epsilon_both_keeps_the_schedule():
    scenario = load_scenario(SCENARIO)
    greedy = with_exploration(scenario, "paper_table_1")
    assert all(greedy.learning.exploration.at(k) == 0.0 for k in (0, 10, 1999, 5000))
    assert greedy.learning.temperature == scenario.learning.temperature     # roles still Boltzmann
    assert with_exploration(scenario, "epsilon_both") is scenario
    with pytest.raises(ValueError):
        with_exploration(scenario, "curiosity")


def test_greedy_paths_explore_fewer_state_actions_than_epsilon_greedy():
    scenario = load_scenario(SCENARIO)
    placement = place_entities(scenario, np.random.default_rng(1))
    counts = {}
    for reading in ("paper_table_1", "epsilon_both"):
        result = run_experiment(with_exploration(scenario, reading), Condition.non_social(), placement, 300,
                                np.random.default_rng(2))
        counts[reading] = result.robot_state_actions[-1] / result.robot_states[-1]
    assert counts["paper_table_1"] < counts["epsilon_both"]     # fewer actions tried per visited state


def test_condition_names_carry_the_reading():
    assert reading_condition("social", "paper_table_1", "paper_table_1") == "social"
    assert reading_condition("social", "epsilon_both", "paper_table_1") == "social@epsilon_both"
    assert split_reading("non_social@epsilon_both", "paper_table_1") == ("non_social", "epsilon_both")
    assert split_reading("without_filtering", "paper_table_1") == ("without_filtering", "paper_table_1")
