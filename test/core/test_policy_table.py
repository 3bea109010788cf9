"""Policy files: round trip, atomic write, and InputError on bad files."""

from pathlib import Path

import numpy as np
import pytest

from social_foraging.core.abstract_state import state_encoding
from social_foraging.core.policy_table import load_policy, save_policy, tables_from_result
from social_foraging.core.learners import table_arrays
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


def rows_of(tables):
    return {robot_id: np.concatenate([states[:, None], rows], axis=1)
            for robot_id, (states, rows) in ((r, table_arrays(tables.robot(r).table)) for r in tables.robot_ids)}


def assert_same(a, b):
    assert a.robot_ids == b.robot_ids and a.next_trial_index == b.next_trial_index and a.q_floor == b.q_floor
    for robot_id, rows in rows_of(a).items():
        np.testing.assert_array_equal(rows, rows_of(b)[robot_id])


def test_round_trip(tmp_path, learned):
    scenario, tables = learned
    path = tmp_path / "policy.npz"
    save_policy(path, tables)
    loaded = load_policy(path, scenario_name=scenario.name, encoding=state_encoding(scenario))
    assert_same(loaded, tables)
    assert loaded.condition["filtering"] is True
    assert 0 < loaded.next_trial_index <= 20
    assert [p.name for p in tmp_path.iterdir()] == ["policy.npz"]  # no temporary left behind


def test_one_robot_loads_only_its_own_tables(tmp_path, learned):
    _, tables = learned
    path = tmp_path / "policy.npz"
    save_policy(path, tables)
    own = load_policy(path, robot_ids=[2])
    assert own.robot_ids == [2] and own.next_trial_index == tables.next_trial_index
    np.testing.assert_array_equal(rows_of(own)[2], rows_of(tables)[2])
    with pytest.raises(InputError, match="robot 7 not in policy"):
        load_policy(path, robot_ids=[7])


def test_file_grows_with_the_entries_visited(tmp_path):
    scenario = load_scenario(SCENARIOS / "scenario_3.yaml")
    placement = place_entities(scenario, np.random.default_rng(0))
    sizes, entries = [], []
    for trials in (5, 400):
        result = run_experiment(scenario, Condition.non_social(), placement, trials, np.random.default_rng(1))
        tables = tables_from_result(scenario, Condition.non_social(), result)
        save_policy(tmp_path / f"{trials}.npz", tables)
        sizes.append((tmp_path / f"{trials}.npz").stat().st_size)
        entries.append(tables.entries)
        assert tables.entries == result.robot_states[-1]
    assert entries[1] > 3 * entries[0] and sizes[1] > sizes[0]
    # Far below a dense table over the eq. 6 index (5 robots x 31,824 states x 18 values x 8 bytes).
    assert sizes[1] < 0.02 * 5 * state_encoding(scenario).size * 18 * 8


def test_dense_schema_1_file_still_loads(tmp_path, learned):
    scenario, tables = learned
    size = state_encoding(scenario).size
    dense = {"schema_version": np.array(1), "scenario_name": np.array(tables.scenario_name),
             "state_encoding": np.array(tables.state_encoding), "condition": np.array("{}"),
             "robot_ids": np.array(tables.robot_ids)}
    for robot_id, rows in rows_of(tables).items():
        q_role, q_path, eta = np.zeros((size, 2)), np.full((size, 8), tables.q_floor), np.full((size, 8), -1)
        states = rows[:, 0].astype(int)
        q_role[states], q_path[states], eta[states] = rows[:, 1:3], rows[:, 3:11], rows[:, 11:19]
        dense.update({f"robot_{robot_id}/q_role": q_role, f"robot_{robot_id}/q_path": q_path,
                      f"robot_{robot_id}/eta": eta})
    path = tmp_path / "dense.npz"
    np.savez(path, **dense)
    loaded = load_policy(path, scenario_name=scenario.name, encoding=state_encoding(scenario))
    assert loaded.q_floor == tables.q_floor and loaded.next_trial_index == tables.next_trial_index
    for robot_id, rows in rows_of(tables).items():
        # Schema 1 kept no record of the choices; a row never updated reads as fresh either way.
        kept = rows[(rows[:, 1:3] != 0).any(axis=1) | (rows[:, 3:11] != tables.q_floor).any(axis=1)
                    | (rows[:, 11:19] >= 0).any(axis=1)]
        np.testing.assert_array_equal(rows_of(loaded)[robot_id][:, :-1], kept[:, :-1])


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

    monkeypatch.setattr(np, "savez_compressed", explode)
    with pytest.raises(OSError):
        save_policy(path, tables)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["policy.npz"]


def test_a_writer_killed_mid_write_leaves_the_old_file_and_its_temporary_is_removable(tmp_path):
    """SIGKILL between the temporary write and the rename: the file keeps its old bytes, and
    ``remove_unfinished`` (what run_team calls once its nodes are gone) removes the orphan only."""
    import signal
    import subprocess
    import sys
    from social_foraging.atomic_write import remove_unfinished, write_text_atomic
    target = tmp_path / "policy_robot_1.npz"
    write_text_atomic(target, "old")
    (tmp_path / "notes.txt").write_text("kept")
    code = ("import sys, time; from social_foraging.atomic_write import atomic_file\n"
            "with atomic_file(sys.argv[1]) as f:\n"
            "    f.write(b'half'); f.flush(); print('writing', flush=True); time.sleep(60)\n")
    writer = subprocess.Popen([sys.executable, "-c", code, str(target)], stdout=subprocess.PIPE, text=True)
    assert writer.stdout.readline() == "writing\n"
    writer.send_signal(signal.SIGKILL)
    writer.wait(timeout=10)
    orphans = [p.name for p in tmp_path.glob(".*.tmp")]
    assert len(orphans) == 1 and orphans[0].startswith(".policy_robot_1.npz.")
    assert remove_unfinished(tmp_path) == orphans
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt", "policy_robot_1.npz"]
    assert target.read_text() == "old"
