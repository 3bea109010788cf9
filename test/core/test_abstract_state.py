"""Eq. 6 encoding."""

import itertools

import pytest

from social_foraging.core.abstract_state import StateEncoding, build_abstract_state
from social_foraging.core.complexity_bounds import abstract_state_bound


def test_round_trip_and_dense():
    enc = StateEncoding(n_entities=6, n_p2=2, n_s_p1=1)
    seen = set()
    for g, c, p, s, mu in itertools.product(range(7), range(4), range(3), range(2), (False, True)):
        if g + 2 * c > 6:
            continue
        index = build_abstract_state(enc, g, c, p, s, mu)
        assert 0 <= index < enc.size
        assert enc.decode(index) == (g, c, p, s, mu)
        seen.add(index)
    assert len(seen) == len(set(seen))


def test_size_within_paper_bound():
    enc = StateEncoding(50, 3, 2)
    assert enc.size <= abstract_state_bound(5, 50)


def test_out_of_range():
    enc = StateEncoding(4, 1, 1)
    with pytest.raises(ValueError):
        enc.index(3, 1, 0, 0, False)  # 3 singles + 1 cluster = 5 entities > 4
    with pytest.raises(ValueError):
        enc.index(0, 0, 2, 0, False)
