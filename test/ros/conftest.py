"""Fixtures of the team tests; the helper modules beside them are importable by name."""

from __future__ import annotations

import pathlib
import sys

import pytest

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))


@pytest.fixture()
def domain():
    """A ROS_DOMAIN_ID of the team tests' range held for the test (team_support.DomainClaim)."""
    from ros_domains import DomainClaim
    claim = DomainClaim()
    yield claim.domain
    claim.release()


@pytest.fixture()
def context(domain, monkeypatch):
    """An rclpy context of its own on the test's domain, this host only, shut down after the test."""
    import rclpy
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    yield ctx
    rclpy.try_shutdown(context=ctx)
