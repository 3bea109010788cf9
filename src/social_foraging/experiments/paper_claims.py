"""The paper's claims, each evaluated on the study's data as *holds* or *does not hold*, with numbers.

Claims (Sec. III-IV of the paper):

- social completion time lower (Fig. 6);
- social converges faster (Fig. 7, the ~90% point of the min_V curve);
- social visits fewer distinct states (Fig. 8);
- the measured state-action reduction lies within the eq. 11 (upper) and eq. 12 (lower) bounds;
- state abstraction reduces n! (eq. 1-2) to the abstract-state bound 2(m+1)^2[(n+1)^2/4 + n + 1]
  and the states actually visited stay within it;
- the code computes the paper's printed numbers (3e64, 50490, 5000, 50, 2500).

A comparison holds only when the direction is the paper's *and* a one-sided paired t-test over the
Monte Carlo experiments (both conditions run on the same placements) is significant; nothing here is
tuned to make a claim hold.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from social_foraging.experiments.stats import mean_ci, paired_less, welch_less


@dataclass(frozen=True)
class Claim:
    """One claim of the paper evaluated on data."""

    key: str
    scenario: str  # scenario label, or "" for a claim about formulas alone
    statement: str
    holds: bool
    evidence: str  # one line with the numbers that decide it
    numbers: dict[str, float] = field(default_factory=dict)

    def to_json(self) -> dict:
        """JSON-ready form (non-finite numbers as null)."""
        data = asdict(self)
        data["numbers"] = {k: (float(v) if math.isfinite(float(v)) else None) for k, v in self.numbers.items()}
        return data


@dataclass(frozen=True)
class ScenarioBounds:
    """The paper's complexity figures for one scenario (m robots, n entities), computed by the core."""

    robots: int
    entities: int
    n_factorial: float  # eq. 1-2: centralized state-action complexity n!
    abstract_state_bound: float  # Sec. III.B: 2(m+1)^2[(n+1)^2/4 + n + 1]
    eq11_upper: float  # eq. 11: n * H_max * X_max
    eq12_lower: float  # eq. 12: n * H_min * X_min
    eq11_average_h_upper: float  # eq. 11 with the team's average h (Sec. IV)


def _fmt(value: float, digits: int = 4) -> str:
    return f"{value:.{digits}g}"


def _interval(samples: np.ndarray, confidence: float) -> tuple[float, str]:
    ci = mean_ci(samples, confidence)
    return ci.mean, f"{_fmt(ci.mean)} [{_fmt(ci.low)}, {_fmt(ci.high)}]"


def claim_lower(key: str, statement: str, scenario: str, social: np.ndarray, non_social: np.ndarray, *,
                significance: float, confidence: float, unit: str = "") -> Claim:
    """Claim that the social samples have the lower mean.

    ``social[e]`` and ``non_social[e]`` come from the same experiment e (same placement, same learning
    stream), so the decision is a one-sided paired t-test on the per-experiment differences: the claim
    holds iff the mean difference is negative and p < significance. Welch's unpaired test is reported
    alongside (it ignores the pairing, so it needs more experiments to see the same effect).
    """
    social = np.asarray(social, dtype=np.float64)
    non_social = np.asarray(non_social, dtype=np.float64)
    paired = paired_less(social, non_social, confidence)
    welch = welch_less(social, non_social)
    social_mean, social_text = _interval(social, confidence)
    non_social_mean, non_social_text = _interval(non_social, confidence)
    flat = int(np.sum(~np.isfinite(social))), int(np.sum(~np.isfinite(non_social)))
    holds = bool(paired.difference < 0 and paired.p_one_sided < significance)
    suffix = f" {unit}" if unit else ""
    evidence = (f"social {social_text}{suffix} vs non-social {non_social_text}{suffix} "
                f"(mean, {confidence:.0%} CI); paired difference {_fmt(paired.difference)} "
                f"± {_fmt(paired.half_width, 2)}{suffix} over {paired.pairs} experiments, paired t="
                f"{_fmt(paired.t_statistic, 3)}, one-sided p={_fmt(paired.p_one_sided, 3)}; unpaired Welch "
                f"p={_fmt(welch.p_one_sided, 3)}")
    if flat != (0, 0):
        evidence += f"; experiments without a value (flat curve): social {flat[0]}, non-social {flat[1]}"
    return Claim(key, scenario, statement, holds, evidence, {
        "social_mean": social_mean, "non_social_mean": non_social_mean, "difference": paired.difference,
        "difference_half_width": paired.half_width, "pairs": float(paired.pairs),
        "t_statistic": paired.t_statistic, "p_one_sided": paired.p_one_sided,
        "welch_p_one_sided": welch.p_one_sided,
    })


def claim_reduction_within_bounds(scenario: str, social_state_actions: np.ndarray,
                                  non_social_state_actions: np.ndarray, social_states: np.ndarray,
                                  non_social_states: np.ndarray, bounds: ScenarioBounds, *,
                                  confidence: float) -> Claim:
    """Eq. 11/12: the measured state-action reduction (non-social minus social, paired by experiment)
    lies within [eq. 12 lower, eq. 11 upper]. The distinct-state reduction is shown alongside (Fig. 8)."""
    pair_reduction = np.asarray(non_social_state_actions, float) - np.asarray(social_state_actions, float)
    state_reduction = np.asarray(non_social_states, float) - np.asarray(social_states, float)
    reduction, reduction_text = _interval(pair_reduction, confidence)
    state_mean, state_text = _interval(state_reduction, confidence)
    holds = bool(bounds.eq12_lower <= reduction <= bounds.eq11_upper)
    evidence = (f"measured reduction in distinct state-action pairs {reduction_text} "
                f"(distinct states: {state_text}); eq. 12 lower bound {_fmt(bounds.eq12_lower)}, "
                f"eq. 11 upper bound {_fmt(bounds.eq11_upper)} (average-h bound {_fmt(bounds.eq11_average_h_upper)})")
    return Claim("reduction_within_bounds", scenario,
                 "the measured state-action space reduction lies within the eq. 11/12 bounds",
                 holds, evidence, {
                     "state_action_reduction": reduction, "state_reduction": state_mean,
                     "eq12_lower": bounds.eq12_lower, "eq11_upper": bounds.eq11_upper,
                     "eq11_average_h_upper": bounds.eq11_average_h_upper,
                 })


def claim_state_abstraction(scenario: str, bounds: ScenarioBounds, max_distinct_states: float) -> Claim:
    """Sec. III.B: the abstract-state bound is far below n!, and no run visits more states than the bound."""
    within = max_distinct_states <= bounds.abstract_state_bound
    holds = bool(bounds.abstract_state_bound < bounds.n_factorial and within)
    evidence = (f"n! = {bounds.n_factorial:.3g} (n={bounds.entities}) vs abstract-state bound "
                f"{_fmt(bounds.abstract_state_bound, 6)} (m={bounds.robots}); most distinct states visited in any "
                f"experiment {_fmt(max_distinct_states)}")
    return Claim("state_abstraction", scenario,
                 "state abstraction reduces the n! centralized complexity to the abstract-state bound, "
                 "and visited states stay within it", holds, evidence, {
                     "n_factorial": bounds.n_factorial, "abstract_state_bound": float(bounds.abstract_state_bound),
                     "max_distinct_states": max_distinct_states,
                 })


PAPER_PRINTED = {
    "n_factorial_50": 3e64,
    "abstract_state_bound_m5_n50": 50490,
    "eq11_upper_m5_n50": 5000,
    "eq12_lower_m5_n50": 50,
    "eq11_average_h_m5_n50": 2500,
}
"""The numbers printed in the paper (Sec. III.B and IV), for m = 5 robots and n = 50 entities."""


def claim_paper_numbers(computed: dict[str, float]) -> Claim:
    """The code's formulas give the paper's printed numbers (n! to the paper's one significant digit)."""
    mismatches = []
    for key, printed in PAPER_PRINTED.items():
        value = float(computed[key])
        # n! is printed as 3e64: compare at one significant digit; the rest are exact integers.
        matches = float(f"{value:.0e}") == printed if key == "n_factorial_50" else value == printed
        if not matches:
            mismatches.append(f"{key}: computed {value:.6g}, paper {printed:g}")
    evidence = ", ".join(f"{key} = {float(computed[key]):.6g}" for key in PAPER_PRINTED)
    if mismatches:
        evidence += "; mismatches: " + "; ".join(mismatches)
    return Claim("paper_numbers", "", "the complexity formulas give the paper's numbers "
                 "(n! ~ 3e64, 50490, 5000, 50, 2500 for m=5, n=50)", not mismatches, evidence,
                 {key: float(computed[key]) for key in PAPER_PRINTED})


# What each "distinct states" reading counts: (states measure, state-action measure) of a ConditionResult.
STATE_COUNT_MEASURES = {
    "robot_table_state_actions": ("final_robot_state_actions", "final_robot_state_actions"),
    "robot_table_states": ("final_robot_states", "final_robot_state_actions"),
    "team_union_states": ("final_distinct_states", "final_distinct_state_actions"),
}


def evaluate_scenario(scenario: str, social, non_social, bounds: ScenarioBounds, *, significance: float,
                      confidence: float, state_count: str = "robot_table_state_actions") -> list[Claim]:
    """All data claims of one scenario, from its social and non-social ConditionResults.

    ``state_count`` (``STATE_COUNT_MEASURES``) picks what the Fig. 8 and eq. 11/12 claims count.
    """
    options = {"significance": significance, "confidence": confidence}
    states, state_actions = STATE_COUNT_MEASURES[state_count]
    return [
        claim_lower("completion_time_lower", "social completion time is lower than non-social (Fig. 6)", scenario,
                    social.final_completion_time, non_social.final_completion_time, unit="s", **options),
        claim_lower("converges_faster", "social learning converges faster: earlier ~90% point of min_V (Fig. 7)",
                    scenario, social.convergence_trial, non_social.convergence_trial, unit="trials", **options),
        claim_lower("fewer_distinct_states", "social learning visits fewer distinct states (Fig. 8)", scenario,
                    getattr(social, states), getattr(non_social, states), **options),
        claim_reduction_within_bounds(scenario, getattr(social, state_actions), getattr(non_social, state_actions),
                                      getattr(social, states), getattr(non_social, states), bounds,
                                      confidence=confidence),
        claim_state_abstraction(scenario, bounds, float(max(np.max(social.final_distinct_states),
                                                            np.max(non_social.final_distinct_states)))),
    ]
