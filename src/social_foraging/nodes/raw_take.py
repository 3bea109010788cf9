"""Take serialized messages with their publisher's gid, which Jazzy's rclpy leaves out.

rclpy's take gives a raw subscription's callback the message info as a dict of the two timestamps
and the two sequence numbers; the rmw message info it reads also holds the publisher's gid, which
is what tells a topic's publishers apart when counting the gaps in their sequence numbers. This
executor takes the messages of raw subscriptions itself, through the same ``rcl`` call
(``rcl_take_serialized_message``), and gives the callback a dict of the two timestamps, the
publication sequence number and ``publisher_gid`` (16 bytes, as in
``TopicEndpointInfo.endpoint_gid``). The layouts below are those of ``rmw`` on Jazzy.
"""

from __future__ import annotations

import ctypes
import time

import rclpy  # noqa: F401 - loads librcl and librcutils, which ctypes then finds by name
from rclpy.exceptions import InvalidHandle
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor, await_or_execute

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
# busy topic cannot starve the others). rclpy takes one message per subscription per wait otherwise, and
# rebuilding the wait set in Python cost the recorder three quarters of its CPU (docs/benchmarks.md).
MAX_TAKEN_PER_WAKE = 256


class GidTakingExecutor(SingleThreadedExecutor):
    """A single-threaded executor that takes every raw subscription's messages with the publisher's
    gid in the info dict; the callbacks of raw subscriptions must take ``(data, info)``. A ready raw
    subscription is drained (up to ``MAX_TAKEN_PER_WAKE``) per wake-up, in order.

    ``gather_s`` > 0: before each new wait, sleep that long, so that one wait (and one rebuild of the
    wait set, in Python) serves every message that arrived meanwhile instead of a wait per message. The
    messages wait in their readers' queues (DDS acknowledges them on receipt), so none is lost while
    the queues hold ``gather_s`` of traffic."""

    def __init__(self, *args, gather_s: float = 0.0, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._take_serialized = _SerializedTake()
        self._gather_s = gather_s

    def _wait_for_ready_callbacks(self, *args, **kwargs):
        if self._gather_s > 0:
            time.sleep(self._gather_s)
            if not self._context.ok():      # shut down (a signal) meanwhile: as rclpy's own wait says it
                raise ExternalShutdownException()
        yield from super()._wait_for_ready_callbacks(*args, **kwargs)

    def _take_subscription(self, sub):
        # Overrides rclpy's (7.1) take of one ready subscription; the others keep it.
        if not sub.raw:
            return super()._take_subscription(sub)
        taken = []
        try:
            with sub.handle:
                while len(taken) < MAX_TAKEN_PER_WAKE:
                    message = self._take_serialized(sub.handle.pointer)
                    if message is None:
                        break
                    taken.append(message)
        except InvalidHandle:  # destroyed meanwhile, as rclpy's own take allows
            pass
        if not taken:
            return None

        async def _execute():
            for message in taken:
                await await_or_execute(sub.callback, *message)

        return _execute
