"""The paper's complexity numbers (eqs. 1-2, Sec. III.B bound, eqs. 11-12 in Sec. IV)."""

import math

import pytest

from social_foraging.core import complexity_bounds as cb


def test_centralized_n_factorial():
    assert cb.centralized_state_action_count(50) == pytest.approx(3.04e64, rel=0.01)
    assert cb.centralized_state_action_log10(50) == pytest.approx(64.483, abs=1e-3)
    assert cb.centralized_product(50, 5) == math.factorial(50)  # eq. 2 collapses to n!


def test_abstract_state_bound():
    assert cb.abstract_state_bound(5, 50) == pytest.approx(50490.0)
    # the d-free bound dominates the generous one for every initial cluster count
    assert all(cb.abstract_state_bound_exact(5, 50, d) <= cb.abstract_state_bound(5, 50) for d in range(26))


def test_social_reduction_bounds():
    h_max, h_min, h_mean = cb.superiors_bounds(5)
    assert (h_max, h_min, h_mean) == (4, 1, 2.0)
    x_max = cb.resulting_states_max(5)
    assert x_max == 25
    assert cb.social_reduction_upper_bound(50, h_max, x_max) == 5000
    assert cb.social_reduction_lower_bound(50, h_min, 1) == 50
    assert cb.social_reduction_upper_bound(50, h_mean, x_max) == 2500
