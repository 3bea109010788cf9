"""The paper's figures (Fig. 6-8) and the ablation bar plot, drawn from a StudyResult (Agg, PNG)."""

from __future__ import annotations

import io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (backend first)
import numpy as np  # noqa: E402

from social_foraging.atomic_write import write_bytes_atomic  # noqa: E402
from social_foraging.experiments.stats import convergence_trial, mean_ci, trailing_moving_average  # noqa: E402
from social_foraging.experiments.study import NON_SOCIAL, SOCIAL, StudyResult  # noqa: E402

COLORS = {SOCIAL: "tab:blue", NON_SOCIAL: "tab:orange"}
LABELS = {SOCIAL: "socially augmented", NON_SOCIAL: "non-social"}


def save_png(figure, path: Path) -> None:
    """Write the figure as PNG atomically (no software stamp, so the same figure gives the same bytes) and close it."""
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=120, metadata={"Software": None})
    plt.close(figure)
    write_bytes_atomic(path, buffer.getvalue())


def _panels(count: int, width: float = 5.0, height: float = 3.8):
    figure, axes = plt.subplots(1, count, figsize=(width * count, height), squeeze=False)
    return figure, list(axes[0])


def _title(scenario: str, robots_entities: dict[str, tuple[int, int]]) -> str:
    robots, entities = robots_entities[scenario]
    return f"{scenario}: {robots} robots, {entities} entities"


MAIN = {SOCIAL: SOCIAL, NON_SOCIAL: NON_SOCIAL}
# The per-trial curve behind each reading of "distinct states" (study_config.STATE_COUNTS).
COUNT_CURVES = {"robot_table_state_actions": ("robot_state_actions", "robot table (state, action) entries, summed"),
                "robot_table_states": ("robot_states", "robot table states, summed"),
                "team_union_states": ("distinct_states", "distinct states of the team (union)")}


def _mean_curves(axis, study: StudyResult, scenario: str, names: dict, metric: str, limit: int,
                 line_width: float) -> None:
    """Both conditions' mean of a per-trial metric over the first ``limit`` trials, with its band."""
    trials = np.arange(limit)
    for condition in (SOCIAL, NON_SOCIAL):
        result = study.conditions[(scenario, names[condition])]
        mean = result.curve_mean[metric][:limit]
        half = result.curve_half_width[metric][:limit]
        axis.plot(trials, mean, color=COLORS[condition], lw=line_width, label=LABELS[condition])
        axis.fill_between(trials, mean - half, mean + half, color=COLORS[condition], alpha=0.25, lw=0)
    axis.set_xlabel("trial")
    axis.legend(fontsize=8)


def completion_time_figure(study: StudyResult, scenarios: list[str], robots_entities: dict, path: Path,
                           names: dict = MAIN, limit: int | None = None) -> None:
    """Fig. 6 analogue: mean team completion time against trial, both conditions, 95% band.

    ``names`` maps social / non-social to the study's condition names (an exploration reading);
    ``limit``: trials shown (all by default)."""
    limit = limit or study.config.trials
    figure, axes = _panels(len(scenarios))
    for axis, scenario in zip(axes, scenarios):
        _mean_curves(axis, study, scenario, names, "completion_time", limit, 0.8)
        axis.set_title(_title(scenario, robots_entities), fontsize=10)
        axis.set_ylabel("team completion time (s)")
    figure.suptitle(f"Team completion time, mean of {study.config.experiments} experiments "
                    f"({study.config.confidence:.0%} band){_reading_note(names)}", fontsize=11)
    figure.tight_layout()
    save_png(figure, path)


def _reading_note(names: dict) -> str:
    _, _, exploration = names[SOCIAL].partition("@")
    return f"; exploration {exploration}" if exploration else ""


def min_value_figure(study: StudyResult, scenarios: list[str], robots_entities: dict, path: Path,
                     names: dict = MAIN, limit: int | None = None) -> None:
    """Fig. 7 analogue: moving average of mean min_V with its ~90% convergence point (red diamond)."""
    config = study.config
    limit = limit or config.trials
    figure, axes = _panels(len(scenarios))
    trials = np.arange(limit)
    for axis, scenario in zip(axes, scenarios):
        points = []
        for offset, condition in zip((8, -16), (SOCIAL, NON_SOCIAL)):
            mean = study.conditions[(scenario, names[condition])].curve_mean["min_value"]
            smoothed = trailing_moving_average(mean, config.moving_average)
            axis.plot(trials, smoothed[:limit], color=COLORS[condition], lw=0.9, label=LABELS[condition])
            point = convergence_trial(mean, config.convergence_fraction, config.moving_average,
                                      config.effective_final_window)
            if np.isfinite(point) and point < limit:
                points.append(point)
                axis.plot([point], [smoothed[int(point)]], marker="D", color="red", ms=7, ls="none")
                axis.annotate(f"trial {int(point)}", (point, smoothed[int(point)]), textcoords="offset points",
                              xytext=(8, offset), fontsize=8, color=COLORS[condition])
        # The approach to the plateau happens early: show it, not thousands of flat trials.
        if points:
            axis.set_xlim(0, min(limit - 1, max(50.0, 5.0 * max(points))))
        axis.set_title(_title(scenario, robots_entities), fontsize=10)
        axis.set_xlabel("trial")
        axis.set_ylabel(f"min_V ({config.moving_average}-trial moving average)")
        axis.legend(fontsize=8)
    figure.suptitle(f"min_V convergence; red diamond: {config.convergence_fraction:.0%} convergence point"
                    f"{_reading_note(names)}", fontsize=11)
    figure.tight_layout()
    save_png(figure, path)


def distinct_states_figure(study: StudyResult, scenarios: list[str], robots_entities: dict, path: Path,
                           names: dict = MAIN, limit: int | None = None, counts: tuple[str, ...] | None = None) -> None:
    """Fig. 8 analogue: what "distinct states" counts (one row per reading in ``counts``; the study's
    ``state_count`` by default), cumulative, against trial."""
    limit = limit or study.config.trials
    counts = counts or (study.config.state_count,)
    figure, grid = plt.subplots(len(counts), len(scenarios), figsize=(5.0 * len(scenarios), 3.6 * len(counts)),
                                squeeze=False)
    for row, count in zip(grid, counts):
        metric, label = COUNT_CURVES[count]
        for axis, scenario in zip(row, scenarios):
            _mean_curves(axis, study, scenario, names, metric, limit, 0.9)
            axis.set_title(_title(scenario, robots_entities), fontsize=10)
            axis.set_ylabel(label, fontsize=9)
    figure.suptitle(f"Distinct states visited (cumulative){_reading_note(names)}", fontsize=11)
    figure.tight_layout()
    save_png(figure, path)


def ablation_figure(study: StudyResult, scenario: str, conditions: list[str], path: Path) -> None:
    """Ablation bars: final completion time, convergence trial and distinct states per condition (95% CI)."""
    metrics = (("final_completion_time", "final completion time (s)"),
               ("convergence_trial", "min_V convergence trial"),
               ("final_distinct_states", "distinct states visited"))
    figure, axes = _panels(len(metrics), width=5.2, height=4.2)
    positions = np.arange(len(conditions))
    for axis, (metric, label) in zip(axes, metrics):
        intervals = [mean_ci(getattr(study.conditions[(scenario, c)], metric), study.config.confidence)
                     for c in conditions]
        means = np.array([ci.mean for ci in intervals])
        errors = np.nan_to_num(np.array([ci.half_width for ci in intervals]))
        colors = [COLORS.get(c, "tab:gray") for c in conditions]
        axis.bar(positions, np.nan_to_num(means), yerr=errors, color=colors, capsize=3)
        axis.set_xticks(positions, [c.replace("without_", "no ").replace("_", " ") for c in conditions],
                        rotation=35, ha="right", fontsize=8)
        axis.set_ylabel(label)
    figure.suptitle(f"Ablation on {scenario}: each social component switched off in turn "
                    f"({study.config.experiments} experiments, {study.config.confidence:.0%} CI)", fontsize=11)
    figure.tight_layout()
    save_png(figure, path)


def beyond_paper_figure(points, path: Path) -> None:
    """Beyond the paper: final completion time, relative social benefit and distinct states against team size."""
    figure, axes = _panels(3, width=4.6, height=3.8)
    robots = np.array([p.robots for p in points])
    for condition, attribute in ((SOCIAL, "social"), (NON_SOCIAL, "non_social")):
        finals = [getattr(p, attribute) for p in points]
        axes[0].errorbar(robots, [c.mean for c in finals], yerr=np.nan_to_num([c.half_width for c in finals]),
                         color=COLORS[condition], marker="o", capsize=3, label=LABELS[condition])
        for suffix, style in (("_states", "-"), ("_robot_states", "--")):
            values = [getattr(p, attribute + suffix) for p in points]
            axes[2].plot(robots, [v.mean for v in values], style, color=COLORS[condition], marker="o",
                         label=f"{LABELS[condition]}, {'team union' if suffix == '_states' else 'robot tables'}")
    benefits = [mean_ci(100.0 * p.relative_benefit) for p in points]
    axes[1].errorbar(robots, [b.mean for b in benefits], yerr=np.nan_to_num([b.half_width for b in benefits]),
                     color="tab:green", marker="o", capsize=3)
    axes[1].axhline(0.0, color="gray", lw=0.8)
    for axis, label in zip(axes, ("final completion time (s)", "social benefit (% of non-social time)",
                                  "distinct states (end of learning)")):
        axis.set_xscale("log", base=2)
        axis.set_xticks(robots, [str(m) for m in robots])
        axis.set_xlabel("robots")
        axis.set_ylabel(label)
    axes[2].set_yscale("log")
    axes[0].legend(fontsize=8)
    axes[2].legend(fontsize=7)
    figure.suptitle("Beyond the paper: social vs non-social as the team grows (95% CI)", fontsize=11)
    figure.tight_layout()
    save_png(figure, path)
