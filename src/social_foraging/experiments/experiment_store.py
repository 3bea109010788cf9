"""Finished experiments on disk, one ``.npz`` file each, so that an interrupted study resumes where it stopped.

The study saves each experiment's outcome atomically as it completes, in ``<out>/experiments/``, under a name
that carries a key of everything the outcome depends on: the job's settings (scenario, condition, experiment,
trials, seed, windows, exploration reading, compiled or plain core), the scenario's content (``scenario_hash``:
everything the trainer reads, not the file's comments or layout), the function that ran it, the fingerprint of the ``social_foraging`` sources (the kernels among them) and the numpy
and numba versions. ``--resume`` reuses a file only under its own key, so an experiment saved under other
settings, another scenario or other code is never reused: it runs again. Outcomes are reloaded bit for bit
(float64 arrays, no pickle), so a resumed study writes the same bytes as an uninterrupted one.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import io
import json
from importlib import metadata
from pathlib import Path
from typing import Callable, Iterable

import numpy as np

from social_foraging.errors import InputError
from social_foraging.atomic_write import write_bytes_atomic
from social_foraging.experiments.cluster import code_fingerprint
from social_foraging.experiments.study import Job, JobOutcome

DIRECTORY = "experiments"
KEY_DIGITS = 16                      # 64 bits of sha256: no two dependency sets meet by chance
CURVE_PREFIX = "curve."
DEPENDS_ON = "depends_on"
_IDENTITY = ("scenario", "condition", "experiment")    # of the outcome; the job supplies them on load


@functools.lru_cache(maxsize=None)
def _scenario_hash(path: str) -> str:
    from social_foraging.core.scenario import scenario_hash
    from social_foraging.scenario_file import load_scenario

    return scenario_hash(load_scenario(path))


@functools.lru_cache(maxsize=1)
def _versions() -> dict[str, str]:
    return {name: metadata.version(name) for name in ("numpy", "numba")}


def depends_on(job: Job, job_runner: Callable) -> dict:
    """Everything the outcome of ``job`` run by ``job_runner`` depends on, as JSON-ready data."""
    settings = dataclasses.asdict(job)
    settings["scenario_hash"] = _scenario_hash(settings.pop("scenario_path"))
    return {**settings, "runner": f"{job_runner.__module__}.{job_runner.__qualname__}", "code": code_fingerprint(),
            **_versions()}


def _encode(job: Job, outcome: JobOutcome, dependencies: str) -> bytes:
    arrays = {DEPENDS_ON: np.array(dependencies)}
    for item in dataclasses.fields(JobOutcome):
        value = getattr(outcome, item.name)
        if item.name == "curves":
            arrays.update({CURVE_PREFIX + name: np.asarray(curve, dtype=np.float64) for name, curve in value.items()})
        elif item.name not in _IDENTITY:
            arrays[item.name] = np.asarray(value, dtype=np.float64)
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    return buffer.getvalue()


def _decode(job: Job, data) -> JobOutcome:
    values: dict = {"scenario": job.scenario, "condition": job.condition, "experiment": job.experiment,
                    "curves": {name[len(CURVE_PREFIX):]: data[name] for name in data.files
                               if name.startswith(CURVE_PREFIX)}}
    for item in dataclasses.fields(JobOutcome):
        if item.name not in values:
            array = data[item.name]
            values[item.name] = float(array) if array.ndim == 0 else array
    return JobOutcome(**values)


class ExperimentStore:
    """The saved experiments of a study writing to ``out``, keyed for ``job_runner``.

    A study of other jobs keeps its own store by overriding ``directory_name``, ``_stem`` (a job's name, unique in
    its plan), ``encode`` and ``decode``; its jobs have a ``scenario_path`` field, as ``Job`` does."""

    directory_name = DIRECTORY

    def __init__(self, out: Path, job_runner: Callable) -> None:
        self.directory = Path(out) / self.directory_name
        self._runner = job_runner

    def encode(self, job, outcome, dependencies: str) -> bytes:
        """The file's bytes: ``outcome`` and the ``dependencies`` it was saved under."""
        return _encode(job, outcome, dependencies)

    def decode(self, job, data):
        """The outcome of ``job`` from its loaded ``.npz`` file."""
        return _decode(job, data)

    def _dependencies(self, job: Job) -> str:
        return json.dumps(depends_on(job, self._runner), sort_keys=True)

    def _stem(self, job: Job) -> str:
        return f"{job.scenario}.{job.condition}.{job.experiment:05d}"

    def path(self, job: Job) -> Path:
        """File of ``job``'s outcome under this study's key."""
        key = hashlib.sha256(self._dependencies(job).encode("utf-8")).hexdigest()[:KEY_DIGITS]
        return self.directory / f"{self._stem(job)}.{key}.npz"

    def save(self, job: Job, outcome: JobOutcome) -> None:
        """Write ``outcome`` atomically (a reader sees no file or the whole file)."""
        self.directory.mkdir(parents=True, exist_ok=True)
        write_bytes_atomic(self.path(job), self.encode(job, outcome, self._dependencies(job)))

    def has(self, job: Job) -> bool:
        """Whether ``job``'s outcome is saved under this study's key."""
        return self.path(job).is_file()

    def load(self, job: Job) -> JobOutcome:
        """The saved outcome of ``job``; InputError naming the file if it is unreadable or not this job's."""
        path = self.path(job)
        try:
            with np.load(path, allow_pickle=False) as data:
                if str(data[DEPENDS_ON]) != self._dependencies(job):
                    raise ValueError("it was saved for another experiment")
                return self.decode(job, data)
        except (OSError, ValueError, KeyError) as exc:
            raise InputError(path, "", f"cannot reuse this saved experiment ({exc}); delete it to run it again")

    def other_keys(self, jobs: Iterable[Job]) -> int:
        """Saved files of these experiments under another key (other settings, scenario or code)."""
        if not self.directory.is_dir():
            return 0
        wanted = {self._stem(job): self.path(job).name for job in jobs}
        return sum(1 for path in self.directory.glob("*.npz")
                   if wanted.get(path.name.rsplit(".", 2)[0], path.name) != path.name)

    def count(self, jobs: Iterable[Job]) -> int:
        """How many of ``jobs`` are saved under this study's key."""
        return sum(self.has(job) for job in jobs)

    def progress(self, jobs: list[Job]) -> str:
        """'N of M experiments finished, saved in DIR; ...' for a study that stopped before its end."""
        done = self.count(jobs)
        rest = (f"run the other {len(jobs) - done}" if done < len(jobs) else "write the report")
        return (f"{done} of {len(jobs)} experiments finished, saved in {self.directory}; "
                f"rerun with --resume to {rest}")

    def discard(self, jobs: Iterable[Job]) -> None:
        """Delete the saved files of ``jobs`` (their results are in the report now), and the directory if empty."""
        for job in jobs:
            self.path(job).unlink(missing_ok=True)
        if self.directory.is_dir() and not any(self.directory.iterdir()):
            self.directory.rmdir()
