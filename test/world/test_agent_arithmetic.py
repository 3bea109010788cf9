"""The agent's scalar shortcuts give numpy's results bit for bit (a changed float would change the trials)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from social_foraging.robot.agent import _midpoint

coordinate = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False)


@settings(max_examples=2000, deadline=None)
@given(st.lists(st.tuples(coordinate, coordinate), min_size=1, max_size=6), st.data())
def test_the_targets_midpoint_and_half_span_are_numpys(points, data):
    xy = np.array(points, dtype=float).reshape(-1, 2)
    ks = data.draw(st.lists(st.integers(0, len(points) - 1), min_size=1, max_size=2, unique=True))
    tx, ty = xy[ks].mean(axis=0)
    half_span = float(np.max(np.hypot(xy[ks, 0] - tx, xy[ks, 1] - ty)))
    assert _midpoint(xy, ks) == (tx, ty, half_span)
