"""The study on a Dask cluster: a LocalCluster, and a real scheduler with worker processes one of which
is killed mid-study; every run writes the local run's result files byte for byte."""

import dataclasses
import json
import os
import signal
import subprocess
import sys
import threading

import pytest

from social_foraging.experiments.pipeline import reproduce

from dask_processes import GATE_ENV, REPO, dask_cluster, gated_run_job, markers, wait_for
from study_support import CONFIG, CONFIG_ARGS, local_result_files, result_files


@pytest.fixture(scope="module")
def local_files(tmp_path_factory):
    return local_result_files(tmp_path_factory.mktemp("local"))


@pytest.mark.slow
def test_local_cluster_writes_the_local_files(tmp_path, local_files):
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        config = dataclasses.replace(CONFIG, out=str(tmp_path / "out"), scheduler=cluster.scheduler_address)
        reproduce(config, argv=["test"], progress=False)
    files = result_files(tmp_path / "out")
    assert set(files) >= {"summary.csv", "curves_scenario_2.csv", "claims.json", "report.md"}
    assert files == local_files


@pytest.mark.slow
def test_the_script_on_a_scheduler_and_two_worker_processes_writes_the_local_files(tmp_path, local_files):
    with dask_cluster(tmp_path, workers=2) as cluster:
        completed = subprocess.run([sys.executable, str(REPO / "scripts" / "reproduce_paper.py"), *CONFIG_ARGS,
                                    "--out", str(tmp_path / "out"), "--scheduler", cluster.address],
                                   capture_output=True, text=True, cwd=REPO, timeout=300)
    assert completed.returncode == 0, completed.stderr[-3000:]
    assert result_files(tmp_path / "out") == local_files
    assert "study: 100%" in completed.stderr and "6/6" in completed.stderr  # the progress bar
    run = json.loads((tmp_path / "out" / "run.json").read_text())
    assert run["workers"] == 2 and run["scheduler"] == cluster.address


@pytest.mark.slow
def test_a_killed_worker_costs_a_rerun_of_its_jobs_and_the_results_stay_the_same(tmp_path, local_files):
    gate = tmp_path / "gate"
    gate.mkdir()
    with dask_cluster(tmp_path, workers=2, env={GATE_ENV: str(gate)}) as cluster:
        victim = cluster.workers[0]
        config = dataclasses.replace(CONFIG, out=str(tmp_path / "out"), scheduler=cluster.address)
        failure = []

        def study():
            try:
                reproduce(config, argv=["test"], progress=False, job_runner=gated_run_job)
            except BaseException as exc:  # re-raised in the test's thread below
                failure.append(exc)

        thread = threading.Thread(target=study)
        thread.start()
        # Every job waits at the closed gate, so the victim holds its job when it dies.
        held = wait_for(lambda: [job for pid, job in markers(gate) if pid == victim.pid], "a job on the victim")
        os.kill(victim.pid, signal.SIGKILL)
        assert victim.wait() == -signal.SIGKILL
        (gate / "open").touch()
        thread.join(timeout=300)
        assert not thread.is_alive() and not failure, failure
        survivors = {w.pid for w in cluster.workers[1:]}
    # The victim's job ran again on the other worker, and the data are the local run's.
    assert any(pid in survivors and job == held[0] for pid, job in markers(gate))
    assert result_files(tmp_path / "out") == local_files
