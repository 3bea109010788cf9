"""Save and load learned Q tables as ``.npz`` (no pickle), with enough metadata to refuse a mismatch.

Layout: ``schema_version`` (int), ``scenario_name``, ``state_encoding`` (``StateEncoding.describe()``),
``condition`` (JSON of the Condition switches), ``robot_ids`` (m,), and per robot
``robot_<id>/q_role`` (S, 2), ``robot_<id>/q_path`` (S, 8), ``robot_<id>/eta`` (S, 8).
Writes are atomic (temporary file in the same directory, then ``os.replace``).
"""

from __future__ import annotations

import json
import os
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from social_foraging.core.abstract_state import StateEncoding
from social_foraging.core.actions import N_ACTIONS, N_ROLES
from social_foraging.errors import InputError

POLICY_SCHEMA_VERSION = 1


@dataclass
class PolicyTables:
    """Learned tables of a team: arrays indexed (robot position, state, action)."""

    scenario_name: str
    state_encoding: str
    condition: dict
    robot_ids: np.ndarray
    q_role: np.ndarray
    q_path: np.ndarray
    eta: np.ndarray

    def robot(self, robot_id: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q_role, q_path, eta) of one robot by id."""
        matches = np.flatnonzero(self.robot_ids == robot_id)
        if not len(matches):
            raise KeyError(f"robot {robot_id} not in policy (robots: {self.robot_ids.tolist()})")
        i = int(matches[0])
        return self.q_role[i], self.q_path[i], self.eta[i]

    @property
    def next_trial_index(self) -> int:
        """The trial index after the tables' last learning trial: eta (eq. 8) holds, per state and
        action, the latest trial at which the action paid off, so its maximum dates the tables."""
        return int(self.eta.max()) + 1 if self.eta.size else 0


def save_policy(path: str | Path, tables: PolicyTables) -> None:
    """Write ``tables`` to ``path`` atomically (an existing file is only replaced by a complete one)."""
    path = Path(path)
    arrays: dict[str, np.ndarray] = {
        "schema_version": np.array(POLICY_SCHEMA_VERSION, dtype=np.int64),
        "scenario_name": np.array(tables.scenario_name),
        "state_encoding": np.array(tables.state_encoding),
        "condition": np.array(json.dumps(tables.condition, sort_keys=True)),
        "robot_ids": np.asarray(tables.robot_ids, dtype=np.int64),
    }
    for i, robot_id in enumerate(np.asarray(tables.robot_ids).tolist()):
        arrays[f"robot_{robot_id}/q_role"] = np.asarray(tables.q_role[i], dtype=float)
        arrays[f"robot_{robot_id}/q_path"] = np.asarray(tables.q_path[i], dtype=float)
        arrays[f"robot_{robot_id}/eta"] = np.asarray(tables.eta[i], dtype=np.int64)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as handle:
            np.savez(handle, **arrays)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def load_policy(path: str | Path, *, scenario_name: str | None = None,
                encoding: StateEncoding | None = None) -> PolicyTables:
    """Read a policy file; InputError when missing, truncated, of another schema, or not matching.

    ``scenario_name`` / ``encoding``, when given, must equal what the file was saved with.
    """
    source = str(path)
    if not Path(path).is_file():
        raise InputError(source, "", "policy file not found")
    try:
        with np.load(path, allow_pickle=False) as data:
            contents = {key: data[key] for key in data.files}
    except (zipfile.BadZipFile, OSError, ValueError, EOFError) as exc:
        raise InputError(source, "", f"not a readable policy file (truncated or corrupt): {exc}") from None
    for key in ("schema_version", "scenario_name", "state_encoding", "condition", "robot_ids"):
        if key not in contents:
            raise InputError(source, key, "missing")
    version = int(contents["schema_version"])
    if version != POLICY_SCHEMA_VERSION:
        raise InputError(source, "schema_version",
                         f"unsupported version {version} (supported: {POLICY_SCHEMA_VERSION})")
    name = str(contents["scenario_name"])
    if scenario_name is not None and name != scenario_name:
        raise InputError(source, "scenario_name", f"policy learned on '{name}', expected '{scenario_name}'")
    described = str(contents["state_encoding"])
    if encoding is not None and described != encoding.describe():
        raise InputError(source, "state_encoding",
                         f"policy encoding '{described}' does not match '{encoding.describe()}'")
    try:
        condition = json.loads(str(contents["condition"]))
    except json.JSONDecodeError:
        raise InputError(source, "condition", "not valid JSON") from None
    robot_ids = np.asarray(contents["robot_ids"], dtype=np.int64).reshape(-1)
    q_role, q_path, eta = [], [], []
    expected_rows = encoding.size if encoding is not None else None
    for robot_id in robot_ids.tolist():
        for key, width, store in (("q_role", N_ROLES, q_role), ("q_path", N_ACTIONS, q_path), ("eta", N_ACTIONS, eta)):
            field = f"robot_{robot_id}/{key}"
            if field not in contents:
                raise InputError(source, field, "missing")
            array = contents[field]
            if array.ndim != 2 or array.shape[1] != width or (
                    expected_rows is not None and array.shape[0] != expected_rows):
                raise InputError(source, field, f"wrong shape {array.shape}")
            if key != "eta" and not np.all(np.isfinite(array)):
                raise InputError(source, field, "contains non-finite values")
            store.append(array)
    rows = {a.shape[0] for a in q_role + q_path + eta}
    if len(rows) > 1:
        raise InputError(source, "robot_*", "tables of different state counts")
    return PolicyTables(name, described, condition, robot_ids, np.stack(q_role), np.stack(q_path),
                        np.stack(eta).astype(np.int64))


def tables_from_result(scenario, condition, result) -> PolicyTables:
    """PolicyTables of an ``ExperimentResult`` (``trainer.run_experiment``) for ``save_policy``."""
    from social_foraging.core.abstract_state import state_encoding
    return PolicyTables(scenario.name, state_encoding(scenario).describe(), condition.as_dict(),
                        np.array([r.id for r in scenario.robots], dtype=np.int64),
                        result.q_role, result.q_path, result.eta)
