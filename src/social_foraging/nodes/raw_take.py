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

    The entities' handles are held from one wake-up to the next, and taken again only when the node's
    entities change (the recorder subscribes as it discovers topics): taking and releasing a hundred
    handles per wake-up was half of its cost at 50 robots. A destroyed entity's handle is therefore
    released at the next wake-up, or when the spinning ends (``close``).

    ``gather_s`` > 0: before each wait, sleep that long, so that one wake-up serves every message that
    arrived meanwhile instead of a wake-up per message. The messages wait in their readers' queues (DDS
    acknowledges them on receipt), so none is lost while the queues hold ``gather_s`` of traffic."""

    def __init__(self, node, gather_s: float = 0.0) -> None:
        self._node = node
        self._context = node.context
        self._gather_s = gather_s
        self._take_serialized = _SerializedTake()
        self._held = _HeldEntities((), (), ())

    def spin(self) -> None:
        """Serve the node until a stop signal (``spin.init_rclpy``) or its context shuts down;
        ExternalShutdownException then, as rclpy's spin."""
        begin_serving()
        try:
            while self._context.ok() and not stop_requested():
                if self._gather_s > 0:
                    time.sleep(self._gather_s)
                self.spin_once()
        finally:
            self.close()
        raise ExternalShutdownException()

    def spin_once(self) -> None:
        """One wait (at most WAIT_S) and everything it found ready; the handles stay held (``close``)."""
        try:
            held = self._entities()
            ready = held.wait(self._context)
        except (InvalidHandle, RuntimeError):
            if self._context.ok():      # not a shutdown meanwhile (an entity destroyed or rcl failing)
                raise
            return
        if not self._context.ok():
            return
        for pointer in ready["timer"]:
            timer = held.timers[pointer]
            if self._take(timer, _call_timer):
                timer.callback()
        for pointer in ready["subscription"]:
            sub = held.subscriptions[pointer]
            for message in self._take(sub, self._drain if sub.raw else _take_one) or ():
                sub.callback(*message)
        for pointer in ready["service"]:
            service = held.services[pointer]
            taken = self._take(service, lambda s: s.handle.service_take_request(s.srv_type.Request))
            if taken is not None and taken[1] is not None:
                service.send_response(service.callback(taken[0], service.srv_type.Response()), taken[1])

    def _entities(self) -> _HeldEntities:
        """The node's entities with their handles held, taken again if they changed since the last wake-up."""
        node = self._node
        now = (tuple(node.subscriptions), tuple(node.timers), tuple(node.services))
        if now != self._held.key:
            self._held.release()
            self._held = _HeldEntities(*now)
            try:
                self._held.hold(self._context)
            except InvalidHandle:
                self._held.release()
                self._held = _HeldEntities((), (), ())     # taken again at the next wake-up
                raise
        return self._held

    def close(self) -> None:
        """Let go of the handles held between wake-ups (``spin`` does as it ends)."""
        self._held.release()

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


class _HeldEntities:
    """One set of a node's subscriptions, timers and services, each found by its handle's pointer (as a wait
    set reports the ready ones), with their handles (and the context's) held while the set is in use."""

    def __init__(self, subscriptions: tuple, timers: tuple, services: tuple) -> None:
        self.key = (subscriptions, timers, services)
        self.subscriptions: dict[int, object] = {}
        self.timers: dict[int, object] = {}
        self.services: dict[int, object] = {}
        self._stack = ExitStack()

    def hold(self, context) -> None:
        """Hold every handle (one destroyed meanwhile raises InvalidHandle, as a wait on it would)."""
        for by_pointer, entities in zip((self.subscriptions, self.timers, self.services), self.key):
            for entity in entities:
                self._stack.enter_context(entity.handle)
                by_pointer[entity.handle.pointer] = entity
        self._stack.enter_context(context.handle)

    def release(self) -> None:
        """Let go of the handles (a destroyed entity's handle is destroyed now)."""
        self._stack.close()

    def wait(self, context) -> dict[str, list[int]]:
        """Wait (at most WAIT_S) on one wait set of the entities; the pointers of those ready, per kind."""
        subscriptions, timers, services = self.key
        wait_set = _rclpy.WaitSet(len(subscriptions), 0, len(timers), 0, len(services), 0, context.handle)
        for sub in subscriptions:
            wait_set.add_subscription(sub.handle)
        for timer in timers:
            wait_set.add_timer(timer.handle)
        for service in services:
            wait_set.add_service(service.handle)
        wait_set.wait(round(WAIT_S * 1e9))
        return {kind: wait_set.get_ready_entities(kind) for kind in ("subscription", "timer", "service")}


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
