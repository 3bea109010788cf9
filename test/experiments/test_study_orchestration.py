"""Orchestration on a synthetic core (synthetic_core.py): seeding, worker independence, outputs."""

import dataclasses

import numpy as np
import pytest

from social_foraging.experiments import figures
from social_foraging.experiments.complexity import paper_numbers, scenario_bounds
from social_foraging.experiments.report import write_outputs
from social_foraging.experiments.study import (
    NON_SOCIAL, SOCIAL, experiment_streams, plan_conditions, plan_jobs, run_study,
)
from social_foraging.experiments.study_config import EXPLORATIONS, StudyConfig

from synthetic_core import run_synthetic_job

TEAMS = {"scenario_1": (2, 20), "scenario_2": (5, 20), "scenario_3": (5, 50)}
CONFIG = StudyConfig(experiments=5, trials=60, final_window=10, workers=1, seed=11)


def write_study(config, out):
    study = run_study(config, progress=False, job_runner=run_synthetic_job)
    out.mkdir()
    bounds = {label: scenario_bounds(*team) for label, team in TEAMS.items()}
    claims = write_outputs(study, out, bounds, paper_numbers(), TEAMS, ["test"])
    return study, claims


def data_files(out):
    return {p.name: p.read_bytes() for p in sorted(out.iterdir()) if p.suffix in (".csv", ".json", ".md")
            and p.name != "run.json"}


def test_streams_are_keyed_by_scenario_and_experiment_only():
    a = experiment_streams(3, "scenario_2", 4)
    b = experiment_streams(3, "scenario_2", 4)
    assert [s.generate_state(2).tolist() for s in a] == [s.generate_state(2).tolist() for s in b]
    others = [experiment_streams(3, "scenario_2", 5), experiment_streams(3, "scenario_3", 4),
              experiment_streams(4, "scenario_2", 4)]
    for other in others:
        assert other[0].generate_state(2).tolist() != a[0].generate_state(2).tolist()
    assert a[0].generate_state(2).tolist() != a[1].generate_state(2).tolist()


def test_plan_covers_main_and_ablation_conditions_once():
    pairs = plan_conditions(CONFIG)
    assert len(pairs) == len(set(pairs)) == 3 * 2 + 3 * 2 + 6     # main, main under epsilon_both, ablation
    assert ("scenario_3", "without_filtering") in pairs and ("scenario_1", "non_social@epsilon_both") in pairs
    assert len(plan_jobs(CONFIG)) == len(pairs) * CONFIG.experiments
    one_reading = dataclasses.replace(CONFIG, ablation=False, readings=("paper_table_1",))
    assert plan_conditions(one_reading) == [
        (s, c) for s in ("scenario_1", "scenario_2", "scenario_3") for c in (SOCIAL, NON_SOCIAL)]
    # The epsilon_both run of a condition is the same job whichever reading is the default.
    flipped = dataclasses.replace(one_reading, exploration="epsilon_both", readings=EXPLORATIONS)
    assert ("scenario_2", "social@paper_table_1") in plan_conditions(flipped)


def test_same_seed_same_bytes_whatever_the_workers_and_another_seed_differs(tmp_path, monkeypatch):
    study_1, claims = write_study(CONFIG, tmp_path / "w1")
    # Only the first run's figures are looked at (rendering them is most of a run): the others' are closed unsaved.
    monkeypatch.setattr(figures, "save_png", lambda figure, path: figures.plt.close(figure))
    write_study(dataclasses.replace(CONFIG, workers=2), tmp_path / "w2")
    write_study(dataclasses.replace(CONFIG, seed=12), tmp_path / "other")
    one, two, other = (data_files(tmp_path / d) for d in ("w1", "w2", "other"))
    assert set(one) >= {"summary.csv", "curves_scenario_1.csv", "curves_scenario_2.csv", "curves_scenario_3.csv",
                        "ablation.csv", "complexity.csv", "claims.json", "report.md"}
    assert one == two
    assert one["summary.csv"] != other["summary.csv"]
    for png in ("fig6_completion_time.png", "fig7_min_v_convergence.png", "fig8_distinct_states.png",
                "ablation.png"):
        assert (tmp_path / "w1" / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # The synthetic social condition is better by construction: its claims must come out holding.
    verdicts = {(c.key, c.scenario): c.holds for c in claims}
    assert verdicts[("completion_time_lower", "scenario_2")]
    assert verdicts[("fewer_distinct_states", "scenario_3")]
    assert verdicts[("converges_faster", "scenario_2")]


def test_curves_are_means_over_experiments():
    config = dataclasses.replace(CONFIG, scenarios=("scenario_2",), ablation=False)
    study = run_study(config, progress=False, job_runner=run_synthetic_job)
    from synthetic_core import synthetic_result

    result = study.conditions[("scenario_2", SOCIAL)]
    jobs = [j for j in plan_jobs(config) if j.condition == SOCIAL]
    stacked = np.stack([synthetic_result(j).completion_time for j in jobs])
    np.testing.assert_allclose(result.curve_mean["completion_time"], stacked.mean(axis=0), rtol=1e-12)
    expected_half = 2.7764451 * stacked.std(axis=0, ddof=1) / np.sqrt(5)  # t_{0.975, 4}
    np.testing.assert_allclose(result.curve_half_width["completion_time"], expected_half, rtol=1e-6)
    np.testing.assert_allclose(result.final_completion_time, stacked[:, -6:].mean(axis=1), rtol=1e-12)
    assert result.final_completion_time.shape == (5,)


@pytest.mark.parametrize("workers", [1, 2])
def test_a_job_the_core_rejects_surfaces_as_input_error(workers):
    from synthetic_core import run_rejecting_job

    from social_foraging.errors import InputError

    config = dataclasses.replace(CONFIG, scenarios=("scenario_2",), ablation=False, workers=workers)
    with pytest.raises(InputError, match="entities.count: could not place"):
        run_study(config, progress=False, job_runner=run_rejecting_job)
