"""What robots and the world agree an entity is: its states (as in Entity.msg) and its published view.

Kept apart from the pymunk world so that a robot process, which only observes entities, does not
load the physics engine.
"""

from __future__ import annotations

from typing import NamedTuple

SINGLE = 0
CLUSTERED = 1
CARRIED = 2
DELIVERED = 3

# Extra distance (m) beyond touching at which a gripper still reaches an entity.
GRIP_MARGIN = 0.15


class EntityView(NamedTuple):
    """An entity as published on /world/entities (in a tick's list, and on that topic).

    A named tuple, not a frozen dataclass: the world makes one per entity at every change and each robot process
    reads hundreds per list, and a frozen dataclass took three times as long to make (2.2 against 0.8 us, timeit)."""

    entity_id: int
    x: float
    y: float
    state: int
    cluster_id: int
    carrier_id: int
