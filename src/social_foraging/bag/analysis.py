"""Per-trial analysis of a recorded team run, and its plots.

For every trial whose END event was read: the completion time, each robot's role timeline (one
segment per role choice, Table I's role selection), its action counts, conflicts avoided, aborted
actions and distance travelled. A trial that started but whose END is not in the file (a bag cut
short by a crash) is listed as incomplete.

Definitions, matching what ``run_team.py`` prints:
- conflicts avoided = action choices made with higher-ranked robots' targets filtered out (eq. 9,
  ``filtered_by_higher_rank`` on a STARTED ActionState) + actions ended early because a
  higher-ranked robot approached the target (``aborted_by_higher_rank`` on an ABORTED one);
- aborted actions = ActionStates with status ABORTED;
- distance = sum of the straight-line steps between consecutive poses whose stamps fall in the
  trial: the pose snapshots of ``/world/tick`` (what run_team records; a re-sent tick counted once),
  or, in a bag without ticks, each ``/robot_N/pose``.

Messages are assigned to a trial by their header stamp (sim time), between the trial's START
stamp and END stamp.

Loss: the recorder's ``social_foraging.loss`` records (``social_foraging.bag.loss``), per topic the
messages received and missed: the totals of the whole recording, or, in a bag cut before its close,
the sums over its finished trials.
"""

from __future__ import annotations

import json
import math
import os
import re
from collections import Counter, defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from social_foraging.atomic_write import write_bytes_atomic
from social_foraging.bag.loss import LOSS_METADATA_NAME, SCOPE_TOTAL, parse_loss_metadata, summed
from social_foraging.bag.reader import BagContents, read_bag
from social_foraging.bag.recording import EVENT_END, EVENT_START
from social_foraging.bag.writer import SCENARIO_METADATA_NAME

TRIAL_TOPIC = "/world/trial"
ENTITIES_TOPIC = "/world/entities"
TICK_TOPIC = "/world/tick"
_ROBOT_TOPIC = re.compile(r"^/robot_(\d+)/(pose|role|action)$")
STATUS_STARTED, STATUS_COMPLETED, STATUS_ABORTED = 0, 1, 2
ROLE_COLORS = {"picker": "tab:blue", "sweeper": "tab:orange"}


def _seconds(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


@dataclass
class TrialWindow:
    """A trial's identity and time span (sim s); ``end`` None when its END was not read."""

    trial_index: int
    experiment: str
    start: float
    end: float | None = None
    completion_time: float | None = None
    completed: bool = False


@dataclass
class FieldMap:
    """The field rectangle and home disc to draw trajectories on (map frame, m)."""

    width: float
    height: float
    home_x: float = 0.0
    home_y: float = 0.0
    home_radius: float | None = None


@dataclass
class BagAnalysis:
    """Everything ``analyze_bag.py`` reports, JSON-ready via :meth:`to_json`."""

    bag: str
    complete_file: bool
    chunks_read: int
    chunks_damaged: int
    trials: list[dict[str, Any]] = field(default_factory=list)
    incomplete_trials: list[dict[str, Any]] = field(default_factory=list)
    field_map: FieldMap | None = None
    trajectories: dict[int, dict[int, list[tuple[float, float]]]] = field(default_factory=dict)
    entity_positions: dict[int, list[tuple[float, float]]] = field(default_factory=dict)
    loss: dict[str, Any] | None = None

    def to_json(self) -> dict[str, Any]:
        """The report as plain JSON types."""
        return {
            "bag": self.bag,
            "complete_file": self.complete_file,
            "chunks_read": self.chunks_read,
            "chunks_damaged": self.chunks_damaged,
            "trials": self.trials,
            "incomplete_trials": self.incomplete_trials,
            "loss": self.loss,
        }


def recorder_loss(contents: BagContents) -> dict[str, Any] | None:
    """Per-topic received and missed counts from the recorder's loss records; None if it wrote none.

    ``scope`` is ``whole recording`` (the totals written at the close) or ``finished trials`` (a bag
    cut before it: the sums of the per-trial records); ``trials`` has each trial's own counts.
    """
    records = []
    for data in contents.metadata_named(LOSS_METADATA_NAME):
        try:
            records.append(parse_loss_metadata(data))
        except (KeyError, ValueError, TypeError):
            continue
    if not records:
        return None
    totals = [record for record in records if record.scope == SCOPE_TOTAL]
    per_trial = [record for record in records if record.scope != SCOPE_TOTAL]
    topics = summed(totals[-1:]) if totals else summed(per_trial)

    def plain(counts):
        return {topic: {"received": c.received, "missed": c.missed} for topic, c in counts.items()}

    return {
        "scope": "whole recording" if totals else "finished trials",
        "topics": plain(topics),
        "trials": {str(record.trial_index): plain(record.topics) for record in per_trial},
    }


def trial_windows(contents: BagContents) -> list[TrialWindow]:
    """Trials from the TrialEvent messages (START/END), or from the trial metadata records."""
    windows: dict[int, TrialWindow] = {}
    for _, event in contents.decoded(TRIAL_TOPIC):
        index = int(event.trial_index)
        if event.event == EVENT_START:
            windows[index] = TrialWindow(index, event.experiment, float(event.start_time))
        elif event.event == EVENT_END:
            window = windows.setdefault(
                index, TrialWindow(index, event.experiment, float(event.start_time)))
            window.end = _seconds(event.header.stamp)
            window.completion_time = float(event.completion_time)
            window.completed = bool(event.completed)
    for record in contents.trial_records():
        if record.trial_index not in windows or windows[record.trial_index].end is None:
            windows[record.trial_index] = TrialWindow(
                record.trial_index, record.experiment, record.start_time, record.end_time,
                record.completion_time, record.completed)
    return [windows[index] for index in sorted(windows)]


def scenario_field(contents: BagContents) -> FieldMap | None:
    """The field from the scenario the recorder stored in the bag, None if absent or unreadable."""
    for data in contents.metadata_named(SCENARIO_METADATA_NAME):
        try:
            spec = yaml.safe_load(data.get("yaml", ""))["field"]
            home = spec.get("home", {})
            return FieldMap(float(spec["width"]), float(spec["height"]), float(home.get("x", 0.0)),
                         float(home.get("y", 0.0)), float(home["radius"]) if "radius" in home else None)
        except (yaml.YAMLError, KeyError, TypeError, ValueError, AttributeError):
            continue
    return None


def _robot_topics(contents: BagContents) -> dict[int, dict[str, str]]:
    robots: dict[int, dict[str, str]] = defaultdict(dict)
    for topic in contents.topic_types():
        match = _ROBOT_TOPIC.match(topic)
        if match:
            robots[int(match.group(1))][match.group(2)] = topic
    return dict(sorted(robots.items()))


def robot_poses(contents: BagContents, robots: dict[int, dict[str, str]]) -> dict[int, list[tuple[float, float, float]]]:
    """Each robot's recorded (t, x, y), in order: from the ticks' pose snapshots when the bag has ticks
    (a re-sent tick once), else from its ``/robot_N/pose``."""
    if TICK_TOPIC not in contents.topic_types():
        return {rid: [(_seconds(m.header.stamp), m.pose.position.x, m.pose.position.y)
                      for _, m in contents.decoded(t["pose"])] for rid, t in robots.items() if "pose" in t}
    poses: dict[int, list[tuple[float, float, float]]] = defaultdict(list)
    seen: set[tuple[int, int]] = set()
    for _, tick in contents.decoded(TICK_TOPIC):
        if (int(tick.trial_index), int(tick.tick)) in seen:
            continue
        seen.add((int(tick.trial_index), int(tick.tick)))
        t = _seconds(tick.poses.header.stamp)
        for rid, x, y in zip(tick.poses.robot_ids, tick.poses.x, tick.poses.y):
            poses[int(rid)].append((t, float(x), float(y)))
    return dict(poses)


def _in(window: TrialWindow, t: float) -> bool:
    return window.start <= t <= (window.end if window.end is not None else math.inf)


def _role_timeline(choices: list[tuple[float, str]], window: TrialWindow) -> list[dict[str, Any]]:
    end = window.end if window.end is not None else (choices[-1][0] if choices else window.start)
    segments = []
    for k, (t, role) in enumerate(choices):
        until = choices[k + 1][0] if k + 1 < len(choices) else end
        segments.append({"start": round(t - window.start, 6), "end": round(until - window.start, 6),
                         "role": role})
    return segments


def analyze(contents: BagContents) -> BagAnalysis:
    """Analyse every trial readable from a bag (see the module docstring for the definitions)."""
    result = BagAnalysis(bag=str(contents.path), complete_file=contents.complete,
                         chunks_read=contents.chunks_read, chunks_damaged=contents.chunks_damaged,
                         field_map=scenario_field(contents), loss=recorder_loss(contents))
    windows = trial_windows(contents)
    robots = _robot_topics(contents)
    poses = robot_poses(contents, robots)
    robots = {rid: robots.get(rid, {}) for rid in sorted(set(robots) | set(poses))}
    poses = {rid: poses.get(rid, []) for rid in robots}
    roles = {rid: [(_seconds(m.header.stamp), str(m.role)) for _, m in contents.decoded(t["role"])]
             if "role" in t else [] for rid, t in robots.items()}
    actions = {rid: [(_seconds(m.header.stamp), m) for _, m in contents.decoded(t["action"])]
               if "action" in t else [] for rid, t in robots.items()}
    entities = [(_seconds(m.header.stamp), int(m.trial_index), m)
                for _, m in contents.decoded(ENTITIES_TOPIC)]

    for window in windows:
        if window.end is None:
            result.incomplete_trials.append({
                "trial_index": window.trial_index, "experiment": window.experiment,
                "start_time": window.start})
            continue
        per_robot: dict[str, Any] = {}
        result.trajectories[window.trial_index] = {}
        for rid in robots:
            path = [(x, y) for t, x, y in poses[rid] if _in(window, t)]
            result.trajectories[window.trial_index][rid] = path
            distance = sum(math.dist(a, b) for a, b in zip(path, path[1:]))
            choices = [(t, role) for t, role in roles[rid] if _in(window, t)]
            states = [m for t, m in actions[rid] if _in(window, t)]
            started = [m for m in states if m.status == STATUS_STARTED]
            aborted = [m for m in states if m.status == STATUS_ABORTED]
            filtered = sum(1 for m in started if m.filtered_by_higher_rank)
            aborted_by_rank = sum(1 for m in aborted if m.aborted_by_higher_rank)
            per_robot[str(rid)] = {
                "role_timeline": _role_timeline(choices, window),
                "role_choices": dict(Counter(role for _, role in choices)),
                "actions": {
                    "started": len(started),
                    "completed": sum(1 for m in states if m.status == STATUS_COMPLETED),
                    "aborted": len(aborted),
                    "started_by_action": dict(Counter(str(m.action) for m in started)),
                },
                "filtered_choices": filtered,
                "aborted_by_higher_rank": aborted_by_rank,
                "conflicts_avoided": filtered + aborted_by_rank,
                "aborted_actions": len(aborted),
                "distance_m": round(distance, 6),
            }
        snapshot = next((m for t, index, m in entities
                         if index == window.trial_index and _in(window, t)), None)
        if snapshot is not None:
            result.entity_positions[window.trial_index] = [
                (e.position.x, e.position.y) for e in snapshot.entities]
        result.trials.append({
            "trial_index": window.trial_index,
            "experiment": window.experiment,
            "start_time": window.start,
            "end_time": window.end,
            "completion_time": window.completion_time,
            "completed": window.completed,
            "robots": per_robot,
            "conflicts_avoided": sum(r["conflicts_avoided"] for r in per_robot.values()),
            "aborted_actions": sum(r["aborted_actions"] for r in per_robot.values()),
            "distance_m": round(sum(r["distance_m"] for r in per_robot.values()), 6),
        })
    return result


def analyze_bag(path: str | os.PathLike[str]) -> BagAnalysis:
    """Read a bag (complete or cut short) and analyse it; InputError for a missing/bad file."""
    return analyze(read_bag(path, is_analysed_topic))


def is_analysed_topic(topic: str) -> bool:
    """Topics the analysis decodes (the others are not kept in memory)."""
    return topic in (TRIAL_TOPIC, ENTITIES_TOPIC, TICK_TOPIC) or _ROBOT_TOPIC.match(topic) is not None


def write_report(analysis: BagAnalysis, out_dir: Path) -> list[Path]:
    """Write ``analysis.json`` and the PNG plots into ``out_dir`` (each file replaced atomically)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    json_path = out_dir / "analysis.json"
    write_bytes_atomic(json_path, (json.dumps(analysis.to_json(), indent=2) + "\n").encode())
    written = [json_path]
    if not analysis.trials:
        return written
    written.append(_plot_completion_times(analysis, out_dir / "completion_times.png"))
    shown = sorted({analysis.trials[0]["trial_index"], analysis.trials[-1]["trial_index"]})
    for index in shown:
        written.append(_plot_trajectories(analysis, index, out_dir / f"trajectories_trial_{index}.png"))
        written.append(_plot_role_gantt(analysis, index, out_dir / f"roles_trial_{index}.png"))
    return written


def _figure():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, target: Path) -> Path:
    import io

    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110, bbox_inches="tight")
    _figure().close(fig)
    write_bytes_atomic(target, buffer.getvalue())
    return target


def _plot_completion_times(analysis: BagAnalysis, target: Path) -> Path:
    plt = _figure()
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    xs = [t["trial_index"] for t in analysis.trials]
    ys = [t["completion_time"] for t in analysis.trials]
    done = [t["completed"] for t in analysis.trials]
    ax.plot(xs, ys, "-", color="0.6", zorder=1)
    for finished, style in ((True, {"color": "tab:green", "label": "completed"}),
                            (False, {"color": "tab:red", "marker": "x", "label": "not completed"})):
        points = [(x, y) for x, y, d in zip(xs, ys, done) if d == finished]
        if points:
            ax.scatter(*zip(*points), zorder=2, **style)
    ax.xaxis.set_major_locator(plt.MaxNLocator(integer=True))
    ax.set_xlabel("trial")
    ax.set_ylabel("team completion time (s)")
    ax.set_title("Completion time per trial")
    ax.legend(loc="best")
    ax.grid(alpha=0.3)
    return _save(fig, target)


def _plot_trajectories(analysis: BagAnalysis, trial_index: int, target: Path) -> Path:
    plt = _figure()
    fig, ax = plt.subplots(figsize=(6.0, 6.0))
    paths = analysis.trajectories.get(trial_index, {})
    entity_points = analysis.entity_positions.get(trial_index, [])
    if analysis.field_map is not None:
        field_spec = analysis.field_map
        ax.add_patch(plt.Rectangle((-field_spec.width / 2, -field_spec.height / 2), field_spec.width,
                                   field_spec.height, fill=False, color="k", lw=1.2))
        if field_spec.home_radius:
            ax.add_patch(plt.Circle((field_spec.home_x, field_spec.home_y), field_spec.home_radius,
                                    color="gold", alpha=0.4, label="home"))
        ax.set_xlim(-field_spec.width / 2 - 0.5, field_spec.width / 2 + 0.5)
        ax.set_ylim(-field_spec.height / 2 - 0.5, field_spec.height / 2 + 0.5)
    if entity_points:
        ax.scatter(*zip(*entity_points), s=12, color="tab:green", label="entities at start")
    for rid, path in paths.items():
        if path:
            ax.plot(*zip(*path), lw=1.0, label=f"robot {rid}")
            ax.plot(*path[0], "o", color="k", ms=3)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, map)")
    ax.set_ylabel("y (m, map)")
    ax.set_title(f"Trajectories, trial {trial_index}")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7)
    return _save(fig, target)


def _plot_role_gantt(analysis: BagAnalysis, trial_index: int, target: Path) -> Path:
    plt = _figure()
    trial = next(t for t in analysis.trials if t["trial_index"] == trial_index)
    robot_ids = sorted(trial["robots"], key=int)
    fig, ax = plt.subplots(figsize=(7.0, 0.6 * max(2, len(robot_ids)) + 1.0))
    for row, rid in enumerate(robot_ids):
        for segment in trial["robots"][rid]["role_timeline"]:
            ax.barh(row, segment["end"] - segment["start"], left=segment["start"], height=0.6,
                    color=ROLE_COLORS.get(segment["role"], "tab:gray"), edgecolor="white")
    ax.set_yticks(range(len(robot_ids)), [f"robot {rid}" for rid in robot_ids])
    ax.set_xlabel("time since trial start (s)")
    ax.set_title(f"Roles per robot, trial {trial_index}")
    handles = [plt.Rectangle((0, 0), 1, 1, color=c) for c in ROLE_COLORS.values()]
    ax.legend(handles, list(ROLE_COLORS), loc="upper right", fontsize=8)
    ax.grid(axis="x", alpha=0.3)
    return _save(fig, target)
