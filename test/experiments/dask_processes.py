"""A real Dask cluster on localhost for the tests: one ``dask scheduler`` and ``dask worker`` processes,
each started here, each ended by its pid; the scheduler picks a free port and writes its address to
a scheduler file, so no port is guessed. And ``gated_run_job``, a job runner whose jobs wait at a
gate, so a test can kill a worker while it provably holds a job."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

from social_foraging.experiments.study import Job, JobOutcome, run_job

REPO = Path(__file__).resolve().parents[2]
DASK = Path(sys.executable).with_name("dask")
START_TIMEOUT_S = 60.0     # a failure bound only
GATE_ENV = "SOCIAL_FORAGING_TEST_GATE"


def wait_for(predicate, what: str, timeout: float = START_TIMEOUT_S):
    """Poll ``predicate`` until it returns something true; fail naming ``what`` after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what}")


def end_process(process: subprocess.Popen) -> None:
    """SIGTERM the process by its pid, SIGKILL it if it lingers, and reap it."""
    if process.poll() is None:
        os.kill(process.pid, signal.SIGTERM)
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.kill(process.pid, signal.SIGKILL)
    process.wait()


@dataclass
class DaskCluster:
    """The address of a running scheduler and its worker processes."""

    address: str
    scheduler: subprocess.Popen
    workers: list[subprocess.Popen] = field(default_factory=list)


@contextlib.contextmanager
def dask_cluster(directory: Path, workers: int = 2, env: dict | None = None) -> Iterator[DaskCluster]:
    """A scheduler and ``workers`` single-threaded workers (no nanny: the pid is the worker itself)."""
    from distributed import Client

    env = dict(os.environ, **(env or {}))
    # The workers import this module (gated_run_job) and the package, as the client does.
    env["PYTHONPATH"] = os.pathsep.join([str(REPO / "src"), str(Path(__file__).parent), env.get("PYTHONPATH", "")])
    scheduler_file = directory / "scheduler.json"
    processes: list[subprocess.Popen] = []

    def start(name: str, argv: list[str]) -> subprocess.Popen:
        log = open(directory / f"{name}.log", "w")
        process = subprocess.Popen([str(DASK), *argv], env=env, stdout=log, stderr=subprocess.STDOUT,
                                   stdin=subprocess.DEVNULL)
        log.close()
        processes.append(process)
        return process

    try:
        scheduler = start("scheduler", ["scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                                        "--scheduler-file", str(scheduler_file)])
        address = json.loads(wait_for(lambda: scheduler_file.is_file() and scheduler_file.read_text(),
                                      "the scheduler file"))["address"]
        cluster = DaskCluster(address, scheduler)
        for k in range(workers):
            cluster.workers.append(start(f"worker_{k}", ["worker", address, "--nthreads", "1", "--no-nanny",
                                                         "--no-dashboard", "--name", f"worker_{k}"]))
        with Client(address, set_as_default=False) as client:
            client.wait_for_workers(workers, timeout=START_TIMEOUT_S)
        yield cluster
    finally:
        for process in reversed(processes):
            end_process(process)


def job_name(job: Job) -> str:
    """The name of a job in the gate's files."""
    return f"{job.scenario}_{job.condition}_{job.experiment}"


def gated_run_job(job: Job) -> JobOutcome:
    """``run_job``, after leaving a marker ``<pid>_<job>`` in the gate directory and waiting until the
    gate's ``open`` file exists, or ``open_<job>`` for this job alone (the test opens the gate once it has
    killed a worker that holds a job)."""
    gate = Path(os.environ[GATE_ENV])
    name = job_name(job)
    (gate / f"{os.getpid()}_{name}").touch()
    wait_for(lambda: (gate / "open").exists() or (gate / f"open_{name}").exists(), "the gate to open",
             timeout=600.0)
    return run_job(job)


def markers(gate: Path) -> list[tuple[int, str]]:
    """(worker pid, job) of every job started behind the gate."""
    return [(int(p.name.split("_", 1)[0]), p.name.split("_", 1)[1]) for p in gate.iterdir()
            if not p.name.startswith("open")]
