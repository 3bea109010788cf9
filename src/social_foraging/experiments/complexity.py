"""The paper's complexity figures for a scenario, from the core's formulas (eqs. 1-2, 6, 11, 12)."""

from __future__ import annotations

from social_foraging.core import complexity_bounds as bounds
from social_foraging.experiments.paper_claims import ScenarioBounds

PAPER_TEAM = (5, 50)
"""(m, n) of the paper's worked example (Sec. III.B and IV): five robots, fifty entities."""


def scenario_bounds(n_robots: int, n_entities: int) -> ScenarioBounds:
    """n!, the abstract-state bound and the eq. 11/12 reduction bounds for m robots, n entities.

    Ascending ranks 1..m as in Sec. IV: H_max = m-1, H_min = 1, the average h = (m-1)/2, and
    X_max = m*m resulting {g, c} pairs, X_min = 1.
    """
    h_max, h_min, h_average = bounds.superiors_bounds(n_robots)
    x_max = bounds.resulting_states_max(n_robots)
    return ScenarioBounds(
        robots=n_robots,
        entities=n_entities,
        n_factorial=bounds.centralized_state_action_count(n_entities),
        abstract_state_bound=bounds.abstract_state_bound(n_robots, n_entities),
        eq11_upper=bounds.social_reduction_upper_bound(n_entities, h_max, x_max),
        eq12_lower=bounds.social_reduction_lower_bound(n_entities, h_min, 1),
        eq11_average_h_upper=bounds.social_reduction_upper_bound(n_entities, h_average, x_max),
    )


def paper_numbers() -> dict[str, float]:
    """The numbers the paper prints for m = 5, n = 50, as computed by the code."""
    m, n = PAPER_TEAM
    example = scenario_bounds(m, n)
    return {
        "n_factorial_50": example.n_factorial,
        "abstract_state_bound_m5_n50": example.abstract_state_bound,
        "eq11_upper_m5_n50": example.eq11_upper,
        "eq12_lower_m5_n50": example.eq12_lower,
        "eq11_average_h_m5_n50": example.eq11_average_h_upper,
    }
