"""How a team node is spun: rclpy's EventsExecutor (the default) or its SingleThreadedExecutor.

The EventsExecutor (``rclpy.experimental``, in Jazzy's rclpy 7.1) dispatches from C++ and does not
rebuild a wait set in Python on every wake-up, so a robot costs markedly less CPU per tick
(``python scripts/bench/bench_team.py --compare-executors``). It is experimental upstream; it is the
default because the whole suite passes with it (the recorder's no-message-lost test included: the
recorder is spun by its own loop, ``nodes/raw_take.py``), and ``executor: single_threaded`` /
``run_team.py --executor single_threaded`` stays an option; lockstep gives the same trials with either
(``test/ros/test_executors.py``).

A node process starts rclpy with ``init_rclpy``, so that a stop signal ends its spinning between callbacks.
"""

from __future__ import annotations

import gc
import signal

import rclpy
from rclpy.executors import Executor, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from social_foraging.nodes.executors import EXECUTORS

# Wall seconds per spin_once. Always finite: rclpy 7.1's EventsExecutor dispatches nothing from a
# spin_once() without a timeout, and a finite one lets the loop see shutdown and ``done``.
SPIN_TIMEOUT = 0.1


def init_rclpy(args: list[str] | None) -> None:
    """``rclpy.init(args)`` for a node process, with its stop signals (SIGINT, SIGTERM) its own: while the node
    starts, one raises KeyboardInterrupt, as Python's default SIGINT does; once it serves (``spin_until``,
    ``raw_take.TakingSpinner``), one asks the serving to end after the callback at work, and the context stays
    valid until the node is torn down.

    rclpy's own handlers shut the context down at once, wherever the main thread is: a callback at work then
    met an invalid context at its next publish, or Python's KeyboardInterrupt, chained by rclpy, inside it; the
    EventsExecutor logs either as a FATAL callback exception with its stack, so a Ctrl-C could leave one in the
    log of any node it caught at work. Main thread only.
    """
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, _STOP)
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)


class _StopSignal:
    """A node process's handler of SIGINT and SIGTERM (``init_rclpy``)."""

    def __init__(self) -> None:
        self.serving = False
        self.requested = False

    def __call__(self, _signum, _frame) -> None:
        if not self.serving:
            raise KeyboardInterrupt
        self.requested = True


_STOP = _StopSignal()


def begin_serving() -> None:
    """From now on a stop signal ends the serving loop instead of raising where the process is."""
    _STOP.serving = True


def stop_requested() -> bool:
    """Whether a stop signal came while serving: the loop ends at its next turn."""
    return _STOP.requested


def make_executor(kind: str) -> Executor:
    """An executor of the given kind (one of EXECUTORS) on the default context."""
    if kind == "events":
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    if kind == "single_threaded":
        return SingleThreadedExecutor()
    raise ValueError(f"unknown executor {kind!r}, expected one of {', '.join(EXECUTORS)}")


def spin_until(executor: Executor, nodes: Node | list[Node], done: Future | None = None) -> None:
    """Spin ``nodes`` (one node or several sharing the process) until a stop signal (``init_rclpy``), ``done``
    (if given) completes or their context shuts down, then shut the executor down.

    Raises ExternalShutdownException, as rclpy.spin does, when the context was shut down under it.
    """
    for node in nodes if isinstance(nodes, list) else [nodes]:
        executor.add_node(node)
    # What the nodes made while starting (scenario, tables, rclpy's entities) lives as long as the process:
    # frozen, the collector's full passes no longer walk it. Those took 35 ms each in a process of 13 robots,
    # a stall of the whole lockstep every time.
    gc.freeze()
    begin_serving()
    try:
        while executor.context.ok() and not stop_requested() and not (done is not None and done.done()):
            executor.spin_once(timeout_sec=SPIN_TIMEOUT)
    finally:
        executor.shutdown()
