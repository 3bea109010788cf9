"""The paper's complexity figures: eqs. 1-2, the eq. 6 abstract-state bound and the eq. 11/12 bounds."""

from __future__ import annotations

import math


def centralized_state_action_log10(n_entities: int) -> float:
    """log10 of n!, the state-action table size of single-agent or centralized foraging (eqs. 1-2)."""
    if n_entities < 0:
        raise ValueError("n_entities must be >= 0")
    return math.lgamma(n_entities + 1) / math.log(10.0)


def centralized_state_action_count(n_entities: int) -> float:
    """n! as a float (eqs. 1-2); inf beyond float range (n > 170)."""
    log10 = centralized_state_action_log10(n_entities)
    return math.inf if log10 > 308 else float(math.factorial(n_entities))


def centralized_product(n_entities: int, n_agents: int) -> int:
    """The eq. 2 product over episodes for m agents with n divisible by m; equals n! exactly."""
    if n_agents < 1 or n_entities % n_agents:
        raise ValueError("eq. 2 assumes n divisible by m")
    product = 1
    for k in range(n_entities // n_agents):
        product *= math.factorial(n_entities - k * n_agents) // math.factorial(n_entities - k * n_agents - n_agents)
    return product


def abstract_state_bound_exact(n_agents: int, n_entities: int, initial_clusters: int = 0) -> int:
    """The "generous" eq. 6 bound (m+1)(m+1)(n-d+1)(d+1)*2 with d clusters at t = 0."""
    return (n_agents + 1) ** 2 * (n_entities - initial_clusters + 1) * (initial_clusters + 1) * 2


def abstract_state_bound(n_agents: int, n_entities: int) -> float:
    """The d-free bound 2 (m+1)^2 [(n+1)^2/4 + n + 1] of Sec. III.B (50490 for m = 5, n = 50)."""
    return 2.0 * (n_agents + 1) ** 2 * ((n_entities + 1) ** 2 / 4.0 + n_entities + 1)


def social_reduction_upper_bound(n_entities: int, h_max: float, x_max: float) -> float:
    """Eq. 11: the total state-action reduction is at most n * H_max * X_max."""
    return n_entities * h_max * x_max


def social_reduction_lower_bound(n_entities: int, h_min: float, x_min: float) -> float:
    """Eq. 12: the total state-action reduction is at least n * H_min * X_min."""
    return n_entities * h_min * x_min


def resulting_states_max(n_agents: int) -> int:
    """X_max of Sec. IV: the {g, c} pairs the other m-1 agents can produce, 5 x 5 = 25 for m = 5.

    Each of the m-1 others takes one or no action changing g, and one or no action changing c, so each
    count can move by 0..m-1: (m) * (m) combinations.
    """
    return n_agents * n_agents


def superiors_bounds(n_agents: int) -> tuple[int, int, float]:
    """(H_max, H_min, average h) for ascending ranks 1..m, counting robots with superiors (Sec. IV).

    With ranks 1..m the lowest robot has m-1 superiors (H_max), the second 1 (H_min over robots that
    have one); the paper uses the team average h rounded, 2 for m = 5 (mean of 0..4).
    """
    superiors = list(range(n_agents))
    return max(superiors), min(s for s in superiors if s > 0) if n_agents > 1 else 0, sum(superiors) / n_agents
