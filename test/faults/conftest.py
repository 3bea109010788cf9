"""Fixtures of the fault tests; the helper module beside them, and the team tests' helpers (test/ros), are
importable by name."""

from __future__ import annotations

import pathlib
import sys

import pytest

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
sys.path.insert(1, str(pathlib.Path(__file__).resolve().parents[1] / "ros"))

from fault_support import release_domains, train_policy, write_scenario  # noqa: E402


@pytest.fixture(autouse=True)
def _domains_held_for_the_test():
    """Every domain a test claimed with ``free_domain`` stays its own until the test ends."""
    yield
    release_domains()


@pytest.fixture(scope="session")
def fault_team(tmp_path_factory) -> tuple[pathlib.Path, pathlib.Path]:
    """(scenario file, trained policy) of the three-robot, four-entity fault scenario."""
    directory = tmp_path_factory.mktemp("fault_team")
    scenario = write_scenario(directory / "fault_small.yaml", entities=4)
    return scenario, train_policy(scenario, directory / "policy.npz")
