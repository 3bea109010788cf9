"""Write the study's outputs: CSV tables, per-trial curves, claims, figures, report.md and run.json.

Every file is written atomically. The result data (``*.csv``, ``claims.json``, ``report.md``) depend
only on the config and seed; ``run.json`` records the run itself (versions, worker count, wall time).
"""

from __future__ import annotations

import csv
import io
import json
import math
import platform
import subprocess
import sys
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from social_foraging.experiments import beyond_paper, figures
from social_foraging.atomic_write import write_text_atomic
from social_foraging.experiments.paper_claims import Claim, ScenarioBounds, claim_paper_numbers, evaluate_scenario
from social_foraging.experiments.stats import MeanCI, convergence_trial, mean_ci, trailing_moving_average
from social_foraging.experiments.study import (
    ABLATION_PREFIX, CURVES, NON_SOCIAL, SOCIAL, ConditionResult, StudyResult, ablation_condition, reading_condition,
)
from social_foraging.experiments.study_config import STATE_COUNTS, scenario_label

READING_FIGURE_TRIALS = 5000


def reading_figure_file(kind: str, exploration: str) -> str:
    """File of a figure variant under one exploration reading (first READING_FIGURE_TRIALS trials)."""
    return FIGURE_FILES[kind].replace(".png", f"_{exploration}.png")


FIGURE_FILES = {
    "completion_time": "fig6_completion_time.png",
    "min_value": "fig7_min_v_convergence.png",
    "distinct_states": "fig8_distinct_states.png",
    "ablation": "ablation.png",
    "beyond_paper": "beyond_paper.png",
}


def _num(value: float) -> str:
    """Deterministic text of a number for CSV (nan for a missing value)."""
    value = float(value)
    if math.isnan(value):
        return "nan"
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    return format(value, ".10g")


def _csv_text(header: list[str], rows: list[list]) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    for row in rows:
        writer.writerow([_num(v) if isinstance(v, (float, np.floating)) else v for v in row])
    return buffer.getvalue()


def curve_convergence_trial(study: StudyResult, result: ConditionResult) -> float:
    """The ~90% convergence trial of the mean min_V curve (the point marked in Fig. 7)."""
    config = study.config
    return convergence_trial(result.curve_mean["min_value"], config.convergence_fraction, config.moving_average,
                             config.final_window_for(result.trials))


def initial_completion_time(study: StudyResult, result: ConditionResult) -> float:
    """Mean completion time over the first final-window trials: the start of learning, to compare with the end."""
    return float(result.curve_mean["completion_time"][:study.config.final_window_for(result.trials)].mean())


def role_shares(result: ConditionResult) -> tuple[float, float]:
    """(picker, sweeper) share of all role choices in the final window, averaged over experiments."""
    picker, sweeper = result.role_share.mean(axis=0)
    return float(picker), float(sweeper)


SUMMARY_METRICS = (
    ("final_completion_time", "final_completion_time_s"),
    ("convergence_trial", "convergence_trial"),
    ("final_distinct_states", "distinct_states"),
    ("final_distinct_state_actions", "distinct_state_actions"),
    ("final_robot_states", "robot_states"),
    ("final_robot_state_actions", "robot_state_actions"),
    ("conflicts_avoided", "conflicts_avoided_per_trial"),
    ("aborted_actions", "aborted_actions_per_trial"),
)


def summary_rows(study: StudyResult, robots_entities: dict) -> tuple[list[str], list[list]]:
    """summary.csv: one row per (scenario, condition): means with CI over experiments."""
    header = ["scenario", "condition", "robots", "entities", "experiments", "trials", "final_window"]
    for _, name in SUMMARY_METRICS:
        header += [f"{name}_mean", f"{name}_ci_low", f"{name}_ci_high"]
    header += ["initial_completion_time_s", "convergence_trial_of_mean_curve", "flat_min_v_experiments",
               "final_min_v_mean", "picker_share", "sweeper_share"]
    rows = []
    for (scenario, condition), result in study.conditions.items():
        robots, entities = robots_entities[scenario]
        window = study.config.final_window_for(result.trials)
        row = [scenario, condition, robots, entities, result.experiments, result.trials, window]
        for attribute, _ in SUMMARY_METRICS:
            ci = mean_ci(getattr(result, attribute), study.config.confidence)
            row += [ci.mean, ci.low, ci.high]
        picker, sweeper = role_shares(result)
        row += [initial_completion_time(study, result), curve_convergence_trial(study, result),
                int(np.sum(~np.isfinite(result.convergence_trial))),
                float(result.curve_mean["min_value"][-window:].mean()), picker, sweeper]
        rows.append(row)
    return header, rows


def curve_rows(study: StudyResult, scenario: str) -> tuple[list[str], list[list]]:
    """curves_<scenario>.csv: per-trial means (and CI bounds) of each curve, social and non-social."""
    header = ["trial"]
    columns = []
    for condition in (SOCIAL, NON_SOCIAL):
        result = study.conditions[(scenario, condition)]
        for name in CURVES:
            mean = result.curve_mean[name]
            half = result.curve_half_width[name]
            header += [f"{condition}_{name}_mean", f"{condition}_{name}_ci_low", f"{condition}_{name}_ci_high"]
            columns += [mean, mean - half, mean + half]
        header.append(f"{condition}_min_value_moving_average")
        columns.append(trailing_moving_average(result.curve_mean["min_value"], study.config.moving_average))
    table = np.column_stack(columns)
    return header, [[trial] + [float(v) for v in table[trial]] for trial in range(table.shape[0])]


def ablation_rows(study: StudyResult) -> tuple[list[str], list[list]]:
    """ablation.csv: each condition of the ablation scenario, and its change from the full social one."""
    config = study.config
    scenario = scenario_label(config.ablation_scenario)
    conditions = ablation_conditions(study)
    reference = study.conditions[(scenario, SOCIAL)]
    metrics = (("final_completion_time", "final_completion_time_s"), ("convergence_trial", "convergence_trial"),
               ("final_distinct_states", "distinct_states"),
               ("final_distinct_state_actions", "distinct_state_actions"))
    header = ["scenario", "condition", "component_off"]
    for _, name in metrics:
        header += [f"{name}_mean", f"{name}_ci_low", f"{name}_ci_high", f"{name}_change_vs_social"]
    rows = []
    for condition in conditions:
        result = study.conditions[(scenario, condition)]
        component = condition[len(ABLATION_PREFIX):] if condition.startswith(ABLATION_PREFIX) else (
            "all" if condition == NON_SOCIAL else "none")
        row = [scenario, condition, component]
        for attribute, _ in metrics:
            ci = mean_ci(getattr(result, attribute), config.confidence)
            base = mean_ci(getattr(reference, attribute), config.confidence)
            row += [ci.mean, ci.low, ci.high, ci.mean - base.mean]
        rows.append(row)
    return header, rows


def ablation_conditions(study: StudyResult) -> list[str]:
    """Ablation conditions in display order: full social, each component off, non-social."""
    return [SOCIAL] + [ablation_condition(c) for c in study.config.ablation_components] + [NON_SOCIAL]


def complexity_rows(bounds: dict[str, ScenarioBounds], claims: list[Claim]) -> tuple[list[str], list[list]]:
    """complexity.csv: the paper's complexity figures per scenario, next to the measured reductions."""
    measured = {c.scenario: c.numbers for c in claims if c.key == "reduction_within_bounds"}
    header = ["scenario", "robots", "entities", "n_factorial", "abstract_state_bound", "eq11_upper",
              "eq12_lower", "eq11_average_h_upper", "measured_state_action_reduction", "measured_state_reduction"]
    rows = []
    for scenario, b in bounds.items():
        numbers = measured.get(scenario, {})
        rows.append([scenario, b.robots, b.entities, float(b.n_factorial), b.abstract_state_bound,
                     float(b.eq11_upper), float(b.eq12_lower), float(b.eq11_average_h_upper),
                     float(numbers.get("state_action_reduction", math.nan)),
                     float(numbers.get("state_reduction", math.nan))])
    return header, rows


def evaluate_claims(study: StudyResult, bounds: dict[str, ScenarioBounds], paper_numbers: dict) -> list[Claim]:
    """Every claim under the study's default readings: per scenario of the main study, then the paper's
    printed numbers."""
    config = study.config
    claims = reading_claims(study, bounds, config.exploration, config.state_count)
    claims.append(claim_paper_numbers(paper_numbers))
    return claims


def reading_claims(study: StudyResult, bounds: dict[str, ScenarioBounds], exploration: str,
                   state_count: str) -> list[Claim]:
    """The data claims of every main scenario under one exploration reading and one state count."""
    config = study.config
    claims: list[Claim] = []
    for scenario in (scenario_label(s) for s in config.scenarios):
        social, non_social = (study.conditions[(scenario, reading_condition(c, exploration, config.exploration))]
                              for c in (SOCIAL, NON_SOCIAL))
        claims += evaluate_scenario(scenario, social, non_social, bounds[scenario], significance=config.significance,
                                    confidence=config.confidence, state_count=state_count)
    return claims


READING_CLAIMS = ("completion_time_lower", "converges_faster", "fewer_distinct_states", "reduction_within_bounds")
COUNTED_CLAIMS = ("fewer_distinct_states", "reduction_within_bounds")   # the ones a state count decides


def readings_rows(study: StudyResult, bounds: dict[str, ScenarioBounds]) -> list[list[str]]:
    """Rows of report.md's readings table: each claim x scenario x reading, holds or not, with its numbers."""
    config = study.config
    rows = []
    for exploration in config.readings:
        for state_count in STATE_COUNTS:
            for claim in reading_claims(study, bounds, exploration, state_count):
                if claim.key not in READING_CLAIMS:
                    continue
                counted = claim.key in COUNTED_CLAIMS
                if not counted and state_count != STATE_COUNTS[0]:
                    continue                     # the count does not touch this claim: one row per exploration
                default = exploration == config.exploration and (not counted or state_count == config.state_count)
                reading = exploration + (f", {state_count}" if counted else "") + (" (default)" if default else "")
                rows.append(((READING_CLAIMS.index(claim.key), claim.scenario),
                             [claim.statement, claim.scenario, reading,
                              "**holds**" if claim.holds else "does not hold", _claim_numbers(claim)]))
    return [row for _, row in sorted(rows, key=lambda keyed: keyed[0])]


def _claim_numbers(claim: Claim) -> str:
    n = claim.numbers
    if claim.key == "reduction_within_bounds":
        return (f"reduction {n['state_action_reduction']:.4g} in [{n['eq12_lower']:.4g}, {n['eq11_upper']:.4g}] "
                f"(average-h bound {n['eq11_average_h_upper']:.4g})")
    return (f"social {n['social_mean']:.4g} vs non-social {n['non_social_mean']:.4g}, paired difference "
            f"{n['difference']:+.4g} ± {n['difference_half_width']:.2g}, p = {n['p_one_sided']:.2g}")


def _markdown_table(header: list[str], rows: list[list]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(cell) for cell in row) + " |" for row in rows]
    return "\n".join(lines)


def _ci_text(samples: np.ndarray, confidence: float, digits: int = 4) -> str:
    ci = mean_ci(samples, confidence)
    if not math.isfinite(ci.mean):
        return "n/a"
    if not math.isfinite(ci.half_width):
        return f"{ci.mean:.{digits}g}"
    return f"{ci.mean:.{digits}g} ± {ci.half_width:.2g}"


def report_markdown(study: StudyResult, bounds: dict[str, ScenarioBounds], claims: list[Claim],
                    robots_entities: dict) -> str:
    """report.md: the claims with their verdicts and numbers, the tables, the figures."""
    config = study.config
    confidence = config.confidence
    scenarios = [scenario_label(s) for s in config.scenarios]
    held = sum(c.holds for c in claims)
    parts = [
        "# Socially augmented hierarchical Q-learning: the paper's Monte Carlo study",
        "",
        f"Scenarios {', '.join(scenarios)}; {config.experiments} experiments x {config.trials} trials per "
        f"condition; seed {config.seed}. Final performance = mean over the last {config.effective_final_window} "
        f"trials of an experiment; intervals are {confidence:.0%} t intervals over experiments. Both conditions "
        "run on the same placements and learning streams, so a comparison holds when the direction is the "
        f"paper's and a one-sided paired t-test over experiments gives p < {config.significance} (the "
        "unpaired Welch p is shown too). "
        f"Convergence trial = first trial at which the {config.moving_average}-trial moving average of min_V "
        f"has covered {config.convergence_fraction:.0%} of its change from the first trial to its final level. "
        "Run facts (versions, workers, wall time) are in `run.json`.",
        "",
        f"## The paper's claims ({held} of {len(claims)} hold)",
        "",
        _markdown_table(["claim", "scenario", "verdict", "evidence"],
                        [[c.statement, c.scenario or "-", "**holds**" if c.holds else "**does not hold**",
                          c.evidence] for c in claims]),
        "",
        "## Readings",
        "",
        f"Each claim under each reading of the text (`docs/model.md`, pre-registration): the exploration of the "
        f"path level ({', '.join(config.readings)}) and, for the Fig. 8 and eq. 11/12 claims, what \"distinct "
        f"states\" counts ({', '.join(STATE_COUNTS)}). The default, by the text's support: {config.exploration}, "
        f"{config.state_count}. Figures per reading over the first {READING_FIGURE_TRIALS:,} trials (as the paper "
        "shows them): " + ", ".join(f"`{reading_figure_file(kind, e)}`" for e in config.readings
                                     for kind in ("completion_time", "min_value", "distinct_states")) + ".",
        "",
        _markdown_table(["claim", "scenario", "reading", "verdict", "numbers"], readings_rows(study, bounds)),
        "",
        "## Results",
        "",
    ]
    result_rows = []
    for scenario in scenarios:
        robots, entities = robots_entities[scenario]
        for condition in (SOCIAL, NON_SOCIAL):
            r = study.conditions[(scenario, condition)]
            result_rows.append([
                scenario, f"{robots}/{entities}", condition, _ci_text(r.final_completion_time, confidence),
                _ci_text(r.convergence_trial, confidence), _num(curve_convergence_trial(study, r)),
                _ci_text(r.final_distinct_states, confidence), _ci_text(r.final_distinct_state_actions, confidence),
                _ci_text(r.final_robot_states, confidence), _ci_text(r.final_robot_state_actions, confidence),
                _ci_text(r.conflicts_avoided, confidence), _ci_text(r.aborted_actions, confidence),
            ])
    parts += [
        _markdown_table(["scenario", "robots/entities", "condition", "final completion time (s)",
                         "convergence trial (per experiment)", "convergence trial (mean curve)",
                         "distinct states (team union)", "distinct state-action pairs (team union)",
                         "robot table states (sum)", "robot table state-actions (sum)", "conflicts avoided / trial",
                         "aborted actions / trial"],
                        result_rows),
        "",
        "## Why a claim holds or not: learning and interaction data",
        "",
        f"Completion time at the start (first {config.effective_final_window} trials) and end of learning "
        "(mean curve), conflicts avoided by filtering (eq. 9) and actions aborted because the target was "
        "taken, per trial in the final window; the role mix; experiments whose min_V curve never moved.",
        "",
        _markdown_table(["scenario", "condition", "completion time start -> end (s)", "learning gain",
                         "conflicts avoided / trial", "aborted actions / trial", "picker / sweeper share",
                         "flat min_V"], diagnostic_rows(study, scenarios)),
        "",
        "## Complexity: the paper's numbers, computed",
        "",
        _markdown_table(["scenario", "m", "n", "n! (eq. 1-2)", "abstract-state bound", "eq. 11 upper",
                         "eq. 12 lower", "eq. 11 with average h", "measured state-action reduction"],
                        [[row[0], row[1], row[2], f"{row[3]:.3g}", row[4], _num(row[5]), _num(row[6]),
                          _num(row[7]), _num(row[8])] for row in complexity_rows(bounds, claims)[1]]),
        "",
        "## Figures",
        "",
        f"- Fig. 6 analogue, team completion time: `{FIGURE_FILES['completion_time']}`",
        f"- Fig. 7 analogue, min_V convergence: `{FIGURE_FILES['min_value']}`",
        f"- Fig. 8 analogue, distinct states: `{FIGURE_FILES['distinct_states']}`",
    ]
    if config.ablation:
        ablation_scenario = scenario_label(config.ablation_scenario)
        reference = study.conditions[(ablation_scenario, SOCIAL)]
        ablation_table = []
        for condition in ablation_conditions(study):
            result = study.conditions[(ablation_scenario, condition)]
            row = [condition]
            for metric in ("final_completion_time", "convergence_trial", "final_distinct_states"):
                change = mean_ci(getattr(result, metric)).mean - mean_ci(getattr(reference, metric)).mean
                row += [_ci_text(getattr(result, metric), confidence), f"{change:+.4g}"]
            ablation_table.append(row)
        parts += [f"- Ablation: `{FIGURE_FILES['ablation']}`", "",
                  f"## Ablation on {ablation_scenario}", "",
                  "Each social component switched off in turn (mu_in_state: the eq. 6 bit mu fixed at 0); "
                  "change = mean minus the full social mean.", "",
                  _markdown_table(["condition", "final completion time (s)", "change", "convergence trial",
                                   "change", "distinct states", "change"], ablation_table)]
    if config.beyond_paper:
        parts += ["", *beyond_paper_section(study, robots_entities)]
    parts += ["", "Tables: `summary.csv`, `curves_<scenario>.csv`, `complexity.csv`"
              + (", `ablation.csv`" if config.ablation else "") + (", `beyond_paper.csv`" if config.beyond_paper else "")
              + "; claims: `claims.json`.", ""]
    return "\n".join(parts)


def beyond_paper_section(study: StudyResult, robots_entities: dict) -> list[str]:
    """report.md's "Beyond the paper" section: both conditions as the team grows, and the trend."""
    config = study.config
    confidence = config.confidence
    points = beyond_paper.team_points(study, robots_entities)
    fit = beyond_paper.trend(points, confidence)

    def ci(value: MeanCI, digits: int = 4) -> str:
        return "n/a" if not math.isfinite(value.mean) else f"{value.mean:.{digits}g} ± {value.half_width:.2g}"

    table = [[p.scenario, f"{p.robots}/{p.entities}", ci(p.social), ci(p.non_social),
              f"{p.difference.difference:+.4g} ± {p.difference.half_width:.2g} (p = {p.difference.p_one_sided:.2g})",
              ci(mean_ci(100.0 * p.relative_benefit, confidence), 3) + " %",
              f"{ci(p.social_convergence)} / {ci(p.non_social_convergence)}",
              f"{ci(p.social_states)} / {ci(p.non_social_states)}",
              f"{ci(p.social_robot_states)} / {ci(p.non_social_robot_states)}"] for p in points]
    if not math.isfinite(fit.slope):
        answer = "Too few teams or experiments to fit a trend."
    elif fit.p_positive < config.significance:
        answer = (f"**Yes**: the relative benefit grows by {100 * fit.slope:.2g} ± {100 * fit.half_width:.2g} "
                  f"percentage points per doubling of the team (one-sided p = {fit.p_positive:.2g}).")
    elif fit.slope + fit.half_width < 0:
        answer = (f"**No, it shrinks**: the relative benefit changes by {100 * fit.slope:.2g} ± "
                  f"{100 * fit.half_width:.2g} percentage points per doubling of the team.")
    else:
        answer = (f"**Not shown**: the relative benefit changes by {100 * fit.slope:.2g} ± {100 * fit.half_width:.2g} "
                  f"percentage points per doubling of the team (one-sided p = {fit.p_positive:.2g} for growth).")
    sizes = sorted({(p.experiments, p.trials) for p in points})
    return [
        "## Beyond the paper: does the social benefit grow with the team?",
        "",
        "Teams of " + ", ".join(str(p.robots) for p in points) + " robots (`config/scenarios/team_<m>.yaml`: three "
        "P2 for every two S_P1, four entities per robot at scenario 3's density, coalitions of three), "
        + "; ".join(f"{e} experiments x {t} trials" for e, t in sizes) + " per condition (the paper's 200 x 10,000 "
        "would take hours at 50 robots on two cores). Relative benefit = (non-social - social) / non-social final "
        "completion time, per experiment. Distinct states: the team's union of eq. 6 states decided in; table "
        "entries: the states in the robots' own tables, summed over the team (what per-robot tables cost).",
        "",
        _markdown_table(["team", "robots/entities", "social final (s)", "non-social final (s)",
                         "social - non-social (s, paired)", "relative benefit", "convergence trial social / non",
                         "distinct states social / non", "table entries social / non"], table),
        "",
        answer,
        "",
        f"- Figure: `{FIGURE_FILES['beyond_paper']}`",
    ]


def diagnostic_rows(study: StudyResult, scenarios: list[str]) -> list[list[str]]:
    """Rows of report.md's diagnostics table (main study conditions of each scenario)."""
    rows = []
    window = study.config.effective_final_window
    for scenario in scenarios:
        for condition in (SOCIAL, NON_SOCIAL):
            result = study.conditions[(scenario, condition)]
            start = initial_completion_time(study, result)
            end = float(result.curve_mean["completion_time"][-window:].mean())
            picker, sweeper = role_shares(result)
            rows.append([scenario, condition, f"{start:.4g} -> {end:.4g}", f"{(start - end) / start:.1%}",
                         f"{result.conflicts_avoided.mean():.3g}", f"{result.aborted_actions.mean():.3g}",
                         f"{picker:.2f} / {sweeper:.2f}", str(int(np.sum(~np.isfinite(result.convergence_trial))))])
    return rows


def _git_commit() -> str:
    try:
        completed = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10,
                                   cwd=Path(__file__).resolve().parent)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return completed.stdout.strip() if completed.returncode == 0 else "unknown"


def run_facts(study: StudyResult, argv: list[str]) -> dict:
    """run.json: config, seed, versions, worker count, jobs and wall time of this run."""
    import matplotlib
    import numba

    import social_foraging

    return {
        "config": study.config.to_json(),
        "seed": study.config.seed,
        "command": argv,
        "finished_utc": datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "wall_time_s": round(study.wall_time_s, 3),
        "jobs": study.jobs,
        "workers": study.workers,
        "scheduler": study.config.scheduler,
        "versions": {
            "python": platform.python_version(), "numpy": np.__version__, "numba": numba.__version__,
            "matplotlib": matplotlib.__version__, "social_foraging": social_foraging.__version__,
            "git_commit": _git_commit(),
        },
        "platform": platform.platform(),
    }


def write_outputs(study: StudyResult, out: Path, bounds: dict[str, ScenarioBounds], paper_numbers: dict,
                  robots_entities: dict[str, tuple[int, int]], argv: list[str] | None = None) -> list[Claim]:
    """Write every output file of the study to ``out`` (which must exist); return the claims."""
    out = Path(out)
    config = study.config
    scenarios = [scenario_label(s) for s in config.scenarios]
    claims = evaluate_claims(study, bounds, paper_numbers)

    write_text_atomic(out / "summary.csv", _csv_text(*summary_rows(study, robots_entities)))
    for scenario in scenarios:
        write_text_atomic(out / f"curves_{scenario}.csv", _csv_text(*curve_rows(study, scenario)))
    write_text_atomic(out / "complexity.csv", _csv_text(*complexity_rows(bounds, claims)))
    write_text_atomic(out / "claims.json",
                      json.dumps([c.to_json() for c in claims], indent=2, sort_keys=True) + "\n")

    figure_scenarios = [s for s in scenarios if s in config.convergence_scenarios] or scenarios
    figures.completion_time_figure(study, scenarios, robots_entities, out / FIGURE_FILES["completion_time"])
    figures.min_value_figure(study, figure_scenarios, robots_entities, out / FIGURE_FILES["min_value"])
    figures.distinct_states_figure(study, figure_scenarios, robots_entities, out / FIGURE_FILES["distinct_states"])
    for exploration in config.readings:
        names = {c: reading_condition(c, exploration, config.exploration) for c in (SOCIAL, NON_SOCIAL)}
        limit = min(config.trials, READING_FIGURE_TRIALS)
        figures.completion_time_figure(study, scenarios, robots_entities,
                                       out / reading_figure_file("completion_time", exploration), names, limit)
        figures.min_value_figure(study, figure_scenarios, robots_entities,
                                 out / reading_figure_file("min_value", exploration), names, limit)
        figures.distinct_states_figure(study, figure_scenarios, robots_entities,
                                       out / reading_figure_file("distinct_states", exploration), names, limit,
                                       counts=STATE_COUNTS)
    if config.ablation:
        write_text_atomic(out / "ablation.csv", _csv_text(*ablation_rows(study)))
        figures.ablation_figure(study, scenario_label(config.ablation_scenario), ablation_conditions(study),
                                out / FIGURE_FILES["ablation"])

    if config.beyond_paper:
        write_text_atomic(out / "beyond_paper.csv", _csv_text(*beyond_paper.rows(study, robots_entities)))
        figures.beyond_paper_figure(beyond_paper.team_points(study, robots_entities), out / FIGURE_FILES["beyond_paper"])
    write_text_atomic(out / "report.md", report_markdown(study, bounds, claims, robots_entities))
    write_text_atomic(out / "run.json", json.dumps(run_facts(study, argv or sys.argv), indent=2) + "\n")
    return claims
