"""Where the study's experiments run: local worker processes, and what they share with the Dask cluster.

Local workers are spawned processes (they start clean: no inherited threads or locks), each running one job
at a time sent over its own pipe, so the study's own process only waits and never sits in a long C call:
Ctrl-C reaches it at once. A worker that dies (SIGKILL, the OOM killer) gives its job back to the others; dead
workers are not replaced, so the study stops with ``StudyStopped`` as soon as the last one is gone, and never
waits for a result that cannot come. Workers ignore Ctrl-C (the terminal sends it to the whole process group;
the study ends them) and die with the study's process, however that ends (Linux ``PR_SET_PDEATHSIG``).
"""

from __future__ import annotations

import collections
import contextlib
import ctypes
import multiprocessing
import os
import signal
import sys
import threading
import traceback
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from typing import Callable, Iterable, Iterator

PR_SET_PDEATHSIG = 1          # <linux/prctl.h>
STOP_TIMEOUT_S = 5.0          # a worker told to stop exits in milliseconds; this is a failure bound


class StudyStopped(Exception):
    """The study cannot go on (its workers are gone, or an experiment kills every worker it runs on)."""


def describe(job) -> str:
    """'scenario_2 social experiment 3': a job as the study's messages name it."""
    return f"{job.scenario} {job.condition} experiment {job.experiment}"


def in_plan_order(count: int, arrivals: Iterable[tuple[int, object]],
                  saved: Callable[[int], object | None]) -> Iterator:
    """Outcomes 0..count-1 in plan order: ``saved(i)`` when it has one, else the ``(i, outcome)`` of
    ``arrivals``, which come in any order and wait here until those before them are in."""
    arrivals = iter(arrivals)
    waiting: dict[int, object] = {}
    for index in range(count):
        outcome = saved(index)
        while outcome is None:
            if index in waiting:
                outcome = waiting.pop(index)
            else:
                arrived, value = next(arrivals)
                waiting[arrived] = value
        yield outcome


def _die_with_parent(parent: int) -> None:
    """Have the kernel SIGKILL this process when the process that started it dies."""
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    if os.getppid() != parent:  # it died before the request took effect
        os._exit(1)


def _serve(job_runner: Callable, connection: Connection, parent: int) -> None:
    """A worker: run each job received, send back ("ok", index, outcome) or ("error", index, exception, text)."""
    from social_foraging.core.refcounts import use_plain_refcounts

    _die_with_parent(parent)
    use_plain_refcounts()  # this process runs only the study's kernels (core.refcounts)
    while True:
        try:
            message = connection.recv()
        except EOFError:
            return
        if message is None:
            return
        index, job = message
        try:
            reply = ("ok", index, job_runner(job))
        except Exception as exc:
            reply = ("error", index, exc, traceback.format_exc())
        try:
            connection.send(reply)
        except Exception as exc:  # an outcome or an error that does not pickle
            connection.send(("error", index, RuntimeError(f"{type(exc).__name__}: {exc}"), traceback.format_exc()))


class RemoteTraceback(Exception):
    """The traceback of an error raised in a worker, shown as the cause of the error re-raised here."""

    def __str__(self) -> str:
        return self.args[0]


@contextlib.contextmanager
def _sigint_ignored() -> Iterator[None]:
    """SIGINT ignored while processes start: they inherit SIG_IGN, and Python keeps an ignored SIGINT. The
    signal is blocked meanwhile, so a Ctrl-C in this moment stays pending for the study instead of being lost."""
    blocked = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        yield
    finally:
        if previous is not None:
            signal.signal(signal.SIGINT, previous)
        signal.pthread_sigmask(signal.SIG_SETMASK, blocked)


@dataclass
class _Worker:
    process: multiprocessing.process.BaseProcess
    connection: Connection
    index: int | None = None  # the job it runs


class LocalWorkers:
    """``count`` worker processes running ``job_runner`` (a picklable top-level function)."""

    def __init__(self, job_runner: Callable, count: int) -> None:
        context = multiprocessing.get_context("spawn")
        self.started = count
        self._workers: list[_Worker] = []
        try:
            with _sigint_ignored():
                for number in range(count):
                    mine, theirs = context.Pipe(duplex=True)
                    process = context.Process(target=_serve, args=(job_runner, theirs, os.getpid()), daemon=True,
                                              name=f"study-worker-{number}")
                    process.start()
                    theirs.close()
                    self._workers.append(_Worker(process, mine))
        except BaseException:  # a Ctrl-C held back while they started comes here
            self.kill()
            raise

    def run(self, jobs: list) -> Iterator[tuple[int, object]]:
        """Yield ``(index, outcome)`` of every job as it finishes; StudyStopped when no worker is left."""
        queue = collections.deque(range(len(jobs)))
        while queue or any(worker.index is not None for worker in self._workers):
            self._dispatch(queue, jobs)
            ready = set(wait([w.connection for w in self._workers] + [w.process.sentinel for w in self._workers]))
            # Replies first: a worker that sent its outcome and then died has finished that job.
            replies = [self._reply(w) for w in self._workers if w.connection in ready and w.index is not None]
            last = self._bury([w for w in self._workers if w.process.sentinel in ready], queue)
            self._dispatch(queue, jobs)  # the next jobs start before the caller saves these outcomes
            yield from (reply for reply in replies if reply is not None)
            if not self._workers:
                raise StudyStopped(self._all_gone(last, jobs))

    def _dispatch(self, queue: collections.deque, jobs: list) -> None:
        """Send the queue's next jobs to the idle workers."""
        for worker in self._workers:
            if worker.index is None and queue:
                worker.index = queue.popleft()
                # A worker that has died takes the job with it; _bury gives it back when its death shows.
                with contextlib.suppress(OSError):
                    worker.connection.send((worker.index, jobs[worker.index]))

    def _reply(self, worker: _Worker) -> tuple[int, object] | None:
        """``(index, outcome)`` that ``worker`` sent, or None if it died before sending it; re-raises the
        job's error."""
        try:
            reply = worker.connection.recv()
        except (EOFError, OSError):
            return None
        if reply[0] == "error":
            _, _, error, text = reply
            raise error from RemoteTraceback(text)
        worker.index = None
        return reply[1], reply[2]

    def _bury(self, dead: list[_Worker], queue: collections.deque) -> _Worker | None:
        """Remove the dead workers, giving their jobs back to the queue's front; the last of them."""
        for worker in dead:
            worker.process.join()  # dead already: this reaps it and sets its exit code
            self._workers.remove(worker)
            if worker.index is not None:
                queue.appendleft(worker.index)
        return dead[-1] if dead else None

    def _all_gone(self, last: _Worker, jobs: list) -> str:
        code = last.process.exitcode
        how = f"signal {signal.Signals(-code).name}" if code is not None and code < 0 else f"exit code {code}"
        running = f", running {describe(jobs[last.index])}" if last.index is not None else ""
        return f"all {self.started} local workers died (the last by {how}{running})"

    def stop(self) -> None:
        """Tell every worker to exit and wait for it; kill the ones that do not."""
        for worker in self._workers:
            with contextlib.suppress(OSError):
                worker.connection.send(None)
        for worker in self._workers:
            worker.process.join(STOP_TIMEOUT_S)
        self.kill()

    def kill(self) -> None:
        """SIGKILL every worker still alive (jobs are pure functions: nothing of theirs needs saving) and reap it."""
        for worker in self._workers:
            if worker.process.is_alive():
                worker.process.kill()
        for worker in self._workers:
            worker.process.join()
            worker.connection.close()
        self._workers = []


def local_outcomes(jobs: list, job_runner: Callable, workers: int) -> Iterator[tuple[int, object]]:
    """``(index, outcome)`` of every job as it finishes, on ``workers`` local worker processes; the workers
    are gone when this ends, however it ends (Ctrl-C, an error, StudyStopped)."""
    if not jobs:
        return
    pool = LocalWorkers(job_runner, max(1, min(workers, len(jobs))))
    try:
        yield from pool.run(jobs)
        pool.stop()
    finally:
        pool.kill()
