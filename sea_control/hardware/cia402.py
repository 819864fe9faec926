"""CANopen CiA 402 drive codec for cyclic synchronous torque (CST, mode 10): PDOs, state machine, EMCY.

The drive runs the CiA 402 power state machine (controlword 6040h in, statusword
6041h out) and, in mode 10, applies the target torque 6071h at every SYNC. The
process data this package maps (:data:`RPDO1`, :data:`TPDO1`, :data:`TPDO2`; the
backend writes the mapping by SDO at configure and reads it back):

=========  ===========  ==================================================  =======
PDO        COB-ID       mapped objects                                      bytes
=========  ===========  ==================================================  =======
RPDO1      0x200 + id   6040h controlword (U16), 6071h target torque (I16)  4
TPDO1      0x180 + id   6041h statusword (U16), 6064h position actual       8
                        (I32), 6077h torque actual (I16)
TPDO2      0x280 + id   606Ch velocity actual (I32)                         4
=========  ===========  ==================================================  =======

all with transmission type 1 (synchronous: an RPDO takes effect at the next
SYNC, the TPDOs are sampled at each SYNC). Torques are in per mille of the motor
rated torque 6076h (mN·m); positions in increments (608Fh: increments per motor
revolution); velocities in the drive's velocity unit, 60A9h "SI unit velocity" (checked at
configure against ``Cia402Config.velocity_unit_rad_s``; the shipped twin and config use 0.001 rpm,
0xFDB44700; EPOS4 ships rpm, 0x00B44700, and takes the power-of-ten prefixes down to milli-rpm).

Sources checked:

- CiA 402 state machine, controlword commands and statusword masks: the
  canopen-python/canopen ``canopen/profiles/p402.py`` tables (``State402``:
  ``SW_MASK``, ``CW_CODE_COMMANDS``, ``NEXTSTATE2ENABLE``), which follow
  IEC 61800-7-201 (CiA 402 part 2), Figure "State machine".
- maxon EPOS4 Firmware Specification (2023), objects 0x6040/0x6041/0x6060/0x6071/
  0x6072/0x6076/0x6077/0x606C/0x608F and 0x1016 (heartbeat consumer: node id in
  bits 16-23, time in ms in bits 0-15); CST mode 10.
- CiA 402 60A9h SI unit velocity, UNSIGNED32 in the CiA 303-2 unit encoding: byte 3 a power-of-ten
  prefix (INTEGER8: 0xFD = 10^-3), byte 2 the numerator unit (0xB4 revolution, 0x10 radian, 0x41
  degree), byte 1 the denominator unit (0x03 second, 0x47 minute, 0x48 hour), byte 0 reserved (0);
  checked against Nanotec's (PD6-C, "60A9h SI Unit Velocity", "Units") and Synapticon's (SOMANET
  "0x60A9 SI unit velocity": 0x00B44700 rpm ... 0xFDB44700 0.001 rpm) object references.
- CiA 301: EMCY on ``0x080 + id``, 8 bytes: error code (U16), error register (U8),
  manufacturer bytes; 0x8130 "life guard error or heartbeat error", 0x0000 "error
  reset or no error".
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from enum import Enum, IntEnum

from sea_control.core.config import require, require_finite
from sea_control.core.params import check_ranges, param

from .errors import MalformedFrameError, WrongLengthError

__all__ = [
    "CST_MODE",
    "Controlword",
    "State402",
    "state_of",
    "Cia402Config",
    "PdoEntry",
    "RPDO1",
    "TPDO1",
    "TPDO2",
    "rpdo1_cob_id",
    "tpdo1_cob_id",
    "tpdo2_cob_id",
    "emcy_cob_id",
    "encode_rpdo1",
    "decode_rpdo1",
    "encode_tpdo1",
    "decode_tpdo1",
    "encode_tpdo2",
    "decode_tpdo2",
    "Emergency",
    "encode_emcy",
    "decode_emcy",
    "EMCY_HEARTBEAT",
    "EMCY_NO_ERROR",
    "SI_UNIT_MILLI_RPM",
    "velocity_unit_of",
    "velocity_unit_code",
    "describe_velocity_unit",
]

CST_MODE = 10
"""Modes of operation (6060h) value of cyclic synchronous torque."""

EMCY_NO_ERROR = 0x0000
EMCY_HEARTBEAT = 0x8130
"""CiA 301 emergency error code "life guard error or heartbeat error"."""

SI_UNIT_MILLI_RPM = 0xFDB44700
"""60A9h SI unit velocity of 0.001 rpm (10^-3 revolution per minute): the twin's and the shipped config's."""

# CiA 303-2 unit codes of 60A9h: numerator (angle, in rad) and denominator (time, in s).
_ANGLE_UNITS = {0xB4: ("rev", 2.0 * math.pi), 0x10: ("rad", 1.0), 0x41: ("°", math.pi / 180.0)}
_TIME_UNITS = {0x03: ("s", 1.0), 0x47: ("min", 60.0), 0x48: ("h", 3600.0)}
_RPM = 0xB44700  # bytes 2..0 of an rpm code: revolution / minute, reserved 0


class Controlword(IntEnum):
    """Controlword (6040h) commands of the CiA 402 state machine (bit 7 = fault reset)."""

    DISABLE_VOLTAGE = 0x0000
    QUICK_STOP = 0x0002
    SHUTDOWN = 0x0006
    SWITCH_ON = 0x0007
    ENABLE_OPERATION = 0x000F
    FAULT_RESET = 0x0080


class State402(Enum):
    """The power states of a CiA 402 drive, as the statusword (6041h) shows them."""

    NOT_READY_TO_SWITCH_ON = "not ready to switch on"
    SWITCH_ON_DISABLED = "switch on disabled"
    READY_TO_SWITCH_ON = "ready to switch on"
    SWITCHED_ON = "switched on"
    OPERATION_ENABLED = "operation enabled"
    QUICK_STOP_ACTIVE = "quick stop active"
    FAULT_REACTION_ACTIVE = "fault reaction active"
    FAULT = "fault"


# (mask, value, state), checked in order (canopen p402 State402.SW_MASK).
_SW_MASKS = (
    (0x4F, 0x00, State402.NOT_READY_TO_SWITCH_ON),
    (0x4F, 0x40, State402.SWITCH_ON_DISABLED),
    (0x6F, 0x21, State402.READY_TO_SWITCH_ON),
    (0x6F, 0x23, State402.SWITCHED_ON),
    (0x6F, 0x27, State402.OPERATION_ENABLED),
    (0x6F, 0x07, State402.QUICK_STOP_ACTIVE),
    (0x4F, 0x0F, State402.FAULT_REACTION_ACTIVE),
    (0x4F, 0x08, State402.FAULT),
)

#: The statusword of each state (bit 4 "voltage enabled" and bit 9 "remote" set where a drive sets them).
STATUSWORD = {
    State402.NOT_READY_TO_SWITCH_ON: 0x0000,
    State402.SWITCH_ON_DISABLED: 0x0240,
    State402.READY_TO_SWITCH_ON: 0x0231,
    State402.SWITCHED_ON: 0x0233,
    State402.OPERATION_ENABLED: 0x0237,
    State402.QUICK_STOP_ACTIVE: 0x0217,
    State402.FAULT_REACTION_ACTIVE: 0x021F,
    State402.FAULT: 0x0218,
}


def state_of(statusword: int) -> State402:
    """The power state a statusword shows.

    Raises
    ------
    MalformedFrameError
        For a bit pattern that is no state (bits 0-3, 5, 6 inconsistent).
    """
    for mask, value, state in _SW_MASKS:
        if statusword & mask == value:
            return state
    raise MalformedFrameError(
        f"statusword 0x{statusword:04X} shows no CiA 402 state", struct.pack("<H", statusword)
    )


@dataclass(frozen=True)
class Cia402Config:
    """One CiA 402 drive in CST mode: node ids, scalings the SDO check compares, heartbeat times.

    The scalings (608Fh, 6076h, 60A9h) are stated here and checked against the drive at configure (a
    wrong rated torque silently rescales every torque), never taken on trust from the wire.
    """

    node_id: int = param(3, "CANopen node id of the drive (1..127)", 1, 127)
    master_node_id: int = param(
        127, "Node id the driver's heartbeat is sent as (0x700 + id); the drive consumes it (1016h)", 1, 127
    )
    counts_per_revolution: int = param(
        65536, "Position increments per motor revolution (608Fh, checked at configure)", 1, 2**31 - 1
    )
    rated_torque_mnm: int = param(
        1000,
        "Motor rated torque [mN·m] (6076h, checked at configure): torques go on the wire in per mille of it",
        1,
        2**31 - 1,
    )
    velocity_unit_rad_s: float = param(
        2 * math.pi / 60000.0,
        "rad/s per unit of 606Ch velocity actual, the drive's 60A9h SI unit velocity (checked at "
        "configure; 0.001 rpm, 60A9h = 0xFDB44700: 2π/60000)",
        1e-12,
        1e6,
    )
    heartbeat_period_ms: int = param(
        10, "Period of the driver's heartbeat [ms], sent from the loop: a frozen loop stops it", 1, 1000
    )
    heartbeat_consumer_ms: int = param(
        25,
        "The drive's heartbeat consumer time (1016h) [ms]: no heartbeat "
        "from the driver for this long and the drive faults on its own "
        "(written and read back at configure)",
        1,
        65535,
    )
    drive_heartbeat_ms: int = param(
        100, "The drive's own heartbeat period (1017h) [ms], written at configure", 0, 65535
    )
    eds: str = param(
        "",
        "EDS file of the drive for the SDO configuration ('' : the twin drive's "
        "sea_cst_drive.eds shipped with the package)",
    )

    def __post_init__(self) -> None:
        for name in ("node_id", "master_node_id"):
            value = getattr(self, name)
            require(_is_int(value) and 1 <= value <= 127, name, f"must be a node id 1..127, got {value!r}")
        require(self.node_id != self.master_node_id, "master_node_id", "must differ from the drive's node_id")
        for name in (
            "counts_per_revolution",
            "rated_torque_mnm",
            "heartbeat_period_ms",
            "heartbeat_consumer_ms",
        ):
            value = getattr(self, name)
            require(_is_int(value) and value > 0, name, f"must be a positive integer, got {value!r}")
        require(
            _is_int(self.drive_heartbeat_ms) and 0 <= self.drive_heartbeat_ms <= 65535,
            "drive_heartbeat_ms",
            f"must be 0..65535, got {self.drive_heartbeat_ms!r}",
        )
        require(self.heartbeat_consumer_ms <= 65535, "heartbeat_consumer_ms", "must fit 16 bits (1016h)")
        require(
            self.heartbeat_consumer_ms >= 2 * self.heartbeat_period_ms,
            "heartbeat_consumer_ms",
            f"must be at least twice heartbeat_period_ms ({self.heartbeat_period_ms} ms), or one late "
            "heartbeat faults the drive",
        )
        require_finite(self.velocity_unit_rad_s, "velocity_unit_rad_s", positive=True)
        check_ranges(self)

    @property
    def position_lsb(self) -> float:
        """Motor radians per position increment."""
        return 2.0 * math.pi / self.counts_per_revolution

    @property
    def torque_lsb(self) -> float:
        """Motor N·m per per-mille unit of 6071h/6077h."""
        return self.rated_torque_mnm * 1e-6


@dataclass(frozen=True)
class PdoEntry:
    """One mapped object: index, subindex and size in bits (a mapping entry ``iiii ss bb``)."""

    index: int
    subindex: int
    bits: int

    @property
    def mapping(self) -> int:
        """The UNSIGNED32 value of the mapping parameter's entry."""
        return self.index << 16 | self.subindex << 8 | self.bits


RPDO1 = (PdoEntry(0x6040, 0, 16), PdoEntry(0x6071, 0, 16))
TPDO1 = (PdoEntry(0x6041, 0, 16), PdoEntry(0x6064, 0, 32), PdoEntry(0x6077, 0, 16))
TPDO2 = (PdoEntry(0x606C, 0, 32),)

_RPDO1 = struct.Struct("<Hh")
_TPDO1 = struct.Struct("<Hih")
_TPDO2 = struct.Struct("<i")
_EMCY = struct.Struct("<HB5s")


def rpdo1_cob_id(node_id: int) -> int:
    return 0x200 + node_id


def tpdo1_cob_id(node_id: int) -> int:
    return 0x180 + node_id


def tpdo2_cob_id(node_id: int) -> int:
    return 0x280 + node_id


def emcy_cob_id(node_id: int) -> int:
    return 0x080 + node_id


def _int16(value: int) -> int:
    return min(max(value, -32768), 32767)


def encode_rpdo1(controlword: int, torque_permille: int) -> bytes:
    """RPDO1 payload; the torque saturates to INTEGER16."""
    return _RPDO1.pack(controlword & 0xFFFF, _int16(torque_permille))


def decode_rpdo1(data: bytes) -> tuple[int, int]:
    """(controlword, target torque per mille) of an RPDO1 payload."""
    _need(data, _RPDO1.size, "RPDO1")
    return _RPDO1.unpack(data)


def encode_tpdo1(statusword: int, position: int, torque_permille: int) -> bytes:
    """TPDO1 payload; the position wraps like the drive's INTEGER32 counter."""
    wrapped = (position + 2**31) % 2**32 - 2**31
    return _TPDO1.pack(statusword & 0xFFFF, wrapped, _int16(torque_permille))


def decode_tpdo1(data: bytes) -> tuple[int, int, int]:
    """(statusword, position increments, torque actual per mille) of a TPDO1 payload."""
    _need(data, _TPDO1.size, "TPDO1")
    return _TPDO1.unpack(data)


def encode_tpdo2(velocity: int) -> bytes:
    return _TPDO2.pack(min(max(velocity, -(2**31)), 2**31 - 1))


def decode_tpdo2(data: bytes) -> int:
    """Velocity actual, in the drive's velocity unit, of a TPDO2 payload."""
    _need(data, _TPDO2.size, "TPDO2")
    return int(_TPDO2.unpack(data)[0])


@dataclass(frozen=True)
class Emergency:
    """An EMCY frame: CiA 301 error code, error register (1001h), manufacturer bytes."""

    code: int
    register: int
    vendor: bytes = b"\x00" * 5

    def __str__(self) -> str:
        return f"EMCY 0x{self.code:04X} (error register 0x{self.register:02X})"


def encode_emcy(emcy: Emergency) -> bytes:
    return _EMCY.pack(emcy.code, emcy.register, emcy.vendor)


def decode_emcy(data: bytes) -> Emergency:
    _need(data, _EMCY.size, "EMCY")
    code, register, vendor = _EMCY.unpack(data)
    return Emergency(code, register, vendor)


def _velocity_unit_parts(code: int) -> tuple[int, tuple[str, float], tuple[str, float]] | None:
    """(power of ten, numerator, denominator) of a 60A9h value; None if it is no angle per time."""
    if not 0 <= code <= 0xFFFFFFFF or code & 0xFF:
        return None
    prefix = code >> 24
    angle = _ANGLE_UNITS.get(code >> 16 & 0xFF)
    time_unit = _TIME_UNITS.get(code >> 8 & 0xFF)
    if angle is None or time_unit is None:
        return None
    return prefix - 256 if prefix >= 128 else prefix, angle, time_unit


def velocity_unit_of(code: int) -> float | None:
    """rad/s per unit of a velocity in the unit a 60A9h value (SI unit velocity) states.

    None for a value that is no angular velocity this package knows (another unit, the reserved
    byte not 0). ``velocity_unit_of(SI_UNIT_MILLI_RPM) == 2π/60000``.
    """
    parts = _velocity_unit_parts(code)
    if parts is None:
        return None
    exponent, (_, rad), (_, seconds) = parts
    return 10.0**exponent * rad / seconds


def velocity_unit_code(rad_s: float) -> int | None:
    """The 60A9h value of a power of ten of rpm (EPOS4's units) that is ``rad_s`` rad/s; None if none is."""
    for exponent in range(-9, 10):
        code = (exponent & 0xFF) << 24 | _RPM
        unit = velocity_unit_of(code)
        if unit is not None and math.isclose(unit, rad_s, rel_tol=1e-6):
            return code
    return None


def describe_velocity_unit(code: int) -> str:
    """A 60A9h value for a message: ``0xFDB44700 (0.001 rev/min)``."""
    parts = _velocity_unit_parts(code)
    if parts is None:
        return f"0x{code:08X} (no angular velocity unit)"
    exponent, (angle, _), (time_unit, _) = parts
    return f"0x{code:08X} ({10.0**exponent:g} {angle}/{time_unit})"


def _need(data: bytes, size: int, what: str) -> None:
    if len(data) != size:
        raise WrongLengthError(f"{what} (expected {size} bytes)", data)


def _is_int(value: object) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)
