"""Saved experiments (experiment_store): bit-for-bit reloads, keys that follow what an experiment depends on,
and a resumed study that runs only the missing experiments and reduces to the uninterrupted study's numbers."""

import dataclasses
import shutil

import numpy as np
import pytest

from social_foraging.errors import InputError
from social_foraging.experiments.experiment_store import ExperimentStore
from social_foraging.experiments.study import SOCIAL, JobOutcome, plan_jobs, run_study
from social_foraging.experiments.study_config import DEFAULT_SCENARIO_DIR, StudyConfig

from synthetic_core import run_rejecting_job, run_synthetic_job

CONFIG = StudyConfig(scenarios=("scenario_2",), experiments=3, trials=60, final_window=10, ablation=False,
                     readings=("paper_table_1",), workers=1, seed=11)


def assert_same_outcome(a: JobOutcome, b: JobOutcome) -> None:
    for item in dataclasses.fields(JobOutcome):
        x, y = getattr(a, item.name), getattr(b, item.name)
        if item.name == "curves":
            assert x.keys() == y.keys()
            for name in x:
                assert x[name].dtype == y[name].dtype and x[name].tobytes() == y[name].tobytes()
        elif isinstance(x, np.ndarray):
            assert x.dtype == y.dtype and x.tobytes() == y.tobytes()
        elif isinstance(x, float):
            assert np.float64(x).tobytes() == np.float64(y).tobytes(), item.name
        else:
            assert x == y


def test_a_saved_outcome_reloads_bit_for_bit(tmp_path):
    store = ExperimentStore(tmp_path, run_synthetic_job)
    job = plan_jobs(CONFIG)[1]
    outcome = dataclasses.replace(run_synthetic_job(job), convergence_trial=float("nan"))
    store.save(job, outcome)
    assert store.has(job) and store.path(job).parent == tmp_path / "experiments"
    assert_same_outcome(store.load(job), outcome)
    assert not list((tmp_path / "experiments").glob("*.tmp"))  # written atomically: no leftover


def test_the_key_follows_what_the_experiment_depends_on(tmp_path):
    store = ExperimentStore(tmp_path, run_synthetic_job)
    job = plan_jobs(CONFIG)[0]
    same_file = tmp_path / "elsewhere" / "scenario_2.yaml"
    same_file.parent.mkdir()
    shutil.copy(DEFAULT_SCENARIO_DIR / "scenario_2.yaml", same_file)
    commented = tmp_path / "commented" / "scenario_2.yaml"
    commented.parent.mkdir()
    commented.write_text(same_file.read_text() + "# a comment\n")
    edited = tmp_path / "edited" / "scenario_2.yaml"
    edited.parent.mkdir()
    edited.write_text(same_file.read_text().replace("grip_time: 2.0", "grip_time: 2.5", 1))
    # What the outcome depends on changes the file; where the scenario file lies, its comments and the
    # study's size do not.
    assert store.path(dataclasses.replace(job, scenario_path=str(same_file))) == store.path(job)
    assert store.path(dataclasses.replace(job, scenario_path=str(commented))) == store.path(job)
    assert store.path(plan_jobs(dataclasses.replace(CONFIG, experiments=7))[0]) == store.path(job)
    others = [dataclasses.replace(job, trials=61), dataclasses.replace(job, seed=12),
              dataclasses.replace(job, exploration="epsilon_both"), dataclasses.replace(job, fast=False),
              dataclasses.replace(job, scenario_path=str(edited))]
    paths = {store.path(other) for other in others}
    assert len(paths) == len(others) and store.path(job) not in paths
    assert ExperimentStore(tmp_path, run_rejecting_job).path(job) != store.path(job)


def test_a_saved_file_of_another_experiment_is_refused_with_its_name(tmp_path):
    store = ExperimentStore(tmp_path, run_synthetic_job)
    first, second = plan_jobs(CONFIG)[:2]
    store.save(second, run_synthetic_job(second))
    store.path(second).rename(store.path(first))
    with pytest.raises(InputError, match=f"{store.path(first).name}: cannot reuse this saved experiment"):
        store.load(first)


def condition_numbers(study):
    """Every number of every ConditionResult (arrays as their bytes)."""
    numbers = {}
    for key, result in study.conditions.items():
        for item in dataclasses.fields(result):
            value = getattr(result, item.name)
            if isinstance(value, dict):
                numbers.update({(key, item.name, name): curve.tobytes() for name, curve in value.items()})
            else:
                numbers[(key, item.name)] = value.tobytes() if isinstance(value, np.ndarray) else value
    return numbers


def test_resume_reuses_the_saved_experiments_and_gives_the_uninterrupted_numbers(tmp_path, capsys):
    bigger = dataclasses.replace(CONFIG, experiments=5)
    uninterrupted = run_study(bigger, progress=False, job_runner=run_synthetic_job)
    store = ExperimentStore(tmp_path, run_synthetic_job)
    run_study(CONFIG, progress=False, job_runner=run_synthetic_job, store=store)    # the first 3 of 5, saved
    # A saved file under another key (an edited scenario file) is not reused; the resume says it saw it.
    stale = dataclasses.replace(plan_jobs(CONFIG)[0], trials=61)
    store.save(stale, run_synthetic_job(stale))
    capsys.readouterr()
    resumed = run_study(dataclasses.replace(bigger, resume=True), progress=False, job_runner=run_synthetic_job,
                        store=store)
    line = capsys.readouterr().err.strip()
    assert line == (f"resuming: 6 of 10 experiments saved in {store.directory}; 1 saved under other settings, "
                    "scenarios or code run again")
    assert condition_numbers(resumed) == condition_numbers(uninterrupted)
    assert store.count(plan_jobs(bigger)) == 10


def test_resume_takes_the_saved_outcome_instead_of_running_it(tmp_path):
    store = ExperimentStore(tmp_path, run_synthetic_job)
    job = plan_jobs(CONFIG)[0]
    assert job.condition == SOCIAL
    store.save(job, dataclasses.replace(run_synthetic_job(job), final_completion_time=-1.0))
    resumed = run_study(dataclasses.replace(CONFIG, resume=True), progress=False, job_runner=run_synthetic_job,
                        store=store)
    assert resumed.conditions[("scenario_2", SOCIAL)].final_completion_time[0] == -1.0
