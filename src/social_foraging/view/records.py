"""The team's role, action and trial records as JSON for Foxglove's panels (Plot, Raw Messages, State
Transitions).

Each record keeps its ``.msg`` field names (``header.stamp``, ``role_q_values``, ``temperature``,
``last_reward``, ``completion_time`` ...), so one message path plots the live view, the bag's replayed view
and the bag itself opened in Foxglove (``/robot_1/role.role_q_values[0]``); it adds values keyed by
name (``q.picker``, ``probabilities.sweeper``) and the status or event by name (``status_name``,
``event_name``). Messages are any objects with the fields of their ``.msg`` (rclpy's or a bag's).
"""

from __future__ import annotations

ACTION_STATUS = ("started", "completed", "aborted")
TRIAL_EVENTS = ("start", "end", "run_end")

_INT, _NUM, _STR, _BOOL = ({"type": t} for t in ("integer", "number", "string", "boolean"))
_HEADER = {"type": "object", "properties": {
    "stamp": {"type": "object", "properties": {"sec": _INT, "nanosec": _INT}}, "frame_id": _STR}}
_NUMBERS = {"type": "object", "additionalProperties": _NUM}


def _array(item: dict) -> dict:
    return {"type": "array", "items": item}


def _schema(title: str, properties: dict) -> dict:
    return {"title": title, "type": "object", "properties": {"header": _HEADER, **properties}}


ROLE_SCHEMA = _schema("social_foraging_interfaces/msg/RoleState", {
    "robot_id": _INT, "robot_type": _STR, "rank": _INT, "role": _STR, "role_names": _array(_STR),
    "role_q_values": _array(_NUM), "role_probabilities": _array(_NUM), "temperature": _NUM, "singles": _INT,
    "clusters": _INT, "active_p2": _INT, "active_s_p1": _INT, "higher_rank_competing": _BOOL, "state_index": _INT,
    "q": _NUMBERS, "probabilities": _NUMBERS})
ACTION_SCHEMA = _schema("social_foraging_interfaces/msg/ActionState", {
    "robot_id": _INT, "role": _STR, "action": _STR, "target_ids": _array(_INT), "episode_index": _INT,
    "trial_index": _INT, "status": _INT, "last_reward": _NUM, "filtered_by_higher_rank": _BOOL,
    "aborted_by_higher_rank": _BOOL, "status_name": {"type": "string", "enum": list(ACTION_STATUS)}})
TRIAL_SCHEMA = _schema("social_foraging_interfaces/msg/TrialEvent", {
    "experiment": _STR, "trial_index": _INT, "event": _INT, "start_time": _NUM, "completion_time": _NUM,
    "completed": _BOOL, "active_robot_ids": _array(_INT), "event_name": {"type": "string", "enum": list(TRIAL_EVENTS)}})


def _header(header) -> dict:
    return {"stamp": {"sec": int(header.stamp.sec), "nanosec": int(header.stamp.nanosec)},
            "frame_id": str(header.frame_id)}


def _name(names: tuple[str, ...], index: int) -> str:
    return names[index] if 0 <= index < len(names) else str(index)


def role_record(role) -> dict:
    """A RoleState as JSON, with its Q-values and probabilities also keyed by role name."""
    names = [str(n) for n in role.role_names]
    q = [float(v) for v in role.role_q_values]
    probabilities = [float(v) for v in role.role_probabilities]
    return {"header": _header(role.header), "robot_id": int(role.robot_id), "robot_type": str(role.robot_type),
            "rank": int(role.rank), "role": str(role.role), "role_names": names, "role_q_values": q,
            "role_probabilities": probabilities, "temperature": float(role.temperature),
            "singles": int(role.singles), "clusters": int(role.clusters), "active_p2": int(role.active_p2),
            "active_s_p1": int(role.active_s_p1), "higher_rank_competing": bool(role.higher_rank_competing),
            "state_index": int(role.state_index), "q": dict(zip(names, q)),
            "probabilities": dict(zip(names, probabilities))}


def action_record(action) -> dict:
    """An ActionState as JSON, with its status also by name."""
    return {"header": _header(action.header), "robot_id": int(action.robot_id), "role": str(action.role),
            "action": str(action.action), "target_ids": [int(t) for t in action.target_ids],
            "episode_index": int(action.episode_index), "trial_index": int(action.trial_index),
            "status": int(action.status), "last_reward": float(action.last_reward),
            "filtered_by_higher_rank": bool(action.filtered_by_higher_rank),
            "aborted_by_higher_rank": bool(action.aborted_by_higher_rank),
            "status_name": _name(ACTION_STATUS, int(action.status))}


def trial_record(event) -> dict:
    """A TrialEvent as JSON, with its event also by name."""
    return {"header": _header(event.header), "experiment": str(event.experiment),
            "trial_index": int(event.trial_index), "event": int(event.event), "start_time": float(event.start_time),
            "completion_time": float(event.completion_time), "completed": bool(event.completed),
            "active_robot_ids": [int(r) for r in event.active_robot_ids],
            "event_name": _name(TRIAL_EVENTS, int(event.event))}
