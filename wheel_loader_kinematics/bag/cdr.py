"""
Fast readers of the node's recorded outputs from their CDR bytes (for offline replay).

Offline replay compares every recorded tick, so decoding the outputs is most of
its reading time: rclpy builds a full message object (a KeyValue per
diagnostics entry), rosbags runs generic Python. These readers take only what
the comparison needs, straight from the little-endian CDR bytes (4-byte
encapsulation header, then fields aligned to their size relative to its end):

* :func:`joint_state`: stamp, frame_id, names, positions, velocities;
* :func:`joint_trajectory`: stamp and the points' accelerations;
* :func:`diagnostic_array`: stamp and, per status, name and key-value pairs.

Inputs are not read here: replay gives those to the Solver as rclpy messages,
exactly as the node receives them. Bytes these readers cannot take (big-endian
encapsulation, truncated data) raise CdrError; the caller falls back to rclpy.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import struct
from typing import Any

__all__ = ['Block', 'CdrError', 'diagnostic_array', 'diagnostic_values', 'joint_state',
           'joint_state_block', 'joint_trajectory', 'joint_trajectory_block', 'Stamped']

_U32 = struct.Struct('<I')
_STAMP = struct.Struct('<iI')


class CdrError(ValueError):
    """Bytes that are not the expected little-endian CDR message."""


@dataclass
class Stamped:
    """What a reader returns: header stamp (ns), frame_id and the fields read."""

    stamp: int
    frame_id: str
    fields: dict


class _Reader:
    """A position in CDR bytes; offsets align relative to the encapsulation's end."""

    __slots__ = ('data', 'pos')

    def __init__(self, data: bytes) -> None:
        if len(data) < 4 or data[0:2] != b'\x00\x01':
            raise CdrError('not little-endian CDR')
        self.data = data
        self.pos = 4

    def align(self, size: int) -> None:
        rest = (self.pos - 4) % size
        if rest:
            self.pos += size - rest

    def u32(self) -> int:
        self.align(4)
        (value,) = _U32.unpack_from(self.data, self.pos)
        self.pos += 4
        return value

    def string(self) -> str:
        size = self.u32()
        end = self.pos + size
        if size == 0 or end > len(self.data) or self.data[end - 1] != 0:
            raise CdrError('bad string')
        text = self.data[self.pos:end - 1].decode('utf-8')
        self.pos = end
        return text

    def strings(self) -> list[str]:
        return [self.string() for _ in range(self.u32())]

    def doubles(self) -> list[float]:
        count = self.u32()
        if count == 0:
            return []
        self.align(8)
        values = list(struct.unpack_from(f'<{count}d', self.data, self.pos))
        self.pos += 8 * count
        return values

    def header(self) -> tuple[int, str]:
        self.align(4)
        sec, nanosec = _STAMP.unpack_from(self.data, self.pos)
        self.pos += 8
        return sec * 1_000_000_000 + nanosec, self.string()

    def done(self) -> None:
        if self.pos > len(self.data):
            raise CdrError('truncated message')


def _pairs(r: _Reader, count: int) -> dict[str, str]:
    """Read ``count`` KeyValue pairs (the inner loop of diagnostics, kept tight)."""
    data, pos, unpack, values = r.data, r.pos, _U32.unpack_from, {}
    strings = []
    for _ in range(2 * count):
        pos += -(pos - 4) % 4
        (size,) = unpack(data, pos)
        end = pos + 4 + size
        if size == 0 or data[end - 1] != 0:
            raise CdrError('bad string')
        strings.append(data[pos + 4:end - 1])
        pos = end
    r.pos = pos
    for i in range(0, 2 * count, 2):
        values[strings[i].decode('utf-8')] = strings[i + 1].decode('utf-8')
    return values


def _read(data: bytes, body: object) -> Stamped:
    try:
        reader = _Reader(data)
        stamp, frame_id = reader.header()
        fields = body(reader)
        reader.done()
    except (struct.error, UnicodeDecodeError, IndexError) as exc:
        raise CdrError(str(exc)) from None
    return Stamped(stamp, frame_id, fields)


def joint_state(data: bytes) -> Stamped:
    """Read a sensor_msgs/JointState: fields name, position, velocity (effort skipped)."""
    def body(r: _Reader) -> dict:
        return {'name': r.strings(), 'position': r.doubles(), 'velocity': r.doubles()}
    return _read(data, body)


def joint_trajectory(data: bytes) -> Stamped:
    """Read a trajectory_msgs/JointTrajectory: fields joint_names, accelerations per point."""
    def body(r: _Reader) -> dict:
        names = r.strings()
        accelerations = []
        for _ in range(r.u32()):
            r.doubles()  # positions
            r.doubles()  # velocities
            accelerations.append(r.doubles())
            r.doubles()  # effort
            r.align(4)
            r.pos += 8  # time_from_start
        return {'joint_names': names, 'accelerations': accelerations}
    return _read(data, body)


def diagnostic_array(data: bytes) -> Stamped:
    """Read a diagnostic_msgs/DiagnosticArray: field status, a list of (name, values)."""
    def body(r: _Reader) -> dict:
        status = []
        for _ in range(r.u32()):
            r.pos += 1  # level (octet)
            name = r.string()
            r.string()  # message
            r.string()  # hardware_id
            status.append((name, _pairs(r, r.u32())))
        return {'status': status}
    return _read(data, body)


# ----------------------------------------------------------------------------
# Many messages of one layout at once (numpy): the node's outputs of a run have
# the same names, frame and array sizes in every message, so only the stamps
# and the doubles differ between them.

@dataclass
class Block:
    """Messages of one layout: stamps (ns), frame_id, names, the double arrays per message."""

    stamps: list[int]
    frame_id: str
    names: list[str]
    #: One (messages x values) float64 array per double array of the layout.
    arrays: list[Any]


def _layout_doubles(r: _Reader) -> tuple[int, int]:
    """Skip a float64[] at the reader; return (offset, count) of its values."""
    count = r.u32()
    if count:
        r.align(8)
    offset = r.pos
    r.pos += 8 * count
    return offset, count


def _joint_state_layout(r: _Reader) -> tuple[list[str], list[tuple[int, int]], list[range]]:
    names = r.strings()
    return names, [_layout_doubles(r) for _ in range(3)], []


def _joint_trajectory_layout(r: _Reader) -> tuple[list[str], list[tuple[int, int]],
                                                  list[range]]:
    names = r.strings()
    if r.u32() != 1:
        raise CdrError('not one trajectory point')
    arrays = [_layout_doubles(r) for _ in range(4)]
    r.align(4)
    free = [range(r.pos, r.pos + 8)]  # time_from_start
    r.pos += 8
    return names, arrays, free


def _block(datas: Sequence[bytes], layout: Any) -> Block:
    import numpy as np

    if not datas:
        raise CdrError('no messages')
    first = datas[0]
    try:
        r = _Reader(first)
        _, frame_id = r.header()
        names, arrays, free = layout(r)
    except (struct.error, UnicodeDecodeError, IndexError) as exc:
        raise CdrError(str(exc)) from None
    size = len(first)
    if r.pos != size or any(len(d) != size for d in datas):
        raise CdrError('messages of different layouts')
    rows = np.frombuffer(b''.join(datas), dtype=np.uint8).reshape(len(datas), size)
    fixed = np.ones(size, dtype=bool)
    fixed[4:12] = False  # stamp
    for offset, count in arrays:
        fixed[offset:offset + 8 * count] = False
    for span in free:
        fixed[span.start:span.stop] = False
    if not (rows[:, fixed] == rows[0, fixed]).all():
        raise CdrError('messages of different layouts')
    sec = rows[:, 4:8].copy().view('<i4')[:, 0].astype(np.int64)
    nanosec = rows[:, 8:12].copy().view('<u4')[:, 0].astype(np.int64)
    values = [rows[:, offset:offset + 8 * count].copy().view('<f8')
              for offset, count in arrays]
    return Block((sec * 1_000_000_000 + nanosec).tolist(), frame_id, names, values)


def joint_state_block(datas: Sequence[bytes]) -> Block:
    """Read JointStates of one layout: arrays position, velocity, effort (CdrError if not)."""
    return _block(datas, _joint_state_layout)


def joint_trajectory_block(datas: Sequence[bytes]) -> Block:
    """Read one-point JointTrajectories of one layout: the point's four arrays."""
    return _block(datas, _joint_trajectory_layout)


_PATTERNS: dict[tuple[str, ...], list[tuple[str, bytes]]] = {}


def _key_patterns(keys: Sequence[str]) -> list[tuple[str, bytes]]:
    """CDR strings of the keys (length, bytes, NUL), cached per key tuple."""
    found = _PATTERNS.get(tuple(keys))
    if found is None:
        found = [(k, _U32.pack(len(k.encode()) + 1) + k.encode() + b'\x00') for k in keys]
        _PATTERNS[tuple(keys)] = found
    return found


#: The node's first five diagnostics keys, each value printed with '%.6e' (12 characters
#: for exponents of two digits): a fixed layout, read with one struct when it holds.
#: Per pair: key (length, bytes, NUL), padding, value length, value, NUL, padding.
_FIXED_KEYS = ('e_loop1', 'e_loop2', 'e_loop3', 'e_total', 'tolerance')
_FIXED = struct.Struct('<' + '12s4s12s1s3x' * 4 + '14s2x4s12s1s3x')
_FIXED_LAYOUT = (tuple(_U32.pack(len(k) + 1) + k.encode() + b'\x00' for k in _FIXED_KEYS),
                 ((13).to_bytes(4, 'little'),) * 5, (b'\x00',) * 5)


def _fixed_values(data: bytes, at: int) -> list[str] | None:
    """Read the five fixed-layout pairs at ``at``; None if the layout does not hold."""
    try:
        fields = _FIXED.unpack_from(data, at)
    except struct.error:
        return None
    if (fields[0::4], fields[1::4], fields[3::4]) != _FIXED_LAYOUT:
        return None
    return [v.decode('ascii') for v in fields[2::4]]


def _skip_string(data: bytes, pos: int) -> int:
    """Return the offset after the CDR string at ``pos`` (aligned to 4 first)."""
    pos += -(pos - 4) % 4
    (size,) = _U32.unpack_from(data, pos)
    if size == 0:
        raise CdrError('bad string')
    return pos + 4 + size


def diagnostic_values(data: bytes, name: str,
                      keys: Sequence[str]) -> tuple[int, dict[str, str] | None]:
    """
    Return the stamp and the ``keys`` of the status called ``name`` of a DiagnosticArray.

    Looks the keys up by their CDR strings (each after the one before, in the
    order given) instead of reading every pair; falls back to
    :func:`diagnostic_array` when the array does not have exactly that one status
    or a key is not found where a key can be. The values are None if no status
    has the name.
    """
    unpack = _U32.unpack_from
    try:
        if data[0:2] != b'\x00\x01':
            raise CdrError('not little-endian CDR')
        sec, nanosec = _STAMP.unpack_from(data, 4)
        stamp = sec * 1_000_000_000 + nanosec
        pos = _skip_string(data, 12)  # frame_id
        pos += -(pos - 4) % 4
        (count,) = unpack(data, pos)
        if count == 1:
            pos += 5  # count, level
            pos += -(pos - 4) % 4
            (size,) = unpack(data, pos)
            raw = name.encode('utf-8')
            if size != len(raw) + 1 or data[pos + 4:pos + 3 + size] != raw:
                return stamp, None
            pos = _skip_string(data, _skip_string(data, pos + 4 + size))  # message, hw id
            values = {}
            start = pos
            find = data.find
            patterns = _key_patterns(keys)
            if tuple(keys[:5]) == _FIXED_KEYS:
                at = find(patterns[0][1], pos)
                fixed = _fixed_values(data, at) if at >= 0 and (at - 4) % 4 == 0 else None
                if fixed is not None:
                    values = dict(zip(_FIXED_KEYS, fixed, strict=True))
                    patterns = patterns[5:]
                    start = at + _FIXED.size
            for key, pattern in patterns:
                at = find(pattern, start)
                if at < 0 or (at - 4) % 4:
                    at = find(pattern, pos)
                    if at < 0 or (at - 4) % 4:
                        break
                at += len(pattern)
                at += -(at - 4) % 4
                (size,) = unpack(data, at)
                end = at + 4 + size
                if size == 0 or end > len(data) or data[end - 1] != 0:
                    break
                values[key] = data[at + 4:end - 1].decode('utf-8')
                start = end
            else:
                return stamp, values
    except (struct.error, UnicodeDecodeError, IndexError, CdrError):
        pass
    full = diagnostic_array(data)
    for status_name, pairs in full.fields['status']:
        if status_name == name:
            return full.stamp, {k: pairs[k] for k in keys if k in pairs}
    return full.stamp, None
