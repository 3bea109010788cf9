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


@pytest.mark.parametrize("seed", range(40))
def test_aligned_targets_gives_each_rows_aligned_target_over_the_field(seed):
    from social_foraging.core import kernels
    rng = np.random.default_rng(seed)
    n_entities, n_robots = int(rng.integers(1, 30)), int(rng.integers(1, 12))
    entity_xy = rng.uniform(-5.0, 5.0, (n_entities, 2))
    eligible = rng.random(n_entities) < 0.8
    rows = []
    for _ in range(n_robots):
        # Robots aimed at an entity (with a slight miss) or anywhere.
        x, y = rng.uniform(-5.0, 5.0, 2)
        aim = entity_xy[int(rng.integers(n_entities))] + rng.normal(0.0, 0.2, 2)
        angle = math.atan2(aim[1] - y, aim[0] - x) if rng.random() < 0.7 else rng.uniform(-math.pi, math.pi)
        rows.append((x, y, math.cos(angle), math.sin(angle), float(rng.uniform(0.1, 0.6))))
    headings = np.array(rows)
    count = int(rng.integers(0, n_robots + 1))
    expected = [kernels.plain().aligned_target(*headings[r, :4], entity_xy, eligible, headings[r, 4])
                for r in range(count)]
    for kernel_set in (kernels.plain(), kernels.fast()):
        out = np.full(n_robots, -7, dtype=np.int64)
        kernel_set.aligned_targets(headings, count, entity_xy, eligible, out)
        assert out[:count].tolist() == expected and (out[count:] == -7).all()
