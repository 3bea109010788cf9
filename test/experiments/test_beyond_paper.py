"""The report's "Beyond the paper" section: jobs planned at their own size, one row per team, and a
verdict that follows the fitted trend of the social benefit against team size."""

from __future__ import annotations

import csv
import dataclasses

import numpy as np

from social_foraging.experiments import beyond_paper
from social_foraging.experiments.complexity import paper_numbers, scenario_bounds
from social_foraging.experiments.report import write_outputs
from social_foraging.experiments.stats import MeanCI, paired_less
from social_foraging.experiments.study import plan_jobs, run_study
from social_foraging.experiments.study_config import StudyConfig

from synthetic_core import run_synthetic_job

TEAMS = {"scenario_2": (5, 20), "team_2": (2, 8), "team_5": (5, 20), "team_10": (10, 40)}
CONFIG = StudyConfig(scenarios=("scenario_2",), experiments=4, trials=60, final_window=10, workers=1, seed=3,
                     ablation=False, beyond_paper=("team_2", "team_5", "team_10"), beyond_experiments=6,
                     beyond_trials=30)


def test_beyond_jobs_have_their_own_size():
    jobs = plan_jobs(CONFIG)
    beyond = [j for j in jobs if j.scenario.startswith("team_")]
    assert len(beyond) == 3 * 2 * 6 and {j.trials for j in beyond} == {30} and {j.final_window for j in beyond} == {3}
    assert {j.trials for j in jobs if j.scenario == "scenario_2"} == {60}


def test_section_csv_and_figure(tmp_path):
    study = run_study(CONFIG, progress=False, job_runner=run_synthetic_job)
    bounds = {label: scenario_bounds(*team) for label, team in TEAMS.items()}
    write_outputs(study, tmp_path, bounds, paper_numbers(), TEAMS, ["test"])
    report = (tmp_path / "report.md").read_text()
    section = report[report.index("## Beyond the paper"):]
    assert all(f"| {team} |" in section for team in ("team_2", "team_5", "team_10"))
    # The synthetic core makes social 1/6 faster at every size: no trend either way.
    assert "**Not shown**" in section and "6 experiments x 30 trials" in section
    rows = list(csv.DictReader((tmp_path / "beyond_paper.csv").open()))
    assert [int(r["robots"]) for r in rows] == [2, 5, 10]
    assert all(abs(float(r["relative_benefit_mean"]) - 1 / 6) < 0.03 for r in rows)
    assert (tmp_path / "beyond_paper.png").stat().st_size > 10_000


def _point(robots: int, benefit: np.ndarray) -> beyond_paper.TeamPoint:
    ci = MeanCI(1.0, 0.1, len(benefit))
    return beyond_paper.TeamPoint(f"team_{robots}", robots, 4 * robots, len(benefit), 100, ci, ci,
                                  paired_less(np.zeros(2), np.ones(2)), benefit, ci, ci, ci, ci, ci, ci)


def test_trend_finds_a_benefit_that_grows_and_one_that_shrinks():
    rng = np.random.default_rng(0)
    growing = [_point(m, 0.05 * np.log2(m) + rng.normal(0, 0.01, 20)) for m in (2, 5, 10, 20)]
    fit = beyond_paper.trend(growing, 0.95)
    assert abs(fit.slope - 0.05) < 0.01 and fit.p_positive < 1e-6
    shrinking = [dataclasses.replace(p, relative_benefit=-p.relative_benefit) for p in growing]
    fit = beyond_paper.trend(shrinking, 0.95)
    assert fit.slope + fit.half_width < 0 and fit.p_positive > 0.99
