"""A robot reads /world/entities from its CDR bytes (nodes/convert.py entities_from_cdr): the same views as
the message, serialized by rclpy's own serializer; anything else is refused whole."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("rclpy")

from rclpy.serialization import serialize_message  # noqa: E402
from social_foraging_interfaces.msg import Entity, EntityArray  # noqa: E402

from social_foraging.nodes.convert import entities_from_cdr, time_msg  # noqa: E402
from social_foraging.world.entity_view import EntityView  # noqa: E402


def entity_array_msg(stamp: int, trial_index: int, views: list[EntityView]) -> EntityArray:
    """The EntityArray rclpy would carry of the views (the reference the bytes are read against)."""
    msg = EntityArray(trial_index=trial_index)
    msg.header.stamp, msg.header.frame_id = time_msg(stamp), "map"
    for view in views:
        entity = Entity(id=view.entity_id, state=view.state, cluster_id=view.cluster_id, carrier_id=view.carrier_id)
        entity.position.x, entity.position.y = view.x, view.y
        msg.entities.append(entity)
    return msg


def random_views(count: int, rng: np.random.Generator) -> list[EntityView]:
    """``count`` entity views with ids 1..count at random positions, states and partners."""
    return [EntityView(k + 1, float(rng.uniform(-20, 20)), float(rng.uniform(-20, 20)), int(rng.integers(0, 4)),
                       int(rng.integers(0, 300)), int(rng.integers(0, 60))) for k in range(count)]


@pytest.mark.parametrize("frame_id", ["", "map", "m", "a_longer_frame"])
@pytest.mark.parametrize("count", [0, 1, 2, 3, 200])
def test_the_bytes_give_the_messages_views(frame_id, count):
    views = random_views(count, np.random.default_rng([count, len(frame_id)]))
    msg = entity_array_msg(1_234_567_891_234, 7, views)
    msg.header.frame_id = frame_id
    assert entities_from_cdr(serialize_message(msg)) == (1_234_567_891_234, tuple(views))


def test_the_same_bytes_give_the_same_views_once_read():
    """Robots sharing a process each receive the list: it is read once, equal bytes give the same object."""
    data = serialize_message(entity_array_msg(5, 0, random_views(50, np.random.default_rng(3))))
    assert entities_from_cdr(bytes(data)) is entities_from_cdr(bytes(data))


def test_a_cut_or_foreign_buffer_is_refused():
    data = serialize_message(entity_array_msg(5, 0, random_views(4, np.random.default_rng(1))))
    assert entities_from_cdr(data[:-1]) is None
    assert entities_from_cdr(data[:10]) is None
    assert entities_from_cdr(b"\x07\x07" + data[2:]) is None      # no CDR encapsulation


@pytest.mark.parametrize("change", [{"x": math.nan}, {"y": math.inf}, {"state": 4}, {"entity_id": 0},
                                    {"entity_id": 1}])
def test_an_invalid_entity_refuses_the_list(change):
    views = random_views(3, np.random.default_rng(2))
    views[2] = views[2]._replace(**change)     # entity_id 1 repeats the first
    assert entities_from_cdr(serialize_message(entity_array_msg(5, 0, views))) is None
