"""The study end to end: check the inputs, run every experiment, write every output."""

from __future__ import annotations

import contextlib
from pathlib import Path
from typing import Callable, Iterator

from social_foraging.experiments.complexity import paper_numbers, scenario_bounds
from social_foraging.experiments.experiment_store import ExperimentStore
from social_foraging.experiments.paper_claims import Claim
from social_foraging.experiments.study import Job, JobOutcome, plan_jobs, run_job, run_study
from social_foraging.experiments.study_config import (StudyConfig, check_output_dir, needed_scenarios, scenario_label,
                                                      validate)
from social_foraging.experiments.workers import StudyStopped


def scenario_teams(config: StudyConfig) -> dict[str, tuple[int, int]]:
    """(robots, entities) of every scenario the study needs, loading (and so validating) each file."""
    from social_foraging.scenario_file import load_scenario

    teams = {}
    for scenario in needed_scenarios(config):
        loaded = load_scenario(config.scenario_path(scenario))
        teams[scenario_label(scenario)] = (loaded.n_robots, loaded.entities.count)
    return teams


@contextlib.contextmanager
def _study_client(scheduler: str | None) -> Iterator:
    """The Dask client of ``scheduler`` for the study's length, or None (local worker processes)."""
    if scheduler is None:
        yield None
        return
    from social_foraging.experiments.cluster import connect
    client = connect(scheduler)
    try:
        yield client
    finally:
        client.close()


class StudyInterrupted(Exception):
    """Ctrl-C ended the study; the message says what finished and where it is saved."""


def reproduce(config: StudyConfig, *, argv: list[str] | None = None, progress: bool = True,
              job_runner: Callable[[Job], JobOutcome] = run_job) -> list[Claim]:
    """Validate ``config`` and the scenario files, run the study, write ``config.out``; return the claims.

    Every input is checked before anything is written, so bad input changes no file; with
    ``config.scheduler`` the scheduler is reached first too. Each finished experiment is saved in
    ``<out>/experiments`` as it completes, and deleted once the report is written. A study that cannot go on
    raises StudyStopped, and Ctrl-C StudyInterrupted, each saying how many experiments are saved and where.
    """
    store = None
    try:
        validate(config)
        teams = scenario_teams(config)
        with _study_client(config.scheduler) as client:
            out = check_output_dir(Path(config.out))
            store = ExperimentStore(out, job_runner)
            study = run_study(config, progress=progress, job_runner=job_runner, client=client, store=store)
        from social_foraging.experiments.report import write_outputs  # matplotlib: only once there is a study
        bounds = {label: scenario_bounds(*team) for label, team in teams.items()}
        claims = write_outputs(study, out, bounds, paper_numbers(), teams, argv)
        store.discard(plan_jobs(config))
    except StudyStopped as exc:
        raise StudyStopped(f"{exc}; {store.progress(plan_jobs(config))}") from None
    except KeyboardInterrupt:
        raise StudyInterrupted(store.progress(plan_jobs(config)) if store is not None
                               else "before any experiment ran") from None
    return claims
