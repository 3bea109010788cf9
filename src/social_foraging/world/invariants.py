"""Physical invariants of a PhysicsWorld, checked after every tick in the sequencer's checking mode.

An entity is in exactly one state (single, clustered, carried, being pushed, delivered) and the
robots' bookkeeping agrees with it; a carried entity has exactly one carrier and no robot carries
more than its capacity; nothing leaves the field; no position or velocity is NaN. A violation is an
:class:`InvariantViolation` naming the invariant, the trial and the tick, so a soak or a test can
say where the world first went wrong instead of where it later crashed.
"""

from __future__ import annotations

import math
import os

from social_foraging.world.entity_view import CARRIED, CLUSTERED, DELIVERED, SINGLE

CHECK_ENV = "SOCIAL_FORAGING_CHECK_INVARIANTS"
# Slack (m) for positions on the field's edge: the world clamps bodies there in floating point.
EDGE_TOLERANCE = 1e-6


class InvariantViolation(RuntimeError):
    """A physical invariant does not hold: which one, in which trial, at which tick."""

    def __init__(self, invariant: str, trial_index: int, tick: int, sim_time: float, detail: str) -> None:
        super().__init__(f"invariant '{invariant}' violated in trial {trial_index} at tick {tick} "
                         f"(t={sim_time:.2f} s): {detail}")
        self.invariant = invariant
        self.trial_index = trial_index
        self.tick = tick
        self.sim_time = sim_time
        self.detail = detail


def checks_enabled_by_environment() -> bool:
    """Whether ``SOCIAL_FORAGING_CHECK_INVARIANTS`` asks for the checking mode (the tests set it to 1)."""
    return os.environ.get(CHECK_ENV, "") not in ("", "0")


def first_violation(world) -> tuple[str, str] | None:
    """(invariant name, detail) of the first invariant the world breaks, None when all hold."""
    for check in (_states, _carrying, _pushing, _clusters, _finite, _inside_field):
        found = check(world)
        if found is not None:
            return found
    return None


def _states(world):
    for e in world.entities.values():
        if e.state not in (SINGLE, CLUSTERED, CARRIED, DELIVERED):
            return "one state", f"entity {e.entity_id} has unknown state {e.state}"
        in_space = e.body.space is not None
        if in_space != (e.state in (SINGLE, CLUSTERED)):
            return "one state", f"entity {e.entity_id} in state {e.state} is {'' if in_space else 'not '}in the space"
        if e.pushed_by and e.state != SINGLE:
            return "one state", f"entity {e.entity_id} is pushed by robot {e.pushed_by} but in state {e.state}"
        if e.pushed_by and e.reserved_by:
            return "one state", f"entity {e.entity_id} is pushed and reserved at once"
        if (e.carrier_id != 0) != (e.state == CARRIED):
            return "one state", f"entity {e.entity_id} in state {e.state} has carrier {e.carrier_id}"
    return None


def _carrying(world):
    carriers: dict[int, list[int]] = {}
    for rid, robot in world.robots.items():
        if len(robot.carried) > robot.spec.capacity:
            return "capacity", f"robot {rid} carries {robot.carried}, capacity {robot.spec.capacity}"
        if robot.carried and not robot.active:
            return "one carrier", f"stopped robot {rid} still carries {robot.carried}"
        for entity_id in robot.carried:
            carriers.setdefault(entity_id, []).append(rid)
    for entity_id, rids in carriers.items():
        entity = world.entities.get(entity_id)
        if entity is None or len(rids) != 1 or entity.state != CARRIED or entity.carrier_id != rids[0]:
            return "one carrier", f"entity {entity_id} is in the load of robots {rids}"
    for e in world.entities.values():
        if e.state == CARRIED and e.entity_id not in carriers:
            return "one carrier", f"entity {e.entity_id} is carried by robot {e.carrier_id}, which does not hold it"
    return None


def _pushing(world):
    for rid, robot in world.robots.items():
        if robot.pushing:
            entity = world.entities.get(robot.pushing)
            if entity is None or entity.pushed_by != rid:
                return "one pusher", f"robot {rid} pushes entity {robot.pushing}, which it does not hold"
            if not robot.active or robot.carried:
                return "one pusher", f"robot {rid} pushes while {'stopped' if not robot.active else 'carrying'}"
        if robot.pending is not None and robot.pending[0] == "cluster" and not robot.pushing:
            return "one pusher", f"robot {rid} lets go of a push it does not hold"
    for e in world.entities.values():
        if e.pushed_by and world.robots[e.pushed_by].pushing != e.entity_id:
            return "one pusher", f"entity {e.entity_id} is pushed by robot {e.pushed_by}, which does not push it"
    return None


def _clusters(world):
    for e in world.entities.values():
        if e.state == CLUSTERED:
            partner = world.entities.get(e.cluster_id)
            if partner is None or partner.state != CLUSTERED or partner.cluster_id != e.entity_id:
                return "one state", f"entity {e.entity_id} is clustered with {e.cluster_id}, which is not its partner"
        elif e.cluster_id:
            return "one state", f"entity {e.entity_id} in state {e.state} keeps cluster partner {e.cluster_id}"
    return None


def _finite(world):
    for rid, robot in world.robots.items():
        body = robot.body
        values = (*body.position, body.angle, *body.velocity, body.angular_velocity, robot.linear, robot.angular)
        if not all(math.isfinite(v) for v in values):
            return "no NaN", f"robot {rid} has a non-finite pose, velocity or command"
    for e in world.entities.values():
        if not all(math.isfinite(v) for v in world.entity_xy(e.entity_id)):
            return "no NaN", f"entity {e.entity_id} has a non-finite position"
    return None


def _inside_field(world):
    half_w, half_h = world.field.width / 2.0 + EDGE_TOLERANCE, world.field.height / 2.0 + EDGE_TOLERANCE
    for rid, robot in world.robots.items():
        x, y = robot.body.position
        if robot.active and (abs(x) > half_w - robot.spec.radius or abs(y) > half_h - robot.spec.radius):
            return "inside the field", f"robot {rid} at ({x:.3f}, {y:.3f})"
    for e in world.entities.values():
        x, y = world.entity_xy(e.entity_id)
        if abs(x) > half_w or abs(y) > half_h:
            return "inside the field", f"entity {e.entity_id} at ({x:.3f}, {y:.3f})"
    return None
