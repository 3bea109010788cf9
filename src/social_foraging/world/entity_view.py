"""What robots and the world agree an entity is: its states (as in Entity.msg) and its published view.

Kept apart from the pymunk world so that a robot process, which only observes entities, does not
load the physics engine.
"""

from __future__ import annotations

from dataclasses import dataclass

SINGLE = 0
CLUSTERED = 1
CARRIED = 2
DELIVERED = 3

# Extra distance (m) beyond touching at which a gripper still reaches an entity.
GRIP_MARGIN = 0.15


@dataclass(frozen=True)
class EntityView:
    """An entity as published on /world/entities."""

    entity_id: int
    x: float
    y: float
    state: int
    cluster_id: int
    carrier_id: int
