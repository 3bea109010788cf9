"""The partial-observability study (``reproduce_paper.py --observability``): does social knowledge still pay
off when robots see less?

For scenarios 2 and 3, ``team_10`` and ``team_20``, two one-dimensional sweeps of the scenario's
``observation:`` block (``docs/model.md`` "Partial observability"): the sensor range (``entity_range`` =
``robot_range``) over inf, 8, 4, 2 m at no noise, and ``pose_noise`` over 0, 0.1, 0.3 m at full range
(the full-range, no-noise point is the paper's model and is run once for both sweeps). Every setting runs
both conditions on the same experiments (placement, learning stream and the robots' noise streams from
``study.experiment_streams``), so the social benefit, social minus non-social final completion time, is
paired over experiments. Writes ``observability.md``, ``observability.csv`` and ``observability.png``.
"""

from __future__ import annotations

import dataclasses
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from social_foraging.atomic_write import write_bytes_atomic, write_text_atomic
from social_foraging.experiments.experiment_store import DEPENDS_ON, ExperimentStore
from social_foraging.experiments.stats import mean_ci, paired_less

SCENARIOS = ("scenario_2", "scenario_3", "team_10", "team_20")
SENSOR_RANGES = (math.inf, 8.0, 4.0, 2.0)
POSE_NOISES = (0.0, 0.1, 0.3)
CONDITIONS = ("social", "non_social")
CONFIDENCE = 0.95
CONVERGENCE = (0.9, 5)            # the study's ~90 % point of the 5-trial moving average (Fig. 7)


@dataclass(frozen=True)
class Sizing:
    """Experiments x trials per (scenario, setting, condition)."""

    experiments: int
    trials: int


FULL = Sizing(experiments=20, trials=300)
QUICK = Sizing(experiments=2, trials=12)
QUICK_SCENARIOS = ("scenario_2", "team_10")


@dataclass(frozen=True)
class Setting:
    """One point of a sweep: sensor range (m, both ranges) and pose noise (m)."""

    sensor_range: float
    pose_noise: float

    @property
    def label(self) -> str:
        """``range=4 m, noise=0 m`` style, ``inf`` for the full field."""
        return f"range={self.sensor_range:g} m, noise={self.pose_noise:g} m"


def settings() -> list[Setting]:
    """The sweeps' distinct settings: the range sweep at no noise, then the noise sweep's noisy points."""
    return ([Setting(r, 0.0) for r in SENSOR_RANGES]
            + [Setting(math.inf, noise) for noise in POSE_NOISES if noise > 0.0])


@dataclass(frozen=True)
class ObservabilityJob:
    """One experiment of one condition at one setting."""

    scenario: str
    setting: Setting
    condition: str
    experiment: int
    trials: int
    seed: int
    scenario_path: str       # the shipped file of ``scenario`` (its content is in a saved experiment's key)


@dataclass(frozen=True)
class ObservabilityOutcome:
    """What the study keeps of one experiment."""

    job: ObservabilityJob
    final_completion_time: float     # mean over the last tenth of the trials, s
    convergence_trial: float         # of the min_V curve (nan: flat)
    robot_state_actions: float       # robot-table (state, action) entries summed over the team, after the last trial


def plan(sizing: Sizing, scenarios: tuple[str, ...], seed: int) -> list[ObservabilityJob]:
    """Every job, in the fixed order the results are reduced in."""
    from social_foraging.resources import shipped_scenario

    return [ObservabilityJob(scenario, setting, condition, experiment, sizing.trials, seed,
                             str(shipped_scenario(scenario)))
            for scenario in scenarios for setting in settings() for condition in CONDITIONS
            for experiment in range(sizing.experiments)]


def observed_scenario(scenario, setting: Setting):
    """``scenario`` with its observation model set to ``setting`` (full observability at inf and no noise)."""
    from social_foraging.core.scenario import FULL_OBSERVATION, ObservationSpec

    spec = ObservationSpec(setting.sensor_range, setting.sensor_range, setting.pose_noise, True)
    return dataclasses.replace(scenario, observation=FULL_OBSERVATION if spec.full else spec)


def run_observability_job(job: ObservabilityJob) -> ObservabilityOutcome:
    """Run one experiment with the real core; its streams are the study's for (seed, scenario, experiment)."""
    from social_foraging.core.scenario import place_entities
    from social_foraging.core.condition import CONDITIONS as CORE_CONDITIONS
    from social_foraging.core.trainer import run_experiment
    from social_foraging.experiments.stats import convergence_trial
    from social_foraging.experiments.study import experiment_streams
    from social_foraging.scenario_file import load_scenario

    scenario = observed_scenario(load_scenario(job.scenario_path), job.setting)
    placement_stream, learning_stream = experiment_streams(job.seed, job.scenario, job.experiment)
    noise_seed = int(learning_stream.generate_state(1)[0])
    result = run_experiment(scenario, CORE_CONDITIONS[job.condition](), place_entities(
        scenario, np.random.default_rng(placement_stream)), job.trials, np.random.default_rng(learning_stream),
        observation_seed=noise_seed)
    window = max(1, job.trials // 10)
    fraction, average = CONVERGENCE
    return ObservabilityOutcome(job, float(result.completion_time[-window:].mean()),
                                convergence_trial(result.min_value, fraction, average, window),
                                float(result.robot_state_actions[-1]))


class ObservabilityStore(ExperimentStore):
    """The finished experiments of an observability study writing to ``out``, in ``<out>/observability_experiments``
    (``experiment_store``: atomic, keyed by everything an outcome depends on, no pickle)."""

    directory_name = "observability_experiments"

    def __init__(self, out: Path) -> None:
        super().__init__(out, run_observability_job)

    def _stem(self, job: ObservabilityJob) -> str:
        setting = job.setting
        return (f"{job.scenario}.range{setting.sensor_range:g}.noise{setting.pose_noise:g}.{job.condition}."
                f"{job.experiment:05d}")

    def encode(self, job: ObservabilityJob, outcome: ObservabilityOutcome, dependencies: str) -> bytes:
        buffer = io.BytesIO()
        np.savez_compressed(buffer, **{DEPENDS_ON: np.array(dependencies)},
                            **{name: np.float64(getattr(outcome, name)) for name in MEASURES})
        return buffer.getvalue()

    def decode(self, job: ObservabilityJob, data) -> ObservabilityOutcome:
        return ObservabilityOutcome(job, *(float(data[name]) for name in MEASURES))


def run_jobs(jobs: list[ObservabilityJob], workers: int, store: ObservabilityStore | None = None,
             resume: bool = False) -> list[ObservabilityOutcome]:
    """Every job's outcome in plan order, on ``workers`` local processes, with a progress bar. With a ``store``
    each outcome is saved as it arrives, and with ``resume`` the jobs it already holds are loaded from it."""
    from tqdm import tqdm

    from social_foraging.experiments.study import resumed_jobs
    from social_foraging.experiments.workers import local_outcomes

    saved = resumed_jobs(store, jobs, resume)
    outcomes: list[ObservabilityOutcome | None] = [store.load(jobs[i]) if i in saved else None
                                                   for i in range(len(jobs))]
    todo = [i for i in range(len(jobs)) if i not in saved]
    with tqdm(total=len(jobs), initial=len(saved), desc="observability", unit="exp") as bar:
        for position, outcome in local_outcomes([jobs[i] for i in todo], run_observability_job, workers):
            if store is not None:
                store.save(jobs[todo[position]], outcome)
            outcomes[todo[position]] = outcome
            bar.update(1)
    return outcomes


@dataclass(frozen=True)
class Row:
    """One (scenario, setting): both conditions over the experiments."""

    scenario: str
    setting: Setting
    values: dict          # measure -> condition -> (experiments,) array


MEASURES = ("final_completion_time", "convergence_trial", "robot_state_actions")


def reduce(outcomes: list[ObservabilityOutcome]) -> list[Row]:
    """Group the outcomes by (scenario, setting), in plan order, experiments in order (paired)."""
    grouped: dict = {}
    for outcome in outcomes:
        job = outcome.job
        values = grouped.setdefault((job.scenario, job.setting), {m: {c: [] for c in CONDITIONS} for m in MEASURES})
        for measure in MEASURES:
            values[measure][job.condition].append(getattr(outcome, measure))
    return [Row(scenario, setting, {m: {c: np.array(v) for c, v in conds.items()} for m, conds in values.items()})
            for (scenario, setting), values in grouped.items()]


HEADER = ["scenario", "sensor_range_m", "pose_noise_m", "experiments", "social_completion_s", "social_ci",
          "non_social_completion_s", "non_social_ci", "social_benefit_s", "benefit_ci", "benefit_p_social_lower",
          "relative_benefit", "social_convergence_trial", "non_social_convergence_trial",
          "social_robot_state_actions", "non_social_robot_state_actions"]


def table(rows: list[Row]) -> list[list]:
    """One line per row in ``HEADER``'s columns."""
    lines = []
    for row in rows:
        done = row.values["final_completion_time"]
        social, non_social = done["social"], done["non_social"]
        benefit = paired_less(social, non_social, CONFIDENCE)
        conv = row.values["convergence_trial"]
        entries = row.values["robot_state_actions"]
        lines.append([row.scenario, row.setting.sensor_range, row.setting.pose_noise, len(social),
                      mean_ci(social, CONFIDENCE).mean, mean_ci(social, CONFIDENCE).half_width,
                      mean_ci(non_social, CONFIDENCE).mean, mean_ci(non_social, CONFIDENCE).half_width,
                      benefit.difference, benefit.half_width, benefit.p_one_sided,
                      float(np.mean((social - non_social) / non_social)),
                      float(np.nanmean(conv["social"])) if np.isfinite(conv["social"]).any() else math.nan,
                      float(np.nanmean(conv["non_social"])) if np.isfinite(conv["non_social"]).any() else math.nan,
                      float(entries["social"].mean()), float(entries["non_social"].mean())])
    return lines


def _cell(value) -> str:
    if isinstance(value, float):
        return "inf" if math.isinf(value) else ("-" if math.isnan(value) else f"{value:.4g}")
    return str(value)


def markdown(lines: list[list], sizing: Sizing) -> str:
    """The table as markdown, with how it was made."""
    head = ["scenario", "range m", "noise m", "social s", "non-social s", "benefit s (95 % CI)", "p",
            "rel.", "conv. S / N", "table entries S / N"]
    out = ["# Partial observability: social vs non-social as robots see less", "",
           f"{sizing.experiments} experiments x {sizing.trials} trials per scenario, setting and condition; "
           "final completion time = mean of the last tenth of the trials; benefit = social - non-social, paired "
           "over experiments (negative: social knowledge helps), p = one-sided p of social >= non-social; "
           "rel. = benefit / non-social; conv. = ~90 % convergence trial of min_V; table entries = robot-table "
           "(state, action) entries summed over the team.", "",
           "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for line in lines:
        (scenario, rng, noise, _, s, s_ci, n, n_ci, b, b_ci, p, rel, cs, cn, es, en) = line
        out.append("| " + " | ".join([
            scenario, _cell(rng), _cell(noise), f"{s:.1f} +- {s_ci:.1f}", f"{n:.1f} +- {n_ci:.1f}",
            f"{b:.1f} +- {b_ci:.1f}", f"{p:.3g}", f"{rel:+.1%}", f"{_cell(cs)} / {_cell(cn)}",
            f"{es:.0f} / {en:.0f}"]) + " |")
    return "\n".join(out) + "\n"


def csv_text(lines: list[list]) -> str:
    """The table as CSV (``HEADER``), numbers at full precision."""
    return "\n".join(",".join(repr(float(v)) if isinstance(v, float) else str(v) for v in line)
                     for line in [HEADER, *lines]) + "\n"


def plot(lines: list[list], path: Path) -> None:
    """The social benefit against what robots see: the range sweep and the noise sweep, one line per scenario."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, (left, right) = plt.subplots(1, 2, figsize=(10.0, 3.8), sharey=True)
    scenarios = list(dict.fromkeys(line[0] for line in lines))
    for scenario in scenarios:
        mine = [line for line in lines if line[0] == scenario]
        ranged = [line for line in mine if line[2] == 0.0]
        x = np.arange(len(ranged))
        left.errorbar(x, [line[8] for line in ranged], yerr=[line[9] for line in ranged], marker="o", capsize=3,
                      label=scenario)
        left.set_xticks(x, [_cell(line[1]) for line in ranged])
        noisy = [line for line in mine if math.isinf(line[1])]
        right.errorbar([line[2] for line in noisy], [line[8] for line in noisy], yerr=[line[9] for line in noisy],
                       marker="o", capsize=3, label=scenario)
    left.set_xlabel("sensor range (entity = robot range), m")
    right.set_xlabel("pose noise sd, m (full range)")
    left.set_ylabel("social benefit: social - non-social\nfinal completion time, s (95 % CI)")
    for axis in (left, right):
        axis.axhline(0.0, color="grey", linewidth=0.8)
        axis.grid(alpha=0.3)
    left.legend(fontsize=8)
    figure.tight_layout()
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=120, metadata={"Software": None})
    plt.close(figure)
    write_bytes_atomic(path, buffer.getvalue())


def run_observability(out: Path, *, quick: bool, workers: int, seed: int, experiments: int | None = None,
                      trials: int | None = None, resume: bool = False) -> Path:
    """Run the study and write its table (markdown, CSV) and plot into ``out``; returns the markdown's path.
    ``experiments`` / ``trials`` override the sizing (``FULL``, or ``QUICK`` with ``quick``).

    Each finished experiment is saved in ``<out>/observability_experiments`` as it completes, and deleted once the
    table is written; ``resume`` reuses the saved ones. A study whose workers all die raises StudyStopped, and
    Ctrl-C StudyInterrupted, each saying how many experiments are saved and where."""
    from social_foraging.experiments.pipeline import StudyInterrupted
    from social_foraging.experiments.workers import StudyStopped

    sizing = QUICK if quick else FULL
    sizing = Sizing(experiments or sizing.experiments, trials or sizing.trials)
    out.mkdir(parents=True, exist_ok=True)
    jobs = plan(sizing, QUICK_SCENARIOS if quick else SCENARIOS, seed)
    store = ObservabilityStore(out)
    try:
        lines = table(reduce(run_jobs(jobs, workers, store, resume)))
    except StudyStopped as exc:
        raise StudyStopped(f"{exc}; {store.progress(jobs)}") from None
    except KeyboardInterrupt:
        raise StudyInterrupted(store.progress(jobs)) from None
    write_text_atomic(out / "observability.md", markdown(lines, sizing))
    write_text_atomic(out / "observability.csv", csv_text(lines))
    plot(lines, out / "observability.png")
    store.discard(jobs)
    return out / "observability.md"
