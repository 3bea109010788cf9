"""Isolation: two run_team.py runs at once on one machine do not see each other (issue 6).

Each run claims a free ROS_DOMAIN_ID with an exclusive lock file (flock), so concurrent claims can
not collide; discovery stays on this host. Both runs, started together with no --domain-id, must
get different domains, see only their own nodes, and reproduce exactly the trials their team gives
when stepped alone in-process.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections import Counter

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("social_foraging_interfaces.msg")

from fault_support import REPO, Probe, TeamRun, free_domain, ros_env  # noqa: E402
from team_support import local_completion_times  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow]
OWN_NODES = [("world_sim", "/"), ("robot", "/robot_1"), ("robot", "/robot_2"), ("robot", "/robot_3")]


def test_concurrent_domain_claims_never_collide(tmp_path):
    """Eight processes claim a domain at the same moment (and hold it): eight different ids."""
    code = ("import sys, time; from social_foraging.team.processes import claim_domain; "
            "time.sleep(max(0.0, float(sys.argv[1]) - time.time())); "
            "domain, lock = claim_domain(None); print(domain, flush=True); time.sleep(3)")
    start_at = time.time() + 4.0
    claimers = [subprocess.Popen([sys.executable, "-c", code, str(start_at)], env=ros_env(None), stdout=subprocess.PIPE,
                                 text=True, cwd=REPO) for _ in range(8)]
    domains = [int(c.communicate(timeout=60)[0]) for c in claimers]
    assert all(c.returncode == 0 for c in claimers)
    assert len(set(domains)) == 8 and all(40 <= d <= 69 for d in domains), domains


def test_two_suites_claim_distinct_test_domains_and_hold_them():
    """Two suites' tests claim a domain at the same moment: two different ids, each held (a third
    claim passes both by) until the test releases it."""
    code = ("import sys, time; sys.path[:0] = sys.argv[2:]; from fault_support import free_domain; "
            "time.sleep(max(0.0, float(sys.argv[1]) - time.time())); "
            "print(free_domain(), flush=True); time.sleep(4)")
    paths = [str(REPO / "test"), str(REPO / "test" / "faults")]
    start_at = time.time() + 3.0
    suites = [subprocess.Popen([sys.executable, "-c", code, str(start_at), *paths], env=ros_env(None),
                               stdout=subprocess.PIPE, text=True, cwd=REPO) for _ in range(2)]
    first, second = (int(s.stdout.readline()) for s in suites)
    third = free_domain()
    for suite in suites:
        suite.communicate(timeout=30)
    assert all(s.returncode == 0 for s in suites)
    assert len({first, second, third}) == 3 and all(70 <= d <= 99 for d in (first, second, third))


def test_a_claim_passes_by_a_domain_where_a_foreign_node_is_alive(tmp_path):
    """A ROS node that is not a team run's (a ros2 daemon, a user's tool) lives on a domain: run_team's
    claim, which finds its DDS participant by its discovery port, takes the next one instead and says why."""
    from social_foraging.team.processes import DOMAIN_RANGE, claim_domain, lock_domain, participants_on_domain
    held = {}      # held until the claim, so that no other run (a test on another worker) takes them meanwhile
    for domain in DOMAIN_RANGE:
        lock = lock_domain(domain)
        if lock is not None:
            held[domain] = lock
        if len(held) == 2:
            break
    busy, quiet = held
    foreign = subprocess.Popen([sys.executable, "-c", "import rclpy; from rclpy.node import Node; rclpy.init(); "
                                "rclpy.spin(Node('foreign_tool'))"], env=ros_env(busy), start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while not participants_on_domain(busy):
            assert foreign.poll() is None and time.monotonic() < deadline, "the foreign node never came up"
            time.sleep(0.1)
        assert participants_on_domain(quiet) == 0
        said = []
        for lock in held.values():
            lock.close()
        domain, lock = claim_domain(None, candidates=[busy, quiet], say=said.append)
        lock.close()
        assert domain == quiet
        assert said and f"ROS_DOMAIN_ID={busy} is in use on this host (1 DDS participant alive)" in said[0]
    finally:
        for lock in held.values():
            lock.close()
        os.killpg(foreign.pid, signal.SIGKILL)
        foreign.wait(timeout=10)


def test_two_runs_at_once_do_not_see_each_other(fault_team, tmp_path):
    """Two runs started together, with no --domain-id, get different domains, see only their own nodes and
    reproduce the trials their team gives alone.

    Each run has more trials than it can finish while the probes look, and is stopped by Ctrl-C once both
    probes have seen all of their run's nodes: how fast a run ends never decides what a probe sees.
    """
    scenario, policy = fault_team
    runs = [TeamRun(["--scenario", str(scenario), "--policy", str(policy), "--trials", "100000", "--seed",
                     str(seed), "--no-record"], tmp_path / f"run_seed{seed}", None) for seed in (0, 1)]
    try:
        for run in runs:
            run.wait_until(lambda: run.processes() is not None, 60, "processes.json")
        domains = [run.processes()["domain_id"] for run in runs]
        assert domains[0] != domains[1]
        probes = [Probe(domain, name="isolation_probe") for domain in domains]
        seen = [Counter() for _ in probes]    # the most copies of each node name a probe saw at once
        try:
            deadline, settled = time.monotonic() + 60.0, None
            while settled is None or time.monotonic() < settled:
                for probe, most in zip(probes, seen):
                    most |= Counter(n for n in probe.node.get_node_names_and_namespaces() if n[0] != "isolation_probe")
                if settled is None and all(set(OWN_NODES) <= set(most) for most in seen):
                    settled = time.monotonic() + 1.0     # time for any foreign node to show up as well
                assert settled is not None or time.monotonic() < deadline, ("the runs' own nodes were not discovered",
                                                                            seen, [run.stdout for run in runs])
                assert all(run.child.poll() is None for run in runs), [run.stdout + run.stderr for run in runs]
                time.sleep(0.1)
        finally:
            for probe in probes:
                probe.close()
        for run in runs:
            run.wait_until(lambda: len((run.world_summary() or {"trials": []})["trials"]) >= 2, 90, "two trials")
            os.killpg(run.child.pid, signal.SIGINT)
        codes = [run.wait(timeout=60) for run in runs]
    finally:
        for run in runs:
            run.close()
    assert all("problem: interrupted by signal 2" in run.stdout for run in runs), \
        [(code, run.stdout + run.stderr) for code, run in zip(codes, runs)]
    for most in seen:
        # Both runs name their nodes alike, so the other run's would show up as a second copy (or an unknown
        # name): each name was seen at most once at a time.
        extra = most - Counter(OWN_NODES)
        assert not extra, most
    for seed, run in zip((0, 1), runs):
        got = [t["completion_time"] for t in json.loads((run.run_dir / "world.json").read_text())["trials"]]
        assert len(got) >= 2 and got == local_completion_times(policy, len(got), seed, scenario), seed
