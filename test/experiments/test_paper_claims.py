"""Claim evaluation on constructed data: a claim that fails must be reported as failing."""

import json
import math

import numpy as np

from social_foraging.experiments.complexity import paper_numbers, scenario_bounds
from social_foraging.experiments.paper_claims import (
    claim_lower, claim_paper_numbers, claim_reduction_within_bounds, claim_state_abstraction,
)

OPTIONS = {"significance": 0.05, "confidence": 0.95}
rng = np.random.default_rng(7)


def test_lower_holds_only_when_lower_and_significant():
    social, non_social = rng.normal(300, 10, 30), rng.normal(340, 10, 30)
    assert claim_lower("k", "s", "sc", social, non_social, **OPTIONS).holds
    reversed_claim = claim_lower("k", "s", "sc", non_social, social, **OPTIONS)
    assert not reversed_claim.holds
    assert reversed_claim.numbers["difference"] > 0
    # Lower on average but buried in noise: not shown, so it does not hold.
    noisy = claim_lower("k", "s", "sc", rng.normal(299, 50, 5), rng.normal(300, 50, 5), **OPTIONS)
    assert noisy.numbers["p_one_sided"] > 0.05 and not noisy.holds


def test_lower_with_flat_curves_reports_them_and_fails():
    claim = claim_lower("converges_faster", "s", "sc", np.full(10, np.nan), rng.normal(50, 5, 10), **OPTIONS)
    assert not claim.holds
    assert "flat curve" in claim.evidence
    assert json.dumps(claim.to_json())  # nan numbers become null, not invalid JSON
    assert claim.to_json()["numbers"]["social_mean"] is None


def test_reduction_within_and_outside_the_eq11_eq12_bounds():
    bounds = scenario_bounds(5, 50)  # lower 50, upper 5000
    social = rng.normal(1000, 20, 20)
    inside = claim_reduction_within_bounds("sc", social, social + 800, social / 3, social / 3 + 200, bounds,
                                           confidence=0.95)
    assert inside.holds and math.isclose(inside.numbers["state_action_reduction"], 800)
    too_small = claim_reduction_within_bounds("sc", social, social + 10, social, social, bounds, confidence=0.95)
    assert not too_small.holds
    too_large = claim_reduction_within_bounds("sc", social, social + 6000, social, social, bounds, confidence=0.95)
    assert not too_large.holds
    negative = claim_reduction_within_bounds("sc", social + 300, social, social, social, bounds, confidence=0.95)
    assert not negative.holds and negative.numbers["state_action_reduction"] < 0


def test_state_abstraction_fails_when_more_states_are_visited_than_the_bound():
    bounds = scenario_bounds(5, 50)
    assert claim_state_abstraction("sc", bounds, 1200.0).holds
    assert not claim_state_abstraction("sc", bounds, bounds.abstract_state_bound + 1).holds


def test_paper_numbers_hold_and_a_wrong_formula_is_reported():
    assert claim_paper_numbers(paper_numbers()).holds
    wrong = dict(paper_numbers(), eq11_upper_m5_n50=4000.0)
    claim = claim_paper_numbers(wrong)
    assert not claim.holds and "eq11_upper_m5_n50" in claim.evidence
    assert not claim_paper_numbers(dict(paper_numbers(), n_factorial_50=4.1e64)).holds
