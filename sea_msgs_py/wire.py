"""The 1 kHz control path's messages as CDR bytes: encoded once per tick, decoded without rclpy.

rclpy builds a Python message object and serialises it in the publishing
thread, and deserialises into a new object before a callback runs; on the
suite's hosts that was 60–130 µs per hop of the state -> command chain
(docs/performance.md). The nodes instead publish the bytes these codecs write
(``Publisher.publish(bytes)`` is rclpy's ``publish_raw``) and subscribe with
``raw=True``. What crosses the wire is unchanged: standard
``sensor_msgs/JointState`` and ``std_msgs/Float64`` in plain little-endian
CDR, every padding byte zero, which any ROS tool reads.

A decoder has one fast path, for the exact layout the suite publishes (empty
``frame_id``, the expected joint names, the expected array lengths,
little-endian), read by a single :class:`struct.Struct` whose padding bytes
are skipped, not compared (rclpy leaves them uninitialised). Anything else, a
``ros2 topic pub`` with a frame_id or a message with a wrong layout, takes the
slow path: rclpy deserialises it and the checks of :mod:`.joint_state` decide,
so both paths give the same state or the same :class:`InvalidMessage`.
"""

from __future__ import annotations

import math
import struct
from operator import itemgetter
from typing import Generic, Sequence

from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from .joint_state import (
    STATE_JOINTS,
    InvalidMessage,
    JointSample,
    S,
    StateFactory,
    StateLike,
    msg_to_command,
    msg_to_state,
    stamp_to_ns,
)

__all__ = ["JointStateLayout", "StateWire", "CommandWire", "encode_float64", "decode_float64"]

_LITTLE_ENDIAN = b"\x00\x01"
_ENCAPSULATION = b"\x00\x01\x00\x00"  # plain CDR, little endian, no options
_STAMP = struct.Struct("<iI")
_F64 = struct.Struct("<d")


class JointStateLayout:
    """The CDR layout of a JointState with an empty frame_id, these names and these array lengths.

    ``template`` is the whole message with a zero stamp and zero values;
    ``value_offsets`` the byte offset of each array's first double.
    :meth:`read` returns the stamp and the values of a message of exactly this
    layout, or ``None`` for any other.
    """

    def __init__(self, names: Sequence[str], counts: tuple[int, int, int]) -> None:
        fmt = ["<", "iI"]  # from byte 4 (after the encapsulation); CDR aligns relative to it
        size = 8
        checks: list[tuple[int, object]] = []  # (field index, expected value)
        defaults: list[object] = [0, 0]  # every field's value in the template, in order
        n_fields = 2

        def field(code: str, width: int, align: int, expected: object) -> None:
            nonlocal size, n_fields
            pad = -size % align
            if pad:
                fmt.append(f"{pad}x")
            fmt.append(code)
            size += pad + width
            checks.append((n_fields, expected))
            defaults.append(expected)
            n_fields += 1

        field("I", 4, 4, 1)  # frame_id: length 1, the NUL
        field("s", 1, 1, b"\0")
        field("I", 4, 4, len(names))
        for name in names:
            data = name.encode() + b"\0"
            field("I", 4, 4, len(data))
            field(f"{len(data)}s", len(data), 1, data)
        offsets: list[int] = []
        value_fields: list[int] = []
        for count in counts:
            field("I", 4, 4, count)
            pad = -size % 8 if count else 0
            if pad:
                fmt.append(f"{pad}x")
            size += pad
            offsets.append(4 + size)
            if count:
                fmt.append(f"{count}d")
                value_fields.extend(range(n_fields, n_fields + count))
                defaults.extend([0.0] * count)
                n_fields += count
                size += 8 * count
        self._struct = struct.Struct("".join(fmt))
        self._checked = itemgetter(*(i for i, _ in checks))
        self._expected = tuple(v for _, v in checks)
        self._values = itemgetter(*value_fields) if len(value_fields) > 1 else None
        self.value_offsets = tuple(offsets)
        self.size = 4 + size
        self.template = _ENCAPSULATION + self._struct.pack(*defaults)

    def read(self, data: bytes) -> tuple[int, tuple[float, ...]] | None:
        """``(stamp_ns, values)`` of a little-endian message of this layout (trailing bytes allowed),
        else None."""
        if len(data) < self.size or data[:2] != _LITTLE_ENDIAN:
            return None
        fields = self._struct.unpack_from(data, 4)
        if self._checked(fields) != self._expected:
            return None
        values = self._values(fields) if self._values is not None else (fields[-1],)
        return fields[0] * 1_000_000_000 + fields[1], values


def _deserialize(data: bytes, msg_type: type) -> object:
    try:
        return deserialize_message(data, msg_type)
    except Exception as err:  # rclpy raises a bare RuntimeError (or worse) for garbage
        raise InvalidMessage(f"not a {msg_type.__name__} in CDR ({len(data)} bytes): {err}") from err


class StateWire(Generic[S]):
    """``joint_states`` as bytes: :meth:`encode` a state, :meth:`decode` with the checks of ``msg_to_state``.

    ``make`` builds the decoded states (:class:`~.joint_state.JointSample`, or ``SeaState``).
    """

    def __init__(
        self,
        names: tuple[str, str] = STATE_JOINTS,
        make: StateFactory[S] = JointSample,  # type: ignore[assignment]
    ) -> None:
        self.names = names
        self._make = make
        self.layout = JointStateLayout(names, (2, 2, 2))
        self._buffer = bytearray(self.layout.template)
        self._pack = struct.Struct("<2d").pack_into
        self._offsets = self.layout.value_offsets

    def encode(self, state: StateLike, stamp_ns: int) -> bytes:
        """The CDR of ``joint_states`` for ``state`` sampled at ``stamp_ns`` (system clock)."""
        buf, pack, (p, v, e) = self._buffer, self._pack, self._offsets
        _STAMP.pack_into(buf, 4, *divmod(stamp_ns, 1_000_000_000))
        pack(buf, p, state.theta_a, state.theta_l)
        pack(buf, v, state.omega_a, state.omega_l)
        pack(buf, e, state.tau_a, state.tau_l)
        return bytes(buf)

    def decode(self, data: bytes) -> tuple[S, int]:
        """``(state, stamp_ns)``; raises :class:`InvalidMessage` as :func:`msg_to_state` does."""
        read = self.layout.read(data)
        if read is not None:
            stamp_ns, (pa, pl, va, vl, ea, el) = read
            if math.isfinite(pa + pl + va + vl + ea + el):  # else the slow path names the culprit
                return self._make(stamp_ns * 1e-9, pa, va, pl, vl, ea, el), stamp_ns
        msg = _deserialize(data, JointState)
        return msg_to_state(msg, self.names, self._make), stamp_to_ns(msg.header.stamp)  # type: ignore[arg-type, attr-defined]


class CommandWire:
    """``motor_command`` as bytes: :meth:`encode` a torque, :meth:`decode` with the checks of
    ``msg_to_command``."""

    def __init__(self, name: str) -> None:
        self.name = name
        self.layout = JointStateLayout((name,), (0, 0, 1))
        self._buffer = bytearray(self.layout.template)
        self._offset = self.layout.value_offsets[2]

    def encode(self, tau_a: float, stamp_ns: int) -> bytes:
        """The CDR of a command applying ``tau_a``, answering the state stamped ``stamp_ns``."""
        buf = self._buffer
        _STAMP.pack_into(buf, 4, *divmod(stamp_ns, 1_000_000_000))
        _F64.pack_into(buf, self._offset, tau_a)
        return bytes(buf)

    def decode(self, data: bytes) -> tuple[float, int]:
        """``(τA, stamp_ns)``; raises :class:`InvalidMessage` as :func:`msg_to_command` does."""
        read = self.layout.read(data)
        if read is not None and math.isfinite(read[1][0]):
            return read[1][0], read[0]
        return msg_to_command(_deserialize(data, JointState), self.name)  # type: ignore[arg-type]


def encode_float64(value: float) -> bytes:
    """The CDR of a ``std_msgs/Float64``."""
    return _ENCAPSULATION + _F64.pack(value)


def decode_float64(data: bytes) -> float:
    """The value of a ``std_msgs/Float64`` in CDR (any endianness)."""
    if len(data) >= 12 and data[:2] == _LITTLE_ENDIAN:
        return _F64.unpack_from(data, 4)[0]
    return float(_deserialize(data, Float64).data)  # type: ignore[attr-defined]
