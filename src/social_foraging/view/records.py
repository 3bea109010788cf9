"""The team's role, action and trial records as JSON for Foxglove's panels (Plot, Raw Messages, State
Transitions): the fields of RoleState, ActionState and TrialEvent, plus values keyed by name where a
plot wants a path (``/robot_1/role.q.picker``, ``.temperature``, ``/robot_1/action.last_reward``).

Messages are any objects with the fields of their ``.msg`` (rclpy's or a bag's decoded ones).
"""

from __future__ import annotations

from social_foraging.view.scene import NS_PER_S, stamp_of

ACTION_STATUS = ("started", "completed", "aborted")
TRIAL_EVENTS = ("start", "end", "run_end")

_TIME = {"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}}
_NUMBERS = {"type": "object", "additionalProperties": {"type": "number"}}


def _schema(title: str, properties: dict) -> dict:
    return {"title": title, "type": "object", "properties": {"timestamp": _TIME, **properties}}


ROLE_SCHEMA = _schema("social_foraging.RoleState", {
    "robot_id": {"type": "integer"}, "robot_type": {"type": "string"}, "rank": {"type": "integer"},
    "role": {"type": "string"}, "q": _NUMBERS, "probabilities": _NUMBERS, "temperature": {"type": "number"},
    "singles": {"type": "integer"}, "clusters": {"type": "integer"}, "active_p2": {"type": "integer"},
    "active_s_p1": {"type": "integer"}, "higher_rank_competing": {"type": "boolean"},
    "state_index": {"type": "integer"}})
ACTION_SCHEMA = _schema("social_foraging.ActionState", {
    "robot_id": {"type": "integer"}, "role": {"type": "string"}, "action": {"type": "string"},
    "target_ids": {"type": "array", "items": {"type": "integer"}}, "episode_index": {"type": "integer"},
    "trial_index": {"type": "integer"}, "status": {"type": "string", "enum": list(ACTION_STATUS)},
    "last_reward": {"type": "number"}, "filtered_by_higher_rank": {"type": "boolean"},
    "aborted_by_higher_rank": {"type": "boolean"}})
TRIAL_SCHEMA = _schema("social_foraging.TrialEvent", {
    "experiment": {"type": "string"}, "trial_index": {"type": "integer"},
    "event": {"type": "string", "enum": list(TRIAL_EVENTS)}, "start_time": {"type": "number"},
    "completion_time": {"type": "number"}, "completed": {"type": "boolean"},
    "active_robot_ids": {"type": "array", "items": {"type": "integer"}}})


def _timestamp(header) -> dict:
    stamp = stamp_of(header)
    return {"sec": stamp // NS_PER_S, "nsec": stamp % NS_PER_S}


def _name(names: tuple[str, ...], index: int) -> str:
    return names[index] if 0 <= index < len(names) else str(index)


def role_record(role) -> dict:
    """A RoleState as JSON: Q-values and probabilities keyed by role name."""
    names = [str(n) for n in role.role_names]
    return {"timestamp": _timestamp(role.header), "robot_id": int(role.robot_id), "robot_type": str(role.robot_type),
            "rank": int(role.rank), "role": str(role.role),
            "q": {n: float(v) for n, v in zip(names, role.role_q_values)},
            "probabilities": {n: float(v) for n, v in zip(names, role.role_probabilities)},
            "temperature": float(role.temperature), "singles": int(role.singles), "clusters": int(role.clusters),
            "active_p2": int(role.active_p2), "active_s_p1": int(role.active_s_p1),
            "higher_rank_competing": bool(role.higher_rank_competing), "state_index": int(role.state_index)}


def action_record(action) -> dict:
    """An ActionState as JSON, its status by name."""
    return {"timestamp": _timestamp(action.header), "robot_id": int(action.robot_id), "role": str(action.role),
            "action": str(action.action), "target_ids": [int(t) for t in action.target_ids],
            "episode_index": int(action.episode_index), "trial_index": int(action.trial_index),
            "status": _name(ACTION_STATUS, int(action.status)), "last_reward": float(action.last_reward),
            "filtered_by_higher_rank": bool(action.filtered_by_higher_rank),
            "aborted_by_higher_rank": bool(action.aborted_by_higher_rank)}


def trial_record(event) -> dict:
    """A TrialEvent as JSON, its event by name."""
    return {"timestamp": _timestamp(event.header), "experiment": str(event.experiment),
            "trial_index": int(event.trial_index), "event": _name(TRIAL_EVENTS, int(event.event)),
            "start_time": float(event.start_time), "completion_time": float(event.completion_time),
            "completed": bool(event.completed), "active_robot_ids": [int(r) for r in event.active_robot_ids]}
