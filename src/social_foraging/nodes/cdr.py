"""CDR (XCDR1, as Fast DDS carries ROS 2 messages) read and written field by field, for the few messages the
team sends or takes every tick: the same bytes rclpy's serializer makes, without a Python message object
in between (building and converting those cost a robot and the world a large part of their tick).

Offsets are aligned to the size of the primitive, counted from the end of the 4-byte encapsulation header.
A string is its length with the terminating NUL (uint32), its UTF-8 bytes and the NUL; a sequence its
length (uint32) and its elements.
"""

from __future__ import annotations

import struct

NS_PER_S = 1_000_000_000
ENCAPSULATION_LE = b"\x00\x01\x00\x00"                        # CDR little endian, no options
BYTE_ORDERS = {b"\x00\x01": "<", b"\x00\x00": ">"}            # encapsulation kind -> struct byte order
_HEADER = len(ENCAPSULATION_LE)


class CdrError(ValueError):
    """The bytes are not a whole message of the type read."""


def align(offset: int, size: int) -> int:
    """``offset`` rounded up to a multiple of ``size``."""
    return (offset + size - 1) // size * size


class CdrWriter:
    """Little-endian CDR of one message, appended field by field."""

    __slots__ = ("_buffer",)

    def __init__(self) -> None:
        self._buffer = bytearray(ENCAPSULATION_LE)

    def pack(self, fmt: str, size: int, *values) -> None:
        """Primitives of ``fmt`` (struct codes, no byte order), the first aligned to ``size`` bytes; the
        format must keep the next fields aligned (as ``"iI"`` or ``"dd"`` does)."""
        pad = -self.offset % size
        if pad:
            self._buffer += bytes(pad)
        self._buffer += struct.pack("<" + fmt, *values)

    def string(self, text: str) -> None:
        """A string field."""
        data = text.encode("utf-8")
        self.pack("I", 4, len(data) + 1)
        self._buffer += data + b"\0"

    def sequence(self, code: str, size: int, values) -> None:
        """A sequence of one primitive (struct ``code`` of ``size`` bytes); an empty one is its length alone."""
        self.pack("I", 4, len(values))
        if len(values):
            self.pack(f"{len(values)}{code}", size, *values)

    def header(self, stamp_ns: int, frame_id: str) -> None:
        """A std_msgs/Header: the stamp (sec, nanosec) and the frame."""
        self.pack("iI", 4, stamp_ns // NS_PER_S, stamp_ns % NS_PER_S)
        self.string(frame_id)

    @property
    def offset(self) -> int:
        """Where the next field starts, from the end of the encapsulation header."""
        return len(self._buffer) - _HEADER

    def extend(self, data: bytes) -> None:
        """Bytes already laid out as CDR from the current offset (an array of structures)."""
        self._buffer += data

    def bytes(self) -> bytes:
        """The serialized message."""
        return bytes(self._buffer)


class CdrReader:
    """Fields of one serialized message, read in order; CdrError when the bytes end early or are not CDR."""

    __slots__ = ("_body", "_order", "offset")

    def __init__(self, data: bytes) -> None:
        self._order = BYTE_ORDERS.get(bytes(data[:2]))
        if self._order is None or len(data) < _HEADER:
            raise CdrError("not a CDR encapsulation")
        self._body = memoryview(data)[_HEADER:]
        self.offset = 0

    def unpack(self, fmt: str, size: int) -> tuple:
        """Primitives of ``fmt`` (as CdrWriter.pack), the first aligned to ``size`` bytes."""
        offset = align(self.offset, size)
        fmt = self._order + fmt
        try:
            values = struct.unpack_from(fmt, self._body, offset)
        except struct.error:
            raise CdrError("the message ends early") from None
        self.offset = offset + struct.calcsize(fmt)
        return values

    def string(self) -> str:
        """A string field."""
        (length,) = self.unpack("I", 4)
        end = self.offset + length
        if length == 0 or end > len(self._body) or self._body[end - 1] != 0:
            raise CdrError("a string without its terminating NUL")
        try:
            text = bytes(self._body[self.offset:end - 1]).decode("utf-8")
        except UnicodeDecodeError:
            raise CdrError("a string that is not UTF-8") from None
        self.offset = end
        return text

    def sequence(self, code: str, size: int) -> tuple:
        """A sequence of one primitive (struct ``code`` of ``size`` bytes)."""
        (count,) = self.unpack("I", 4)
        if count == 0:
            return ()
        if align(self.offset, size) + count * size > len(self._body):
            raise CdrError("a sequence longer than the message")
        return self.unpack(f"{count}{code}", size)

    def header(self) -> tuple[int, str]:
        """A std_msgs/Header: (stamp in ns, frame_id)."""
        sec, nanosec = self.unpack("iI", 4)
        return sec * NS_PER_S + nanosec, self.string()

    def records(self, fmt: str, count: int) -> list[tuple]:
        """``count`` structures of ``fmt`` (struct codes, padding written out, no byte order) back to back from
        here: an array of structures whose layout repeats, as CdrWriter.extend writes one."""
        layout = struct.Struct(self._order + fmt)
        end = self.offset + layout.size * count
        if end > len(self._body):
            raise CdrError("a sequence longer than the message")
        values = list(layout.iter_unpack(self._body[self.offset:end]))
        self.offset = end
        return values

    def remaining(self) -> int:
        """Bytes after the last field read."""
        return len(self._body) - self.offset
