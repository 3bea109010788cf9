"""The study's experiments on a Dask cluster (``reproduce_paper.py --scheduler tcp://HOST:PORT``).

Each job becomes one Dask task, submitted at once with its plan index as priority; outcomes are
reduced in plan order as they arrive, so the data are the local run's, byte for byte, whatever the
cluster's size. A worker that dies takes its running and queued tasks with it; the scheduler runs
them again on the others (a job is a pure function of its seed, so the rerun gives the same outcome).
A task that was running on every worker that died (Dask's ``KilledWorker``, after its allowed failures),
or a cluster left without any worker for ``--worker-timeout`` seconds, stops the study with one line.
Outcomes travel over Dask's own wire serialization only; nothing the study writes is a pickle.

Every worker must run the same social_foraging code as the client: each task checks a fingerprint
of the package's sources and refuses to run under other code, which would give other numbers.
"""

from __future__ import annotations

import functools
import hashlib
import logging
import math
import re
import socket
import time
import uuid
from pathlib import Path
from typing import Callable, Iterator

from social_foraging.errors import InputError
from social_foraging.experiments.workers import StudyStopped, describe

CONNECT_TIMEOUT_S = 10.0      # a reachable scheduler answers in milliseconds
POLL_S = 0.1                  # s between looks for finished tasks (as_completed's own wait step)
WORKER_CHECK_S = 1.0          # s between counts of the scheduler's workers while none has finished
ADDRESS = re.compile(r"^(tcp)://(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):(\d{1,5})$")
PACKAGE = Path(__file__).resolve().parents[1]


@functools.lru_cache(maxsize=1)
def code_fingerprint() -> str:
    """sha256 over the package's Python sources (relative path and bytes, in path order)."""
    digest = hashlib.sha256()
    for path in sorted(PACKAGE.rglob("*.py")):
        digest.update(str(path.relative_to(PACKAGE)).encode("utf-8") + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()[:16]


class CodeMismatch(RuntimeError):
    """A worker runs social_foraging sources other than the client's."""


def run_checked(job_runner: Callable, fingerprint: str, job):
    """On a worker: run ``job`` with ``job_runner`` if this worker's sources are the client's."""
    from social_foraging.core.refcounts import use_plain_refcounts
    use_plain_refcounts()
    here = code_fingerprint()
    if here != fingerprint:
        raise CodeMismatch(f"sources {here} differ from the client's {fingerprint}")
    return job_runner(job)


def check_address(address: str) -> str:
    """``address`` if it reads ``tcp://HOST:PORT``; InputError naming --scheduler if not."""
    match = ADDRESS.match(address)
    if match is None or not 0 < int(match.group(3)) < 65536:
        raise InputError("--scheduler", "", f"{address!r} is not a scheduler address like tcp://HOST:PORT")
    return address


def _probe(address: str) -> None:
    """Open and close a TCP connection to the scheduler: a refused port or an unknown host fails here at
    once, where Dask's client would retry until its timeout."""
    _, host, port = ADDRESS.match(address).groups()
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=CONNECT_TIMEOUT_S).close()
    except OSError as exc:
        raise InputError("--scheduler", "", f"cannot reach the Dask scheduler at {address}: "
                                            f"{exc.strerror or exc}") from None


def connect(address: str):
    """A Dask client of the scheduler at ``address``; InputError (one line, exit 2) if it cannot connect."""
    from distributed import Client

    check_address(address)
    _probe(address)
    # The client's own log lines about a failed or lost connection would repeat the one line we print
    # (distributed gives its client logger a level of its own).
    for name in ("distributed", "distributed.client"):
        logging.getLogger(name).setLevel(logging.CRITICAL)
    try:
        return Client(address, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
    except (OSError, TimeoutError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise InputError("--scheduler", "", f"cannot reach the Dask scheduler at {address}: {reason}") from None


def cluster_workers(client) -> int:
    """Workers the scheduler has now."""
    return len(client.nthreads())


def _worker_count(client) -> int:
    """Workers the scheduler has now; 0 when the scheduler cannot be asked (it is gone too)."""
    try:
        return cluster_workers(client)
    except (OSError, TimeoutError):
        return 0


def _outcome(future, result, name: str):
    """The outcome of a finished task, from ``as_completed(with_results=True)``; one-line errors for other
    code, for a task that kills its workers and for a task the cluster dropped (the scheduler is lost)."""
    from distributed import KilledWorker

    if isinstance(result, BaseException):  # the task was cancelled
        raise StudyStopped(f"the Dask cluster dropped {name} ({getattr(result, 'reason', result)})")
    if future.status != "error":
        return result
    _, error, trace = result
    if isinstance(error, CodeMismatch):
        raise InputError("--scheduler", "", f"a worker runs other social_foraging code: {error}; "
                                            "install the same version on every worker")
    if isinstance(error, KilledWorker):
        raise StudyStopped(f"{name} was running on each of {error.allowed_failures + 1} Dask workers that died "
                           "(KilledWorker)")
    raise error.with_traceback(trace)


def cluster_outcomes(client, jobs: list, job_runner: Callable, worker_timeout: float) -> Iterator:
    """Run ``jobs`` on the cluster; yield ``(index, outcome)`` of each as it finishes.

    Keys are unique to this run, so two studies on one scheduler never share a result. When the cluster has
    had no worker for ``worker_timeout`` s the study stops (StudyStopped); whatever way this ends, the jobs
    not finished are cancelled on the scheduler.
    """
    from distributed import as_completed

    run = uuid.uuid4().hex[:12]
    fingerprint = code_fingerprint()
    futures = [client.submit(run_checked, job_runner, fingerprint, job, key=f"study-{run}-{index}",
                             priority=-index, pure=False)
               for index, job in enumerate(jobs)]
    index_of = {future.key: index for index, future in enumerate(futures)}
    finished: set[int] = set()
    # Results are gathered in the client's own thread: this one never waits on a result that a dead worker
    # held (the scheduler computes it again, when a worker comes), so it can count the workers meanwhile.
    completed = as_completed(futures, loop=client.loop, with_results=True, raise_errors=False)
    absent = _Absence(client, worker_timeout)
    try:
        while not completed.is_empty():
            if not completed.has_ready():
                absent.check()
                time.sleep(POLL_S)
                continue
            for future, result in completed.next_batch(block=False):
                index = index_of[future.key]
                outcome = _outcome(future, result, describe(jobs[index]))
                finished.add(index)
                future.release()
                yield index, outcome
    finally:
        client.cancel([f for index, f in enumerate(futures) if index not in finished])


class _Absence:
    """How long the cluster has had no worker; StudyStopped once that is longer than ``timeout`` s."""

    def __init__(self, client, timeout: float) -> None:
        self._client = client
        self._timeout = timeout
        self._checked = -math.inf
        self._since: float | None = None

    def check(self) -> None:
        """Count the workers (at most once per WORKER_CHECK_S); raise StudyStopped past the timeout."""
        now = time.monotonic()
        if now - self._checked < WORKER_CHECK_S:
            return
        self._checked = now
        if _worker_count(self._client):
            self._since = None
            return
        self._since = now if self._since is None else self._since
        if now - self._since > self._timeout:
            raise StudyStopped(f"the Dask cluster at {self._client.scheduler.address} has had no worker for "
                               f"{self._timeout:g} s")
