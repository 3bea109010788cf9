"""team.physical_gap: the robot-tick classes, the teams a command line names, and one team measured."""

from __future__ import annotations

import pytest

from social_foraging.errors import InputError
from social_foraging.team.physical_gap import CLASSES, classify, gap_study, measure, report, team_files
from social_foraging.resources import shipped_scenario

PERIOD = 0.25


@pytest.mark.parametrize(("moved", "linear", "angular", "busy", "expected"), [
    (0.5, 1.0, 0.0, False, "idle"),          # no action: idle whatever the motion
    (0.125, 0.5, 0.0, True, "driving"),      # covered the whole commanded 0.125 m
    (0.0625, 0.5, 0.0, True, "driving"),     # exactly half of it
    (0.06, 0.5, 0.0, True, "blocked"),       # less than half
    (0.0, 0.0, 1.2, True, "turning"),
    (0.0, 0.0, -1.2, True, "turning"),
    (0.0, 0.0, 0.0, True, "stopped"),
])
def test_a_robot_tick_is_classified_by_its_command_and_how_far_it_moved(moved, linear, angular, busy, expected):
    assert classify(moved, linear, angular, busy, PERIOD) == expected


def test_team_sizes_name_the_shipped_teams_and_bad_ones_name_the_option():
    assert team_files("2,5", None) == [shipped_scenario("team_2"), shipped_scenario("team_5")]
    assert team_files("2,5", "scenario_1") == [shipped_scenario("scenario_1")]
    for robots, scenarios, option in (("7", None, "--robots"), ("two", None, "--robots"),
                                      ("5", "nope", "--scenarios"), ("5", "missing/file.yaml", "--scenarios")):
        with pytest.raises(InputError) as caught:
            team_files(robots, scenarios)
        assert caught.value.field == option
    with pytest.raises(InputError, match="--trials"):
        gap_study("2", trials=0)


def test_one_team_measured_classifies_every_running_robot_tick(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)             # the policy cache goes under the current directory
    row = measure(shipped_scenario("team_2"), "social", 1, 0)
    assert (tmp_path / "results").is_dir()
    assert row["m"] == 2 and len(row["physical"]) == len(row["abstract"]) == 1
    assert row["physical"][0] > 0 and row["abstract"][0] > 0
    assert set(row["counts"]) <= set(CLASSES) and sum(row["counts"].values()) > 0
    assert all(row["near_home"][c] <= row["counts"][c] for c in CLASSES)
    # Two robots, one tick each of control period: the ticks classified cover the trial (less each first tick).
    ticks = sum(row["counts"].values()) / 2
    assert abs(ticks * PERIOD - row["physical"][0]) <= 2 * PERIOD
    [head, line] = report([row]).splitlines()
    assert head.split()[:5] == ["m", "condition", "physical", "s", "abstract"]
    gap = (row["physical"][0] - row["abstract"][0]) / row["abstract"][0] * 100
    assert line.split()[4] == f"{gap:+.0f}%"
