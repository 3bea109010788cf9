"""Repair a bag cut short (recorder killed, power lost): a valid MCAP copy that every reader opens.

The copy holds the file's data section up to the last complete unit, byte for byte: the header,
then each chunk that is whole with all its message indexes and passes its CRC, and each whole
metadata record (the trial records of every trial that finished among them). After it come a
``rosbag2`` metadata record (when the bag has none: the one the writer writes at close, with the
counts of what was kept), the data end, and a summary (schemas, channels, statistics, chunk and
metadata indexes, summary offsets) with its footer. The original is never changed; the copy is
written to a temporary file and linked into place only when complete, and never over a file.

Where the recording stopped is found by either of two ways, which give the same bytes:
- the bag's index (``<bag>.index``, ``social_foraging.bag.bag_index``), which the writer kept while
  recording: each unit it names is copied once its CRC matches, and its summary records are used
  as they are;
- a scan, from where the index ends (or the header, with no index): every record is parsed, a
  chunk's data decompressed and checked against its CRC and its message indexes.
The data ends at the first record that is cut, damaged, zeroed or not MCAP.
"""

from __future__ import annotations

import os
import zlib
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    Message,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)

from social_foraging.atomic_write import Discard, atomic_file
from social_foraging.bag.bag_index import IndexedUnit, index_path, read_index
from social_foraging.bag.mcap_records import (
    RECORD_HEADER,
    BadRecord,
    ChunkUnit,
    chunk_contents,
    chunk_unit,
    parse_body,
    record_bytes,
    split_records,
)
from social_foraging.bag.reader import MCAP_MAGIC
from social_foraging.bag.rosbag2_yaml import BagSummary, TopicSummary, bag_metadata_yaml, parse_qos_profiles_yaml
from social_foraging.bag.writer import PROFILE, ROSBAG2_METADATA_NAME, TRIAL_METADATA_NAME
from social_foraging.errors import InputError

REPAIRED_SUFFIX = ".repaired.mcap"
REPAIR_COMMAND = "python scripts/repair_bag.py"


@dataclass
class RepairReport:
    """What a repair kept: ``target`` is None when the bag was whole (nothing written)."""

    source: Path
    target: Path | None
    messages: int
    chunks: int
    trials: list[int]
    kept_bytes: int
    dropped_bytes: int
    indexed_units: int  # chunks and metadata records copied as the bag's index named them
    scanned_units: int  # those found by scanning
    stop: str  # where and why the data section ends

    @property
    def whole(self) -> bool:
        """True when the bag was a valid MCAP file already."""
        return self.target is None

    def describe(self) -> str:
        """``N messages in M chunks, trials 0-1`` (or ``no finished trial``)."""
        return f"{self.messages} messages in {self.chunks} chunks, {_trial_list(self.trials)}"


def _trial_list(trials: list[int]) -> str:
    if not trials:
        return "no finished trial"
    if trials == list(range(trials[0], trials[-1] + 1)) and len(trials) > 1:
        return f"trials {trials[0]}-{trials[-1]}"
    return ("trial " if len(trials) == 1 else "trials ") + ", ".join(map(str, trials))


def default_target(source: Path) -> Path:
    """``<stem>.repaired.mcap`` beside the source."""
    return source.with_name(source.stem + REPAIRED_SUFFIX)


def cut_bag_notice(path: Path, chunks_read: int, chunks_damaged: int = 0) -> str:
    """The one line the bag tools print when they read a bag that is not a whole MCAP file."""
    damaged = f", skipped {chunks_damaged} damaged" if chunks_damaged else ""
    return (f"note: {path} was cut short (not closed by its recorder); read {chunks_read} complete "
            f"chunks{damaged}; for other MCAP readers, repair it: {REPAIR_COMMAND} {path}")


def repair_note(bag: Path) -> str:
    """The line a team run prints after its recorder died: what the repair wrote, or why it could not."""
    try:
        report = repair_bag(bag)
    except InputError as exc:
        return f"recording was cut and could not be repaired: {exc}"
    if report.whole:
        return f"recording {bag} is whole ({report.describe()}); nothing to repair"
    return f"recording was cut; repaired copy written to {report.target} ({report.describe()})"


@dataclass
class _DataSection:
    """What the copy's summary needs, gathered unit by unit as the data section is copied."""

    end: int
    header: Header
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    chunk_indexes: list[ChunkIndex] = field(default_factory=list)
    metadata_indexes: list[MetadataIndex] = field(default_factory=list)
    message_counts: Counter = field(default_factory=Counter)
    trials: list[int] = field(default_factory=list)
    indexed_units: int = 0
    scanned_units: int = 0

    def add_definitions(self, records: list) -> None:
        """Schemas and channels in the order the file defines them (a repeated id keeps the first)."""
        for record in records:
            if isinstance(record, Schema):
                self.schemas.setdefault(record.id, record)
            elif isinstance(record, Channel):
                self.channels.setdefault(record.id, record)

    def add_chunk(self, unit: ChunkUnit) -> None:
        """A chunk copied whole with its message indexes."""
        self.chunk_indexes.append(unit.index)
        self.message_counts.update(unit.message_counts)
        self.end = unit.index.chunk_start_offset + unit.index.chunk_length + unit.index.message_index_length

    def add_metadata(self, index: MetadataIndex, record: Metadata) -> None:
        """A metadata record copied whole."""
        self.metadata_indexes.append(index)
        if record.name == TRIAL_METADATA_NAME and record.metadata.get("trial_index", "").isdigit():
            self.trials.append(int(record.metadata["trial_index"]))
        self.end = index.offset + index.length


def repair_bag(source: str | os.PathLike[str], target: str | os.PathLike[str] | None = None) -> RepairReport:
    """Write a valid MCAP copy of a cut bag to ``target`` (default ``<stem>.repaired.mcap``).

    A bag that is whole already is left alone (``report.whole``; nothing written). InputError for a
    missing file, one that is not MCAP or was cut inside its header, and a target that exists.
    """
    source_path = Path(source)
    target_path = Path(target) if target is not None else default_target(source_path)
    if not source_path.is_file():
        raise InputError(str(source_path), "", "no such bag file")
    if target_path.resolve() == source_path.resolve():
        raise InputError(str(target_path), "target", "is the bag itself; the original is never overwritten")
    if target_path.exists():
        raise InputError(str(target_path), "target", "already exists; not overwriting")
    size = source_path.stat().st_size
    with open(source_path, "rb") as bag:
        section = _read_header(bag, source_path)
        with atomic_file(target_path, overwrite=False, field="target") as stream:
            out = _Tracked(stream)
            bag.seek(0)
            out.write(bag.read(section.end))
            _copy_indexed(bag, size, read_index(index_path(source_path)), section, out)
            stop, whole = _scan(bag, size, section, out)
            report = RepairReport(
                source=source_path, target=None if whole else target_path,
                messages=sum(section.message_counts.values()), chunks=len(section.chunk_indexes),
                trials=section.trials, kept_bytes=section.end, dropped_bytes=size - section.end,
                indexed_units=section.indexed_units, scanned_units=section.scanned_units, stop=stop)
            if whole:
                raise Discard        # nothing to repair: no copy is written
            _write_end(out, section, target_path.name)
    return report


def _read_header(bag, path: Path) -> _DataSection:
    if bag.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
        raise InputError(str(path), "", "not an MCAP file (bad magic)")
    head = bag.read(RECORD_HEADER.size)
    opcode, length = RECORD_HEADER.unpack(head) if len(head) == RECORD_HEADER.size else (None, 0)
    body = bag.read(length) if opcode == Opcode.HEADER else b""
    try:
        if len(body) != length or opcode != Opcode.HEADER:
            raise BadRecord("no whole header record")
        header = parse_body(Header, body)
    except BadRecord:
        raise InputError(str(path), "", "cut short before its MCAP header: nothing recorded") from None
    return _DataSection(end=len(MCAP_MAGIC) + RECORD_HEADER.size + length, header=header)


def _read_at(bag, offset: int, length: int) -> bytes:
    bag.seek(offset)
    return bag.read(length)


def _copy_indexed(bag, size: int, units: list[IndexedUnit], section: _DataSection, out) -> None:
    """Copy the units the index names while each is where it says and has its CRC."""
    for unit in units:
        if unit.offset != section.end or unit.offset + unit.length > size:
            return
        data = _read_at(bag, unit.offset, unit.length)
        if zlib.crc32(data) != unit.crc:
            return
        try:
            if unit.chunk_index is not None:
                chunk = chunk_unit(data, unit.offset)
                if chunk.index != unit.chunk_index:
                    return
                section.add_definitions(unit.schemas + unit.channels)
                section.add_chunk(chunk)
            elif unit.metadata_index is not None:
                section.add_metadata(unit.metadata_index, _metadata(data))
            else:
                return
        except BadRecord:
            return
        section.indexed_units += 1
        out.write(data)


def _metadata(data: bytes) -> Metadata:
    """A whole metadata record; BadRecord for a zeroed or garbled one (no NUL is ever written)."""
    records = list(split_records(data))
    if len(records) != 1 or records[0][0] != Opcode.METADATA or records[0][1] + records[0][2] != len(data):
        raise BadRecord("not one metadata record")
    record = parse_body(Metadata, data[RECORD_HEADER.size:])
    texts = [record.name, *record.metadata, *record.metadata.values()]
    if not record.name or any("\0" in text for text in texts):
        raise BadRecord("metadata record with empty name or NUL characters")
    return record


def _scan(bag, size: int, section: _DataSection, out) -> tuple[str, bool]:
    """Copy the complete units from ``section.end`` on; return why the data ends and whether the
    file was a whole MCAP file."""
    while True:
        offset = section.end
        head = _read_at(bag, offset, RECORD_HEADER.size)
        if len(head) < RECORD_HEADER.size:
            return (f"the file ends at byte {size}" if offset == size
                    else f"the file ends inside a record header at byte {offset}"), False
        opcode, length = RECORD_HEADER.unpack(head)
        if length > size - offset - RECORD_HEADER.size:
            return f"the file ends inside a record (opcode 0x{opcode:02x}) at byte {offset}", False
        if opcode == Opcode.DATA_END:
            return _after_data_end(bag, size, offset)
        data = head + bag.read(length)
        try:
            if opcode == Opcode.CHUNK:
                data += _message_index_run(bag, size)
                unit, definitions = _checked_chunk(data, offset, section)
                section.add_definitions(definitions)
                section.add_chunk(unit)
            elif opcode == Opcode.METADATA:
                record = _metadata(data)
                section.add_metadata(MetadataIndex(offset, len(data), record.name), record)
            elif opcode in (Opcode.SCHEMA, Opcode.CHANNEL):
                record_type = Schema if opcode == Opcode.SCHEMA else Channel
                section.add_definitions([parse_body(record_type, data[RECORD_HEADER.size:])])
                section.end = offset + len(data)
            else:
                return f"a record this repair does not copy (opcode 0x{opcode:02x}) at byte {offset}", False
        except BadRecord as exc:
            return f"a damaged record (opcode 0x{opcode:02x}) at byte {offset}: {exc}", False
        section.scanned_units += 1
        out.write(data)


def _message_index_run(bag, size: int) -> bytes:
    """The whole message-index records that follow the chunk just read."""
    run = b""
    while True:
        start = bag.tell()
        head = bag.read(RECORD_HEADER.size)
        if len(head) < RECORD_HEADER.size:
            return run
        opcode, length = RECORD_HEADER.unpack(head)
        if opcode != Opcode.MESSAGE_INDEX or length > size - start - RECORD_HEADER.size:
            return run
        run += head + bag.read(length)


def _checked_chunk(data: bytes, offset: int, section: _DataSection) -> tuple[ChunkUnit, list]:
    """The chunk at the start of ``data`` with its message indexes, checked against its content:
    CRC, every message on a defined channel, one message index per channel listing exactly its
    messages. BadRecord otherwise (a chunk cut inside its message indexes among them)."""
    unit = chunk_unit(data, offset)
    chunk = parse_body(Chunk, data[RECORD_HEADER.size:unit.index.chunk_length])
    contents = chunk_contents(chunk)
    definitions: list = []
    expected: dict[int, list[tuple[int, int]]] = {}
    end = 0
    for opcode, body, length in split_records(contents):
        start = body - RECORD_HEADER.size
        if opcode == Opcode.SCHEMA:
            definitions.append(parse_body(Schema, contents[body:body + length]))
        elif opcode == Opcode.CHANNEL:
            definitions.append(parse_body(Channel, contents[body:body + length]))
        elif opcode == Opcode.MESSAGE:
            message = parse_body(Message, contents[body:body + length], length)
            known = section.channels.keys() | {d.id for d in definitions if isinstance(d, Channel)}
            if message.channel_id not in known:
                raise BadRecord(f"message on undefined channel {message.channel_id}")
            expected.setdefault(message.channel_id, []).append((message.log_time, start))
        end = body + length
    if end != len(contents):
        raise BadRecord("chunk records do not fill the chunk")
    found = {index.channel_id: index.records for index in unit.message_indexes}
    if found != expected:
        raise BadRecord("message indexes missing or not matching the chunk")
    return unit, definitions


def _after_data_end(bag, size: int, offset: int) -> tuple[str, bool]:
    """At the data end: the file is whole if its summary records end in a footer and the magic."""
    position = offset
    while position + RECORD_HEADER.size <= size:
        opcode, length = RECORD_HEADER.unpack(_read_at(bag, position, RECORD_HEADER.size))
        position += RECORD_HEADER.size + length
        if opcode == Opcode.FOOTER:
            whole = position + len(MCAP_MAGIC) == size and _read_at(bag, position, 8) == MCAP_MAGIC
            return (f"the data section ends at byte {offset}; "
                    + ("the file is whole" if whole else "other bytes follow the footer")), whole
    return f"the data section ends at byte {offset}; its summary is cut", False


def _write_end(out, section: _DataSection, file_name: str) -> None:
    """The rosbag2 record (if missing), the data end, the summary, the footer and the magic."""
    if section.header.profile == PROFILE and ROSBAG2_METADATA_NAME not in {
            index.name for index in section.metadata_indexes}:
        record = record_bytes(Metadata(ROSBAG2_METADATA_NAME, {
            "serialized_metadata": bag_metadata_yaml(_bag_summary(section, file_name))}))
        section.metadata_indexes.append(MetadataIndex(out.tell(), len(record), ROSBAG2_METADATA_NAME))
        out.write(record)
    out.write(record_bytes(DataEnd(out.crc)))
    summary_start = out.tell()
    groups = [
        (Opcode.SCHEMA, [section.schemas[k] for k in sorted(section.schemas)]),
        (Opcode.CHANNEL, [section.channels[k] for k in sorted(section.channels)]),
        (Opcode.STATISTICS, [_statistics(section)]),
        (Opcode.CHUNK_INDEX, section.chunk_indexes),
        (Opcode.METADATA_INDEX, section.metadata_indexes),
    ]
    summary = b""
    offsets = []
    for opcode, records in groups:
        if records:
            group = record_bytes(*records)
            offsets.append(SummaryOffset(opcode, summary_start + len(summary), len(group)))
            summary += group
    summary_offset_start = summary_start + len(summary)
    summary += record_bytes(*offsets)
    footer_start = RECORD_HEADER.pack(Opcode.FOOTER, 20) + summary_start.to_bytes(8, "little") \
        + summary_offset_start.to_bytes(8, "little")
    out.write(summary)
    out.write(record_bytes(Footer(summary_start, summary_offset_start,
                                  zlib.crc32(footer_start, zlib.crc32(summary)))))
    out.write(MCAP_MAGIC)


def _statistics(section: _DataSection) -> Statistics:
    with_messages = [index for index in section.chunk_indexes if index.message_index_offsets]
    return Statistics(
        attachment_count=0,
        channel_count=len(section.channels),
        channel_message_counts=dict(sorted(section.message_counts.items())),
        chunk_count=len(section.chunk_indexes),
        message_count=sum(section.message_counts.values()),
        message_end_time=max((index.message_end_time for index in with_messages), default=0),
        message_start_time=min((index.message_start_time for index in with_messages), default=0),
        metadata_count=len(section.metadata_indexes),
        schema_count=len(section.schemas),
    )


def _bag_summary(section: _DataSection, file_name: str) -> BagSummary:
    """What the writer's close would have put in the rosbag2 record, for the data kept."""
    statistics = _statistics(section)
    topics = []
    for channel_id in sorted(section.channels):
        channel = section.channels[channel_id]
        schema = section.schemas.get(channel.schema_id)
        try:
            offers = parse_qos_profiles_yaml(channel.metadata.get("offered_qos_profiles", ""))
        except ValueError:
            offers = []
        topics.append(TopicSummary(
            name=channel.topic, type=schema.name if schema else "", qos_profiles=offers,
            type_hash=channel.metadata.get("topic_type_hash", ""),
            message_count=section.message_counts.get(channel_id, 0),
            serialization_format=channel.message_encoding))
    return BagSummary(
        file_name=file_name, starting_time_ns=statistics.message_start_time,
        duration_ns=statistics.message_end_time - statistics.message_start_time,
        message_count=statistics.message_count, topics=topics)


class _Tracked:
    """A stream that counts the offset and the CRC-32 of everything written to it."""

    def __init__(self, stream) -> None:
        self._stream = stream
        self._offset = 0
        self.crc = 0

    def write(self, data: bytes) -> None:
        self._stream.write(data)
        self._offset += len(data)
        self.crc = zlib.crc32(data, self.crc)

    def tell(self) -> int:
        return self._offset
