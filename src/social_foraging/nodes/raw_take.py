"""Take serialized messages with their publisher's gid, which Jazzy's rclpy leaves out.

rclpy's take gives a raw subscription's callback the message info as a dict of the two timestamps
and the two sequence numbers; the rmw message info it reads also holds the publisher's gid, which
is what tells a topic's publishers apart when counting the gaps in their sequence numbers. The
spinner below takes the messages of raw subscriptions itself, through the same ``rcl`` call
(``rcl_take_serialized_message``), and gives the callback a dict of the two timestamps, the
publication sequence number and ``publisher_gid`` (16 bytes, as in
``TopicEndpointInfo.endpoint_gid``). The layouts below are those of ``rmw`` on Jazzy.
"""

from __future__ import annotations

import ctypes
import time
from contextlib import ExitStack

import rclpy  # noqa: F401 - loads librcl and librcutils, which ctypes then finds by name
from rclpy.exceptions import InvalidHandle
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.subscription import Subscription

from social_foraging.nodes.spin import begin_serving, stop_requested

RMW_GID_STORAGE_SIZE = 16  # Jazzy's rmw
RCL_RET_OK = 0


class _Allocator(ctypes.Structure):
    _fields_ = [(name, ctypes.c_void_p)
                for name in ("allocate", "deallocate", "reallocate", "zero_allocate", "state")]


class _SerializedMessage(ctypes.Structure):  # rcutils_uint8_array_t
    _fields_ = [("buffer", ctypes.POINTER(ctypes.c_uint8)), ("buffer_length", ctypes.c_size_t),
                ("buffer_capacity", ctypes.c_size_t), ("allocator", _Allocator)]


class _Gid(ctypes.Structure):  # rmw_gid_t
    _fields_ = [("implementation_identifier", ctypes.c_char_p),
                ("data", ctypes.c_uint8 * RMW_GID_STORAGE_SIZE)]


class _MessageInfo(ctypes.Structure):  # rmw_message_info_t, with room to spare
    _fields_ = [("source_timestamp", ctypes.c_int64), ("received_timestamp", ctypes.c_int64),
                ("publication_sequence_number", ctypes.c_uint64),
                ("reception_sequence_number", ctypes.c_uint64), ("publisher_gid", _Gid),
                ("from_intra_process", ctypes.c_bool), ("_spare", ctypes.c_uint8 * 64)]


class _SerializedTake:
    """One reusable serialized-message buffer and the ``rcl`` take into it."""

    def __init__(self) -> None:
        rcl = ctypes.CDLL("librcl.so")
        rcutils = ctypes.CDLL("librcutils.so")
        rcutils.rcutils_get_default_allocator.restype = _Allocator
        rcutils.rcutils_uint8_array_init.argtypes = [
            ctypes.POINTER(_SerializedMessage), ctypes.c_size_t, ctypes.POINTER(_Allocator)]
        rcl.rcl_take_serialized_message.argtypes = [
            ctypes.c_void_p, ctypes.POINTER(_SerializedMessage), ctypes.POINTER(_MessageInfo),
            ctypes.c_void_p]
        rcl.rcl_take_serialized_message.restype = ctypes.c_int32
        self._take = rcl.rcl_take_serialized_message
        self._allocator = rcutils.rcutils_get_default_allocator()
        # The rmw grows the buffer as needed; it lives as long as the process.
        self._message = _SerializedMessage()
        if rcutils.rcutils_uint8_array_init(ctypes.byref(self._message), 4096,
                                            ctypes.byref(self._allocator)) != RCL_RET_OK:
            raise MemoryError("could not allocate a serialized message buffer")

    def __call__(self, subscription_pointer: int) -> tuple[bytes, dict] | None:
        """The next message of the subscription and its info, or None if there is none."""
        info = _MessageInfo()
        if self._take(subscription_pointer, ctypes.byref(self._message), ctypes.byref(info),
                      None) != RCL_RET_OK:
            return None
        data = ctypes.string_at(self._message.buffer, self._message.buffer_length)
        return data, {
            "source_timestamp": info.source_timestamp,
            "received_timestamp": info.received_timestamp,
            "publication_sequence_number": info.publication_sequence_number,
            "publisher_gid": bytes(info.publisher_gid.data),
        }


# Messages taken from one ready raw subscription per wake-up: every one waiting, up to this bound (so one
# busy topic cannot starve the others).
MAX_TAKEN_PER_WAKE = 256
WAIT_S = 0.1     # wall s of one wait at most: shutdown (a signal) is seen within it


class TakingSpinner:
    """Spins one node on its own, without an rclpy executor: per wake-up one wait set of the node's
    subscriptions, timers and services, then every ready one served in one pass, a ready raw subscription
    drained (up to ``MAX_TAKEN_PER_WAKE``) with the publisher's gid in the info dict (its callback must take
    ``(data, info)``). rclpy's SingleThreadedExecutor rebuilt its wait set in Python and made a task per
    message; that was half of the recorder's CPU (docs/benchmarks.md). Node guards and waitables are not
    served (a LeanNode has none).

    ``gather_s`` > 0: before each wait, sleep that long, so that one wake-up serves every message that
    arrived meanwhile instead of a wake-up per message. The messages wait in their readers' queues (DDS
    acknowledges them on receipt), so none is lost while the queues hold ``gather_s`` of traffic."""

    def __init__(self, node, gather_s: float = 0.0) -> None:
        self._node = node
        self._context = node.context
        self._gather_s = gather_s
        self._take_serialized = _SerializedTake()

    def spin(self) -> None:
        """Serve the node until a stop signal (``spin.init_rclpy``) or its context shuts down;
        ExternalShutdownException then, as rclpy's spin."""
        begin_serving()
        while self._context.ok() and not stop_requested():
            if self._gather_s > 0:
                time.sleep(self._gather_s)
            self.spin_once()
        raise ExternalShutdownException()

    def spin_once(self) -> None:
        """One wait (at most WAIT_S) and everything it found ready."""
        subscriptions, timers, services = (list(entities) for entities in (
            self._node.subscriptions, self._node.timers, self._node.services))
        try:
            ready = self._wait(subscriptions, timers, services)
        except (InvalidHandle, RuntimeError):
            if self._context.ok():      # not a shutdown meanwhile (an entity destroyed or rcl failing)
                raise
            return
        if not self._context.ok():
            return
        for timer in timers:
            if timer.handle.pointer in ready["timer"] and self._take(timer, _call_timer):
                timer.callback()
        for sub in subscriptions:
            if sub.handle.pointer in ready["subscription"]:
                for message in self._take(sub, self._drain if sub.raw else _take_one) or ():
                    sub.callback(*message)
        for service in services:
            if service.handle.pointer in ready["service"]:
                taken = self._take(service, lambda s: s.handle.service_take_request(s.srv_type.Request))
                if taken is not None and taken[1] is not None:
                    service.send_response(service.callback(taken[0], service.srv_type.Response()), taken[1])

    def _wait(self, subscriptions, timers, services) -> dict[str, set[int]]:
        """Wait (at most WAIT_S) on one wait set of the entities; the pointers of those ready, per kind."""
        with ExitStack() as handles:
            for entity in (*subscriptions, *timers, *services):
                handles.enter_context(entity.handle)
            handles.enter_context(self._context.handle)
            wait_set = _rclpy.WaitSet(len(subscriptions), 0, len(timers), 0, len(services), 0, self._context.handle)
            for sub in subscriptions:
                wait_set.add_subscription(sub.handle)
            for timer in timers:
                wait_set.add_timer(timer.handle)
            for service in services:
                wait_set.add_service(service.handle)
            wait_set.wait(round(WAIT_S * 1e9))
            return {kind: set(wait_set.get_ready_entities(kind)) for kind in ("subscription", "timer", "service")}

    @staticmethod
    def _take(entity, take):
        """``take(entity)`` with the entity's handle held; None if it was destroyed meanwhile."""
        try:
            with entity.handle:
                return take(entity)
        except InvalidHandle:
            return None

    def _drain(self, sub) -> list[tuple[bytes, dict]]:
        taken = []
        while len(taken) < MAX_TAKEN_PER_WAKE:
            message = self._take_serialized(sub.handle.pointer)
            if message is None:
                break
            taken.append(message)
        return taken


def _call_timer(timer) -> bool:
    """Whether the timer is due (rcl may report a cancelled one ready), marking it called if so."""
    if not timer.handle.is_timer_ready():
        return False
    timer.handle.call_timer()
    return True


def _take_one(sub) -> list[tuple]:
    """The next message of a subscription rclpy converts (the /clock of sim time), as its callback takes it."""
    taken = sub.handle.take_message(sub.msg_type, sub.raw)
    if taken is None:
        return []
    return [(taken[0],) if sub._callback_type is Subscription.CallbackType.MessageOnly else taken]
