"""Intent estimate from synthetic pose tracks."""

import math

import numpy as np
import pytest

from social_foraging.core.learners import IntentEstimator

ENTITIES = np.array([[5.0, 0.0], [5.0, 2.0], [-4.0, 0.0], [2.0, -0.1], [0.0, 6.0]])


def drive(estimator, robot_id, start, goal, speed=0.5, dt=0.1, steps=8, t0=0.0):
    start = np.asarray(start, float)
    direction = (np.asarray(goal, float) - start) / np.linalg.norm(np.asarray(goal, float) - start)
    yaw = math.atan2(direction[1], direction[0])
    for k in range(steps):
        x, y = start + direction * speed * dt * k
        estimator.observe(robot_id, t0 + dt * k, x, y, yaw)
    return t0 + dt * (steps - 1)


def test_heading_straight_to_an_entity():
    est = IntentEstimator(window=1.0, max_cross=0.35)
    now = drive(est, 3, (-1.0, 2.0), ENTITIES[1])
    assert est.likely_targets(3, ENTITIES, now)[0] == 1


def test_nearer_aligned_entity_ranks_by_cross_track():
    est = IntentEstimator(window=1.0, max_cross=0.35)
    now = drive(est, 1, (0.0, 0.0), ENTITIES[0])
    targets = est.likely_targets(1, ENTITIES, now)
    assert targets[0] == 0 and 3 in targets and 2 not in targets  # entity 2 is behind


def test_entities_behind_or_off_line_are_ignored_and_eligibility_applies():
    est = IntentEstimator(window=1.0, max_cross=0.35)
    now = drive(est, 1, (0.0, 0.0), (0.0, 10.0))
    assert est.likely_targets(1, ENTITIES, now) == [4]
    eligible = np.array([True, True, True, True, False])
    assert est.likely_targets(1, ENTITIES, now, eligible) == []


def test_still_robot_uses_yaw_and_stale_history_is_unknown():
    est = IntentEstimator(window=1.0, max_cross=0.35)
    est.observe(2, 0.0, 0.0, 0.0, math.pi)
    est.observe(2, 0.5, 0.0, 0.0, math.pi)
    assert est.likely_targets(2, ENTITIES, 0.5) == [2]
    assert est.likely_targets(2, ENTITIES, 5.0) == []
    assert est.likely_targets(99, ENTITIES, 0.5) == []


def test_moving_away_is_not_closing():
    est = IntentEstimator(window=1.0, max_cross=0.35)
    # drives towards +x but yaw claims -x: the motion decides, and entity 2 at -x is not closing
    for k in range(8):
        est.observe(4, 0.1 * k, -3.0 + 0.05 * k, 0.0, math.pi)
    assert 2 not in est.likely_targets(4, ENTITIES, 0.7)


def test_invalid_parameters():
    with pytest.raises(ValueError):
        IntentEstimator(window=0.0)
