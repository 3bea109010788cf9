"""Climbing and penalty games (Claus and Boutilier 1998): eq. 7 + eq. 8 coordinate, independent Q does not.

Each play is one stateless, terminal episode: both agents choose (epsilon-greedy, same schedule),
both receive the common payoff, each updates only its own table, with the path-level kernels the
foraging learner uses.
"""

import functools

import numpy as np

from social_foraging.core import kernels
from social_foraging.core._dual import compile_kernels
from social_foraging.core.path_learner import path_choice, path_update
from social_foraging.core.scenario import schedule_value

SEEDS = range(100)
PLAYS = 2000


def climbing_game() -> np.ndarray:
    """Payoff of the climbing game; unique optimum (0, 0) = 11."""
    return np.array([[11.0, -30.0, 0.0], [-30.0, 7.0, 6.0], [0.0, 0.0, 5.0]])


def penalty_game(k: float = -100.0) -> np.ndarray:
    """Payoff of the penalty game with penalty k; two optima (0, 0) and (2, 2) = 10."""
    return np.array([[10.0, 0.0, k], [0.0, 2.0, 0.0], [k, 0.0, 10.0]])


def matrix_game_plays(payoff, epsilons, q_a, eta_a, q_b, eta_b, alpha, w, optimistic, temporal, rng):
    """Play len(epsilons) rounds, updating both agents' (1, n) tables in place (one terminal episode each)."""
    mask_a = np.ones(q_a.shape[1], dtype=np.bool_)
    mask_b = np.ones(q_b.shape[1], dtype=np.bool_)
    for play in range(epsilons.shape[0]):
        a = path_choice(q_a[0], eta_a[0], mask_a, w, temporal, epsilons[play], rng)
        b = path_choice(q_b[0], eta_b[0], mask_b, w, temporal, epsilons[play], rng)
        reward = payoff[a, b]
        path_update(q_a[0], eta_a[0], a, reward, q_a[0], True, mask_a, alpha, 0.0, optimistic, play)
        path_update(q_b[0], eta_b[0], b, reward, q_b[0], True, mask_b, alpha, 0.0, optimistic, play)


PLAIN = dict(kernels.PLAIN_FUNCTIONS, matrix_game_plays=matrix_game_plays)


@functools.cache
def compiled_game_kernels() -> dict:
    """The kernels with ``matrix_game_plays`` among them, compiled (once per process, not cached on disk)."""
    return compile_kernels(PLAIN, kernels.INLINE, cache=False)


def play_matrix_game(payoff: np.ndarray, n_plays: int, rng: np.random.Generator, *, optimistic: bool,
                     temporal: bool, alpha: float = 0.99, w: float = 1e-6, epsilon_initial: float = 0.5,
                     epsilon_final: float = 0.01, fast: bool = True) -> tuple[int, int]:
    """Learn for ``n_plays`` plays; return the joint greedy action (pi* of Table I) at the end.

    Exploration decays geometrically from ``epsilon_initial`` to ``epsilon_final`` over the first
    80 % of the plays. Tables start at the lowest payoff (the floor below any return, as in the
    foraging learner).
    """
    k = compiled_game_kernels() if fast else PLAIN
    payoff = np.ascontiguousarray(payoff, dtype=float)
    n_a, n_b = payoff.shape
    floor = float(payoff.min())
    q_a, q_b = np.full((1, n_a), floor), np.full((1, n_b), floor)
    eta_a, eta_b = np.full((1, n_a), -1, dtype=np.int64), np.full((1, n_b), -1, dtype=np.int64)
    decay = max(1, int(0.8 * n_plays))
    epsilons = np.array([schedule_value(epsilon_initial, epsilon_final, decay, play) for play in range(n_plays)])
    k["matrix_game_plays"](payoff, epsilons, q_a, eta_a, q_b, eta_b, float(alpha), float(w), bool(optimistic),
                           bool(temporal), rng)
    a = k["greedy_action"](q_a[0], eta_a[0], np.ones(n_a, dtype=np.bool_), w, temporal, rng)
    b = k["greedy_action"](q_b[0], eta_b[0], np.ones(n_b, dtype=np.bool_), w, temporal, rng)
    return int(a), int(b)


def success_rate(payoff, optima, **learner):
    hits = sum(play_matrix_game(payoff, PLAYS, np.random.default_rng(seed), **learner) in optima for seed in SEEDS)
    return hits / len(SEEDS)


def test_climbing_game():
    optimistic = success_rate(climbing_game(), {(0, 0)}, optimistic=True, temporal=True)
    independent = success_rate(climbing_game(), {(0, 0)}, optimistic=False, temporal=False)
    assert optimistic >= 0.95
    assert independent <= 0.3
    assert optimistic - independent >= 0.6


def test_penalty_game():
    optima = {(0, 0), (2, 2)}
    optimistic = success_rate(penalty_game(-100.0), optima, optimistic=True, temporal=True)
    independent = success_rate(penalty_game(-100.0), optima, optimistic=False, temporal=False)
    assert optimistic >= 0.95
    assert independent <= 0.3


def test_plain_python_plays_the_same_game():
    fast = play_matrix_game(penalty_game(), 300, np.random.default_rng(3), optimistic=True, temporal=True)
    plain = play_matrix_game(penalty_game(), 300, np.random.default_rng(3), optimistic=True, temporal=True, fast=False)
    assert fast == plain
