"""Learner kernels: eq. 4, eq. 7, eq. 8, terminal mask, Boltzmann probabilities, shared random stream."""

from __future__ import annotations

import math

import numpy as np
import pytest

from social_foraging.core import kernels
from social_foraging.core.learners import PathLearner, QTable, RoleLearner

K = kernels.fast()
ALL3 = np.ones(3, dtype=np.bool_)
ALL8 = np.ones(8, dtype=np.bool_)


@pytest.fixture(params=["fast", "plain"])
def ks(request):
    return kernels.fast() if request.param == "fast" else kernels.plain()


def test_optimistic_update_ignores_negative_td(ks):
    q = np.array([[-5.0, -5.0, -5.0], [-1.0, -2.0, -3.0]])
    delta = ks.q_update_optimistic(q[0], 1, -10.0, q[1], False, ALL3, 0.5, 0.9)
    assert delta == pytest.approx(-10.0 - 0.9 - (-5.0))
    assert q[0, 1] == -5.0  # eq. 7: negative TD error leaves Q unchanged
    delta = ks.q_update_optimistic(q[0], 1, -2.0, q[1], False, ALL3, 0.5, 0.9)
    assert delta == pytest.approx(-2.0 - 0.9 + 5.0)
    assert q[0, 1] == pytest.approx(-5.0 + 0.5 * delta)


def test_standard_update_applies_negative_td(ks):
    q = np.array([[-5.0, -5.0, -5.0], [-1.0, -2.0, -3.0]])
    ks.q_update_standard(q[0], 1, -10.0, q[1], False, ALL3, 0.5, 0.9)
    assert q[0, 1] == pytest.approx(0.5 * -5.0 + 0.5 * (-10.0 + 0.9 * -1.0))


def test_terminal_mask_stops_bootstrap(ks):
    q = np.array([[0.0, 0.0], [100.0, 100.0]])
    mask = np.ones(2, dtype=np.bool_)
    ks.q_update_standard(q[0], 0, -4.0, q[1], True, mask, 1.0, 0.9)
    assert q[0, 0] == -4.0
    ks.q_update_standard(q[0], 1, -4.0, q[1], False, mask, 1.0, 0.9)
    assert q[0, 1] == pytest.approx(-4.0 + 90.0)


def test_bootstrap_uses_only_available_actions(ks):
    q = np.array([[0.0, 0.0], [-1.0, 50.0]])
    ks.q_update_standard(q[0], 0, -4.0, q[1], False, np.array([True, False]), 1.0, 0.5)
    assert q[0, 0] == pytest.approx(-4.5)


def test_temporal_tiebreak_picks_most_recent(ks):
    q_row = np.array([-3.0, -3.0, -3.0, -9.0])
    eta_row = np.array([4, 17, 9, 30], dtype=np.int64)
    mask = np.ones(4, dtype=np.bool_)
    rng = np.random.default_rng(0)
    assert all(ks.greedy_action(q_row, eta_row, mask, 1e-6, True, rng) == 1 for _ in range(20))
    # w * eta never overtakes a real Q difference
    q_row[3] = -2.999
    assert ks.greedy_action(q_row, eta_row, mask, 1e-6, True, rng) == 3


def test_random_tiebreak_without_temporal_term(ks):
    q_row = np.array([-3.0, -3.0, -3.0, -9.0])
    eta_row = np.array([4, 17, 9, 30], dtype=np.int64)
    mask = np.array([True, True, True, True])
    rng = np.random.default_rng(1)
    picks = [ks.greedy_action(q_row, eta_row, mask, 1e-6, False, rng) for _ in range(600)]
    counts = np.bincount(picks, minlength=4)
    assert counts[3] == 0 and all(150 < c < 250 for c in counts[:3])


def test_eta_records_trial_only_when_td_nonnegative(ks):
    q = np.full((1, 2), -10.0)
    eta = np.full((1, 2), -1, dtype=np.int64)
    mask = np.ones(2, dtype=np.bool_)
    ks.path_update(q[0], eta[0], 0, -4.0, q[0], True, mask, 0.99, 0.9, True, 7)
    assert eta[0, 0] == 7
    ks.path_update(q[0], eta[0], 0, -8.0, q[0], True, mask, 0.99, 0.9, True, 8)
    assert eta[0, 0] == 7 and q[0, 0] == pytest.approx(-10 + 0.99 * 6)


def test_boltzmann_probabilities(ks):
    q_row = np.array([-1.0, -3.0])
    out = np.empty(2)
    ks.boltzmann_probabilities(q_row, np.ones(2), np.ones(2, dtype=np.bool_), 2.0, out)
    expected = np.exp(q_row / 2.0) / np.exp(q_row / 2.0).sum()
    np.testing.assert_allclose(out, expected)
    ks.boltzmann_probabilities(q_row, np.array([0.2, 0.8]), np.ones(2, dtype=np.bool_), 2.0, out)
    weighted = np.array([0.2, 0.8]) * np.exp(q_row / 2.0)
    np.testing.assert_allclose(out, weighted / weighted.sum())
    ks.boltzmann_probabilities(q_row, np.ones(2), np.array([False, True]), 2.0, out)
    np.testing.assert_array_equal(out, [0.0, 1.0])
    # no overflow at tiny temperatures
    ks.boltzmann_probabilities(np.array([-1000.0, -1000.5]), np.ones(2), np.ones(2, dtype=np.bool_), 0.01, out)
    assert math.isfinite(out.sum()) and out[0] == pytest.approx(1.0)


def test_boltzmann_choice_frequencies():
    q_row = np.array([0.0, -math.log(3.0)])
    rng = np.random.default_rng(5)
    draws = [K.boltzmann_choice(q_row, np.ones(2), np.ones(2, dtype=np.bool_), 1.0, rng) for _ in range(4000)]
    assert np.mean(np.array(draws) == 0) == pytest.approx(0.75, abs=0.03)


def test_numba_and_numpy_share_the_generator_stream():
    a = np.random.default_rng(42)
    b = np.random.default_rng(42)
    q_row = np.zeros(5)
    eta_row = np.zeros(5, dtype=np.int64)
    mask = np.ones(5, dtype=np.bool_)
    for _ in range(50):
        assert kernels.fast().path_choice(q_row, eta_row, mask, 0.0, False, 0.5, a) == \
            kernels.plain().path_choice(q_row, eta_row, mask, 0.0, False, 0.5, b)
    assert a.random() == b.random()  # both advanced the same generator state


def test_learner_classes_use_the_kernels():
    table = QTable(q_floor=-100.0)
    role = RoleLearner(table, np.array([0.3, 0.7]), alpha=0.99, gamma=0.9)
    probs = role.probabilities(2, np.ones(2, dtype=bool), tau=1.0)
    np.testing.assert_allclose(probs, [0.3, 0.7])
    assert role.choose(2, np.array([False, True]), np.random.default_rng(0), tau=1.0) == 1
    assert len(table) == 0  # reading and choosing never grow the table
    role.update(2, 1, -5.0, 3, terminal=True)
    assert role.values(2)[1] == pytest.approx(-4.95) and len(table) == 1
    path = PathLearner(table, alpha=0.99, gamma=0.9, w=1e-6)
    path.update(1, 2, -5.0, 0, terminal=True, trial_index=3)
    assert path.values(1)[2] == pytest.approx(-100 + 0.99 * 95) and table.eta(1)[2] == 3
    assert path.greedy(1, ALL8, np.random.default_rng(0)) == 2
    path.update(1, 2, -50.0, 0, terminal=True, trial_index=4)
    assert table.eta(1)[2] == 3  # a worse outcome is ignored by eq. 7
    # A state never visited reads as fresh: role 0, path at the floor, eta never.
    assert list(role.values(9)) == [0.0, 0.0] and set(path.values(9)) == {-100.0} and set(table.eta(9)) == {-1.0}
    assert len(table) == 2
