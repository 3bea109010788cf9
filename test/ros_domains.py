"""ROS domains for the tests: every test that starts ROS processes holds one for as long as it runs.

A claim is a lock file per id (``flock``), held until released, so two suites running at once on
this machine never share a domain. The tests' ids (10-39 for the team tests, 70-99 for the fault and
bag tests) lie outside the range run_team claims by itself (40-69), so neither a developer's run nor
a test's run without ``--domain-id`` can land on a test's domain.
"""

from __future__ import annotations

import fcntl
import tempfile
from pathlib import Path

TEAM_TEST_DOMAINS = range(10, 40)
FAULT_TEST_DOMAINS = range(70, 100)
LOCK_DIR = Path(tempfile.gettempdir())


class DomainClaim:
    """A ROS_DOMAIN_ID of ``domains`` that no other test on this machine holds now; held until ``release``."""

    def __init__(self, domains: range = TEAM_TEST_DOMAINS, exclude: tuple[int, ...] = ()) -> None:
        for domain in domains:
            if domain in exclude:
                continue
            handle = open(LOCK_DIR / f"social_foraging_test_domain_{domain}.lock", "w")
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                handle.close()
                continue
            self.domain, self._handle = domain, handle
            return
        raise RuntimeError(f"every test ROS domain id in {domains.start}..{domains.stop - 1} is in use")

    def release(self) -> None:
        """Give the id back."""
        self._handle.close()
