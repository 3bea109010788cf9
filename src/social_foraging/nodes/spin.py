"""How a team node is spun: rclpy's EventsExecutor (the default) or its SingleThreadedExecutor.

The EventsExecutor (``rclpy.experimental``, in Jazzy's rclpy 7.1) dispatches from C++ and does not
rebuild a wait set in Python on every wake-up, so a robot costs markedly less CPU per tick
(``python scripts/bench/bench_team.py --compare-executors``). It is experimental upstream; it is the
default because the whole suite passes with it (the recorder's no-message-lost test included: the
recorder is spun by its own loop, ``nodes/raw_take.py``), and ``executor: single_threaded`` /
``run_team.py --executor single_threaded`` stays an option; lockstep gives the same trials with either
(``test/ros/test_executors.py``).

A node process starts rclpy with ``init_rclpy``, so that a stop signal only shuts its context down.
"""

from __future__ import annotations

import gc
import signal

import rclpy
from rclpy.exceptions import NotInitializedException
from rclpy.executors import Executor, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from social_foraging.nodes.executors import EXECUTORS

# Wall seconds per spin_once. Always finite: rclpy 7.1's EventsExecutor dispatches nothing from a
# spin_once() without a timeout, and a finite one lets the loop see shutdown and ``done``.
SPIN_TIMEOUT = 0.1


def init_rclpy(args: list[str] | None) -> None:
    """``rclpy.init(args)`` for a node process: SIGINT, as SIGTERM, only shuts the context down, which ends
    ``spin_until`` (with ExternalShutdownException from an EventsExecutor).

    rclpy's signal handler shuts the context down and then calls the handler installed before it. Python's
    default there raises KeyboardInterrupt wherever the main thread is: inside a subscription's callback the
    EventsExecutor logs that as a FATAL callback exception with its stack, so a Ctrl-C left one in the log
    of any node it caught at work. A handler that does nothing, installed first, leaves the stop to rclpy.
    Main thread only.
    """
    signal.signal(signal.SIGINT, _leave_the_stop_to_rclpy)
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.ALL)


def _leave_the_stop_to_rclpy(_signum, _frame) -> None:
    """Python's part of a SIGINT in a node process: nothing (``init_rclpy``)."""


def stopped_while_working(exc: Exception) -> bool:
    """Whether ``exc`` is what rclpy raises when a stop signal shut the context down under running code (a
    node being made, a publish): a shutdown, not a fault."""
    return isinstance(exc, (RuntimeError, NotInitializedException)) and not rclpy.ok()


def make_executor(kind: str) -> Executor:
    """An executor of the given kind (one of EXECUTORS) on the default context."""
    if kind == "events":
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    if kind == "single_threaded":
        return SingleThreadedExecutor()
    raise ValueError(f"unknown executor {kind!r}, expected one of {', '.join(EXECUTORS)}")


def spin_until(executor: Executor, nodes: Node | list[Node], done: Future | None = None) -> None:
    """Spin ``nodes`` (one node or several sharing the process) until their context shuts down or ``done``
    (if given) completes, then shut the executor down.

    Raises ExternalShutdownException (or KeyboardInterrupt) as rclpy.spin does when a signal ends it.
    """
    for node in nodes if isinstance(nodes, list) else [nodes]:
        executor.add_node(node)
    # What the nodes made while starting (scenario, tables, rclpy's entities) lives as long as the process:
    # frozen, the collector's full passes no longer walk it. Those took 35 ms each in a process of 13 robots,
    # a stall of the whole lockstep every time.
    gc.freeze()
    try:
        while executor.context.ok() and not (done is not None and done.done()):
            executor.spin_once(timeout_sec=SPIN_TIMEOUT)
    finally:
        executor.shutdown()
