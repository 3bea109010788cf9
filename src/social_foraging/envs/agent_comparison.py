"""Team policies compared on the foraging task through the foraging_v0 environment, on the same placements.

Policies: ``random`` (uniform over the action mask), ``greedy_closest`` (a cluster, else a single,
else a sweep closest to me), the paper's learners (``paper_social`` on the social environment,
``paper_non_social`` on the non-social one), and ``independent_q`` (a tabular Q-learner per robot
on the same eq. 6 observations and masks). The baselines run on both environments (their masks apply
eq. 9 filtering only in the social one). Each experiment is one placement (``place_entities`` from
``[seed, e]``), the same for every policy, with fresh learners. The table gives, per policy, the mean
completion time of the first and the last ``window`` trials: the mean over experiments with its 95 %
t interval. ``scripts/compare_agents.py`` is its command line.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from social_foraging.errors import InputError

# (row label, policy name, environment condition)
ENTRIES = (("random", "random", "non_social"), ("random (social masks)", "random", "social"),
           ("greedy_closest", "greedy_closest", "non_social"),
           ("greedy_closest (social masks)", "greedy_closest", "social"),
           ("independent_q", "independent_q", "non_social"),
           ("independent_q (social masks)", "independent_q", "social"),
           ("paper_non_social", "paper", "non_social"), ("paper_social", "paper", "social"))
CSV_NAME = "compare_agents.csv"
PLOT_NAME = "compare_agents.png"


def make_policy(name: str, env, condition: str, rng: np.random.Generator):
    """A fresh team policy for one experiment."""
    from social_foraging.core.condition import CONDITIONS
    from social_foraging.envs.policies import GreedyClosestPolicy, IndependentQLearners, PaperLearners, RandomPolicy
    if name == "random":
        return RandomPolicy(rng)
    if name == "greedy_closest":
        return GreedyClosestPolicy()
    if name == "independent_q":
        return IndependentQLearners(env.scenario.n_robots, rng)
    return PaperLearners(env.scenario, CONDITIONS[condition](), rng)


def run_entry(scenario: str, entry: int, experiments: int, trials: int, seed: int, progress) -> np.ndarray:
    """(experiments, trials) completion times of one table row (``ENTRIES[entry]``); ``progress`` is
    a tqdm bar, advanced by the trials run."""
    from social_foraging.core.scenario import place_entities
    from social_foraging.envs import foraging_v0
    from social_foraging.envs.policies import run_trial
    _, name, condition = ENTRIES[entry]
    env = foraging_v0.raw_env(scenario=scenario, condition=condition)
    times = np.zeros((experiments, trials))
    for e in range(experiments):
        placement = place_entities(env.scenario, np.random.default_rng([seed, e]))
        policy = make_policy(name, env, condition, np.random.default_rng([seed, e, entry]))
        for k in range(trials):
            times[e, k] = run_trial(env, policy, options={"placement": placement}).time
        progress.update(trials)
    return times


def table(results: dict[str, np.ndarray], window: int) -> str:
    """The markdown table of first- and final-window completion times (mean +- 95 % CI over experiments)."""
    from social_foraging.experiments.stats import mean_ci
    lines = [f"| policy | first {window} trials (s) | last {window} trials (s) |", "| --- | --- | --- |"]
    for label, times in results.items():
        first = mean_ci(times[:, :window].mean(axis=1))
        last = mean_ci(times[:, -window:].mean(axis=1))
        lines.append(f"| {label} | {first.mean:.1f} +- {first.half_width:.1f} | {last.mean:.1f} +- "
                     f"{last.half_width:.1f} |")
    return "\n".join(lines)


def trials_csv(results: dict[str, np.ndarray]) -> str:
    """Every trial: ``policy,experiment,trial,completion_time`` rows."""
    rows = ["policy,experiment,trial,completion_time"]
    rows += [f"{label},{e},{k},{t:.6f}" for label, times in results.items()
             for e in range(times.shape[0]) for k, t in enumerate(times[e])]
    return "\n".join(rows) + "\n"


def plot(results: dict[str, np.ndarray], window: int, title: str, path: Path) -> None:
    """Learning curves: the mean over experiments of each trial's completion time, a trailing mean over
    ``window`` (PNG, atomically)."""
    from social_foraging.experiments.figures import save_png  # first: it chooses the Agg backend
    import matplotlib.pyplot as plt
    from social_foraging.experiments.stats import trailing_moving_average
    figure, axis = plt.subplots(figsize=(8, 4.5))
    for label, times in results.items():
        curve = trailing_moving_average(times.mean(axis=0), window)
        axis.plot(np.arange(1, len(curve) + 1), curve, label=label, linestyle="--" if "social masks" in label else "-")
    axis.set_xlabel("trial")
    axis.set_ylabel(f"completion time (s), trailing mean of {window}")
    axis.set_title(title)
    axis.legend(fontsize=8)
    figure.tight_layout()
    save_png(figure, path)


def check_settings(scenario: str, experiments: int, trials: int, window: int) -> None:
    """InputError naming the option when the comparison cannot run as asked."""
    from social_foraging.envs import foraging_v0
    if experiments < 2:
        raise InputError("--experiments", "", f"must be >= 2 (a confidence interval needs two), got {experiments}")
    if trials < 1:
        raise InputError("--trials", "", f"must be >= 1, got {trials}")
    if not 1 <= window <= trials:
        raise InputError("--final-window", "", f"must be in 1..--trials ({trials}), got {window}")
    try:
        foraging_v0.raw_env(scenario=scenario)
    except InputError as exc:
        raise InputError("--scenario", "", str(exc)) from None


def compare_agents(scenario: str = "scenario_2", experiments: int = 10, trials: int = 1000, window: int = 100,
                   seed: int = 0, out: Path | None = None, plot_path: Path | None = None) -> str:
    """Run every policy of ``ENTRIES`` on the same placements with a progress bar; write the trials'
    CSV and the learning curves to ``out`` (default ``results/compare_agents`` under the current
    directory; the plot to ``plot_path`` if given); the summary to print."""
    from tqdm import tqdm

    from social_foraging.atomic_write import write_text_atomic
    from social_foraging.resources import results_dir
    check_settings(scenario, experiments, trials, window)
    out = Path(out) if out is not None else results_dir() / "compare_agents"
    out.mkdir(parents=True, exist_ok=True)
    results = {}
    with tqdm(total=len(ENTRIES) * experiments * trials, unit="trial", desc="compare_agents") as progress:
        for entry, (label, _, _) in enumerate(ENTRIES):
            results[label] = run_entry(scenario, entry, experiments, trials, seed, progress)
    write_text_atomic(out / CSV_NAME, trials_csv(results))
    title = f"{scenario}: {experiments} placements x {trials} trials (foraging_v0)"
    plot_path = plot_path or out / PLOT_NAME
    plot(results, window, title, plot_path)
    return "\n".join([f"{title}; mean over experiments +- 95 % CI", table(results, window),
                      f"wrote {out / CSV_NAME} and {plot_path}"])
