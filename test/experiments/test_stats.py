import math

import numpy as np
import pytest

from social_foraging.experiments.stats import (
    convergence_trial, mean_ci, paired_less, student_t_cdf, student_t_quantile, trailing_moving_average,
    welch_less,
)


@pytest.mark.parametrize("p, df, expected", [(0.975, 1, 12.7062), (0.975, 10, 2.2281), (0.975, 199, 1.9720),
                                             (0.95, 5, 2.0150), (0.995, 30, 2.7500)])
def test_t_quantile_matches_tables(p, df, expected):
    assert student_t_quantile(p, df) == pytest.approx(expected, abs=1e-4)
    assert student_t_cdf(student_t_quantile(p, df), df) == pytest.approx(p, abs=1e-10)


def test_mean_ci_covers_the_true_mean_about_95_percent_of_the_time():
    rng = np.random.default_rng(1)
    hits = 0
    for _ in range(2000):
        ci = mean_ci(rng.normal(3.0, 2.0, 12))
        hits += ci.low <= 3.0 <= ci.high
    assert 0.93 < hits / 2000 < 0.97


def test_welch_detects_a_lower_mean_and_not_a_higher_one():
    rng = np.random.default_rng(2)
    low, high = rng.normal(0.0, 1.0, 40), rng.normal(1.0, 3.0, 40)
    assert welch_less(low, high).p_one_sided < 0.05
    assert welch_less(high, low).p_one_sided > 0.95
    assert welch_less(low, high).difference == pytest.approx(low.mean() - high.mean())


def test_welch_false_positive_rate_is_near_alpha():
    rng = np.random.default_rng(3)
    rejections = sum(welch_less(rng.normal(0, 1, 15), rng.normal(0, 4, 25)).p_one_sided < 0.05 for _ in range(2000))
    assert 0.035 < rejections / 2000 < 0.065


def test_moving_average_is_trailing():
    assert trailing_moving_average(np.array([1.0, 2, 3, 4, 5, 6]), 3).tolist() == [1.0, 1.5, 2.0, 3.0, 4.0, 5.0]


def test_convergence_trial_finds_the_ninety_percent_point_and_nan_when_flat():
    curve = -10.0 * (1.0 - np.exp(-np.arange(400) / 20.0))
    trial = convergence_trial(curve, 0.9, 1, 50)
    assert trial == pytest.approx(-20.0 * math.log(0.1), abs=1.5)
    assert math.isnan(convergence_trial(np.zeros(100), 0.9, 5, 10))


def test_paired_test_uses_the_pairing_and_drops_incomplete_pairs():
    rng = np.random.default_rng(4)
    unit_effect = rng.normal(0.0, 50.0, 30)  # large spread between units, small consistent shift
    a, b = unit_effect - 2.0 + rng.normal(0, 1, 30), unit_effect + rng.normal(0, 1, 30)
    assert paired_less(a, b).p_one_sided < 1e-6
    assert welch_less(a, b).p_one_sided > 0.3  # the unpaired test cannot see it
    a[0] = np.nan
    result = paired_less(a, b)
    assert result.pairs == 29 and result.difference == pytest.approx(np.mean(a[1:] - b[1:]))
    assert paired_less(b, a).p_one_sided > 0.999
