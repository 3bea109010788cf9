"""Leftovers of a SIGKILLed run must not break or slow the next run (issue 6).

A run killed with SIGKILL (run_team and every node at once, so nobody cleans up) leaves whatever
its DDS participants had open: shared-memory segments and their lock files in /dev/shm, and its
domain lock file. Segments whose owners are all dead are found by their free ``_el`` lock and
removed (run_team does this before it starts a team). The next run, on the very same domain, must
behave as a run on a clean machine: the same trials (lockstep is deterministic) at a similar speed.
"""

from __future__ import annotations

import fcntl
import json
import os
import signal
import time
from pathlib import Path

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("social_foraging_interfaces.msg")

from fault_support import TeamRun, free_domain, process_group_members  # noqa: E402
from social_foraging.team.processes import DATA_SEGMENT, remove_stale_shm_segments  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow]
SHM = "/dev/shm"


def _free_old_data_lock(lock_path: Path) -> bool:
    """``lock_path`` is the lock of a data segment, older than 1 s, that nobody holds (a dead owner)."""
    if not (lock_path.name.endswith("_el") and DATA_SEGMENT.fullmatch(lock_path.name[:-len("_el")])):
        return False
    try:
        if time.time() - lock_path.stat().st_mtime < 1.0:
            return False
        with open(lock_path, "rb") as handle:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return True
    except OSError:             # held by a live owner, or gone meanwhile
        return False


def _run(args, run_dir, domain) -> tuple[list, float]:
    started = time.monotonic()
    team = TeamRun(args, run_dir, domain)
    try:
        code = team.wait(timeout=120)
    finally:
        team.close()
    assert code == 0, team.stdout + team.stderr
    world = json.loads((run_dir / "world.json").read_text())
    outcome = [(t["completed"], t["completion_time"], t["distance"]) for t in world["trials"]]
    return outcome, time.monotonic() - started


def test_run_after_a_sigkilled_run_is_like_a_run_on_a_clean_machine(fault_team, tmp_path):
    scenario, policy = fault_team
    domain = free_domain()

    def args(name):
        return ["--scenario", str(scenario), "--policy", str(policy), "--trials", "2", "--bag",
                str(tmp_path / f"{name}.mcap")]

    clean, clean_wall = _run(args("clean"), tmp_path / "clean", domain)

    before = set(os.listdir(SHM))
    killed = TeamRun(args("killed") + ["--trials", "50"], tmp_path / "killed", domain)
    try:
        killed.wait_until(lambda: len((killed.world_summary() or {"trials": []})["trials"]) >= 1, 90, "a trial")
        group = killed.processes()["process_group"]
        for pgid in (killed.child.pid, group):        # run_team and all its nodes at once: nobody cleans up
            os.killpg(pgid, signal.SIGKILL)
        killed.child.wait(timeout=10)
        deadline = time.monotonic() + 10
        while process_group_members(group) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert process_group_members(group) == []
    finally:
        killed.close()
    left = sorted(set(os.listdir(SHM)) - before)
    # run_team removes segments whose owners are all dead (their _el lock is free) before it starts
    # a team, sparing those younger than a minute (they may still be being created). Here the owners
    # are known dead, so the grace is 1 s; wait it out so that a segment created just before the
    # kill is not spared by the cleanup and then counted by the check below.
    time.sleep(1.5)
    removed = remove_stale_shm_segments(Path(SHM), min_age=1.0)
    unowned = [name for name in set(os.listdir(SHM)) & set(left) if _free_old_data_lock(Path(SHM) / name)]
    assert not unowned, f"segments of dead processes were left: {unowned}"

    after, after_wall = _run(args("after"), tmp_path / "after", domain)
    assert after == clean, f"leftovers {left} changed the trials"
    # A stale segment that made DDS wait would stop a robot as lost (its step timeout) or hold the
    # world's start past its deadline (the run's timeout above): the condition itself, not a timing.
    assert json.loads((tmp_path / "after" / "world.json").read_text())["faults"] == [], left
    print(f"clean run {clean_wall:.1f} s, after a SIGKILLed run {after_wall:.1f} s; {len(left)} new entries in "
          f"{SHM} after the kill, {removed} dead segments removed")
