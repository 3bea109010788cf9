"""Thread-CPU accounting of a team node's tick, loaded by ``scripts/bench/tick_cpu.py`` (not part of the package).

``tick_cpu.py`` puts this directory first on the team's ``PYTHONPATH`` and names an output directory in
``SF_TICK_CPU_OUT``; Python then loads this file in every process of the team before its main module. It wraps,
as each module is imported, the functions that make up a tick: reading and writing the lockstep's bytes, the
agent, the world's step and its physics, ``Publisher.publish`` and every subscription callback. Each wrapped call
adds its own main-thread CPU time (``time.thread_time_ns``, its wrapped callees excluded) to its part; the
accounting's own cost (about 2 us a call, measured in the process before it serves) is taken out again. The
serving loop (``spin_until``, or the recorder's ``TakingSpinner.spin``) is measured from the end of a warm-up
(``SF_TICK_CPU_WARM`` ticks, default 50: the first ticks load numba's cached kernels and message modules) to its end,
for the main thread and for all threads, so what no wrapped call took there is the executor's (its takes and
wake-ups) and the other threads' (DDS). When the loop ends the process writes ``<kind>-<pid>.json`` to the directory.

No import is added: a module is wrapped only when the process itself imports it, so the order in which a node
loads numba and its reference-count choice stay as they are.
"""

from __future__ import annotations

import functools
import importlib.abc
import importlib.machinery
import json
import os
import sys
import threading
import time

OUT = os.environ.get("SF_TICK_CPU_OUT")
WARM_TICKS = int(os.environ.get("SF_TICK_CPU_WARM", "50"))
_MAIN = threading.main_thread().ident
_own: dict[str, int] = {}          # part -> its calls' own main-thread CPU ns
_calls: dict[str, int] = {}        # part -> calls
_children: dict[str, int] = {}     # part -> wrapped calls made within its calls
_topics: dict[str, int] = {}       # subscription topic -> callbacks
_nested = [[0, 0]]                  # per wrapped call under way: its wrapped callees' CPU ns and number


def _timed(part: str, function):
    """``function`` adding its own main-thread CPU time to ``part``."""
    @functools.wraps(function)
    def wrapper(*args, **kwargs):
        if threading.get_ident() != _MAIN:
            return function(*args, **kwargs)
        _nested.append([0, 0])
        start = time.thread_time_ns()
        try:
            return function(*args, **kwargs)
        finally:
            spent = time.thread_time_ns() - start
            callees, count = _nested.pop()
            _own[part] = _own.get(part, 0) + spent - callees
            _calls[part] = _calls.get(part, 0) + 1
            _children[part] = _children.get(part, 0) + count
            _nested[-1][0] += spent
            _nested[-1][1] += 1
            if len(_nested) == 1:
                _open_window_after_warm_up()
    return wrapper


def _calibrate(n: int = 5000) -> tuple[float, float]:
    """The accounting's own CPU ns per wrapped call: what it adds to the call's part, and to its caller's."""
    def plain():
        return None

    def loop(call):
        for _ in range(n):
            call()

    start = time.thread_time_ns()
    loop(plain)
    bare = time.thread_time_ns() - start
    _timed("calibration, outer", loop)(_timed("calibration, inner", plain))
    inside = _own.pop("calibration, inner") / n
    outside = (_own.pop("calibration, outer") - bare) / n
    for part in ("calibration, inner", "calibration, outer"):
        _calls.pop(part)
        _children.pop(part)
    return max(inside, 0.0), max(outside, 0.0)


def _wrap(owner, names: tuple[str, ...], part: str) -> None:
    for name in names:
        if hasattr(owner, name):
            setattr(owner, name, _timed(part, getattr(owner, name)))


def _lean_node(module) -> None:
    original = module.LeanNode.create_subscription

    def create_subscription(self, msg_type, topic, callback, *args, **kwargs):
        def counted(*message):
            _topics[topic] = _topics.get(topic, 0) + 1
            return callback(*message)
        return original(self, msg_type, topic, _timed("callback, the rest", counted), *args, **kwargs)

    module.LeanNode.create_subscription = create_subscription


def _spin(module) -> None:
    module.spin_until = _serving(module.spin_until)


def _raw_take(module) -> None:
    module.TakingSpinner.spin = _serving(module.TakingSpinner.spin)


def _robots_here() -> int:
    return sys.argv[sys.argv.index("--robots") + 1].count(",") + 1 if "--robots" in sys.argv else 1


def _ticks_seen() -> int:
    """Ticks this process has handled: the world's steps, or the ticks its nodes took (per node)."""
    steps = _calls.get("world step, the rest", 0)
    return steps if steps else _topics.get("/world/tick", 0) // _robots_here()


_window: dict = {}      # the window's start: the counters and clocks once the warm-up ticks are past


def _open_window_after_warm_up() -> None:
    """Once the process has handled ``SF_TICK_CPU_WARM`` ticks, start the measured window there: the first ticks
    load what each part first needs (numba's cached kernels, message modules), once per process."""
    if _window or _ticks_seen() < WARM_TICKS:
        return
    _window.update(counters=(dict(_own), dict(_calls), dict(_children)), ticks=_ticks_seen(),
                   main=time.thread_time_ns(), process=time.process_time_ns(), wall=time.monotonic_ns())


def _serving(serve):
    """``serve`` with the window measured from the warm-up's end to its return; the file is written then."""
    @functools.wraps(serve)
    def wrapper(*args, **kwargs):
        overhead = _calibrate()
        try:
            return serve(*args, **kwargs)
        finally:
            if _window:
                _write(overhead)
    return wrapper


def _write(overhead: tuple[float, float]) -> None:
    """The window's CPU per part, the accounting's own cost taken out of each part and of the main thread."""
    inside, outside = overhead
    main_ns, process_ns = time.thread_time_ns() - _window["main"], time.process_time_ns() - _window["process"]
    own, calls, children = ({part: value - earlier.get(part, 0) for part, value in now.items()}
                            for now, earlier in zip((_own, _calls, _children), _window["counters"]))
    parts = {part: max(ns - calls[part] * inside - children[part] * outside, 0.0) / 1e9 for part, ns in own.items()}
    accounting = sum(calls.values()) * (inside + outside)
    kind = os.path.splitext(os.path.basename(sys.argv[0]))[0]
    record = {"kind": kind, "robots": _robots_here(), "main_s": (main_ns - accounting) / 1e9,
              "all_threads_s": (process_ns - accounting) / 1e9, "wall_s": (time.monotonic_ns() - _window["wall"]) / 1e9,
              "ticks": _ticks_seen() - _window["ticks"], "parts_s": parts, "calls": calls,
              "accounting_s": accounting / 1e9, "accounting_us_per_call": (inside + outside) / 1e3}
    path = os.path.join(OUT, f"{kind}-{os.getpid()}.json")
    with open(path + ".tmp", "w", encoding="utf-8") as handle:
        json.dump(record, handle)
    os.replace(path + ".tmp", path)


# module -> what to wrap once it is loaded
PATCHES = {
    "rclpy.publisher": lambda m: _wrap(m.Publisher, ("publish",), "publish"),
    "social_foraging.nodes.lean_node": _lean_node,
    "social_foraging.nodes.spin": _spin,
    "social_foraging.nodes.raw_take": _raw_take,
    "social_foraging.nodes.lockstep_cdr": lambda m: (
        _wrap(m, ("world_tick_from_cdr", "step_ack_from_cdr"), "read bytes"),
        _wrap(m, ("world_tick_cdr", "step_ack_cdr", "team_commands_cdr", "team_poses_cdr"), "build messages")),
    "social_foraging.nodes.convert": lambda m: (
        _wrap(m, ("entities_from_cdr",), "read bytes"),
        _wrap(m, ("entity_array_cdr", "pose_msg", "twist_msg", "time_msg"), "build messages")),
    "social_foraging.nodes.marker_cdr": lambda m: _wrap(m, ("marker_array_cdr",), "build messages"),
    "social_foraging.robot.agent": lambda m: _wrap(m.RobotAgent, ("step",), "agent"),
    "social_foraging.world.sequencer": lambda m: _wrap(m.WorldSequencer, ("advance",), "world step, the rest"),
    "social_foraging.world.physics_world": lambda m: _wrap(m.PhysicsWorld, ("step",), "physics"),
}


class _PatchingLoader(importlib.abc.Loader):
    def __init__(self, loader, patch) -> None:
        self._loader, self._patch = loader, patch

    def create_module(self, spec):
        return self._loader.create_module(spec)

    def exec_module(self, module) -> None:
        self._loader.exec_module(module)
        self._patch(module)


class _PatchingFinder(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        if name not in PATCHES:
            return None
        spec = importlib.machinery.PathFinder.find_spec(name, path)
        if spec is not None and spec.loader is not None:
            spec.loader = _PatchingLoader(spec.loader, PATCHES[name])
        return spec


if OUT:
    sys.meta_path.insert(0, _PatchingFinder())
