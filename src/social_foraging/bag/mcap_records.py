"""Strict parsing of single MCAP records from bytes, shared by the bag index and the repair.

The ``mcap`` package reads records from a stream and lets a short read pass unnoticed; a bag cut
by a crash or a zeroed tail needs the opposite: a record counts only if its body is exactly as long
as its header says and every field fits in it.
"""

from __future__ import annotations

import io
import struct
import zlib
from dataclasses import dataclass

from mcap.data_stream import ReadDataStream, RecordBuilder
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import Chunk, ChunkIndex, McapRecord, MessageIndex
from mcap.stream_reader import get_chunk_data_stream

RECORD_HEADER = struct.Struct("<BQ")


class BadRecord(ValueError):
    """A record whose body does not parse to exactly its stated length."""


class _ExactStream(ReadDataStream):
    """A ReadDataStream that refuses a short read instead of returning fewer bytes."""

    def read(self, length: int) -> bytes:
        data = super().read(length)
        if len(data) != length:
            raise BadRecord(f"field of {length} bytes runs past the record")
        return data


def parse_body(record_type, body: bytes, *args):
    """``record_type.read`` on exactly ``body``; BadRecord if it is shorter or longer than that."""
    stream = _ExactStream(io.BytesIO(body))
    try:
        record = record_type.read(stream, *args)
    except (McapError, struct.error, UnicodeDecodeError) as exc:
        raise BadRecord(str(exc)) from None
    if stream.count != len(body):
        raise BadRecord(f"{len(body) - stream.count} bytes left over")
    return record


def split_records(data: bytes, start: int = 0):
    """(opcode, body offset, body length) of each whole record of ``data`` from ``start``.

    Stops at the first record whose stated length runs past the end of ``data``.
    """
    offset = start
    while offset + RECORD_HEADER.size <= len(data):
        opcode, length = RECORD_HEADER.unpack_from(data, offset)
        body = offset + RECORD_HEADER.size
        if length > len(data) - body:
            return
        yield opcode, body, length
        offset = body + length


def record_bytes(*records: McapRecord) -> bytes:
    """The records serialized back to back."""
    builder = RecordBuilder()
    for record in records:
        record.write(builder)
    return builder.end()


def chunk_contents(chunk: Chunk) -> bytes:
    """The chunk's uncompressed records; BadRecord if they do not decompress or fail the CRC."""
    try:
        stream, length = get_chunk_data_stream(chunk, validate_crc=True)
        return stream.read(length)
    except (McapError, ValueError, RuntimeError, EOFError) as exc:
        raise BadRecord(f"chunk data: {exc}") from None


@dataclass(frozen=True)
class ChunkUnit:
    """A chunk and the message-index records written right after it, as found in the file."""

    index: ChunkIndex
    message_counts: dict[int, int]  # channel id -> messages of the chunk
    message_indexes: list[MessageIndex]
    crc: int  # of the unit's bytes: the chunk record and its message indexes


def chunk_unit(data: bytes, offset: int) -> ChunkUnit:
    """The chunk record at the start of ``data`` (at ``offset`` in its file) and the message indexes
    that follow it in ``data``; the chunk's data is not decompressed. BadRecord if it is no chunk.

    One implementation for the writer (on the bytes it just wrote) and the repair (on bytes read
    back), so both describe a chunk by the same ChunkIndex.
    """
    records = split_records(data)
    first = next(records, None)
    if first is None or first[0] != Opcode.CHUNK:
        raise BadRecord("no whole chunk record")
    _, body, length = first
    chunk = parse_body(Chunk, data[body:body + length])
    chunk_length = RECORD_HEADER.size + length
    offsets: dict[int, int] = {}
    indexes: list[MessageIndex] = []
    end = chunk_length
    for opcode, body, length in records:
        if opcode != Opcode.MESSAGE_INDEX:
            break
        index = parse_body(MessageIndex, data[body:body + length])
        offsets[index.channel_id] = offset + end
        indexes.append(index)
        end = body + length
    return ChunkUnit(
        index=ChunkIndex(
            message_start_time=chunk.message_start_time,
            message_end_time=chunk.message_end_time,
            chunk_start_offset=offset,
            chunk_length=chunk_length,
            message_index_offsets=offsets,
            message_index_length=end - chunk_length,
            compression=chunk.compression,
            compressed_size=len(chunk.data),
            uncompressed_size=chunk.uncompressed_size,
        ),
        message_counts={index.channel_id: len(index.records) for index in indexes},
        message_indexes=indexes,
        crc=zlib.crc32(data[:end]),
    )
