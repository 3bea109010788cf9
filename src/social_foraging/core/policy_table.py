"""Save and load learned tables as ``.npz`` (no pickle), with enough metadata to refuse a mismatch.

Layout (schema 2, sparse): ``schema_version`` (int), ``scenario_name``, ``scenario_hash`` (the
``scenario.scenario_hash`` of the content trained on; absent in files saved before it was recorded), ``state_encoding``
(``StateEncoding.describe()``), ``condition`` (JSON of the Condition switches), ``q_floor`` (the
fresh path value), ``next_trial_index`` (trials learned, for the schedules), ``robot_ids`` (m,), and per
robot only the states it decided in:
``robot_<id>/states`` (k,) ascending eq. 6 indices, ``robot_<id>/q_role`` (k, 2),
``robot_<id>/q_path`` (k, 8), ``robot_<id>/eta`` (k, 8) and ``robot_<id>/chosen`` (k,) bit masks of
the path actions chosen. A file grows with the entries visited, and a reader can load one robot's
arrays without reading the others'. Schema 1 files (dense over the whole eq. 6 index) still load:
a dense row that differs from a fresh row becomes a sparse row.
Writes are atomic (``social_foraging.atomic_write``).
"""

from __future__ import annotations

import hashlib
import json
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from social_foraging.atomic_write import atomic_file
from social_foraging.core import kernels
from social_foraging.core._dual import kernel_source_stamp
from social_foraging.core.abstract_state import StateEncoding, state_encoding
from social_foraging.core.actions import N_ACTIONS, N_ROLES
from social_foraging.core.learners import QTable, table_arrays, table_from_arrays
from social_foraging.core.q_table import CHOSEN, ETA, PATH_Q, ROLE_Q, ROW_WIDTH
from social_foraging.core.scenario import scenario_hash
from social_foraging.core.trainer import q_floor
from social_foraging.errors import InputError

POLICY_SCHEMA_VERSION = 2
DENSE_SCHEMA_VERSION = 1
SUPPORTED_VERSIONS = (DENSE_SCHEMA_VERSION, POLICY_SCHEMA_VERSION)


@dataclass
class PolicyTables:
    """Learned tables of a team (or of some of its robots): one ``QTable`` per robot id."""

    scenario_name: str
    state_encoding: str
    condition: dict
    q_floor: float
    tables: dict[int, QTable]
    next_trial_index: int                # the trial after the tables' last learning trial (for the schedules)
    scenario_hash: str | None = None     # of the scenario content trained on; None: saved before it was recorded

    @property
    def robot_ids(self) -> list[int]:
        """The robots whose tables these are, ascending."""
        return sorted(self.tables)

    def robot(self, robot_id: int) -> QTable:
        """One robot's table by id."""
        if robot_id not in self.tables:
            raise KeyError(f"robot {robot_id} not in policy (robots: {self.robot_ids})")
        return self.tables[robot_id]

    def in_order(self, robot_ids) -> list:
        """The typed dicts of ``robot_ids``' tables in that order (shared, not copied)."""
        return [self.robot(robot_id).table for robot_id in robot_ids]

    @property
    def entries(self) -> int:
        """Rows stored, summed over the robots."""
        return sum(len(t) for t in self.tables.values())


def save_policy(path: str | Path, tables: PolicyTables) -> None:
    """Write ``tables`` to ``path`` atomically (an existing file is only replaced by a complete one)."""
    path = Path(path)
    arrays: dict[str, np.ndarray] = {
        "schema_version": np.array(POLICY_SCHEMA_VERSION, dtype=np.int64),
        "scenario_name": np.array(tables.scenario_name),
        "state_encoding": np.array(tables.state_encoding),
        "condition": np.array(json.dumps(tables.condition, sort_keys=True)),
        "q_floor": np.array(float(tables.q_floor)),
        "next_trial_index": np.array(int(tables.next_trial_index), dtype=np.int64),
        "robot_ids": np.asarray(tables.robot_ids, dtype=np.int64),
    }
    if tables.scenario_hash is not None:
        arrays["scenario_hash"] = np.array(tables.scenario_hash)
    for robot_id in tables.robot_ids:
        states, rows = table_arrays(tables.tables[robot_id].table)
        arrays[f"robot_{robot_id}/states"] = states
        arrays[f"robot_{robot_id}/q_role"] = rows[:, ROLE_Q:PATH_Q]
        arrays[f"robot_{robot_id}/q_path"] = rows[:, PATH_Q:ETA]
        arrays[f"robot_{robot_id}/eta"] = rows[:, ETA:CHOSEN].astype(np.int64)
        arrays[f"robot_{robot_id}/chosen"] = rows[:, CHOSEN].astype(np.int64)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_file(path) as handle:
        np.savez_compressed(handle, **arrays)


class _Reader:
    """Reads one member of an open policy file at a time, each problem an InputError naming it."""

    def __init__(self, source: str, data) -> None:
        self.source = source
        self.data = data
        self.names = set(data.files)

    def get(self, key: str) -> np.ndarray:
        if key not in self.names:
            raise InputError(self.source, key, "missing")
        try:
            return self.data[key]
        except (zipfile.BadZipFile, OSError, ValueError, EOFError) as exc:
            raise InputError(self.source, key, f"unreadable (truncated or corrupt): {exc}") from None

    def table(self, key: str, shape_tail: tuple, rows: int | None) -> np.ndarray:
        array = self.get(key)
        if array.ndim != 1 + len(shape_tail) or array.shape[1:] != shape_tail or (
                rows is not None and array.shape[0] != rows):
            raise InputError(self.source, key, f"wrong shape {array.shape}")
        if array.dtype.kind == "f" and not np.all(np.isfinite(array)):
            raise InputError(self.source, key, "contains non-finite values")
        return array


def load_policy(path: str | Path, *, scenario_name: str | None = None, encoding: StateEncoding | None = None,
                robot_ids=None) -> PolicyTables:
    """Read a policy file; InputError when missing, truncated, of another schema, or not matching.

    ``scenario_name`` / ``encoding``, when given, must equal what the file was saved with.
    ``robot_ids``, when given, loads only those robots' tables (a robot node loads its own);
    a robot the file does not hold is an InputError.
    """
    source = str(path)
    if not Path(path).is_file():
        raise InputError(source, "", "policy file not found")
    try:
        with np.load(path, allow_pickle=False) as data:
            return _read(_Reader(source, data), scenario_name, encoding, robot_ids)
    except (zipfile.BadZipFile, OSError, ValueError, EOFError) as exc:
        raise InputError(source, "", f"not a readable policy file (truncated or corrupt): {exc}") from None


def _read(reader: _Reader, scenario_name, encoding, robot_ids) -> PolicyTables:
    source = reader.source
    version = int(reader.get("schema_version"))
    if version not in SUPPORTED_VERSIONS:
        raise InputError(source, "schema_version",
                         f"unsupported version {version} (supported: {', '.join(map(str, SUPPORTED_VERSIONS))})")
    name = str(reader.get("scenario_name"))
    if scenario_name is not None and name != scenario_name:
        raise InputError(source, "scenario_name", f"policy learned on '{name}', expected '{scenario_name}'")
    described = str(reader.get("state_encoding"))
    if encoding is not None and described != encoding.describe():
        raise InputError(source, "state_encoding",
                         f"policy encoding '{described}' does not match '{encoding.describe()}'")
    try:
        condition = json.loads(str(reader.get("condition")))
    except json.JSONDecodeError:
        raise InputError(source, "condition", "not valid JSON") from None
    stored = np.asarray(reader.get("robot_ids"), dtype=np.int64).reshape(-1).tolist()
    wanted = stored if robot_ids is None else [int(r) for r in robot_ids]
    for robot_id in wanted:
        if robot_id not in stored:
            raise InputError(source, "robot_ids", f"robot {robot_id} not in policy (robots: {stored})")
    if version == DENSE_SCHEMA_VERSION:
        return _read_dense(reader, name, described, condition, stored, wanted, encoding)
    trained_on = str(reader.get("scenario_hash")) if "scenario_hash" in reader.names else None
    q_floor = float(reader.get("q_floor"))
    size = encoding.size if encoding is not None else None
    tables = {}
    for robot_id in wanted:
        prefix = f"robot_{robot_id}/"
        states = reader.table(prefix + "states", (), None).astype(np.int64)
        k = len(states)
        if k and (np.any(np.diff(states) <= 0) or states[0] < 0 or (size is not None and states[-1] >= size)):
            raise InputError(source, prefix + "states", "not ascending unique state indices of the encoding")
        rows = np.empty((k, ROW_WIDTH))
        rows[:, ROLE_Q:PATH_Q] = reader.table(prefix + "q_role", (N_ROLES,), k)
        rows[:, PATH_Q:ETA] = reader.table(prefix + "q_path", (N_ACTIONS,), k)
        rows[:, ETA:CHOSEN] = reader.table(prefix + "eta", (N_ACTIONS,), k)
        rows[:, CHOSEN] = reader.table(prefix + "chosen", (), k)
        tables[robot_id] = QTable(q_floor, table_from_arrays(states, rows))
    return PolicyTables(name, described, condition, q_floor, tables, int(reader.get("next_trial_index")), trained_on)


def _read_dense(reader: _Reader, name, described, condition, stored, wanted, encoding) -> PolicyTables:
    """A schema 1 file: dense (S, .) arrays per robot, every robot read (the trial count is the team's
    latest eta). The floor is the value of a never-updated path entry: the most common one (nearly
    every dense entry is never visited)."""
    source = reader.source
    size = encoding.size if encoding is not None else None
    dense = {}
    for robot_id in stored:
        prefix = f"robot_{robot_id}/"
        dense[robot_id] = (reader.table(prefix + "q_role", (N_ROLES,), size),
                           reader.table(prefix + "q_path", (N_ACTIONS,), size),
                           reader.table(prefix + "eta", (N_ACTIONS,), size))
    if len({a.shape[0] for arrays in dense.values() for a in arrays}) > 1:
        raise InputError(source, "robot_*", "tables of different state counts")
    values, counts = np.unique(np.concatenate([d[1].ravel() for d in dense.values()]), return_counts=True)
    q_floor = float(values[np.argmax(counts)]) if len(values) else 0.0
    latest = max(int(d[2].max()) if d[2].size else -1 for d in dense.values())
    tables = {}
    for robot_id in wanted:
        q_role, q_path, eta = dense[robot_id]
        touched = np.flatnonzero((q_role != 0).any(axis=1) | (q_path != q_floor).any(axis=1) | (eta >= 0).any(axis=1))
        rows = np.empty((len(touched), ROW_WIDTH))
        rows[:, ROLE_Q:PATH_Q] = q_role[touched]
        rows[:, PATH_Q:ETA] = q_path[touched]
        rows[:, ETA:CHOSEN] = eta[touched]
        rows[:, CHOSEN] = 0        # schema 1 did not record the choices
        tables[robot_id] = QTable(q_floor, table_from_arrays(touched, rows))
    return PolicyTables(name, described, condition, q_floor, tables, latest + 1)


def tables_from_result(scenario, condition, result) -> PolicyTables:
    """PolicyTables of an ``ExperimentResult`` (``trainer.run_experiment``) for ``save_policy``."""
    floor = q_floor(scenario)
    tables = {robot.id: QTable(floor, table) for robot, table in zip(scenario.robots, result.tables)}
    return PolicyTables(scenario.name, state_encoding(scenario).describe(), condition.as_dict(), floor, tables,
                        latest_trial(tables.values()) + 1, scenario_hash(scenario))


def check_trained_on(policy: PolicyTables, expected_hash: str, source: str, force: bool = False,
                     force_option: str = "--force-policy") -> str | None:
    """Whether ``policy`` was trained on the scenario content whose ``scenario_hash`` is ``expected_hash``.

    None when it was. A policy of other content (the same name with other ranks, sizes or rates, or
    another scenario altogether) is an InputError naming ``source``, unless ``force``: then the
    warning line to show. A file that records no hash (saved before policies recorded it) is used with
    a warning line.
    """
    if policy.scenario_hash is None:
        return (f"{source}: the policy records no scenario hash (saved before policies recorded the scenario "
                f"they were trained on); using it as it is")
    if policy.scenario_hash == expected_hash:
        return None
    stale = (f"trained on other content of scenario '{policy.scenario_name}' (scenario hash "
             f"{policy.scenario_hash[:12]}, the scenario run has {expected_hash[:12]})")
    if not force:
        raise InputError(source, "scenario_hash", f"{stale}: a stale or foreign policy; leave it out to train one "
                                                  f"for this scenario, or give {force_option} to run it anyway")
    return f"{source}: {stale}; running it anyway ({force_option})"


def policy_cache_key(scenario) -> str:
    """16 hex digits that a cached policy of ``scenario`` must match besides its name, seed, condition and
    training length: the hash of the scenario's content and the kernels' source stamp (the trainer's code).
    Not numba's reference-count style: it changes the speed of the kernels, never their results."""
    kernels.fast()             # registers the kernel files whose sources the stamp covers
    digest = hashlib.sha256(scenario_hash(scenario).encode() + kernel_source_stamp())
    return digest.hexdigest()[:16]


def latest_trial(tables) -> int:
    """The latest trial index in the eta of any of ``tables`` (-1 when none paid off yet): eta (eq. 8)
    holds, per state and action, the latest trial at which the action paid off, so it dates the tables."""
    return max((table.latest_trial() for table in tables), default=-1)
