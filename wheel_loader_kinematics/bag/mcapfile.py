"""
Record-by-record reading of MCAP files, complete or not (reindex and replay).

An MCAP file (https://mcap.dev/spec) is the magic, then records (opcode u8,
length u64, body); a complete file ends with a Footer record and the magic
again. A recording cut short (a killed recorder) has no summary, no footer,
and may end inside a record. :func:`scan` reads the data section in file
order, takes every complete Schema, Channel and Message record (also inside
Chunk records, uncompressed or zstd), and stops where the data stops making
sense: it says where that is and why. Inside an uncompressed chunk that was
cut short, the complete message records before the cut are kept too.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
import struct
from typing import NamedTuple

__all__ = ['Channel', 'McapError', 'MAGIC', 'Message', 'Scan', 'Schema', 'scan', 'is_complete']

MAGIC = b'\x89MCAP0\r\n'

_OP_HEADER, _OP_FOOTER, _OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK = 1, 2, 3, 4, 5, 6
_OP_DATA_END = 0x0F
_KNOWN_OPS = frozenset(range(0x01, 0x10))
_U16 = struct.Struct('<H')
_U32 = struct.Struct('<I')
_U64 = struct.Struct('<Q')
_RECORD = struct.Struct('<BQ')
_CHUNK = struct.Struct('<QQQI')


class McapError(ValueError):
    """Bytes that are not an MCAP file."""


@dataclass(frozen=True)
class Schema:
    """A Schema record: id, type name, encoding (ros2msg, ros2idl), definition text."""

    id: int  # noqa: A003 - the MCAP field name
    name: str
    encoding: str
    data: bytes


@dataclass(frozen=True)
class Channel:
    """A Channel record: id, schema id, topic, message encoding (cdr), metadata."""

    id: int  # noqa: A003 - the MCAP field name
    schema_id: int
    topic: str
    message_encoding: str
    metadata: dict[str, str]


class Message(NamedTuple):
    """A Message record: channel id, log time (ns) and the message bytes."""

    channel_id: int
    log_time: int
    data: bytes


@dataclass
class Scan:
    """What :func:`scan` found, in file order."""

    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    messages: list[Message] = field(default_factory=list)
    #: The data section ended properly (DataEnd record or footer reached).
    finished: bool = False
    #: Offset just after the last record read completely.
    end: int = 0
    #: Why the scan stopped early ('' if it did not).
    damage: str = ''
    #: Messages kept from a cut-short uncompressed chunk.
    from_partial_chunk: int = 0
    #: Which topics to keep the messages of (None: all).
    keep: Callable[[str], bool] | None = None
    #: Channels whose messages are skipped (topics ``keep`` refuses).
    skipped: set[int] = field(default_factory=set)


def is_complete(data: bytes) -> bool:
    """Tell whether the bytes end with an MCAP footer and the closing magic."""
    return (len(data) >= 2 * len(MAGIC) + 29 and data.startswith(MAGIC)
            and data.endswith(MAGIC) and data[-8 - 29] == _OP_FOOTER)


def _string(body: bytes, pos: int) -> tuple[str, int]:
    (size,) = _U32.unpack_from(body, pos)
    end = pos + 4 + size
    if end > len(body):
        raise struct.error('string beyond the record')
    return body[pos + 4:end].decode('utf-8'), end


def _schema(body: bytes) -> Schema:
    (sid,) = _U16.unpack_from(body, 0)
    name, pos = _string(body, 2)
    encoding, pos = _string(body, pos)
    (size,) = _U32.unpack_from(body, pos)
    if pos + 4 + size > len(body):
        raise struct.error('schema data beyond the record')
    return Schema(sid, name, encoding, bytes(body[pos + 4:pos + 4 + size]))


def _channel(body: bytes) -> Channel:
    cid, schema_id = struct.unpack_from('<HH', body, 0)
    topic, pos = _string(body, 4)
    encoding, pos = _string(body, pos)
    (size,) = _U32.unpack_from(body, pos)
    pos += 4
    end = pos + size
    metadata = {}
    while pos < end:
        key, pos = _string(body, pos)
        value, pos = _string(body, pos)
        metadata[key] = value
    return Channel(cid, schema_id, topic, encoding, metadata)


def _decompress(compression: str, data: bytes, size: int) -> bytes:
    if compression == '':
        return data
    if compression == 'zstd':
        try:
            from compression import zstd  # Python >= 3.14
        except ImportError:
            from backports import zstd  # what rosbags installs before 3.14
        return zstd.decompress(data)
    if compression == 'lz4':
        try:
            import lz4.frame
        except ImportError:
            raise McapError('lz4-compressed chunk (the lz4 package is not installed)') from None
        return lz4.frame.decompress(data)
    raise McapError(f'unknown chunk compression {compression!r}')


def _records(result: Scan, data: bytes, pos: int, end: int, in_chunk: bool) -> tuple[int, str]:
    """Read records from ``pos`` to ``end``; return where reading stopped and why."""
    messages, channels, skipped = result.messages, result.channels, result.skipped
    unpack_record, unpack_u16, unpack_u64 = _RECORD.unpack_from, _U16.unpack_from, \
        _U64.unpack_from
    make = tuple.__new__
    while pos < end:
        if pos + 9 > end:
            return pos, f'{end - pos} bytes of an incomplete record header'
        op, length = unpack_record(data, pos)
        body_start = pos + 9
        body_end = body_start + length
        if op not in _KNOWN_OPS:
            return pos, f'unknown record opcode 0x{op:02x} at offset {pos}'
        if body_end > end:
            if op == _OP_CHUNK and not in_chunk:
                _partial_chunk(result, data, body_start, end)
            return pos, (f'a record (opcode 0x{op:02x}) of {length} bytes cut short after '
                         f'{end - body_start}')
        try:
            if op == _OP_MESSAGE:
                if body_end - body_start < 22:
                    raise struct.error('message record shorter than its header')
                (channel_id,) = unpack_u16(data, body_start)
                if channel_id in skipped:
                    pass
                elif channel_id in channels:
                    messages.append(make(Message, (channel_id,
                                                   unpack_u64(data, body_start + 6)[0],
                                                   data[body_start + 22:body_end])))
                else:
                    return pos, f'a message on unknown channel {channel_id} at offset {pos}'
            elif op == _OP_CHUNK and not in_chunk:
                _chunk(result, data[body_start:body_end])
            elif op == _OP_SCHEMA:
                schema = _schema(data[body_start:body_end])
                result.schemas[schema.id] = schema
            elif op == _OP_CHANNEL:
                channel = _channel(data[body_start:body_end])
                result.channels[channel.id] = channel
                if result.keep is not None and not result.keep(channel.topic):
                    result.skipped.add(channel.id)
            elif op in (_OP_DATA_END, _OP_FOOTER) and not in_chunk:
                result.finished = True
                return body_end, ''
        except (struct.error, UnicodeDecodeError) as exc:
            return pos, f'a malformed record (opcode 0x{op:02x}) at offset {pos}: {exc}'
        pos = body_end
        if not in_chunk:
            result.end = pos
    return pos, ''


def _chunk(result: Scan, body: bytes) -> None:
    _, _, size, _ = _CHUNK.unpack_from(body, 0)
    compression, pos = _string(body, 28)
    (length,) = _U64.unpack_from(body, pos)
    pos += 8
    if pos + length > len(body):
        raise struct.error('chunk records beyond the record')
    records = _decompress(compression, body[pos:pos + length], size)
    stop, why = _records(result, records, 0, len(records), True)
    if why:
        raise struct.error(f'inside a chunk: {why}')


def _partial_chunk(result: Scan, data: bytes, start: int, end: int) -> None:
    """Keep the complete records of an uncompressed chunk the file ends inside."""
    try:
        compression, pos = _string(data[start:end], 28)
        if compression != '':
            return
        records = start + pos + 8
        before = len(result.messages)
        _records(result, data, records, end, True)
        result.from_partial_chunk = len(result.messages) - before
    except struct.error:
        return


def scan(data: bytes, keep: Callable[[str], bool] | None = None) -> Scan:
    """
    Read an MCAP file's data section record by record, complete or cut short.

    ``keep(topic)`` chooses the topics whose messages are returned (default all).
    Raises McapError if the bytes do not start with the MCAP magic (an empty file is
    an empty scan: a recording killed before anything reached the disk).
    """
    result = Scan(keep=keep)
    if len(data) == 0:
        result.damage = 'empty file'
        return result
    if not data.startswith(MAGIC[:len(data)]) or len(data) < len(MAGIC):
        if data.startswith(MAGIC[:len(data)]):
            result.damage = f'{len(data)} bytes of the magic only'
            return result
        raise McapError('not an MCAP file (no MCAP magic at the start)')
    result.end = len(MAGIC)
    _, result.damage = _records(result, data, len(MAGIC), len(data), False)
    if not result.finished and not result.damage:
        result.damage = 'no DataEnd record or footer (the recording was not finished)'
    return result
