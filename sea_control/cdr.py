"""Exact CDR encoders and fast decoders of the standard types the suite records and reports (no rclpy).

The analysis reads millions of ``sensor_msgs/JointState`` and
``std_msgs/Float64`` messages; the generic decoder (mcap-ros2-support, built
from the schema at run time) spends ~40 µs on each JointState, these ~3 µs. They
read plain little-endian CDR (encapsulation ``00 01``), the only encoding the
ROS 2 middlewares here emit, and say so (:class:`UnsupportedEncoding`) for
anything else, so a caller can fall back to the generic decoder. A test checks
them against the generic decoder message by message.

The encoders write the same plain little-endian CDR with every padding byte
zero and nothing after the last field, so a simulated recording is
byte-for-byte the same on every run. rclpy's ``serialize_message`` does not
give that: it leaves padding uninitialised and appends up to 8 stray bytes
after a JointState with empty arrays, which strict readers (rosbags) refuse
as "CDR message size mismatch". A test checks the encoders byte for byte
against rosbags' serializer and decodes their output with rclpy, rosbags and
mcap-ros2-support.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence

__all__ = [
    "UnsupportedEncoding",
    "joint_state",
    "float64",
    "encode_joint_state",
    "encode_float64",
    "encode_diagnostic_array",
]

_LE = b"\x00\x01"
_ENCAPSULATION = b"\x00\x01\x00\x00"  # plain CDR, little endian, no options
_ZEROS = [b"\0" * n for n in range(8)]
_U32 = struct.Struct("<I")
_STAMP = struct.Struct("<iI")
_F64 = struct.Struct("<d")
_DOUBLES = [struct.Struct(f"<{n}d") for n in range(64)]


class UnsupportedEncoding(ValueError):
    """Not little-endian plain CDR; use the generic decoder."""


def _check(data: bytes) -> None:
    if data[:2] != _LE:
        raise UnsupportedEncoding(f"encapsulation {data[:2].hex()} is not little-endian CDR (0001)")


def joint_state(
    data: bytes,
) -> tuple[int, list[str], tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
    """``sensor_msgs/msg/JointState`` CDR -> ``(stamp_ns, name, position, velocity, effort)``."""
    _check(data)
    sec, nanosec = _STAMP.unpack_from(data, 4)
    # Offsets below are absolute; CDR alignment is relative to byte 4 (after the encapsulation header).
    (n,) = _U32.unpack_from(data, 12)
    pos = 16 + n  # frame_id bytes (with NUL)
    pos += -(pos - 4) % 4
    (count,) = _U32.unpack_from(data, pos)
    pos += 4
    names = []
    for _ in range(count):
        pos += -(pos - 4) % 4
        (n,) = _U32.unpack_from(data, pos)
        names.append(data[pos + 4 : pos + 3 + n].decode())
        pos += 4 + n
    arrays = []
    for _ in range(3):
        pos += -(pos - 4) % 4
        (count,) = _U32.unpack_from(data, pos)
        pos += 4
        if count:
            pos += -(pos - 4) % 8
            fmt = _DOUBLES[count] if count < 64 else struct.Struct(f"<{count}d")
            arrays.append(fmt.unpack_from(data, pos))
            pos += 8 * count
        else:
            arrays.append(())
    return sec * 1_000_000_000 + nanosec, names, arrays[0], arrays[1], arrays[2]


def float64(data: bytes) -> float:
    """``std_msgs/msg/Float64`` CDR -> its value."""
    _check(data)
    return _F64.unpack_from(data, 4)[0]


class _Writer:
    """Plain little-endian CDR into a list of parts; alignment relative to the end of the encapsulation."""

    __slots__ = ("parts", "offset")

    def __init__(self) -> None:
        self.parts: list[bytes] = [_ENCAPSULATION]
        self.offset = 0

    def _align(self, size: int) -> None:
        pad = -self.offset % size
        if pad:
            self.parts.append(_ZEROS[pad])
            self.offset += pad

    def uint32(self, value: int) -> None:
        self._align(4)
        self.parts.append(_U32.pack(value))
        self.offset += 4

    def octet(self, value: int) -> None:
        self.parts.append(bytes((value,)))
        self.offset += 1

    def string(self, text: str) -> None:
        data = text.encode()
        self.uint32(len(data) + 1)
        self.parts.append(data + b"\0")
        self.offset += len(data) + 1

    def header(self, stamp_ns: int, frame_id: str) -> None:
        sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
        self.parts.append(_STAMP.pack(sec, nanosec))
        self.offset += 8
        self.string(frame_id)

    def float64_sequence(self, values: tuple[float, ...] | list[float]) -> None:
        self.uint32(len(values))
        if values:  # CDR aligns an element, so an empty sequence has no padding after its length
            self._align(8)
            n = len(values)
            self.parts.append((_DOUBLES[n] if n < 64 else struct.Struct(f"<{n}d")).pack(*values))
            self.offset += 8 * n

    def data(self) -> bytes:
        return b"".join(self.parts)


def encode_joint_state(
    stamp_ns: int,
    name: list[str] | tuple[str, ...],
    position: list[float] | tuple[float, ...] = (),
    velocity: list[float] | tuple[float, ...] = (),
    effort: list[float] | tuple[float, ...] = (),
    frame_id: str = "",
) -> bytes:
    """``sensor_msgs/msg/JointState`` -> exact CDR (zero padding, no trailing bytes)."""
    w = _Writer()
    w.header(stamp_ns, frame_id)
    w.uint32(len(name))
    for n in name:
        w.string(n)
    w.float64_sequence(position)
    w.float64_sequence(velocity)
    w.float64_sequence(effort)
    return w.data()


def encode_float64(value: float) -> bytes:
    """``std_msgs/msg/Float64`` -> CDR."""
    return _ENCAPSULATION + _F64.pack(value)


def encode_diagnostic_array(
    stamp_ns: int,
    statuses: Sequence[tuple[int, str, str, str, Sequence[tuple[str, str]]]],
    frame_id: str = "",
) -> bytes:
    """``diagnostic_msgs/msg/DiagnosticArray`` -> exact CDR; a status is
    ``(level, name, message, hardware_id, values)``."""
    w = _Writer()
    w.header(stamp_ns, frame_id)
    w.uint32(len(statuses))
    for level, name, message, hardware_id, values in statuses:
        w.octet(level)
        w.string(name)
        w.string(message)
        w.string(hardware_id)
        w.uint32(len(values))
        for key, value in values:
            w.string(key)
            w.string(value)
    return w.data()
