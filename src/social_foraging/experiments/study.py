"""The paper's Monte Carlo study (Sec. IV) over a process pool or a Dask cluster (``experiments.cluster``).

A *job* is one experiment (one random placement, fresh learners, ``trials`` learning trials) of one
condition on one scenario. Experiment e of scenario s draws everything from
``SeedSequence(seed, spawn_key=(crc32(s), e))`` -- the same tree ``SeedSequence(seed).spawn`` builds
-- split into a placement stream and a learning stream, so:

- every condition of an experiment sees the same placement and the same learning stream
  (common random numbers: condition differences are not placement luck);
- a job's outcome depends only on (seed, scenario, experiment, condition), never on scheduling,
  and jobs are reduced in plan order, so the data are byte-identical whatever the worker count.
"""

from __future__ import annotations

import dataclasses
import functools
import sys
import time
import zlib
from dataclasses import dataclass, field
from typing import Callable, Iterable, Iterator

import numpy as np
from tqdm import tqdm

from social_foraging.experiments.cluster import cluster_outcomes, cluster_workers
from social_foraging.experiments.stats import convergence_trial, t_critical
from social_foraging.experiments.study_config import StudyConfig, scenario_label
from social_foraging.experiments.workers import in_plan_order, local_outcomes

SOCIAL = "social"
NON_SOCIAL = "non_social"
ABLATION_PREFIX = "without_"
READING_SEPARATOR = "@"       # "social@epsilon_both": a main-study condition under another exploration reading
CURVES = ("completion_time", "min_value", "distinct_states", "distinct_state_actions", "robot_states",
          "robot_state_actions")


def ablation_condition(component: str) -> str:
    """Condition name of the social condition with ``component`` switched off."""
    return ABLATION_PREFIX + component


def reading_condition(condition: str, exploration: str, default: str) -> str:
    """Name of ``condition`` under an exploration reading (the plain name under the study's default)."""
    return condition if exploration == default else f"{condition}{READING_SEPARATOR}{exploration}"


def split_reading(name: str, default: str) -> tuple[str, str]:
    """(condition, exploration reading) of a condition name from ``reading_condition``."""
    condition, _, exploration = name.partition(READING_SEPARATOR)
    return condition, exploration or default


@dataclass(frozen=True)
class Job:
    """One experiment of one condition on one scenario."""

    scenario: str  # label (file stem)
    scenario_path: str
    condition: str  # SOCIAL, NON_SOCIAL or ablation_condition(component)
    experiment: int
    trials: int
    seed: int
    final_window: int
    moving_average: int
    convergence_fraction: float
    fast: bool
    exploration: str = "paper_table_1"  # the study's default reading; a condition name may name another


@dataclass
class JobOutcome:
    """Per-trial curves and per-experiment scalars of one job (what the parent aggregates)."""

    scenario: str
    condition: str
    experiment: int
    curves: dict[str, np.ndarray]  # name -> (trials,) float64
    final_completion_time: float  # mean completion time over the final window, s
    convergence_trial: float  # 90% convergence trial of this experiment's min_V curve (nan: flat)
    final_distinct_states: float  # the team's union of states decided in
    final_distinct_state_actions: float
    final_robot_states: float  # entries of the robots' own tables, summed over the team
    final_robot_state_actions: float
    conflicts_avoided: float  # per trial, mean over the final window
    aborted_actions: float  # per trial, mean over the final window
    role_share: np.ndarray  # (picker, sweeper) share of all role choices over the final window


def scenario_key(label: str) -> int:
    """Stable integer key of a scenario for seeding (crc32 of its label)."""
    return zlib.crc32(label.encode("utf-8"))


def experiment_streams(seed: int, label: str, experiment: int) -> tuple[np.random.SeedSequence, np.random.SeedSequence]:
    """(placement, learning) seed sequences of one experiment; independent of the condition."""
    root = np.random.SeedSequence(seed, spawn_key=(scenario_key(label), experiment))
    placement, learning = root.spawn(2)
    return placement, learning


def plan_conditions(config: StudyConfig) -> list[tuple[str, str]]:
    """(scenario, condition) pairs to run, main study first, then the ablation's extra conditions."""
    pairs: list[tuple[str, str]] = []
    for scenario in config.scenarios:
        pairs += [(scenario, SOCIAL), (scenario, NON_SOCIAL)]
    for exploration in config.readings:
        if exploration != config.exploration:
            pairs += [(scenario, reading_condition(c, exploration, config.exploration))
                      for scenario in config.scenarios for c in (SOCIAL, NON_SOCIAL)]
    if config.ablation:
        ablation = [(config.ablation_scenario, SOCIAL), (config.ablation_scenario, NON_SOCIAL)]
        ablation += [(config.ablation_scenario, ablation_condition(c)) for c in config.ablation_components]
        have = {(scenario_label(s), c) for s, c in pairs}
        pairs += [pair for pair in ablation if (scenario_label(pair[0]), pair[1]) not in have]
    return pairs


def plan_jobs(config: StudyConfig) -> list[Job]:
    """Every job of the study, in the fixed order in which results are reduced."""
    def jobs(pairs, experiments: int, trials: int) -> list[Job]:
        window = config.final_window_for(trials)
        return [Job(scenario_label(scenario), str(config.scenario_path(scenario)), condition, experiment, trials,
                    config.seed, window, config.moving_average, config.convergence_fraction, config.fast,
                    config.exploration)
                for scenario, condition in pairs for experiment in range(experiments)]

    beyond = [(scenario, condition) for scenario in config.beyond_paper for condition in (SOCIAL, NON_SOCIAL)]
    return (jobs(plan_conditions(config), config.experiments, config.trials)
            + jobs(beyond, config.beyond_experiments, config.beyond_trials))


@functools.lru_cache(maxsize=None)
def _load_scenario(path: str):
    from social_foraging.scenario_file import load_scenario

    return load_scenario(path)


def with_exploration(scenario, exploration: str):
    """The scenario as the exploration reading runs it: ``paper_table_1`` turns the path level's epsilon
    off (Table I's greedy eq. 8); ``epsilon_both`` keeps the scenario's own schedule."""
    from social_foraging.core.scenario import ScheduleSpec

    if exploration == "epsilon_both":
        return scenario
    if exploration != "paper_table_1":
        raise ValueError(f"unknown exploration reading {exploration!r}")
    greedy = dataclasses.replace(scenario.learning, exploration=ScheduleSpec(0.0, 0.0, 0))
    return dataclasses.replace(scenario, learning=greedy)


def build_condition(name: str):
    """The core's Condition for a study condition name."""
    from social_foraging.core.trainer import Condition

    if name == SOCIAL:
        return Condition.social_default()
    if name == NON_SOCIAL:
        return Condition.non_social()
    if name.startswith(ABLATION_PREFIX):
        return Condition.without(name[len(ABLATION_PREFIX):])
    raise ValueError(f"unknown condition {name!r}")


def summarize_experiment(job: Job, result) -> JobOutcome:
    """Reduce the core's ExperimentResult to the curves and scalars the study reports."""
    curves = {name: np.asarray(getattr(result, name), dtype=np.float64) for name in CURVES}
    for name, curve in curves.items():
        if curve.shape != (job.trials,):
            raise ValueError(f"ExperimentResult.{name} has shape {curve.shape}, expected ({job.trials},)")
    window = slice(job.trials - job.final_window, job.trials)
    role_counts = np.asarray(result.role_counts, dtype=np.float64)
    # (trials, robots, roles): share of each role among all role choices of the final window.
    role_totals = role_counts[window].reshape(-1, role_counts.shape[-1]).sum(axis=0)
    role_share = role_totals / role_totals.sum() if role_totals.sum() > 0 else role_totals
    return JobOutcome(
        scenario=job.scenario,
        condition=job.condition,
        experiment=job.experiment,
        curves=curves,
        final_completion_time=float(curves["completion_time"][window].mean()),
        convergence_trial=convergence_trial(curves["min_value"], job.convergence_fraction, job.moving_average,
                                            job.final_window),
        final_distinct_states=float(curves["distinct_states"][-1]),
        final_distinct_state_actions=float(curves["distinct_state_actions"][-1]),
        final_robot_states=float(curves["robot_states"][-1]),
        final_robot_state_actions=float(curves["robot_state_actions"][-1]),
        conflicts_avoided=float(np.asarray(result.conflicts_avoided, dtype=np.float64)[window].mean()),
        aborted_actions=float(np.asarray(result.aborted_actions, dtype=np.float64)[window].mean()),
        role_share=role_share,
    )


def run_job(job: Job) -> JobOutcome:
    """Run one experiment with the real core (placement and learning from the experiment's streams)."""
    from social_foraging.core.scenario import place_entities
    from social_foraging.core.trainer import run_experiment

    condition, exploration = split_reading(job.condition, job.exploration)
    scenario = with_exploration(_load_scenario(job.scenario_path), exploration)
    placement_stream, learning_stream = experiment_streams(job.seed, job.scenario, job.experiment)
    placement = place_entities(scenario, np.random.default_rng(placement_stream))
    result = run_experiment(scenario, build_condition(condition), placement, job.trials,
                            np.random.default_rng(learning_stream), fast=job.fast)
    return summarize_experiment(job, result)


@dataclass
class ConditionResult:
    """Everything the study keeps of one condition on one scenario, over its experiments."""

    scenario: str
    condition: str
    experiments: int
    curve_mean: dict[str, np.ndarray]  # name -> (trials,) mean over experiments
    curve_half_width: dict[str, np.ndarray]  # name -> (trials,) CI half-width of that mean
    final_completion_time: np.ndarray  # (experiments,)
    convergence_trial: np.ndarray  # (experiments,), nan where an experiment's min_V curve is flat
    final_distinct_states: np.ndarray
    final_distinct_state_actions: np.ndarray
    final_robot_states: np.ndarray
    final_robot_state_actions: np.ndarray
    conflicts_avoided: np.ndarray
    aborted_actions: np.ndarray
    role_share: np.ndarray  # (experiments, roles)

    @property
    def trials(self) -> int:
        """Trials per experiment of this condition."""
        return len(self.curve_mean["completion_time"])


@dataclass
class _Accumulator:
    """Welford running mean/variance of each curve, fed in plan order (deterministic floats)."""

    count: int = 0
    mean: dict[str, np.ndarray] = field(default_factory=dict)
    m2: dict[str, np.ndarray] = field(default_factory=dict)
    outcomes: list[JobOutcome] = field(default_factory=list)

    def add(self, outcome: JobOutcome) -> None:
        self.count += 1
        for name, curve in outcome.curves.items():
            if name not in self.mean:
                self.mean[name] = np.zeros_like(curve)
                self.m2[name] = np.zeros_like(curve)
            delta = curve - self.mean[name]
            self.mean[name] += delta / self.count
            self.m2[name] += delta * (curve - self.mean[name])
        outcome.curves = {}  # the running moments keep what the report needs
        self.outcomes.append(outcome)

    def finish(self, scenario: str, condition: str, confidence: float) -> ConditionResult:
        critical = t_critical(self.count, confidence)
        half_width = {}
        for name, m2 in self.m2.items():
            if self.count < 2:
                half_width[name] = np.full_like(m2, np.nan)
            else:
                half_width[name] = critical * np.sqrt(m2 / (self.count - 1) / self.count)
        outcomes = sorted(self.outcomes, key=lambda o: o.experiment)

        def column(name: str) -> np.ndarray:
            return np.array([getattr(o, name) for o in outcomes], dtype=np.float64)

        return ConditionResult(
            scenario=scenario, condition=condition, experiments=self.count,
            curve_mean=dict(self.mean), curve_half_width=half_width,
            final_completion_time=column("final_completion_time"), convergence_trial=column("convergence_trial"),
            final_distinct_states=column("final_distinct_states"),
            final_distinct_state_actions=column("final_distinct_state_actions"),
            final_robot_states=column("final_robot_states"),
            final_robot_state_actions=column("final_robot_state_actions"),
            conflicts_avoided=column("conflicts_avoided"), aborted_actions=column("aborted_actions"),
            role_share=np.array([o.role_share for o in outcomes], dtype=np.float64),
        )


@dataclass
class StudyResult:
    """The reduced study: one ConditionResult per (scenario, condition), plus run facts."""

    config: StudyConfig
    conditions: dict[tuple[str, str], ConditionResult]
    wall_time_s: float
    jobs: int
    workers: int  # local worker processes, or the cluster's workers when the study started


def reduce_outcomes(config: StudyConfig, outcomes: Iterable[JobOutcome]) -> dict[tuple[str, str], ConditionResult]:
    """Aggregate job outcomes (in plan order) into one ConditionResult per (scenario, condition)."""
    accumulators: dict[tuple[str, str], _Accumulator] = {}
    for outcome in outcomes:
        accumulators.setdefault((outcome.scenario, outcome.condition), _Accumulator()).add(outcome)
    return {key: acc.finish(key[0], key[1], config.confidence) for key, acc in accumulators.items()}


def run_study(config: StudyConfig, *, progress: bool = True,
              job_runner: Callable[[Job], JobOutcome] = run_job, client=None, store=None) -> StudyResult:
    """Run every job of ``config`` (``job_runner`` must be a picklable top-level function) on local worker
    processes, or on the Dask cluster of ``client`` (``experiments.cluster.connect``) when given.

    With a ``store`` (``experiment_store.ExperimentStore``) each outcome is saved as it arrives, and with
    ``config.resume`` the jobs it already holds are loaded from it instead of run.
    """
    jobs = plan_jobs(config)
    saved = resumed_jobs(store, jobs, config.resume)
    todo = [i for i in range(len(jobs)) if i not in saved]
    workers = max(1, min(config.workers, len(todo)))
    started = time.perf_counter()
    bar = tqdm(total=len(jobs), initial=len(saved), unit="exp", desc="study", disable=not progress,
               dynamic_ncols=True)
    with bar:
        if client is None:
            runs = local_outcomes([jobs[i] for i in todo], job_runner, workers)
        else:
            workers = cluster_workers(client)
            runs = cluster_outcomes(client, [jobs[i] for i in todo], job_runner, config.worker_timeout)

        def arrivals() -> Iterator[tuple[int, JobOutcome]]:
            for position, outcome in runs:
                if store is not None:
                    store.save(jobs[todo[position]], outcome)
                bar.set_postfix_str(f"{outcome.scenario} {outcome.condition}", refresh=False)
                bar.update(1)
                yield todo[position], outcome

        outcomes = in_plan_order(len(jobs), arrivals(), lambda i: store.load(jobs[i]) if i in saved else None)
        conditions = reduce_outcomes(config, outcomes)
    return StudyResult(config, conditions, time.perf_counter() - started, len(jobs), workers)


def resumed_jobs(store, jobs: list, resume: bool) -> set[int]:
    """With ``resume`` and a ``store`` (an ``experiment_store.ExperimentStore``): the indices of the ``jobs`` it holds
    under this run's key, said in one line on stderr with how many saved files it does not reuse (another key).
    Else none."""
    if not resume or store is None:
        return set()
    saved = {i for i, job in enumerate(jobs) if store.has(job)}
    others = store.other_keys(jobs)
    note = f"; {others} saved under other settings, scenarios or code run again" if others else ""
    tqdm.write(f"resuming: {len(saved)} of {len(jobs)} experiments saved in {store.directory}{note}", file=sys.stderr)
    return saved
