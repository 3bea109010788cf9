"""Write an MCAP file in the shape rosbag2's Jazzy MCAP storage plugin writes.

Header profile ``ros2``; one schema per type (encoding ``ros2msg``, full concatenated definition);
one channel per topic (message encoding ``cdr``, metadata ``offered_qos_profiles`` and
``topic_type_hash``); messages with log time = receive time and publish time = send time; chunked
with message indexes; at close a ``rosbag2`` metadata record (``serialized_metadata``), then the
summary (schemas, channels, statistics, chunk and metadata indexes, summary offsets).

Crash safety: a chunk is closed and handed to the operating system when it reaches
``chunk_size`` bytes or is older than ``max_chunk_age_s`` seconds of wall time, so a writer killed
at any moment loses at most the chunk it was filling. Trial boundaries are metadata records named
``TRIAL_METADATA_NAME``, written right after the trial's messages are flushed. While the bag is
open, ``<bag>.index`` (``social_foraging.bag.bag_index``) names every chunk and metadata record
written so far with the summary records it needs, so that repairing a cut bag is a checked copy.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path

import zlib

from mcap.records import Channel, MetadataIndex, Schema
from mcap.writer import CompressionType, Writer

from social_foraging import __version__
from social_foraging.bag.bag_index import BagIndexWriter, index_path
from social_foraging.bag.definitions import MessageDefinition, message_definition
from social_foraging.bag.loss import LOSS_METADATA_NAME, LossLedger
from social_foraging.bag.mcap_records import chunk_unit
from social_foraging.bag.rosbag2_yaml import (
    BagSummary,
    QosProfile,
    TopicSummary,
    bag_metadata_yaml,
    qos_profiles_yaml,
)
from social_foraging.errors import InputError

PROFILE = "ros2"
LIBRARY = f"social_foraging {__version__} (rosbag2_storage_mcap layout)"
MESSAGE_ENCODING = "cdr"
ROSBAG2_METADATA_NAME = "rosbag2"
TRIAL_METADATA_NAME = "social_foraging.trial"
SCENARIO_METADATA_NAME = "social_foraging.scenario"
DEFAULT_CHUNK_SIZE = 768 * 1024  # the MCAP C++ writer's default, which rosbag2 keeps
DEFAULT_MAX_CHUNK_AGE_S = 1.0
_RECORD_OVERHEAD = 31  # opcode, length, channel id, sequence, two timestamps of a Message record


@dataclass(frozen=True)
class TopicInfo:
    """A recorded topic: name, ``pkg/msg/Type``, the publishers' QoS and the type's RIHS01 hash."""

    name: str
    type: str
    qos_profiles: tuple[QosProfile, ...] = ()
    type_hash: str = ""


@dataclass(frozen=True)
class TrialRecord:
    """One trial's boundaries, as stored in a ``social_foraging.trial`` metadata record."""

    experiment: str
    trial_index: int
    start_time: float
    end_time: float
    completion_time: float
    completed: bool

    def to_metadata(self) -> dict[str, str]:
        """String key-value form of an MCAP metadata record (times in s, repr precision)."""
        return {
            "experiment": self.experiment,
            "trial_index": str(self.trial_index),
            "start_time": repr(float(self.start_time)),
            "end_time": repr(float(self.end_time)),
            "completion_time": repr(float(self.completion_time)),
            "completed": "true" if self.completed else "false",
        }

    @classmethod
    def from_metadata(cls, data: dict[str, str]) -> "TrialRecord":
        """Parse a record written by :meth:`to_metadata`; ValueError/KeyError if malformed."""
        return cls(
            experiment=data["experiment"],
            trial_index=int(data["trial_index"]),
            start_time=float(data["start_time"]),
            end_time=float(data["end_time"]),
            completion_time=float(data["completion_time"]),
            completed=data["completed"] == "true",
        )


class BagWriter:
    """An open rosbag2-compatible MCAP file; create with :meth:`create`, finish with :meth:`close`."""

    def __init__(
        self,
        path: Path,
        stream,
        chunk_size: int,
        max_chunk_age_s: float,
        compression: CompressionType,
        index: BagIndexWriter,
    ) -> None:
        self.path = path
        self._stream = stream
        self._writer = Writer(stream, chunk_size=1 << 62, compression=compression)
        self._writer.start(profile=PROFILE, library=LIBRARY)
        self._chunk_size = chunk_size
        self._max_chunk_age_s = max_chunk_age_s
        self._schema_ids: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._topics: dict[str, TopicSummary] = {}
        self._pending_bytes = 0
        self._chunk_opened_at: float | None = None
        self._first_log_time: int | None = None
        self._last_log_time = 0
        self._message_count = 0
        self._closed = False
        self._index = index
        # Schemas and channels go into the chunk being filled: indexed with the chunk once written.
        self._unindexed: tuple[list[Schema], list[Channel]] = ([], [])

    @classmethod
    def create(
        cls,
        path: str | os.PathLike[str],
        chunk_size: int = DEFAULT_CHUNK_SIZE,
        max_chunk_age_s: float = DEFAULT_MAX_CHUNK_AGE_S,
        compression: str = "none",
    ) -> "BagWriter":
        """Open a new bag file; InputError if it exists or its folder cannot be made.

        ``compression`` is ``none`` (rosbag2's default), ``zstd`` or ``lz4``.
        """
        bag_path = Path(path)
        if bag_path.suffix != ".mcap":
            raise InputError(str(bag_path), "bag_path", "must end in .mcap")
        if chunk_size <= 0 or max_chunk_age_s <= 0:
            raise InputError(str(bag_path), "chunk_size", "chunk size and age must be positive")
        codecs = {"none": CompressionType.NONE, "zstd": CompressionType.ZSTD,
                  "lz4": CompressionType.LZ4}
        if compression not in codecs:
            raise InputError(str(bag_path), "compression", f"unknown codec {compression!r}")
        try:
            bag_path.parent.mkdir(parents=True, exist_ok=True)
            # Unbuffered: every flushed chunk goes straight to the OS, so a SIGKILL cannot eat it.
            stream = open(bag_path, "xb", buffering=0)  # noqa: SIM115 - closed in close()
        except FileExistsError:
            raise InputError(str(bag_path), "bag_path", "already exists; not overwriting") from None
        except OSError as exc:
            raise InputError(str(bag_path), "bag_path", exc.strerror or str(exc)) from None
        try:
            index = BagIndexWriter(index_path(bag_path))
        except OSError as exc:
            stream.close()
            bag_path.unlink()
            raise InputError(str(index_path(bag_path)), "bag_path", exc.strerror or str(exc)) from None
        return cls(bag_path, _UnbufferedStream(stream), chunk_size, max_chunk_age_s,
                   codecs[compression], index)

    @property
    def topics(self) -> dict[str, TopicSummary]:
        """Topics added so far with their message counts."""
        return self._topics

    def add_topic(self, topic: TopicInfo, definition: MessageDefinition | None = None) -> None:
        """Register a topic (schema once per type, one channel per topic).

        The definition defaults to the installed interfaces' (see definitions.message_definition).
        """
        if topic.name in self._channels:
            return
        if topic.type not in self._schema_ids:
            definition = definition or message_definition(topic.type)
            schema = Schema(id=0, name=topic.type, encoding=definition.encoding,
                            data=definition.text.encode("utf-8"))
            schema.id = self._writer.register_schema(schema.name, schema.encoding, schema.data)
            self._schema_ids[topic.type] = schema.id
            self._unindexed[0].append(schema)
        channel = Channel(id=0, topic=topic.name, message_encoding=MESSAGE_ENCODING,
                          schema_id=self._schema_ids[topic.type], metadata={
                              "offered_qos_profiles": qos_profiles_yaml(list(topic.qos_profiles)),
                              "topic_type_hash": topic.type_hash})
        channel.id = self._writer.register_channel(channel.topic, channel.message_encoding,
                                                   channel.schema_id, channel.metadata)
        self._channels[topic.name] = channel.id
        self._unindexed[1].append(channel)
        self._topics[topic.name] = TopicSummary(
            name=topic.name, type=topic.type, qos_profiles=list(topic.qos_profiles),
            type_hash=topic.type_hash)

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int,
              sequence: int = 0) -> None:
        """Append one serialized (CDR) message of an added topic."""
        self._writer.add_message(
            channel_id=self._channels[topic], log_time=log_time_ns, data=data,
            publish_time=publish_time_ns, sequence=sequence)
        self._topics[topic].message_count += 1
        self._message_count += 1
        if self._first_log_time is None:
            self._first_log_time = log_time_ns
        self._first_log_time = min(self._first_log_time, log_time_ns)
        self._last_log_time = max(self._last_log_time, log_time_ns)
        self._pending_bytes += len(data) + _RECORD_OVERHEAD
        if self._chunk_opened_at is None:
            self._chunk_opened_at = time.monotonic()
        if self._pending_bytes >= self._chunk_size:
            self.flush()
        else:
            self.flush_if_stale()

    def flush_if_stale(self) -> None:
        """Close the open chunk if it is older than the maximum chunk age (call from a timer)."""
        if (self._chunk_opened_at is not None
                and time.monotonic() - self._chunk_opened_at >= self._max_chunk_age_s):
            self.flush()

    def flush(self) -> None:
        """Close the open chunk now and hand it, with its message indexes, to the OS; then index it."""
        offset = self._stream.tell()
        written = self._stream.capture(self._writer.flush)
        self._pending_bytes = 0
        self._chunk_opened_at = None
        if written:  # the MCAP writer writes no chunk without messages
            unit = chunk_unit(written, offset)
            schemas, channels = self._unindexed
            self._index.add_chunk(schemas, channels, unit.index, unit.crc)
            self._unindexed = ([], [])

    def write_metadata(self, name: str, data: dict[str, str]) -> None:
        """Write a metadata record after flushing every message written before it; then index it."""
        self.flush()
        offset = self._stream.tell()
        written = self._stream.capture(lambda: self._writer.add_metadata(name, data))
        self._index.add_metadata(MetadataIndex(offset=offset, length=len(written), name=name),
                                 zlib.crc32(written))

    def write_trial(self, trial: TrialRecord, loss: LossLedger | None = None) -> None:
        """Mark a trial's boundaries with a ``social_foraging.trial`` metadata record, followed by
        the ledger's ``social_foraging.loss`` record of the trial (counts since the previous one)."""
        self.write_metadata(TRIAL_METADATA_NAME, trial.to_metadata())
        if loss is not None:
            self.write_metadata(LOSS_METADATA_NAME, loss.trial_metadata(trial.trial_index))

    def close(self, custom_data: dict[str, str] | None = None, loss: LossLedger | None = None) -> None:
        """Write the ledger's loss totals, the ``rosbag2`` metadata record and the summary, then
        close the file."""
        if self._closed:
            return
        self._closed = True
        if loss is not None:
            self.write_metadata(LOSS_METADATA_NAME, loss.total_metadata())
        start = self._first_log_time or 0
        summary = BagSummary(
            file_name=self.path.name,
            starting_time_ns=start,
            duration_ns=max(0, self._last_log_time - start),
            message_count=self._message_count,
            topics=list(self._topics.values()),
            custom_data=custom_data or {},
        )
        self.write_metadata(ROSBAG2_METADATA_NAME,
                            {"serialized_metadata": bag_metadata_yaml(summary)})
        self._writer.finish()
        self._stream.close()
        self._index.remove()


class _UnbufferedStream:
    """A write-through file wrapper that also answers ``tell`` (the MCAP writer needs offsets).

    The MCAP writer wraps a raw file in a BufferedWriter; passing this object instead keeps
    writes unbuffered so a flushed chunk is in the OS page cache when flush returns.
    """

    def __init__(self, raw) -> None:
        self._raw = raw
        self._offset = 0
        self._captured: list[bytes] | None = None

    def write(self, data: bytes) -> int:
        view = memoryview(data)
        while view:
            written = self._raw.write(view)
            view = view[written:]
        self._offset += len(data)
        if self._captured is not None:
            self._captured.append(bytes(data))
        return len(data)

    def capture(self, action) -> bytes:
        """Run ``action`` and return every byte it wrote (what the bag's index describes)."""
        self._captured = []
        try:
            action()
            return b"".join(self._captured)
        finally:
            self._captured = None

    def tell(self) -> int:
        return self._offset

    def flush(self) -> None:
        """Nothing is buffered here."""

    def close(self) -> None:
        self._raw.close()
