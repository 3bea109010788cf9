"""Fixtures of the bag tests; the helper modules beside them are importable by name."""

from __future__ import annotations

import pathlib
import sys

import pytest

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))

from bag_samples import REPO, write_team_bag  # noqa: E402


@pytest.fixture
def domain_id():
    """A ROS_DOMAIN_ID of the tests' own held for the test (``ros_domains``): no other test gets it,
    and run_team never claims it by itself."""
    from ros_domains import FAULT_TEST_DOMAINS, DomainClaim
    claim = DomainClaim(FAULT_TEST_DOMAINS)
    try:
        yield claim.domain
    finally:
        claim.release()


@pytest.fixture(scope="session")
def team_bag(tmp_path_factory) -> tuple[pathlib.Path, list]:
    """A complete synthetic bag of 2 trials, 2 robots, with the scenario-1 field stored."""
    path = tmp_path_factory.mktemp("bags") / "team.mcap"
    written = write_team_bag(path, scenario=REPO / "config" / "scenarios" / "scenario_1.yaml")
    return path, written
