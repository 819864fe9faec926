"""Codec for the MIT mini-cheetah / CubeMars AK-series "MIT mode" CAN protocol.

Wire format (big-endian bit fields, unsigned fixed point over configured ranges)::

    command, 8 bytes, id = motor id
      0: p[15:8]  1: p[7:0]  2: v[11:4]  3: v[3:0]|kp[11:8]  4: kp[7:0]
      5: kd[11:4]  6: kd[3:0]|t[11:8]  7: t[7:0]
    reply, 6 bytes (8 on CubeMars firmware that appends temperature, error code)
      0: motor id  1: p[15:8]  2: p[7:0]  3: v[11:4]  4: v[3:0]|t[11:8]  5: t[7:0]
      [6: temperature  7: error code]
    special frames: FF FF FF FF FF FF FF FC enter motor mode,
                    ... FD exit motor mode, ... FE set current position to zero

``x`` maps to ``floor((x - min) * (2**bits - 1) / (max - min))`` (truncation, as
the reference ``float_to_uint``; so frames are byte-identical to the reference
host code) and back to ``min + raw * (max - min) / (2**bits - 1)``. Out-of-range
inputs are clamped to the range edge and the field is reported, never wrapped.
The motor firmware does *not* clamp its replies: a position past ±P_MAX wraps
around, so multi-turn tracking belongs upstream.

Sources checked (all agree on the layouts above):

- bgkatz/motorcontrol ``Core/Src/can.c`` (``unpack_cmd``, ``pack_reply``),
  ``Core/Src/math_ops.c`` (``float_to_uint``, ``uint_to_float``) and
  ``Core/Src/stm32f4xx_it.c`` (the FC/FD/FE special frames are tested before
  ``unpack_cmd``, so a command equal to one of them is obeyed as that special).
- The mini-cheetah SPIne host code (mbed ``main.cpp``: ``pack_cmd``,
  ``unpack_reply``, ``EnterMotorMode``, ``ExitMotorMode``, ``Zero``; limits
  P ±12.5, V ±65, KP 0..500, KD 0..5, T ±18).
- CubeMars "AK Series Actuator Driver Manual V1.0.8", §5.3 pp. 48-50
  (https://www.manualshelf.com/manual/cubemars/ak80-64-kv80/ak80-64-ak-series-actuator-driver-manual-v1-0-8-english-somali/page-48.html
  and ``page-49.html``, ``page-50.html``): special codes, both layouts, the
  per-model range table used for :data:`MIT_MODEL_LIMITS`.
- neurobionics/TMotorCANControl ``src/TMotorCANControl/mit_can.py``
  (``MIT_Params``, ``power_on``/``power_off``/``zero``, ``MIT_controller``,
  ``parse_MIT_message`` accepting 6- or 8-byte replies).
- bgkatz/motorcontrol issue #9: a candump of a real motor, pinned in the tests.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from types import MappingProxyType
from typing import Mapping

import can

from sea_control.core.config import require, require_finite
from sea_control.core.errors import ConfigError

from .errors import MalformedFrameError, NonFiniteValueError, ReservedFrameError, UnexpectedIdError
from .frames import make_message, payload_of

__all__ = [
    "COMMAND_DLC",
    "REPLY_DLCS",
    "FIELD_BITS",
    "MitSpecial",
    "MitLimits",
    "MIT_MODEL_LIMITS",
    "MitCommand",
    "MitReply",
    "EncodedFrame",
    "special_kind",
    "encode_command",
    "decode_command",
    "command_torque",
    "encode_reply",
    "decode_reply",
    "command_message",
    "special_message",
    "reply_from_message",
]

COMMAND_DLC = 8
"""Length of a command frame."""

REPLY_DLCS = (6, 8)
"""Accepted reply lengths: classic 6 bytes, or CubeMars' 8 with temperature and error code."""

FIELD_BITS: Mapping[str, int] = MappingProxyType(
    {"position": 16, "velocity": 12, "kp": 12, "kd": 12, "torque": 12}
)
"""Width of each fixed-point field on the wire."""

_COMMAND_FIELDS = ("position", "velocity", "kp", "kd", "torque")
_REPLY_FIELDS = ("position", "velocity", "torque")
_SPECIAL_PREFIX = b"\xff" * 7


class MitSpecial(Enum):
    """The reserved 8-byte frames that switch the motor's mode instead of commanding it."""

    ENTER_MOTOR_MODE = _SPECIAL_PREFIX + b"\xfc"
    EXIT_MOTOR_MODE = _SPECIAL_PREFIX + b"\xfd"
    SET_ZERO_POSITION = _SPECIAL_PREFIX + b"\xfe"


_RANGE_ATTRIBUTES = {
    field: (f"{prefix}_min", f"{prefix}_max")
    for field, prefix in {"position": "p", "velocity": "v", "kp": "kp", "kd": "kd", "torque": "t"}.items()
}
_SPECIALS = {member.value: member for member in MitSpecial}


@dataclass(frozen=True, slots=True)
class MitLimits:
    """Fixed-point ranges of one motor model; they must match the motor's firmware exactly.

    A mismatch silently rescales every value (a torque command of 1 N·m sent
    with AK80-9 ranges to an AK10-9 becomes about 3.6 N·m), so take the values
    from the motor's configuration tool when in doubt: the tables differ
    between firmware versions.

    Attributes
    ----------
    p_min, p_max
        Position range [rad].
    v_min, v_max
        Velocity range [rad/s].
    kp_min, kp_max
        Position gain range [N·m/rad].
    kd_min, kd_max
        Velocity gain range [N·m·s/rad].
    t_min, t_max
        Feed-forward and reported torque range [N·m].
    """

    p_min: float
    p_max: float
    v_min: float
    v_max: float
    kp_min: float
    kp_max: float
    kd_min: float
    kd_max: float
    t_min: float
    t_max: float
    _codes: Mapping[str, tuple[float, float, float, int]] = field(
        init=False, repr=False, compare=False, hash=False
    )
    """Per wire field ``(lo, hi, hi - lo, top code)``, built once: the codec's per-frame lookups."""

    def __post_init__(self) -> None:
        for prefix in ("p", "v", "kp", "kd", "t"):
            lo = getattr(self, f"{prefix}_min")
            hi = getattr(self, f"{prefix}_max")
            require_finite(lo, f"{prefix}_min")
            require_finite(hi, f"{prefix}_max")
            require(lo < hi, f"{prefix}_min", f"must be < {prefix}_max, got {lo!r} >= {hi!r}")
        codes = {}
        for name, (low, high) in _RANGE_ATTRIBUTES.items():
            lo, hi = getattr(self, low), getattr(self, high)
            codes[name] = (lo, hi, hi - lo, (1 << FIELD_BITS[name]) - 1)
        object.__setattr__(self, "_codes", MappingProxyType(codes))

    @classmethod
    def for_model(cls, model: str) -> MitLimits:
        """Return the published ranges of ``model`` (a key of :data:`MIT_MODEL_LIMITS`)."""
        try:
            return MIT_MODEL_LIMITS[model]
        except KeyError:
            known = ", ".join(MIT_MODEL_LIMITS)
            raise ConfigError("model", f"unknown MIT motor model {model!r} (known: {known})") from None

    def range_of(self, field: str) -> tuple[float, float]:
        """Return ``(min, max)`` of a wire field: position, velocity, kp, kd or torque."""
        low, high = _RANGE_ATTRIBUTES[field]  # ~20 calls per 1 kHz tick: no per-call dict or f-string
        return getattr(self, low), getattr(self, high)

    def step(self, field: str) -> float:
        """Return the quantisation step (one LSB) of a wire field, in its SI unit."""
        lo, hi = self.range_of(field)
        return (hi - lo) / ((1 << FIELD_BITS[field]) - 1)


def _symmetric(p: float, v: float, t: float) -> MitLimits:
    return MitLimits(-p, p, -v, v, 0.0, 500.0, 0.0, 5.0, -t, t)


MIT_MODEL_LIMITS: Mapping[str, MitLimits] = MappingProxyType(
    {
        # CubeMars AK Series Actuator Driver Manual V1.0.8, p. 50 (Kp 0..500, Kd 0..5 for all);
        # TMotorCANControl MIT_Params agrees except AK60-6 (it has V ±50) and lacks mini-cheetah.
        "AK10-9": _symmetric(12.5, 50.0, 65.0),
        "AK60-6": _symmetric(12.5, 45.0, 15.0),
        "AK70-10": _symmetric(12.5, 50.0, 25.0),
        "AK80-6": _symmetric(12.5, 76.0, 12.0),
        "AK80-9": _symmetric(12.5, 50.0, 18.0),
        "AK80-64": _symmetric(12.5, 8.0, 144.0),  # "AK80-80" in the manual's table
        # Original mini-cheetah actuator, SPIne host code "Value Limits".
        "mini-cheetah": _symmetric(12.5, 65.0, 18.0),
    }
)
"""Published ranges per motor model, by name."""


@dataclass(frozen=True, slots=True)
class MitCommand:
    """One impedance command; the motor applies τ = kp·(position − θ) + kd·(velocity − θ̇) + torque.

    Attributes
    ----------
    position, velocity
        Set-points [rad, rad/s].
    kp, kd
        Stiffness [N·m/rad] and damping [N·m·s/rad].
    torque
        Feed-forward torque [N·m].
    """

    position: float
    velocity: float
    kp: float
    kd: float
    torque: float


@dataclass(frozen=True, slots=True)
class MitReply:
    """One motor state reply.

    Attributes
    ----------
    motor_id
        Driver id from byte 0, identifying the sender.
    position, velocity, torque
        Output-side state [rad, rad/s, N·m]; "torque" is the firmware's
        estimate from q-axis current (CubeMars calls the field "current").
    temperature_raw, error_code
        Bytes 6 and 7 of an 8-byte CubeMars reply, as sent; ``None`` for 6-byte replies.
    """

    motor_id: int
    position: float
    velocity: float
    torque: float
    temperature_raw: int | None = None
    error_code: int | None = None


@dataclass(frozen=True, slots=True)
class EncodedFrame:
    """An encoded payload and the names of the fields clamped to a range edge to build it."""

    data: bytes
    clamped: tuple[str, ...] = ()


def _quantise(
    names: tuple[str, ...], values: tuple[float, ...], limits: MitLimits
) -> tuple[list[int], tuple[str, ...]]:
    """Check, clamp and quantise fields; return the raw ints and the names that were clamped."""
    raws: list[int] = []
    clamped: list[str] = []
    codes = limits._codes
    for name, value in zip(names, values):
        if not math.isfinite(value):
            raise NonFiniteValueError(name, value)
        lo, hi, span, top = codes[name]
        if value <= lo:
            if value < lo:
                clamped.append(name)
            raws.append(0)
        elif value >= hi:
            if value > hi:
                clamped.append(name)
            raws.append(top)
        else:  # the reference's float_to_uint: [lo, hi] onto [0, top] by truncation
            raws.append(min(top, int((value - lo) * top / span)))
    return raws, tuple(clamped)


def _decoded(limits: MitLimits, name: str, raw: int) -> float:
    """Field ``name`` of ``raw``: the reference's uint_to_float (exact at both edges)."""
    lo, _, span, top = limits._codes[name]
    return lo + raw * span / top


def special_kind(data: bytes) -> MitSpecial | None:
    """Return which special frame ``data`` is, or ``None`` for any other payload."""
    return _SPECIALS.get(
        bytes(data)
    )  # not MitSpecial(data): its ValueError for every ordinary frame cost ~5 us


def encode_command(cmd: MitCommand, limits: MitLimits) -> EncodedFrame:
    """Encode a command; values outside ``limits`` are clamped and listed in ``clamped``.

    Raises
    ------
    NonFiniteValueError
        If any field is NaN or infinite.
    ReservedFrameError
        If the frame would equal a special frame (every field at its maximum and
        the torque 1-3 LSB below), which the motor would obey as "exit motor
        mode" or "set zero" instead of as a command.
    """
    values = (cmd.position, cmd.velocity, cmd.kp, cmd.kd, cmd.torque)
    (p, v, kp, kd, t), clamped = _quantise(_COMMAND_FIELDS, values, limits)
    data = bytes(
        (
            p >> 8,
            p & 0xFF,
            v >> 4,
            ((v & 0xF) << 4) | (kp >> 8),
            kp & 0xFF,
            kd >> 4,
            ((kd & 0xF) << 4) | (t >> 8),
            t & 0xFF,
        )
    )
    special = special_kind(data)
    if special is not None:
        raise ReservedFrameError(f"command {cmd} encodes to the {special.name} frame; refusing to send it")
    return EncodedFrame(data, clamped)


def decode_command(data: bytes, limits: MitLimits) -> MitCommand:
    """Decode a command payload (the motor side; used by simulators and tests).

    Raises
    ------
    MalformedFrameError
        If the payload is not 8 bytes or is a special frame (check
        :func:`special_kind` first).
    """
    if len(data) != COMMAND_DLC:
        raise MalformedFrameError(f"MIT command must be {COMMAND_DLC} bytes, got {len(data)}", bytes(data))
    special = special_kind(data)
    if special is not None:
        raise MalformedFrameError(f"{special.name} frame is not a command", bytes(data))
    raws = (
        (data[0] << 8) | data[1],
        (data[2] << 4) | (data[3] >> 4),
        ((data[3] & 0xF) << 8) | data[4],
        (data[5] << 4) | (data[6] >> 4),
        ((data[6] & 0xF) << 8) | data[7],
    )
    p, v, kp, kd, t = (_decoded(limits, name, raw) for name, raw in zip(_COMMAND_FIELDS, raws))
    return MitCommand(position=p, velocity=v, kp=kp, kd=kd, torque=t)


def command_torque(data: bytes, limits: MitLimits) -> float:
    """The feed-forward torque an 8-byte command payload carries, as :func:`decode_command` gives it."""
    return _decoded(limits, "torque", ((data[6] & 0xF) << 8) | data[7])


def encode_reply(reply: MitReply, limits: MitLimits) -> EncodedFrame:
    """Encode a reply (the motor side; used by simulators and tests).

    Gives 6 bytes, or 8 when both ``temperature_raw`` and ``error_code`` are set.
    Values outside ``limits`` are clamped and listed, like :func:`encode_command`.

    Raises
    ------
    NonFiniteValueError
        If a state value is NaN or infinite.
    ValueError
        If the id, temperature or error code is not a byte, or only one of the last two is set.
    """
    extras = (reply.temperature_raw, reply.error_code)
    for name, byte in (
        ("motor_id", reply.motor_id),
        ("temperature_raw", extras[0]),
        ("error_code", extras[1]),
    ):
        if byte is not None and not 0 <= byte <= 0xFF:
            raise ValueError(f"{name} must fit in one byte, got {byte!r}")
    if (extras[0] is None) != (extras[1] is None):
        raise ValueError("set both temperature_raw and error_code (8-byte reply) or neither (6-byte reply)")
    values = (reply.position, reply.velocity, reply.torque)
    (p, v, t), clamped = _quantise(_REPLY_FIELDS, values, limits)
    data = bytes((reply.motor_id, p >> 8, p & 0xFF, v >> 4, ((v & 0xF) << 4) | (t >> 8), t & 0xFF))
    if extras[0] is not None and extras[1] is not None:
        data += bytes((extras[0], extras[1]))
    return EncodedFrame(data, clamped)


def decode_reply(data: bytes, limits: MitLimits, expected_id: int | None = None) -> MitReply:
    """Decode a reply payload, optionally checking it comes from motor ``expected_id``.

    Raises
    ------
    MalformedFrameError
        If the payload is neither 6 nor 8 bytes.
    UnexpectedIdError
        If ``expected_id`` is given and byte 0 differs from it.
    """
    if len(data) not in REPLY_DLCS:
        raise MalformedFrameError(f"MIT reply must be 6 or 8 bytes, got {len(data)}", bytes(data))
    if expected_id is not None and data[0] != expected_id:
        raise UnexpectedIdError("motor id", data[0], (expected_id,))
    raws = ((data[1] << 8) | data[2], (data[3] << 4) | (data[4] >> 4), ((data[4] & 0xF) << 8) | data[5])
    codes = limits._codes
    (p_lo, _, p_span, p_top), (v_lo, _, v_span, v_top), (t_lo, _, t_span, t_top) = (
        codes["position"],
        codes["velocity"],
        codes["torque"],
    )  # the reference's uint_to_float, as _decoded
    p, v, t = (
        p_lo + raws[0] * p_span / p_top,
        v_lo + raws[1] * v_span / v_top,
        t_lo + raws[2] * t_span / t_top,
    )
    temperature, error = (data[6], data[7]) if len(data) == 8 else (None, None)
    return MitReply(data[0], p, v, t, temperature, error)


def command_message(motor_id: int, encoded: EncodedFrame) -> can.Message:
    """Wrap an encoded command in a frame addressed to ``motor_id``."""
    if len(encoded.data) != COMMAND_DLC:
        raise ValueError(f"MIT command must be {COMMAND_DLC} bytes, got {len(encoded.data)}")
    return make_message(motor_id, encoded.data)


def special_message(motor_id: int, special: MitSpecial) -> can.Message:
    """Build the special frame ``special`` (enter/exit motor mode, set zero) for ``motor_id``."""
    return make_message(motor_id, special.value)


def reply_from_message(
    msg: can.Message,
    limits: MitLimits,
    expected_id: int | None = None,
    master_id: int | None = None,
) -> MitReply:
    """Decode a received reply frame.

    Parameters
    ----------
    msg
        The received frame.
    limits
        Ranges of the motor that sent it.
    expected_id
        If given, the motor id byte 0 must carry.
    master_id
        If given, the arbitration id replies must use (``CAN_MASTER`` in the
        reference firmware, 0 by default; CubeMars firmware varies, so this is opt-in).

    Raises
    ------
    MalformedFrameError, UnexpectedIdError
        As :func:`decode_reply`, plus for a non-classic frame or a wrong arbitration id.
    """
    data = payload_of(msg)
    if master_id is not None and msg.arbitration_id != master_id:
        raise UnexpectedIdError("reply arbitration id", msg.arbitration_id, (master_id,))
    return decode_reply(data, limits, expected_id)
