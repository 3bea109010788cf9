"""The agent's scalar shortcuts give numpy's results bit for bit (a changed float would change the trials)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from social_foraging.robot.agent import _midpoint, near_by_loop, near_by_table

coordinate = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False)


@settings(max_examples=2000, deadline=None)
@given(st.lists(st.tuples(coordinate, coordinate), min_size=1, max_size=6), st.data())
def test_the_targets_midpoint_and_half_span_are_numpys(points, data):
    xy = np.array(points, dtype=float).reshape(-1, 2)
    ks = data.draw(st.lists(st.integers(0, len(points) - 1), min_size=1, max_size=2, unique=True))
    tx, ty = xy[ks].mean(axis=0)
    half_span = float(np.max(np.hypot(xy[ks, 0] - tx, xy[ks, 1] - ty)))
    assert _midpoint(xy, ks) == (tx, ty, half_span)


@settings(max_examples=1000, deadline=None)
@given(st.lists(st.tuples(coordinate, coordinate, coordinate), min_size=1, max_size=15), st.data(),
       st.floats(min_value=0.0, max_value=1e4), st.floats(min_value=0.0, max_value=1e4))
def test_the_near_robots_found_by_a_loop_are_those_of_the_shared_table(points, data, near, extra):
    poses = {rid: pose for rid, pose in enumerate(points, start=1)}
    me = data.draw(st.integers(1, len(points)))
    x, y, _ = poses[me]
    # the table's pairs under a wider bound, then under the robot's own; a bound below it falls back to its own gaps
    for bound in (near + extra, near, near * 0.5):
        assert near_by_loop(poses, x, y, near) == near_by_table(poses, me, x, y, near, bound)
    # and from a point that is no robot's pose
    assert near_by_loop(poses, x + 0.5, y, near) == near_by_table(poses, me, x + 0.5, y, near, near + extra)
