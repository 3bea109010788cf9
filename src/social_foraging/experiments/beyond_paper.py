"""Beyond the paper: social vs non-social learning as the team grows (config/scenarios/team_<m>.yaml).

The paper's argument is that social knowledge makes larger teams tractable. For each team of the
study's ``beyond_paper`` scenarios this module reduces both conditions to one point: final
completion times, their paired difference, the relative social benefit (non-social - social) /
non-social per experiment, convergence trials and distinct states (the team's union, and the
entries of the robots' own tables). ``trend`` fits the relative benefit against log2(m) over every
experiment: a positive slope whose interval excludes 0 means the benefit grows with the team.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from social_foraging.experiments.stats import MeanCI, PairedResult, mean_ci, paired_less, student_t_cdf, t_critical
from social_foraging.experiments.study import NON_SOCIAL, SOCIAL, StudyResult
from social_foraging.experiments.study_config import scenario_label


@dataclass(frozen=True)
class TeamPoint:
    """Both conditions of one team, over its experiments."""

    scenario: str
    robots: int
    entities: int
    experiments: int
    trials: int
    social: MeanCI                   # final completion time, s
    non_social: MeanCI
    difference: PairedResult         # social - non-social, s (paired by experiment)
    relative_benefit: np.ndarray     # (experiments,) (non-social - social) / non-social
    social_convergence: MeanCI
    non_social_convergence: MeanCI
    social_states: MeanCI            # the team's union of states decided in
    non_social_states: MeanCI
    social_robot_states: MeanCI      # entries of the robots' own tables, summed
    non_social_robot_states: MeanCI


@dataclass(frozen=True)
class Trend:
    """Least-squares slope of the relative benefit against log2(team size), over all experiments."""

    slope: float                     # benefit change per doubling of the team
    half_width: float
    p_positive: float                # one-sided p of slope <= 0


def team_points(study: StudyResult, teams: dict[str, tuple[int, int]]) -> list[TeamPoint]:
    """One point per team of ``study.config.beyond_paper``, in team-size order."""
    confidence = study.config.confidence
    points = []
    for scenario in map(scenario_label, study.config.beyond_paper):
        social = study.conditions[(scenario, SOCIAL)]
        non_social = study.conditions[(scenario, NON_SOCIAL)]
        robots, entities = teams[scenario]
        points.append(TeamPoint(
            scenario, robots, entities, social.experiments, social.trials,
            mean_ci(social.final_completion_time, confidence), mean_ci(non_social.final_completion_time, confidence),
            paired_less(social.final_completion_time, non_social.final_completion_time, confidence),
            (non_social.final_completion_time - social.final_completion_time) / non_social.final_completion_time,
            mean_ci(social.convergence_trial, confidence), mean_ci(non_social.convergence_trial, confidence),
            mean_ci(social.final_distinct_states, confidence), mean_ci(non_social.final_distinct_states, confidence),
            mean_ci(social.final_robot_states, confidence), mean_ci(non_social.final_robot_states, confidence)))
    return sorted(points, key=lambda p: p.robots)


def trend(points: list[TeamPoint], confidence: float) -> Trend:
    """The benefit's slope per doubling of the team, with its t interval and one-sided p."""
    x = np.concatenate([np.full(len(p.relative_benefit), math.log2(p.robots)) for p in points])
    y = np.concatenate([p.relative_benefit for p in points])
    keep = np.isfinite(y)
    x, y = x[keep], y[keep]
    if len(x) < 3 or np.ptp(x) == 0:
        return Trend(math.nan, math.nan, math.nan)
    dx = x - x.mean()
    slope = float((dx * (y - y.mean())).sum() / (dx ** 2).sum())
    residual = y - y.mean() - slope * dx
    se = math.sqrt(float((residual ** 2).sum()) / (len(x) - 2) / float((dx ** 2).sum()))
    if se == 0.0:
        return Trend(slope, 0.0, 0.0 if slope > 0 else 1.0)
    # t_critical(k) uses k - 1 degrees of freedom; the slope has len(x) - 2.
    return Trend(slope, t_critical(len(x) - 1, confidence) * se, 1.0 - student_t_cdf(slope / se, len(x) - 2))


def rows(study: StudyResult, teams: dict[str, tuple[int, int]]) -> tuple[list[str], list[list]]:
    """beyond_paper.csv: one row per team."""
    header = ["scenario", "robots", "entities", "experiments", "trials", "social_final_completion_time_s",
              "social_ci_half_width", "non_social_final_completion_time_s", "non_social_ci_half_width",
              "paired_difference_s", "paired_difference_ci_half_width", "paired_p_social_lower",
              "relative_benefit_mean", "social_convergence_trial", "non_social_convergence_trial",
              "social_distinct_states", "non_social_distinct_states", "social_robot_states",
              "non_social_robot_states"]
    table = []
    for p in team_points(study, teams):
        benefit = mean_ci(p.relative_benefit, study.config.confidence)
        table.append([p.scenario, p.robots, p.entities, p.experiments, p.trials, p.social.mean, p.social.half_width,
                      p.non_social.mean, p.non_social.half_width, p.difference.difference, p.difference.half_width,
                      p.difference.p_one_sided, benefit.mean, p.social_convergence.mean,
                      p.non_social_convergence.mean, p.social_states.mean, p.non_social_states.mean,
                      p.social_robot_states.mean, p.non_social_robot_states.mean])
    return header, table
