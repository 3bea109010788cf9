"""Fig. 2 social structure derived from the shipped scenario 2."""

from pathlib import Path

import numpy as np
import pytest

from social_foraging.core.social_structure import build_social_structure
from social_foraging.scenario_file import load_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "config" / "scenarios"


def test_scenario_2_structure():
    structure = build_social_structure(load_scenario(SCENARIOS / "scenario_2.yaml"))
    # picker score of robot 1 (ranks mobility 3, sensing 1, capacity 1, m = 5): 0.3*3 + 0.2*5 + 0.5*5
    assert structure.role_scores[0, 0] == pytest.approx(4.4)
    assert structure.role_scores[0, 1] == 0.0  # a P2 cannot sweep
    # robot 4 (S_P1, mobility 1, sensing 4): sweeper 0.7*5 + 0.3*2 = 4.1, picker 0.3*5 + 0.2*2 + 0.5*2 = 2.9
    np.testing.assert_allclose(structure.role_scores[3], [2.9, 4.1])
    np.testing.assert_array_equal(structure.rank, [1, 3, 5, 2, 4])
    # leaders: highest-kinship higher-ranked robot of the same coalition (blue 1,3,4; red 2,5)
    np.testing.assert_array_equal(structure.leader, [-1, -1, 0, 0, 1])
    np.testing.assert_allclose(structure.leader_kinship, [0.0, 0.0, 0.5, 0.5, 0.5])
    np.testing.assert_allclose(structure.role_preference[3], [2.9 / 7.0, 4.1 / 7.0])
    np.testing.assert_allclose(structure.role_preference[0], [1.0, 0.0])
    np.testing.assert_array_equal(structure.higher_ranked(2), [0, 1, 3, 4])


def test_scenario_1_structure():
    structure = build_social_structure(load_scenario(SCENARIOS / "scenario_1.yaml"))
    assert sorted(structure.rank.tolist()) == [1, 2]
    assert (structure.leader >= 0).sum() == 1  # the lower-ranked robot follows the other
