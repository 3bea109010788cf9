"""A policy follows its scenario: the scenario hash (content, not layout or name), the hash a policy file
records, the refusal of a policy of other content, and the key of the policy cache."""

from __future__ import annotations

import copy
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml

from social_foraging.core.policy_table import (check_trained_on, load_policy, policy_cache_key, save_policy,
                                               tables_from_result)
from social_foraging.core.scenario import place_entities, scenario_hash, validate_scenario
from social_foraging.core.trainer import Condition, run_experiment
from social_foraging.errors import InputError
from social_foraging.scenario_file import load_scenario

SCENARIO_2 = Path(__file__).resolve().parents[2] / "config" / "scenarios" / "scenario_2.yaml"


def raw_2() -> dict:
    return yaml.safe_load(SCENARIO_2.read_text(encoding="utf-8"))


def swap_ranks(raw: dict) -> dict:
    """Robots 1 and 2 trade their physical ranks (the name stays)."""
    raw = copy.deepcopy(raw)
    one, two = raw["robots"][0], raw["robots"][1]
    one["physical_rank"], two["physical_rank"] = two["physical_rank"], one["physical_rank"]
    return raw


@pytest.fixture(scope="module")
def trained():
    scenario = load_scenario(SCENARIO_2)
    result = run_experiment(scenario, Condition.social_default(), place_entities(scenario, np.random.default_rng(0)),
                            10, np.random.default_rng(0))
    return scenario, tables_from_result(scenario, Condition.social_default(), result)


def test_the_hash_ignores_layout_name_and_spelled_out_defaults(tmp_path):
    original = scenario_hash(load_scenario(SCENARIO_2))
    raw = raw_2()
    raw["name"], raw["description"] = "another_name", "the same team in other words"
    del raw["learning"]["exploration"]        # its default is the file's value
    raw["robot_types"]["P2"]["sweep_speed"] = raw["robot_types"]["P2"]["speed"]     # the default, spelled out
    raw["field"]["width"] = 20                # an int where the file has 20.0
    raw["robots"].reverse()                   # listed in another order: the validator orders them by id
    path = tmp_path / "reformatted.yaml"
    path.write_text(yaml.safe_dump(raw, default_flow_style=True, sort_keys=True), encoding="utf-8")
    assert scenario_hash(load_scenario(path)) == original


@pytest.mark.parametrize("edit", [
    swap_ranks,
    lambda raw: raw["robot_types"]["S_P1"].update(speed=0.61) or raw,
    lambda raw: raw["learning"].update(temporal_weight=2e-6) or raw,
    lambda raw: raw["social"]["kinship"][0].__setitem__(1, 0.3) or raw["social"]["kinship"][1].__setitem__(0, 0.3)
    or raw,
    lambda raw: raw["entities"].update(count=21) or raw,
])
def test_any_change_the_trainer_reads_changes_the_hash(edit):
    assert scenario_hash(validate_scenario(edit(raw_2()), "edited")) != scenario_hash(load_scenario(SCENARIO_2))


def test_a_policy_file_records_the_hash_it_was_trained_on(tmp_path, trained):
    scenario, tables = trained
    assert tables.scenario_hash == scenario_hash(scenario)
    save_policy(tmp_path / "p.npz", tables)
    loaded = load_policy(tmp_path / "p.npz", robot_ids=[3])
    assert loaded.scenario_hash == scenario_hash(scenario)
    assert check_trained_on(loaded, scenario_hash(scenario), "p.npz") is None


def test_a_policy_of_other_content_is_refused_in_one_line_unless_forced(tmp_path, trained):
    scenario, tables = trained
    save_policy(tmp_path / "p.npz", tables)
    policy = load_policy(tmp_path / "p.npz")
    swapped = scenario_hash(validate_scenario(swap_ranks(raw_2()), "swapped"))
    with pytest.raises(InputError) as refused:
        check_trained_on(policy, swapped, str(tmp_path / "p.npz"))
    line = str(refused.value)
    assert "\n" not in line and line.startswith(f"{tmp_path / 'p.npz'}: scenario_hash: ")
    assert "scenario_2" in line and swapped[:12] in line and "--force-policy" in line
    warning = check_trained_on(policy, swapped, "p.npz", force=True)
    assert "running it anyway (--force-policy)" in warning and "\n" not in warning


def test_a_file_saved_before_the_hash_loads_with_one_warning(tmp_path, trained):
    scenario, tables = trained
    save_policy(tmp_path / "old.npz", replace(tables, scenario_hash=None))
    with np.load(tmp_path / "old.npz") as data:
        assert "scenario_hash" not in data.files
    old = load_policy(tmp_path / "old.npz", scenario_name="scenario_2")
    assert old.scenario_hash is None
    warning = check_trained_on(old, scenario_hash(scenario), "old.npz")
    assert warning.startswith("old.npz: the policy records no scenario hash") and "\n" not in warning


def test_the_cache_key_follows_content_not_name():
    original = load_scenario(SCENARIO_2)
    renamed = raw_2()
    renamed["name"] = "scenario_2_copy"
    assert policy_cache_key(validate_scenario(renamed, "renamed")) == policy_cache_key(original)
    assert policy_cache_key(validate_scenario(swap_ranks(raw_2()), "swapped")) != policy_cache_key(original)
    assert len(policy_cache_key(original)) == 16
