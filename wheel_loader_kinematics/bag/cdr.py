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

from dataclasses import dataclass
import struct

__all__ = ['CdrError', 'diagnostic_array', 'joint_state', 'joint_trajectory', 'Stamped']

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
