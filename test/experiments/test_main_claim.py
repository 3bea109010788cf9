"""The paper's main claim on a medium run of the real core, under the epsilon_both reading (epsilon-greedy
paths in both conditions): in scenario 2 (two S_P1 + three P2, 20 entities) socially augmented learning
ends with a lower team completion time than non-social learning (Fig. 6). Under paper_table_1 it does not
at this size (README, the study's readings). Both conditions run on the same placements, so the test is a paired t-test over Monte
Carlo experiments on the mean of the final trials (Welch's unpaired p is shown on failure)."""

import pytest

from social_foraging.experiments.stats import mean_ci, paired_less, welch_less
from social_foraging.experiments.study import NON_SOCIAL, SOCIAL, run_study
from social_foraging.experiments.study_config import StudyConfig

# 80 experiments: with 40 the paired test has too little power for the ~4 s gain at 2,000 trials (p = 0.054).
MEDIUM = StudyConfig(scenarios=("scenario_2",), experiments=80, trials=2000, ablation=False, workers=2,
                     exploration="epsilon_both", readings=("epsilon_both",))


@pytest.mark.slow
def test_social_completion_time_is_below_non_social_on_scenario_2():
    study = run_study(MEDIUM, progress=False)
    social = study.conditions[("scenario_2", SOCIAL)].final_completion_time
    non_social = study.conditions[("scenario_2", NON_SOCIAL)].final_completion_time
    test = paired_less(social, non_social)
    evidence = (f"final {MEDIUM.effective_final_window} trials of {MEDIUM.experiments} experiments x "
                f"{MEDIUM.trials} trials: social {mean_ci(social)} vs non-social {mean_ci(non_social)}, "
                f"paired difference {test.difference:.3g} +- {test.half_width:.2g} s, one-sided p = "
                f"{test.p_one_sided:.3g} (Welch p = {welch_less(social, non_social).p_one_sided:.3g})")
    assert test.difference < 0 and test.p_one_sided < 0.05, evidence

