"""Climbing and penalty games (Claus and Boutilier 1998): eq. 7 + eq. 8 coordinate, independent Q does not."""

import numpy as np

from social_foraging.core.matrix_games import climbing_game, penalty_game, play_matrix_game

SEEDS = range(100)
PLAYS = 2000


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
