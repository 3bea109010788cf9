"""Policy files: round trip, atomic write, and InputError on bad files."""

from pathlib import Path

import numpy as np
import pytest

from social_foraging.core.abstract_state import state_encoding
from social_foraging.core.policy_table import load_policy, save_policy, tables_from_result
from social_foraging.core.scenario import place_entities
from social_foraging.core.trainer import Condition, run_experiment
from social_foraging.errors import InputError
from social_foraging.scenario_file import load_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "config" / "scenarios"


@pytest.fixture(scope="module")
def learned():
    scenario = load_scenario(SCENARIOS / "scenario_1.yaml")
    result = run_experiment(scenario, Condition.social_default(), place_entities(scenario, np.random.default_rng(0)),
                            20, np.random.default_rng(1))
    return scenario, tables_from_result(scenario, Condition.social_default(), result)


def test_round_trip(tmp_path, learned):
    scenario, tables = learned
    path = tmp_path / "policy.npz"
    save_policy(path, tables)
    loaded = load_policy(path, scenario_name=scenario.name, encoding=state_encoding(scenario))
    np.testing.assert_array_equal(loaded.q_path, tables.q_path)
    np.testing.assert_array_equal(loaded.eta, tables.eta)
    assert loaded.condition["filtering"] is True
    q_role, q_path, eta = loaded.robot(2)
    np.testing.assert_array_equal(q_path, tables.q_path[1])
    assert [p.name for p in tmp_path.iterdir()] == ["policy.npz"]  # no temporary left behind


def test_mismatched_scenario_and_encoding(tmp_path, learned):
    scenario, tables = learned
    path = tmp_path / "policy.npz"
    save_policy(path, tables)
    with pytest.raises(InputError, match="scenario_name"):
        load_policy(path, scenario_name="scenario_3")
    other = load_scenario(SCENARIOS / "scenario_3.yaml")
    with pytest.raises(InputError) as info:
        load_policy(path, encoding=state_encoding(other))
    assert info.value.field == "state_encoding"


def test_truncated_and_missing(tmp_path, learned):
    _, tables = learned
    path = tmp_path / "policy.npz"
    save_policy(path, tables)
    data = path.read_bytes()
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(data[: len(data) // 2])
    with pytest.raises(InputError, match="truncated or corrupt"):
        load_policy(truncated)
    with pytest.raises(InputError, match="not found"):
        load_policy(tmp_path / "absent.npz")


def test_wrong_schema_and_pickled_content(tmp_path, learned):
    _, tables = learned
    path = tmp_path / "old.npz"
    np.savez(path, schema_version=np.array(99), scenario_name=np.array("x"), state_encoding=np.array("e"),
             condition=np.array("{}"), robot_ids=np.array([1]))
    with pytest.raises(InputError) as info:
        load_policy(path)
    assert info.value.field == "schema_version"
    pickled = tmp_path / "pickled.npz"
    np.savez(pickled, schema_version=np.array([{"a": 1}], dtype=object))
    with pytest.raises(InputError):
        load_policy(pickled)


def test_failed_save_keeps_old_file(tmp_path, learned, monkeypatch):
    _, tables = learned
    path = tmp_path / "policy.npz"
    save_policy(path, tables)
    before = path.read_bytes()

    def explode(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez", explode)
    with pytest.raises(OSError):
        save_policy(path, tables)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["policy.npz"]
