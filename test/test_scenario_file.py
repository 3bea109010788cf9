"""Scenario files: the shipped ones load; every kind of wrong file fails with file and field named."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
import yaml

from social_foraging.core.scenario import validate_scenario
from social_foraging.errors import InputError
from social_foraging.scenario_file import load_scenario, load_scenario_parameter

SCENARIOS = Path(__file__).resolve().parents[1] / "config" / "scenarios"


def raw_scenario(number: int = 2) -> dict:
    return yaml.safe_load((SCENARIOS / f"scenario_{number}.yaml").read_text())


def write(tmp_path: Path, raw) -> Path:
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(raw) if not isinstance(raw, str) else raw)
    return path


def expect_error(tmp_path: Path, raw, field: str, fragment: str) -> InputError:
    path = write(tmp_path, raw)
    with pytest.raises(InputError) as info:
        load_scenario(path)
    assert info.value.source == str(path)
    assert info.value.field == field
    assert fragment in info.value.problem
    assert str(path) in str(info.value)
    return info.value


@pytest.mark.parametrize("number,m,n", [(1, 2, 20), (2, 5, 20), (3, 5, 50)])
def test_shipped_scenarios_load(number, m, n):
    scenario = load_scenario(SCENARIOS / f"scenario_{number}.yaml")
    assert scenario.n_robots == m
    assert scenario.entities.count == n
    assert [r.id for r in scenario.robots] == list(range(1, m + 1))
    assert scenario.learning.alpha == 0.99 and scenario.learning.gamma == 0.9
    assert set(scenario.robot_types) == {"P2", "S_P1"}


def test_a_node_parameter_file_is_read_anew_once_it_changes(tmp_path):
    """The nodes of a process share one parse of the same content, never a stale one: an edited file is read as
    it now is, and a file made invalid is refused."""
    raw = raw_scenario(2)
    path = write(tmp_path, raw)
    first = load_scenario_parameter(str(path))
    assert load_scenario_parameter(str(path)) == first
    raw["name"] = "edited"
    raw["learning"]["alpha"] = 0.5
    write(tmp_path, raw)
    edited = load_scenario_parameter(str(path))
    assert (edited.name, edited.learning.alpha) == ("edited", 0.5) and first.name != "edited"
    raw["learning"]["alpha"] = 2.0
    write(tmp_path, raw)
    with pytest.raises(InputError) as info:
        load_scenario_parameter(str(path))
    assert info.value.source == str(path) and "alpha" in info.value.field


def test_unknown_robot_type(tmp_path):
    raw = raw_scenario()
    raw["robots"][2]["type"] = "X"
    error = expect_error(tmp_path, raw, "robots[2].type", "unknown robot type 'X'")
    assert "known: P2, S_P1" in error.problem


def test_unknown_type_definition(tmp_path):
    raw = raw_scenario()
    raw["robot_types"]["P3"] = copy.deepcopy(raw["robot_types"]["P2"])
    expect_error(tmp_path, raw, "robot_types.P3", "unknown robot type 'P3'")


def test_duplicate_ids(tmp_path):
    raw = raw_scenario()
    raw["robots"][3]["id"] = 1
    expect_error(tmp_path, raw, "robots[3].id", "duplicate robot id 1")


def test_ids_not_consecutive(tmp_path):
    raw = raw_scenario()
    raw["robots"][4]["id"] = 9
    expect_error(tmp_path, raw, "robots", "robot ids must be 1..5")


@pytest.mark.parametrize("count,fragment", [(-3, "must be in [1, 500]"), (0, "must be in [1, 500], got 0"),
                                             (2.5, "expected an integer in [1, 500]"), (501, "got 501"),
                                             (10 ** 400, "must be in [1, 500]"), (400, "do not fit")])
def test_bad_entity_counts(tmp_path, count, fragment):
    raw = raw_scenario()
    raw["entities"]["count"] = count
    expect_error(tmp_path, raw, "entities.count", fragment)


def test_affiliation_wrong_rows(tmp_path):
    raw = raw_scenario()
    raw["social"]["affiliation"] = raw["social"]["affiliation"][:4]
    expect_error(tmp_path, raw, "social.affiliation", "expected 5 rows")


def test_kinship_wrong_columns(tmp_path):
    raw = raw_scenario()
    raw["social"]["kinship"][1] = [0.2, 1.0, 0.2]
    expect_error(tmp_path, raw, "social.kinship[1]", "expected 5 columns")


def test_kinship_not_symmetric(tmp_path):
    raw = raw_scenario()
    raw["social"]["kinship"][0][1] = 0.9
    expect_error(tmp_path, raw, "social.kinship[0][1]", "symmetric")


def test_missing_rank(tmp_path):
    raw = raw_scenario()
    del raw["robots"][1]["physical_rank"]["sensing"]
    expect_error(tmp_path, raw, "robots[1].physical_rank.sensing", "missing")


def test_ranks_not_a_permutation(tmp_path):
    raw = raw_scenario()
    raw["robots"][1]["physical_rank"]["mobility"] = 3
    expect_error(tmp_path, raw, "robots[*].physical_rank.mobility", "permutation of 1..5")


def test_negative_speed(tmp_path):
    raw = raw_scenario()
    raw["robot_types"]["S_P1"]["speed"] = -0.6
    expect_error(tmp_path, raw, "robot_types.S_P1.speed", "must be in [0.05, 2] m/s, got -0.6")


def test_alpha_out_of_range(tmp_path):
    raw = raw_scenario()
    raw["learning"]["alpha"] = 1.5
    expect_error(tmp_path, raw, "learning.alpha", "(0, 1]")


def test_missing_section(tmp_path):
    raw = raw_scenario()
    del raw["field"]
    expect_error(tmp_path, raw, "field", "missing")


def test_bad_yaml(tmp_path):
    path = write(tmp_path, "field: [1, 2\nrobots: {")
    with pytest.raises(InputError) as info:
        load_scenario(path)
    assert info.value.source == str(path)
    assert "bad YAML at line" in info.value.problem


def test_missing_file(tmp_path):
    path = tmp_path / "nope.yaml"
    with pytest.raises(InputError) as info:
        load_scenario(path)
    assert info.value.source == str(path) and "not found" in info.value.problem


def test_not_a_mapping(tmp_path):
    expect_error(tmp_path, "- 1\n- 2\n", "<root>", "expected a mapping")


def test_validate_scenario_names_source():
    raw = raw_scenario()
    raw["robots"][0]["type"] = "Q"
    with pytest.raises(InputError) as info:
        validate_scenario(raw, "inline")
    assert str(info.value).startswith("inline: robots[0].type: unknown robot type 'Q'")


def test_cli_style_exit_code(tmp_path, capsys):
    from social_foraging.errors import run_cli
    raw = raw_scenario()
    raw["robots"][0]["type"] = "Q"
    path = write(tmp_path, raw)
    with pytest.raises(SystemExit) as info:
        run_cli(lambda: load_scenario(path) and 0)
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "robots[0].type" in err and str(path) in err


def test_unknown_key_is_rejected(tmp_path):
    raw = raw_scenario()
    raw["social"]["leader_reward_wieght"] = 0.3
    expect_error(tmp_path, raw, "social.leader_reward_wieght", "unknown key")


def test_leader_weight_must_keep_rewards_non_positive(tmp_path):
    raw = raw_scenario()
    raw["social"]["leader_reward_weight"] = 1.0
    expect_error(tmp_path, raw, "social.leader_reward_weight", "non-positive")


def test_docs_state_every_range():
    # docs/model.md "Scenario file: ranges" lists each field with the range the validator states.
    from social_foraging.core.scenario import RANGES
    text = (Path(__file__).resolve().parents[1] / "docs" / "model.md").read_text(encoding="utf-8")
    section = text.split("## Scenario file: ranges", 1)[1].split("\n## ", 1)[0]
    cells = [line.split(" | ") for line in section.splitlines() if line.startswith("| ") and " | " in line]
    for field, allowed in RANGES.items():
        name = field.rsplit(".", 1)[-1]
        assert any(f"{name}`" in row[0] and row[1].startswith(str(allowed)) for row in cells), (field, str(allowed))


@pytest.mark.parametrize("path,value,fragment", [
    (("field", "width"), 1e308, "field.width: must be in [2, 200] m, got 1e+308"),
    (("robot_types", "S_P1", "speed"), 1e12, "robot_types.S_P1.speed: must be in [0.05, 2] m/s, got 1000000000000.0"),
    (("learning", "temporal_weight"), 1e308, "learning.temporal_weight: must be in [0, 1e-05] (eq. 8"),
    (("learning", "gamma"), 1.0, "learning.gamma: must be in [0, 1)"),
    (("learning", "temperature", "final"), 0.0, "learning.temperature.final: must be in [0.001, 1000]"),
    (("robot_types", "P2", "grip_time"), float("nan"), "robot_types.P2.grip_time: must be in [0, 60] s, got nan"),
    (("entities", "radius"), float("inf"), "entities.radius: must be in [0.01, 0.5] m, got inf"),
    (("social", "role_weights", "picker", "sensing"), 1e308, "social.role_weights.picker.sensing: must be in [0, 100]"),
    (("field", "home", "x"), 1.0, "field.home.x: must be 0 m (the home disc is at the map origin), got 1.0"),
    (("robots", 0, "type"), ["P2"], "robots[0].type: unknown robot type ['P2']"),
    (("name",), "a/b", "name: must be 1-64 letters"),
])
def test_each_number_is_refused_outside_its_stated_range(tmp_path, path, value, fragment):
    raw = raw_scenario()
    parent = raw
    for key in path[:-1]:
        parent = parent[key]
    parent[path[-1]] = value
    path_ = write(tmp_path, raw)
    with pytest.raises(InputError) as info:
        load_scenario(path_)
    assert f"{path_}: {fragment}" in str(info.value) and "\n" not in str(info.value)


def test_affiliation_matrix_must_agree_with_the_robots_labels(tmp_path):
    raw = raw_scenario()
    # Robots 1 and 2 are 'blue' and 'red': a symmetric matrix that puts them in one coalition contradicts them.
    raw["social"]["affiliation"][0][1] = raw["social"]["affiliation"][1][0] = 1
    error = expect_error(tmp_path, raw, "social.affiliation[0][1]", "must be 0: robots 1 and 2 are 'blue' and 'red'")
    raw = raw_scenario()
    raw["robots"][1]["affiliation"] = "blue"       # now the matrix contradicts the relabelled robot
    expect_error(tmp_path, raw, "social.affiliation[0][1]", "must be 1")
    assert error.problem.endswith("(rows and columns in robot id order)")


def test_kinship_with_oneself_is_one(tmp_path):
    raw = raw_scenario()
    raw["social"]["kinship"][2][2] = 0.5
    expect_error(tmp_path, raw, "social.kinship[2][2]", "a robot's kinship with itself is 1")
