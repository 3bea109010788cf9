"""The index a bag writer keeps beside its bag while recording: ``<bag>.index``.

After every chunk (with its message indexes) or metadata record it hands to the operating system,
the writer appends to this file the summary records that unit will need in the bag's summary: the
schemas and channels the chunk defines, its ChunkIndex or the MetadataIndex, then a ``UNIT`` record
(private opcode 0x80: offset, length and CRC-32 of the unit's bytes in the bag). A bag cut short by
a crash is then repaired by copying the units the index names, each checked by its CRC, and writing
these records as its summary: no chunk is decompressed or parsed. The file is removed when the bag
is closed; a repair without it scans the bag instead (``social_foraging.bag.repair``).

Layout: the 8 bytes ``INDEX_MAGIC``, then MCAP-framed records (opcode, u64 length, body). A file cut
anywhere is read up to its last whole unit.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from pathlib import Path

from mcap.opcode import Opcode
from mcap.records import Channel, ChunkIndex, McapRecord, MetadataIndex, Schema

from social_foraging.bag.mcap_records import BadRecord, parse_body, record_bytes, split_records

INDEX_MAGIC = b"\x89SFIDX1\n"
INDEX_SUFFIX = ".index"
UNIT_OPCODE = 0x80
_UNIT = struct.Struct("<QQI")
_RECORD_TYPES = {Opcode.SCHEMA: Schema, Opcode.CHANNEL: Channel, Opcode.CHUNK_INDEX: ChunkIndex,
                 Opcode.METADATA_INDEX: MetadataIndex}


def index_path(bag_path: Path) -> Path:
    """Where the index of ``bag_path`` is kept while it is written."""
    return bag_path.with_name(bag_path.name + INDEX_SUFFIX)


@dataclass
class IndexedUnit:
    """One unit of the bag as the index names it: a chunk (with its schemas and channels) or a
    metadata record, at ``offset`` for ``length`` bytes whose CRC-32 is ``crc``."""

    offset: int
    length: int
    crc: int
    schemas: list[Schema] = field(default_factory=list)
    channels: list[Channel] = field(default_factory=list)
    chunk_index: ChunkIndex | None = None
    metadata_index: MetadataIndex | None = None


class BagIndexWriter:
    """Appends the index entries of one bag; each entry is a single unbuffered write."""

    def __init__(self, path: Path) -> None:
        self.path = path
        # A leftover index of a bag that no longer exists describes nothing: start it anew.
        self._file = open(path, "wb", buffering=0)  # noqa: SIM115 - closed in remove()
        self._file.write(INDEX_MAGIC)

    def add_chunk(self, schemas: list[Schema], channels: list[Channel], index: ChunkIndex,
                  crc: int) -> None:
        """Index a chunk written at ``index.chunk_start_offset`` with its message indexes."""
        length = index.chunk_length + index.message_index_length
        self._append([*schemas, *channels, index], index.chunk_start_offset, length, crc)

    def add_metadata(self, index: MetadataIndex, crc: int) -> None:
        """Index a metadata record."""
        self._append([index], index.offset, index.length, crc)

    def _append(self, records: list[McapRecord], offset: int, length: int, crc: int) -> None:
        unit = _UNIT.pack(offset, length, crc)
        self._file.write(record_bytes(*records) + struct.pack("<BQ", UNIT_OPCODE, len(unit)) + unit)

    def remove(self) -> None:
        """Close and delete the index (the bag has its own summary now)."""
        self._file.close()
        self.path.unlink(missing_ok=True)


def read_index(path: Path) -> list[IndexedUnit]:
    """The whole units of an index file, in file order; [] if it is missing or not an index."""
    try:
        data = path.read_bytes()
    except OSError:
        return []
    if not data.startswith(INDEX_MAGIC):
        return []
    units: list[IndexedUnit] = []
    pending: list[McapRecord] = []
    for opcode, body, length in split_records(data, len(INDEX_MAGIC)):
        try:
            if opcode == UNIT_OPCODE:
                if length != _UNIT.size:
                    break
                units.append(_unit(pending, *_UNIT.unpack_from(data, body)))
                pending = []
            elif opcode in _RECORD_TYPES:
                pending.append(parse_body(_RECORD_TYPES[opcode], data[body:body + length]))
            else:
                break
        except BadRecord:
            break
    return units


def _unit(records: list[McapRecord], offset: int, length: int, crc: int) -> IndexedUnit:
    unit = IndexedUnit(offset, length, crc)
    for record in records:
        if isinstance(record, Schema):
            unit.schemas.append(record)
        elif isinstance(record, Channel):
            unit.channels.append(record)
        elif isinstance(record, ChunkIndex):
            unit.chunk_index = record
        else:
            unit.metadata_index = record
    return unit
