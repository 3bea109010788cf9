"""A stand-in for the core's run_experiment, for orchestration tests only: curves shaped like the
study's (completion time falling with learning, cumulative distinct states), drawn from the job's
own seed streams, with the social condition better by construction."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from social_foraging.errors import InputError
from social_foraging.experiments.study import (SOCIAL, Job, JobOutcome, experiment_streams, split_reading,
                                              summarize_experiment)


def synthetic_result(job: Job) -> SimpleNamespace:
    placement_stream, learning_stream = experiment_streams(job.seed, job.scenario, job.experiment)
    placement_rng = np.random.default_rng(placement_stream)
    rng = np.random.default_rng(learning_stream)
    difficulty = placement_rng.uniform(0.9, 1.1)
    social = split_reading(job.condition, job.exploration)[0] == SOCIAL
    trials = np.arange(job.trials)
    level = (300.0 if social else 360.0) * difficulty
    completion = level * (1.0 + np.exp(-trials / 10.0)) + rng.normal(0.0, 5.0, job.trials)
    min_value = -level / 100.0 * (1.0 - np.exp(-trials / (5.0 if social else 12.0)))
    new_states = rng.poisson(0.5 if social else 1.5, job.trials)
    distinct_states = np.cumsum(new_states) + 1
    return SimpleNamespace(
        completion_time=completion, min_value=min_value, distinct_states=distinct_states,
        distinct_state_actions=distinct_states * 3, robot_states=distinct_states * 4,
        robot_state_actions=distinct_states * 9, conflicts_avoided=rng.poisson(2.0, job.trials) * social,
        aborted_actions=rng.poisson(1.0, job.trials), role_counts=rng.integers(0, 5, (job.trials, 5, 2)))


def run_synthetic_job(job: Job) -> JobOutcome:
    return summarize_experiment(job, synthetic_result(job))


def run_rejecting_job(job: Job) -> JobOutcome:
    """A core that rejects the scenario of experiment 1 (as place_entities does for an overfull field)."""
    if job.experiment == 1:
        raise InputError(job.scenario_path, "entities.count", "could not place 3 entities")
    return run_synthetic_job(job)
