"""Tolerant reader of rosbag2 MCAP files, complete or cut short by a crash.

A bag whose writer was killed has no summary and ends inside a record. The reader walks the
top-level records from the start, stops at the first record that does not fit in the file, and
reads every complete record before it: each chunk whose CRC checks out (a damaged chunk is
counted and skipped), and the metadata records between chunks. It needs no index, so a complete
and a cut-short file are read the same way.
"""

from __future__ import annotations

import io
import os
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable

from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap_ros2.decoder import DecoderFactory

from social_foraging.bag.writer import TRIAL_METADATA_NAME, TrialRecord
from social_foraging.errors import InputError

MCAP_MAGIC = b"\x89MCAP0\r\n"
_RECORD_HEADER = struct.Struct("<BQ")


@dataclass(frozen=True)
class BagMessage:
    """One recorded message: topic, ``pkg/msg/Type``, times in ns and the CDR bytes."""

    topic: str
    type: str
    log_time_ns: int
    publish_time_ns: int
    sequence: int
    data: bytes
    channel_id: int


@dataclass
class BagContents:
    """Everything readable from one bag file, messages in log-time order."""

    path: Path
    profile: str
    library: str
    complete: bool  # the file ends in its footer and magic (False: cut short, or bytes after it)
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    metadata: list[tuple[str, dict[str, str]]] = field(default_factory=list)
    messages: list[BagMessage] = field(default_factory=list)
    chunks_read: int = 0
    chunks_damaged: int = 0
    _decoders: DecoderFactory = field(default_factory=DecoderFactory, repr=False)
    _by_topic: dict[str, list[BagMessage]] | None = field(default=None, repr=False)

    def topic_types(self) -> dict[str, str]:
        """Topic name -> ``pkg/msg/Type`` for every channel read."""
        return {
            channel.topic: self.schemas[channel.schema_id].name
            for channel in self.channels.values()
            if channel.schema_id in self.schemas
        }

    def channel_for(self, topic: str) -> Channel:
        """The channel of a topic; KeyError if the bag has none."""
        for channel in self.channels.values():
            if channel.topic == topic:
                return channel
        raise KeyError(topic)

    def trial_records(self) -> list[TrialRecord]:
        """The per-trial metadata records, in file order (malformed ones are skipped)."""
        records = []
        for name, data in self.metadata:
            if name == TRIAL_METADATA_NAME:
                try:
                    records.append(TrialRecord.from_metadata(data))
                except (KeyError, ValueError):
                    continue
        return records

    def metadata_named(self, name: str) -> list[dict[str, str]]:
        """All metadata records with the given name, in file order."""
        return [data for record_name, data in self.metadata if record_name == name]

    def decoder(self, topic: str) -> Callable[[bytes], object]:
        """A CDR decoder for a topic, built from the definition stored in the bag."""
        channel = self.channel_for(topic)
        decode = self._decoders.decoder_for(channel.message_encoding,
                                            self.schemas.get(channel.schema_id))
        if decode is None:
            raise KeyError(f"{topic}: no ros2msg schema in the bag")
        return decode

    def decoded(self, topic: str) -> list[tuple[BagMessage, object]]:
        """Every message of a topic with its decoded content (log-time order)."""
        if topic not in self.topic_types():
            return []
        decode = self.decoder(topic)
        return [(message, decode(message.data)) for message in self.messages_on(topic)]

    def messages_on(self, topic: str) -> list[BagMessage]:
        """The messages of one topic, in log-time order."""
        if self._by_topic is None:
            self._by_topic = {}
            for message in self.messages:
                self._by_topic.setdefault(message.topic, []).append(message)
        return self._by_topic.get(topic, [])


class _Prefix(io.RawIOBase):
    """The first ``limit`` bytes of a file, so the stream reader never sees a partial record."""

    def __init__(self, raw, limit: int) -> None:
        self._raw = raw
        self._left = limit

    def readable(self) -> bool:
        return True

    def readinto(self, buffer) -> int:
        count = min(len(buffer), self._left)
        if count <= 0:
            return 0
        read = self._raw.readinto(memoryview(buffer)[:count])
        self._left -= read
        return read


def _complete_prefix(handle, size: int) -> tuple[int, bool]:
    """Byte length of the leading run of whole records, and whether the footer was reached."""
    offset = len(MCAP_MAGIC)
    while offset + _RECORD_HEADER.size <= size:
        handle.seek(offset)
        opcode, length = _RECORD_HEADER.unpack(handle.read(_RECORD_HEADER.size))
        end = offset + _RECORD_HEADER.size + length
        if end > size:
            break
        offset = end
        if opcode == Opcode.FOOTER:
            return offset, True
    return offset, False


def read_bag(path: str | os.PathLike[str],
             topics: Iterable[str] | Callable[[str], bool] | None = None) -> BagContents:
    """Read every complete chunk and metadata record of a bag.

    ``topics`` (names, or a predicate on the name) limits which messages are kept (all by
    default); schemas and channels are always kept. Raises InputError for a missing file, a file
    that is not MCAP, or one that is not a ROS 2 bag (profile other than ``ros2``).
    """
    bag_path = Path(path)
    if topics is None or callable(topics):
        wanted = topics
    else:
        wanted = set(topics).__contains__
    if not bag_path.is_file():
        raise InputError(str(bag_path), "", "no such bag file")
    size = bag_path.stat().st_size
    with open(bag_path, "rb") as handle:
        if handle.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
            raise InputError(str(bag_path), "", "not an MCAP file (bad magic)")
        valid_end, complete = _complete_prefix(handle, size)
        if complete:
            # Whole only if the end magic closes the file: other readers look for the footer there.
            handle.seek(valid_end)
            complete = valid_end + len(MCAP_MAGIC) == size and handle.read(len(MCAP_MAGIC)) == MCAP_MAGIC
            valid_end = min(size, valid_end + len(MCAP_MAGIC))  # the stream reader checks the magic
        handle.seek(len(MCAP_MAGIC))
        reader = StreamReader(_Prefix(handle, valid_end - len(MCAP_MAGIC)), skip_magic=True,
                              emit_chunks=True)
        contents = BagContents(path=bag_path, profile="", library="", complete=complete)
        try:
            for record in reader.records:
                _take(contents, record, wanted)
        except (McapError, struct.error, EOFError):
            # Only reachable when the footer is missing: the prefix ends on a record boundary.
            pass
    if not contents.library and not contents.profile:
        raise InputError(str(bag_path), "", "cut short before its MCAP header: nothing recorded")
    if contents.profile != "ros2":
        raise InputError(str(bag_path), "profile",
                         f"not a ROS 2 bag (MCAP profile {contents.profile!r})")
    contents.messages.sort(key=lambda message: message.log_time_ns)
    return contents


def _take(contents: BagContents, record, wanted: Callable[[str], bool] | None) -> None:
    if isinstance(record, Header):
        contents.profile, contents.library = record.profile, record.library
    elif isinstance(record, Chunk):
        try:
            inner = breakup_chunk(record, validate_crc=True)
        except (McapError, ValueError, struct.error, EOFError):
            contents.chunks_damaged += 1
            return
        contents.chunks_read += 1
        for item in inner:
            _take(contents, item, wanted)
    elif isinstance(record, Schema):
        contents.schemas[record.id] = record
    elif isinstance(record, Channel):
        contents.channels[record.id] = record
    elif isinstance(record, Metadata):
        contents.metadata.append((record.name, dict(record.metadata)))
    elif isinstance(record, Message):
        channel = contents.channels.get(record.channel_id)
        if channel is None or (wanted is not None and not wanted(channel.topic)):
            return
        schema = contents.schemas.get(channel.schema_id)
        contents.messages.append(BagMessage(
            topic=channel.topic, type=schema.name if schema else "",
            log_time_ns=record.log_time, publish_time_ns=record.publish_time,
            sequence=record.sequence, data=bytes(record.data), channel_id=record.channel_id))
