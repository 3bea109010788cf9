"""Scenario mutants (social_foraging.scenario_fuzz): each is refused in one line naming file and field, or it
trains and runs a physical trial. About 300 mutants of the paper's files and a ten-robot team, derandomized
so every run draws the same ones; the long run is scripts/fuzz_scenarios.py."""

from __future__ import annotations

import copy
import tempfile
from collections import Counter
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, note, settings
from hypothesis import strategies as st

from social_foraging.scenario_file import load_scenario
from social_foraging.scenario_fuzz import DELETE, PAPER_SCENARIOS, Mutant, check_mutant, load_bases, mutate

# The paper's scenarios and a ten-robot team (six P2, four S_P1, 40 entities on a 28 m field).
BASES = PAPER_SCENARIOS + (Path(__file__).resolve().parent / "fixtures" / "team_10_40.yaml",)


def test_every_mutant_is_refused_in_one_line_or_runs():
    tally = Counter()

    @settings(max_examples=300, deadline=None, derandomize=True, database=None,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
    # Hypothesis seeds each mutant's generator: its own draws favour the first options (a file's first keys).
    @given(rnd=st.randoms(use_true_random=True))
    def one(rnd):
        mutant = mutate(rnd, load_bases(BASES))
        note(mutant.describe())          # printed with a failing example
        with tempfile.TemporaryDirectory() as directory:
            outcome = check_mutant(mutant, Path(directory))
        tally["refused" if outcome.refusal else "ran"] += 1

    one()
    # A fuzzer whose mutants were all refused (or all accepted) would test half of the rule.
    assert tally["refused"] >= 100 and tally["ran"] >= 10, tally


@pytest.mark.parametrize("edits,field", [
    ([(("robots", 1, "type"), [1, 2])], "robots[1].type"),
    ([(("learning",), [1, 2])], "learning"),
    ([(("robot_types", "P2", "speed"), 1e12)], "robot_types.P2.speed"),
    ([(("robot_types", "P2"), 1e308)], "robot_types.P2"),
    ([(("field", "width"), 1e308)], "field.width"),
    ([(("learning", "temporal_weight"), 1e308)], "learning.temporal_weight"),
    ([(("entities", "count"), 10 ** 400)], "entities.count"),
    ([(("social", "affiliation", 0, 1), 1), (("social", "affiliation", 1, 0), 1)], "social.affiliation[0][1]"),
    ([(("name",), "../../elsewhere")], "name"),
    ([(("field", "home"), DELETE)], "field.home"),
])
def test_the_issues_mutants_are_refused(tmp_path, edits, field):
    # The raw exceptions and silent acceptances found by mutating scenario_2 by hand.
    raw = copy.deepcopy(load_bases()["scenario_2"])
    for path, value in edits:
        parent = raw
        for key in path[:-1]:
            parent = parent[key]
        if value is DELETE:
            del parent[path[-1]]
        else:
            parent[path[-1]] = value
    outcome = check_mutant(Mutant("scenario_2", tuple(edits), raw), tmp_path)
    assert outcome.refusal is not None and f": {field}: " in outcome.refusal, outcome


def test_an_accepted_mutant_runs_its_physical_trial(tmp_path):
    raw = copy.deepcopy(load_bases()["scenario_1"])
    raw["robot_types"]["P2"]["speed"] = 2          # the top of its range
    raw["entities"]["count"] = 1
    outcome = check_mutant(Mutant("scenario_1", ((("robot_types", "P2", "speed"), 2),), raw), tmp_path)
    assert outcome.refusal is None and outcome.completed and 0 < outcome.completion_time < 300.0
    assert load_scenario(tmp_path / "scenario_1_mutant.yaml").robot_types["P2"].speed == 2.0
    raw["robot_types"]["P2"]["speed"] = 2.5
    outcome = check_mutant(Mutant("scenario_1", ((("robot_types", "P2", "speed"), 2.5),), raw), tmp_path)
    assert outcome.refusal.endswith("robot_types.P2.speed: must be in [0.05, 2] m/s, got 2.5")
