"""The team's scene from a bag, with no ROS: the recorded messages folded in sim-time order.

The poses come from the ``/world/tick`` snapshots run_team records (or, in a bag without ticks, from each
``/robot_N/pose``); the field and the robots from the scenario the recorder stored in the bag. A tick of
the bag is one header stamp of those messages. The replay's view (``serve_bag``) and the video
(``view.video``) both take their scenes from a ``BagTimeline``.
"""

from __future__ import annotations

import re
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator

import yaml

from social_foraging.bag.analysis import TICK_TOPIC, TrialWindow, is_analysed_topic, trial_windows
from social_foraging.bag.reader import BagContents, read_bag
from social_foraging.bag.writer import SCENARIO_METADATA_NAME
from social_foraging.core.scenario import validate_scenario
from social_foraging.errors import InputError
from social_foraging.view.scene import (NS_PER_S, Scene, SceneLayout, TeamState, apply_action, apply_entities,
                                        apply_pose, apply_role, apply_tick, apply_trial, build_scene,
                                        stamp_of)

TRIAL_TOPIC = "/world/trial"
ENTITIES_TOPIC = "/world/entities"
ROBOT_TOPIC = re.compile(r"^/robot_(\d+)/(pose|role|action)$")
KIND_ORDER = {"trial": 0, "entities": 1, "role": 2, "action": 3, "pose": 4, "tick": 4}   # within one stamp
POSE_KINDS = ("pose", "tick")


def read_scene_bag(path: str | Path) -> BagContents:
    """A bag's scene topics, the analysis's own (InputError for a missing or unreadable file)."""
    return read_bag(path, is_analysed_topic)


def bag_layout(contents: BagContents) -> SceneLayout:
    """The scene's layout from the scenario stored in the bag; InputError when it has none."""
    for data in contents.metadata_named(SCENARIO_METADATA_NAME):
        try:
            raw = yaml.safe_load(data.get("yaml", ""))
        except yaml.YAMLError:
            continue
        if isinstance(raw, dict):
            return SceneLayout.from_scenario(validate_scenario(raw, f"{contents.path} (stored scenario)"))
    raise InputError(str(contents.path), SCENARIO_METADATA_NAME, "the bag stores no scenario to draw the field from")


@dataclass(frozen=True)
class Event:
    """One recorded message to fold: its sim time, what it is, for which robot (0: none)."""

    stamp_ns: int
    kind: str
    robot_id: int
    message: object


_APPLY: dict[str, Callable[[TeamState, Event], None]] = {
    "trial": lambda state, e: apply_trial(state, e.message),
    "entities": lambda state, e: apply_entities(state, e.message),
    "role": lambda state, e: apply_role(state, e.message),
    "action": lambda state, e: apply_action(state, e.message),
    "pose": lambda state, e: apply_pose(state, e.robot_id, e.message),
    "tick": lambda state, e: apply_tick(state, e.message),
}


def _events(contents: BagContents) -> list[Event]:
    events = []
    kinds = {TRIAL_TOPIC: "trial", ENTITIES_TOPIC: "entities", TICK_TOPIC: "tick"}
    for topic in contents.topic_types():
        match = ROBOT_TOPIC.match(topic)
        if topic in kinds or match:
            kind = match.group(2) if match else kinds[topic]
            robot_id = int(match.group(1)) if match else 0
            events += [Event(stamp_of(m.header), kind, robot_id, m) for _, m in contents.decoded(topic)]
    events.sort(key=lambda e: (e.stamp_ns, KIND_ORDER[e.kind]))
    return events


class BagTimeline:
    """A bag's messages in sim-time order, and the scenes they make."""

    def __init__(self, contents: BagContents) -> None:
        self.contents = contents
        self.layout = bag_layout(contents)
        self.events = _events(contents)
        self.trials: list[TrialWindow] = trial_windows(contents)
        if not any(e.kind in POSE_KINDS for e in self.events):
            raise InputError(str(contents.path), "/world/tick", "the bag holds no robot poses to draw")

    def trial(self, index: int, option: str = "--trial") -> TrialWindow:
        """Trial ``index``'s window; InputError when the bag has not its START (or, for a video, its END)."""
        for window in self.trials:
            if window.trial_index == index:
                return window
        have = ", ".join(str(w.trial_index) for w in self.trials) or "none"
        raise InputError(str(self.contents.path), option, f"no trial {index} in the bag (trials: {have})")

    def tick_stamps(self, start_ns: int = 0, end_ns: int | None = None) -> list[int]:
        """The distinct stamps of the pose messages from ``start_ns`` to ``end_ns``: the bag's ticks."""
        return sorted({e.stamp_ns for e in self.events if e.kind in POSE_KINDS and e.stamp_ns >= start_ns
                       and (end_ns is None or e.stamp_ns <= end_ns)})

    def fold(self, times_ns: list[int], on_event: Callable[[Event], None] | None = None) -> Iterator[Scene]:
        """The scene at each of ``times_ns`` (ascending), every message stamped up to it folded in;
        ``on_event`` sees each message as it is folded."""
        state = TeamState.for_layout(self.layout)
        k = 0
        for t in times_ns:
            while k < len(self.events) and self.events[k].stamp_ns <= t:
                _APPLY[self.events[k].kind](state, self.events[k])
                if on_event is not None:
                    on_event(self.events[k])
                k += 1
            state.stamp_ns = max(state.stamp_ns, t)
            yield build_scene(self.layout, state)


def frame_times(window: TrialWindow, speed: float, fps: float) -> list[int]:
    """Sim times (ns) of a video's frames: from the trial's start to its end, ``speed / fps`` sim s apart."""
    end = window.end if window.end is not None else window.start
    step = speed / fps
    count = int((end - window.start) / step + 1e-9) + 1
    return [round((window.start + k * step) * NS_PER_S) for k in range(count)]


def serve_bag(timeline: BagTimeline, server, rate: float, start_trial: int | None = None, loop: bool = False,
              progress=None) -> int:
    """Send the bag's scenes (one per tick) and records through a ``ViewServer``, paced by the sim time
    between ticks divided by ``rate``, from the start or trial ``start_trial``'s START; the scenes sent."""
    start_ns = round(timeline.trial(start_trial, "--start-trial").start * NS_PER_S) if start_trial is not None else 0
    stamps = timeline.tick_stamps(start_ns)
    publish = {"role": server.publish_role, "action": server.publish_action, "trial": server.publish_trial}
    sent = 0

    def on_event(event: Event) -> None:
        # What came before the start is folded into the first scene, not sent: the records start there.
        if event.kind in publish and event.stamp_ns >= start_ns:
            publish[event.kind](event.message)

    while True:
        server.restart()
        began = time.monotonic()
        for scene in timeline.fold(stamps, on_event):
            delay = began + (scene.stamp_ns - stamps[0]) / NS_PER_S / rate - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            server.publish_scene(scene)
            sent += 1
            if progress is not None:
                progress.update(1)
        if not loop:
            return sent
