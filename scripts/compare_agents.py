#!/usr/bin/env python3
"""Compare team policies on the foraging task through the foraging_v0 environment, on the same placements.

    python scripts/compare_agents.py                                   # scenario 2, 10 placements x 1,000 trials
    python scripts/compare_agents.py --scenario scenario_3 --experiments 20 --trials 2000

Policies: ``random`` (uniform over the action mask), ``greedy_closest`` (a cluster, else a single,
else a sweep closest to me), the paper's learners (``paper_social`` on the social environment,
``paper_non_social`` on the non-social one), and ``independent_q`` (a tabular Q-learner per robot
on the same eq. 6 observations and masks). The baselines run on both environments (their masks apply
eq. 9 filtering only in the social one). Each experiment is one placement (``place_entities`` from
``[seed, e]``), the same for every policy, with fresh learners, ``--trials`` trials. The table gives,
per policy, the mean completion time of the first and the last ``--final-window`` trials: the mean
over experiments with its 95 % t interval. Writes ``compare_agents.csv`` (every trial) and
``compare_agents.png`` (learning curves, or ``--plot PATH``) to ``--out``.
"""

from __future__ import annotations

import argparse
import io
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (backend first)
import numpy as np  # noqa: E402
from tqdm import tqdm  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from social_foraging.core.refcounts import use_plain_refcounts  # noqa: E402
from social_foraging.core.scenario import place_entities  # noqa: E402
from social_foraging.envs import foraging_v0  # noqa: E402
from social_foraging.core.trainer import CONDITIONS  # noqa: E402
from social_foraging.envs.policies import (GreedyClosestPolicy, IndependentQLearners, PaperLearners,  # noqa: E402
                                           RandomPolicy, run_trial)
from social_foraging.errors import InputError, run_cli  # noqa: E402
from social_foraging.atomic_write import write_bytes_atomic, write_text_atomic  # noqa: E402
from social_foraging.experiments.stats import mean_ci, trailing_moving_average  # noqa: E402

# (row label, policy name, environment condition)
ENTRIES = (("random", "random", "non_social"), ("random (social masks)", "random", "social"),
           ("greedy_closest", "greedy_closest", "non_social"),
           ("greedy_closest (social masks)", "greedy_closest", "social"),
           ("independent_q", "independent_q", "non_social"),
           ("independent_q (social masks)", "independent_q", "social"),
           ("paper_non_social", "paper", "non_social"), ("paper_social", "paper", "social"))


def make_policy(name: str, env, condition: str, rng: np.random.Generator):
    """A fresh team policy for one experiment."""
    if name == "random":
        return RandomPolicy(rng)
    if name == "greedy_closest":
        return GreedyClosestPolicy()
    if name == "independent_q":
        return IndependentQLearners(env.scenario.n_robots, rng)
    return PaperLearners(env.scenario, CONDITIONS[condition](), rng)


def run_entry(scenario: str, entry: int, experiments: int, trials: int, seed: int, progress) -> np.ndarray:
    """(experiments, trials) completion times of one table row."""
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
    lines = [f"| policy | first {window} trials (s) | last {window} trials (s) |", "| --- | --- | --- |"]
    for label, times in results.items():
        first = mean_ci(times[:, :window].mean(axis=1))
        last = mean_ci(times[:, -window:].mean(axis=1))
        lines.append(f"| {label} | {first.mean:.1f} +- {first.half_width:.1f} | {last.mean:.1f} +- "
                     f"{last.half_width:.1f} |")
    return "\n".join(lines)


def plot(results: dict[str, np.ndarray], window: int, title: str, path: Path) -> None:
    """Learning curves: the mean over experiments of each trial's completion time, a trailing mean over ``window``."""
    figure, axis = plt.subplots(figsize=(8, 4.5))
    for label, times in results.items():
        curve = trailing_moving_average(times.mean(axis=0), window)
        axis.plot(np.arange(1, len(curve) + 1), curve, label=label, linestyle="--" if "social masks" in label else "-")
    axis.set_xlabel("trial")
    axis.set_ylabel(f"completion time (s), trailing mean of {window}")
    axis.set_title(title)
    axis.legend(fontsize=8)
    figure.tight_layout()
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=120, metadata={"Software": None})
    plt.close(figure)
    write_bytes_atomic(path, buffer.getvalue())


def main() -> int:
    use_plain_refcounts()
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="scenario_2", help="scenario name or YAML path (default scenario_2)")
    parser.add_argument("--experiments", type=int, default=10, help="placements, each with fresh learners (default 10)")
    parser.add_argument("--trials", type=int, default=1000, help="trials per experiment (default 1000)")
    parser.add_argument("--final-window", type=int, default=100, help="trials averaged at each end (default 100)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the placements and the policies (default 0)")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "compare_agents", help="output folder")
    parser.add_argument("--plot", type=Path, default=None, help="the plot's path (default OUT/compare_agents.png)")
    args = parser.parse_args()
    if args.experiments < 2:
        raise InputError("--experiments", "", f"must be >= 2 (a confidence interval needs two), got {args.experiments}")
    if args.trials < 1:
        raise InputError("--trials", "", f"must be >= 1, got {args.trials}")
    if not 1 <= args.final_window <= args.trials:
        raise InputError("--final-window", "", f"must be in 1..--trials ({args.trials}), got {args.final_window}")
    try:
        foraging_v0.raw_env(scenario=args.scenario)
    except InputError as exc:
        raise InputError("--scenario", "", str(exc)) from None
    args.out.mkdir(parents=True, exist_ok=True)
    results = {}
    with tqdm(total=len(ENTRIES) * args.experiments * args.trials, unit="trial", desc="compare_agents") as progress:
        for entry, (label, _, _) in enumerate(ENTRIES):
            results[label] = run_entry(args.scenario, entry, args.experiments, args.trials, args.seed, progress)
    rows = ["policy,experiment,trial,completion_time"]
    rows += [f"{label},{e},{k},{t:.6f}" for label, times in results.items()
             for e in range(times.shape[0]) for k, t in enumerate(times[e])]
    write_text_atomic(args.out / "compare_agents.csv", "\n".join(rows) + "\n")
    title = f"{args.scenario}: {args.experiments} placements x {args.trials} trials (foraging_v0)"
    plot_path = args.plot or args.out / "compare_agents.png"
    plot(results, args.final_window, title, plot_path)
    print(f"{title}; mean over experiments +- 95 % CI")
    print(table(results, args.final_window))
    print(f"wrote {args.out / 'compare_agents.csv'} and {plot_path}")
    return 0


if __name__ == "__main__":
    run_cli(main)
