"""CANopen CiA 406 encoder codec: position (and speed) TPDO, NMT commands, heartbeat.

Defaults of the standard as used here (CANopen payloads are little-endian):

- TPDOn COB-ID ``0x180 + 0x100·(n-1) + node id``; TPDO1 maps 6004h "position
  value" (UNSIGNED32, mapping entry ``6004 00 20h``), optionally followed by
  6030h sub 1 "speed value" (INTEGER16).
- NMT node control on COB-ID 0x000, payload ``[command, node id]`` (node 0 = all):
  0x01 start remote node, 0x02 stop, 0x80 enter pre-operational, 0x81 reset
  node, 0x82 reset communication.
- Heartbeat on ``0x700 + node id``, one byte: 0x00 boot-up, 0x04 stopped,
  0x05 operational, 0x7F pre-operational (bit 7 is the node-guarding toggle).

Sources checked:

- CiA DS 406 V3.1 history table (https://scribd.com/document/722564654/406-v03010001):
  the 1st TPDO is sent on entering Operational; 6010h/6020h are INTEGER32.
- Fritz Kübler 9080 CANopen manual, DS 406 object table
  (https://manualshive.com/en/manual/kubler-0/9080-series/2008436?page=68):
  6004h position value, ro, UNSIGNED32.
- Lika IF55 manual (https://manualshive.com/ru/manual/lika/if55-rot-cb/1915959?page=55):
  TPDO1 mapping default 6004 0020h (6004h, 32 bits).
- BEI Sensors CANopen manual p. 46 (https://azmanual.top/manuals/327294/bei-sensors-mhk5-absolute-hollow-shaft-encoder-mhm5-absolute-hollow-shaft-encoder.html?page=46):
  6030h sub 1 speed value INTEGER16, mapping entry ``6030 01 10h``, Intel byte order.
- canopen-python/canopen ``canopen/nmt.py`` (NMT_COMMANDS, NMT_STATES, heartbeat
  on ``0x700 + id`` with the toggle bit masked) and ``canopen/pdo/__init__.py``
  (TPDO COB-ID base 0x180).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from enum import IntEnum

import can

from sea_control.core.config import require, require_finite
from sea_control.core.params import check_ranges, param

from .errors import (
    MalformedFrameError,
    NonFiniteValueError,
    RawValueOutOfRangeError,
    UnexpectedIdError,
    ValueOutOfRangeError,
)
from .frames import make_message, payload_of

__all__ = [
    "NMT_COB_ID",
    "NmtCommand",
    "NmtState",
    "Cia406Config",
    "EncoderSample",
    "tpdo_cob_id",
    "heartbeat_cob_id",
    "encode_tpdo",
    "decode_tpdo",
    "nmt_frame",
    "decode_heartbeat",
    "tpdo_message",
    "nmt_message",
    "decode_message",
]

NMT_COB_ID = 0x000
"""COB-ID of NMT node-control frames (from the master)."""

_TPDO_BASE = 0x180
_HEARTBEAT_BASE = 0x700
_POSITION_BYTES = 4
_SPEED_BYTES = 2


class NmtCommand(IntEnum):
    """NMT node-control command specifiers (CiA 301)."""

    START_REMOTE_NODE = 0x01
    STOP_REMOTE_NODE = 0x02
    ENTER_PRE_OPERATIONAL = 0x80
    RESET_NODE = 0x81
    RESET_COMMUNICATION = 0x82


class NmtState(IntEnum):
    """Node states as reported in a heartbeat frame (CiA 301)."""

    BOOT_UP = 0x00
    STOPPED = 0x04
    OPERATIONAL = 0x05
    PRE_OPERATIONAL = 0x7F


def _check_node_id(node_id: int, *, broadcast: bool = False) -> None:
    lowest = 0 if broadcast else 1
    if isinstance(node_id, bool) or not isinstance(node_id, int) or not lowest <= node_id <= 127:
        raise ValueError(f"CANopen node id must be an integer in {lowest}..127, got {node_id!r}")


@dataclass(frozen=True, slots=True)
class Cia406Config:
    """How one encoder's TPDO is laid out and scaled to SI units.

    Position is ``direction * (raw - offset_counts) * position_lsb`` and speed
    ``direction * raw_speed * velocity_lsb``. Set exactly one of
    ``counts_per_revolution`` (rotary SEA, rad) or ``counts_per_metre``
    (linear SEA, m); plain fields so YAML can be read with ``from_mapping``.

    Attributes
    ----------
    node_id
        CANopen node id, 1..127.
    counts_per_revolution
        Rotary resolution; positions come out in rad.
    counts_per_metre
        Linear resolution; positions come out in m.
    offset_counts
        Raw count read at the zero position.
    direction
        +1, or -1 when the encoder counts against the SEA's positive direction.
    signed
        Decode the position as INTEGER32 (linear encoders, 6010h/6020h) rather
        than UNSIGNED32 (6004h).
    velocity_lsb
        Speed per raw speed unit [rad/s or m/s] when 6030h sub 1 follows the
        position in the TPDO; ``None`` when the TPDO carries position only. The
        raw unit is manufacturer-configured: 2π/60 for rpm, 2π/counts_per_revolution
        for counts/s.
    measuring_range
        Total measuring range (6002h) in counts; a raw unsigned position at or
        beyond it is rejected as corrupt. ``None`` disables the check. The
        codec does not unwrap a multi-turn count that rolls over the range.
    tpdo
        Which TPDO (1..4) carries the data; its COB-ID is ``0x180 + 0x100·(tpdo-1) + node_id``.
    """

    node_id: int = param(dataclasses.MISSING, "CiA 406 encoder CANopen node id (1..127)", 1, 127)
    counts_per_revolution: float | None = param(
        None, "Rotary encoder resolution [counts/rev] (0: unset; set exactly one of the two)", 0.0, unset=0.0
    )
    counts_per_metre: float | None = param(
        None, "Linear encoder resolution [counts/m] (0: unset; set exactly one of the two)", 0.0, unset=0.0
    )
    offset_counts: int = param(0, "Raw count read at the zero position")
    direction: int = param(1, "+1, or -1 when the encoder counts against the SEA's positive direction", -1, 1)
    signed: bool = param(
        False, "Position is INTEGER32 (6010h, linear encoders) rather than UNSIGNED32 (6004h)"
    )
    velocity_lsb: float | None = param(
        None,
        "Speed per raw unit of 6030h sub 1 in the TPDO (0: the TPDO carries position only)",
        0.0,
        unset=0.0,
    )
    measuring_range: int | None = param(
        None, "Measuring range of an unsigned position in counts (0: no check)", 0, 2**32, unset=0
    )
    tpdo: int = param(1, "Which TPDO (1..4) carries the encoder data", 1, 4)

    def __post_init__(self) -> None:
        require(
            not isinstance(self.node_id, bool) and isinstance(self.node_id, int) and 1 <= self.node_id <= 127,
            "node_id",
            f"must be an integer in 1..127, got {self.node_id!r}",
        )
        require(
            (self.counts_per_revolution is None) != (self.counts_per_metre is None),
            "counts_per_revolution",
            "set exactly one of counts_per_revolution (rotary) or counts_per_metre (linear)",
        )
        for name in ("counts_per_revolution", "counts_per_metre"):
            if getattr(self, name) is not None:
                require_finite(getattr(self, name), name, positive=True)
        require(
            isinstance(self.offset_counts, int),
            "offset_counts",
            f"must be an integer, got {self.offset_counts!r}",
        )
        require(self.direction in (1, -1), "direction", f"must be 1 or -1, got {self.direction!r}")
        if self.velocity_lsb is not None:
            require_finite(self.velocity_lsb, "velocity_lsb", positive=True)
        if self.measuring_range is not None:
            require(not self.signed, "measuring_range", "only applies to unsigned (6004h) positions")
            require(
                isinstance(self.measuring_range, int) and 1 <= self.measuring_range <= 1 << 32,
                "measuring_range",
                f"must be an integer in 1..2**32, got {self.measuring_range!r}",
            )
        require(self.tpdo in (1, 2, 3, 4), "tpdo", f"must be 1, 2, 3 or 4, got {self.tpdo!r}")
        check_ranges(self)

    @property
    def position_lsb(self) -> float:
        """Position per count [rad or m]."""
        if self.counts_per_metre is not None:
            return 1.0 / self.counts_per_metre
        assert self.counts_per_revolution is not None  # __post_init__ set exactly one
        return 2.0 * math.pi / self.counts_per_revolution

    @property
    def dlc(self) -> int:
        """TPDO payload length: 4 bytes of position, plus 2 of speed if mapped."""
        return _POSITION_BYTES + (_SPEED_BYTES if self.velocity_lsb is not None else 0)


@dataclass(frozen=True, slots=True)
class EncoderSample:
    """One decoded TPDO, in SI units and as raw counts (for logging and diagnosis).

    Attributes
    ----------
    node_id
        Sender.
    position
        Position [rad or m] after offset, direction and scaling.
    velocity
        Speed [rad/s or m/s], or ``None`` when the TPDO has no speed.
    raw_position, raw_velocity
        The integers on the wire.
    """

    node_id: int
    position: float
    velocity: float | None
    raw_position: int
    raw_velocity: int | None


def tpdo_cob_id(node_id: int, tpdo: int = 1) -> int:
    """Return the default COB-ID of TPDO ``tpdo`` (1..4) of ``node_id``."""
    _check_node_id(node_id)
    if tpdo not in (1, 2, 3, 4):
        raise ValueError(f"TPDO number must be 1..4, got {tpdo!r}")
    return _TPDO_BASE + 0x100 * (tpdo - 1) + node_id


def heartbeat_cob_id(node_id: int) -> int:
    """Return the heartbeat (NMT error control) COB-ID of ``node_id``."""
    _check_node_id(node_id)
    return _HEARTBEAT_BASE + node_id


def encode_tpdo(position: float, config: Cia406Config, velocity: float | None = None) -> bytes:
    """Encode a position (and speed) as the encoder would send it (for simulators and tests).

    Values round to the nearest count. A measurement that does not fit its
    field is an error, not clamped: a simulated encoder must not lie quietly.

    Raises
    ------
    NonFiniteValueError
        If a value is NaN or infinite.
    ValueOutOfRangeError
        If a value does not fit the 32-bit position (or the measuring range) or 16-bit speed field.
    ValueError
        If ``velocity`` is given without a mapped speed, or missing with one.
    """
    if (velocity is None) != (config.velocity_lsb is None):
        raise ValueError("pass a velocity exactly when config.velocity_lsb is set")
    if not math.isfinite(position):
        raise NonFiniteValueError("position", position)
    raw = round(config.direction * position / config.position_lsb) + config.offset_counts
    lo, hi = (-(1 << 31), (1 << 31) - 1) if config.signed else (0, (config.measuring_range or 1 << 32) - 1)
    if not lo <= raw <= hi:
        raise ValueOutOfRangeError(f"position {position!r} is {raw} counts, outside {lo}..{hi}")
    data = raw.to_bytes(_POSITION_BYTES, "little", signed=config.signed)
    if velocity is not None and config.velocity_lsb is not None:
        if not math.isfinite(velocity):
            raise NonFiniteValueError("velocity", velocity)
        raw_v = round(config.direction * velocity / config.velocity_lsb)
        if not -(1 << 15) <= raw_v < 1 << 15:
            raise ValueOutOfRangeError(f"velocity {velocity!r} is {raw_v} raw units, outside INTEGER16")
        data += raw_v.to_bytes(_SPEED_BYTES, "little", signed=True)
    return data


def decode_tpdo(data: bytes, config: Cia406Config) -> EncoderSample:
    """Decode a TPDO payload into an :class:`EncoderSample`.

    Raises
    ------
    MalformedFrameError
        If the length is not :attr:`Cia406Config.dlc`.
    RawValueOutOfRangeError
        If an unsigned position is at or beyond ``config.measuring_range``.
    """
    if len(data) != config.dlc:
        raise MalformedFrameError(
            f"TPDO of node {config.node_id} must be {config.dlc} bytes, got {len(data)}", bytes(data)
        )
    raw = int.from_bytes(data[:_POSITION_BYTES], "little", signed=config.signed)
    if config.measuring_range is not None and raw >= config.measuring_range:
        raise RawValueOutOfRangeError(
            f"position {raw} counts is beyond the measuring range {config.measuring_range}", bytes(data)
        )
    position = config.direction * (raw - config.offset_counts) * config.position_lsb
    raw_v: int | None = None
    velocity: float | None = None
    if config.velocity_lsb is not None:
        raw_v = int.from_bytes(data[_POSITION_BYTES:], "little", signed=True)
        velocity = config.direction * raw_v * config.velocity_lsb
    return EncoderSample(config.node_id, position, velocity, raw, raw_v)


def nmt_frame(command: NmtCommand, node_id: int = 0) -> bytes:
    """Return the 2-byte NMT payload sending ``command`` to ``node_id`` (0 = every node)."""
    _check_node_id(node_id, broadcast=True)
    return bytes((NmtCommand(command), node_id))


def decode_heartbeat(data: bytes) -> NmtState:
    """Decode a 1-byte heartbeat payload, ignoring the node-guarding toggle bit.

    Raises
    ------
    MalformedFrameError
        If the payload is not one byte or names no known state.
    """
    if len(data) != 1:
        raise MalformedFrameError(f"heartbeat must be 1 byte, got {len(data)}", bytes(data))
    try:
        return NmtState(data[0] & 0x7F)
    except ValueError:
        raise MalformedFrameError(f"unknown NMT state 0x{data[0] & 0x7F:02X}", bytes(data)) from None


def tpdo_message(position: float, config: Cia406Config, velocity: float | None = None) -> can.Message:
    """Build the TPDO frame the encoder would send (see :func:`encode_tpdo`)."""
    return make_message(tpdo_cob_id(config.node_id, config.tpdo), encode_tpdo(position, config, velocity))


def nmt_message(command: NmtCommand, node_id: int = 0) -> can.Message:
    """Build an NMT node-control frame, e.g. ``nmt_message(NmtCommand.START_REMOTE_NODE, 5)``."""
    return make_message(NMT_COB_ID, nmt_frame(command, node_id))


def decode_message(msg: can.Message, config: Cia406Config) -> EncoderSample | NmtState:
    """Decode a frame from the encoder: its TPDO gives a sample, its heartbeat a state.

    Raises
    ------
    UnexpectedIdError
        If the COB-ID is neither the configured TPDO nor this node's heartbeat.
    MalformedFrameError
        For a non-classic frame or a bad payload (see :func:`decode_tpdo`, :func:`decode_heartbeat`).
    """
    data = payload_of(msg)
    tpdo = tpdo_cob_id(config.node_id, config.tpdo)
    heartbeat = heartbeat_cob_id(config.node_id)
    if msg.arbitration_id == tpdo:
        return decode_tpdo(data, config)
    if msg.arbitration_id == heartbeat:
        return decode_heartbeat(data)
    raise UnexpectedIdError("COB-ID", msg.arbitration_id, (tpdo, heartbeat))
