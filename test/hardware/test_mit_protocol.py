"""Byte-level tests of the MIT-mode codec: literal frames, clamping, errors, a virtual bus."""

from __future__ import annotations

import dataclasses
import math

import can
import pytest
from hypothesis import given
from hypothesis import strategies as st

from sea_control.core.errors import ConfigError
from sea_control.hardware.errors import (
    CanProtocolError,
    MalformedFrameError,
    NonFiniteValueError,
    ReservedFrameError,
    UnexpectedIdError,
)
from sea_control.hardware.frames import payload_of
from sea_control.hardware.mit_protocol import (
    MIT_MODEL_LIMITS,
    MitCommand,
    MitLimits,
    MitReply,
    MitSpecial,
    command_message,
    command_torque,
    decode_command,
    decode_reply,
    encode_command,
    encode_reply,
    reply_from_message,
    special_kind,
    special_message,
)

AK80_9 = MitLimits.for_model("AK80-9")  # P ±12.5, V ±50, KP 0..500, KD 0..5, T ±18
FIELDS = ("position", "velocity", "kp", "kd", "torque")


def centre_of(raw: int, lo: float, hi: float, bits: int) -> float:
    """A value in the middle of quantisation cell ``raw``, robust to float rounding."""
    return lo + (raw + 0.5) * (hi - lo) / ((1 << bits) - 1)


# --- special frames ---------------------------------------------------------


@pytest.mark.parametrize(
    ("special", "hex_bytes"),
    [
        (MitSpecial.ENTER_MOTOR_MODE, "FF FF FF FF FF FF FF FC"),
        (MitSpecial.EXIT_MOTOR_MODE, "FF FF FF FF FF FF FF FD"),
        (MitSpecial.SET_ZERO_POSITION, "FF FF FF FF FF FF FF FE"),
    ],
)
def test_special_frames_are_the_published_bytes(special: MitSpecial, hex_bytes: str) -> None:
    assert special.value == bytes.fromhex(hex_bytes)
    assert special_kind(bytes.fromhex(hex_bytes)) is special
    msg = special_message(7, special)
    assert (msg.arbitration_id, bytes(msg.data), msg.dlc, msg.is_extended_id) == (7, special.value, 8, False)


@pytest.mark.parametrize(
    "hex_bytes", ["FF FF FF FF FF FF FF FF", "FF FF FF FF FF FF FF FB", "FF FF FF FF FF FF FC"]
)
def test_other_payloads_are_not_special(hex_bytes: str) -> None:
    assert special_kind(bytes.fromhex(hex_bytes)) is None


# --- command layout ---------------------------------------------------------


def test_command_at_lower_edges_is_all_zero() -> None:
    enc = encode_command(MitCommand(-12.5, -50.0, 0.0, 0.0, -18.0), AK80_9)
    assert enc.data == bytes(8)
    assert enc.clamped == ()


def test_command_at_upper_edges_is_all_ones() -> None:
    enc = encode_command(MitCommand(12.5, 50.0, 500.0, 5.0, 18.0), AK80_9)
    assert enc.data == bytes.fromhex("FF FF FF FF FF FF FF FF")
    assert enc.clamped == ()


def test_command_at_midpoints_truncates_like_the_reference() -> None:
    # 32767.5 -> 0x7FFF for position; 2047.5 -> 0x7FF for each 12-bit field.
    enc = encode_command(MitCommand(0.0, 0.0, 250.0, 2.5, 0.0), AK80_9)
    assert enc.data == bytes.fromhex("7F FF 7F F7 FF 7F F7 FF")


def test_zero_command_matches_a_captured_real_frame() -> None:
    # candump of a real motor in bgkatz/motorcontrol issue #9: "001 [8] 7F FF 7F F0 00 00 07 FF".
    enc = encode_command(MitCommand(0.0, 0.0, 0.0, 0.0, 0.0), AK80_9)
    assert enc.data == bytes.fromhex("7F FF 7F F0 00 00 07 FF")


def test_command_fields_land_in_their_nibbles() -> None:
    raws = {"position": 0x1234, "velocity": 0x567, "kp": 0x89A, "kd": 0xBCD, "torque": 0xEF0}
    values = {
        name: centre_of(raw, *AK80_9.range_of(name), 16 if name == "position" else 12)
        for name, raw in raws.items()
    }
    enc = encode_command(MitCommand(**values), AK80_9)
    assert enc.data == bytes.fromhex("12 34 56 78 9A BC DE F0")


def test_command_decodes_back_from_literal_bytes() -> None:
    cmd = decode_command(bytes.fromhex("FF FF 00 08 00 7F F0 00"), AK80_9)
    assert cmd.position == 12.5
    assert cmd.velocity == -50.0
    assert cmd.kp == pytest.approx(0x800 * 500 / 4095)
    assert cmd.kd == pytest.approx(0x7FF * 5 / 4095)
    assert cmd.torque == -18.0


def test_command_message_is_a_standard_frame_to_the_motor() -> None:
    msg = command_message(3, encode_command(MitCommand(0.0, 0.0, 0.0, 0.0, 0.0), AK80_9))
    assert (msg.arbitration_id, msg.dlc, msg.is_extended_id, msg.is_remote_frame) == (3, 8, False, False)


# --- clamping ---------------------------------------------------------------


def test_values_beyond_the_edges_are_clamped_and_named() -> None:
    enc = encode_command(MitCommand(20.0, -60.0, -1.0, 5.0, 1e6), AK80_9)
    assert enc.clamped == ("position", "velocity", "kp", "torque")
    assert enc.data == encode_command(MitCommand(12.5, -50.0, 0.0, 5.0, 18.0), AK80_9).data


def test_clamping_is_to_the_edge_not_a_wrap() -> None:
    just_over = encode_command(MitCommand(12.5 + 1e-9, 0.0, 0.0, 0.0, 0.0), AK80_9)
    assert just_over.data[:2] == b"\xff\xff"
    assert just_over.clamped == ("position",)


@pytest.mark.parametrize("field", FIELDS)
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_command_values_raise(field: str, bad: float) -> None:
    values = dict.fromkeys(FIELDS, 0.0) | {field: bad}
    with pytest.raises(NonFiniteValueError) as info:
        encode_command(MitCommand(**values), AK80_9)
    assert info.value.field == field
    assert isinstance(info.value, ValueError)


@pytest.mark.parametrize("torque_raw", [0xFFC, 0xFFD, 0xFFE])
def test_commands_that_would_be_special_frames_are_refused(torque_raw: int) -> None:
    torque = centre_of(torque_raw, -18.0, 18.0, 12)
    with pytest.raises(ReservedFrameError):
        encode_command(MitCommand(12.5, 50.0, 500.0, 5.0, torque), AK80_9)


def test_the_neighbour_of_a_special_frame_is_allowed() -> None:
    torque = centre_of(0xFFB, -18.0, 18.0, 12)
    enc = encode_command(MitCommand(12.5, 50.0, 500.0, 5.0, torque), AK80_9)
    assert enc.data == bytes.fromhex("FF FF FF FF FF FF FF FB")


# --- reply layout -----------------------------------------------------------


def test_reply_matches_a_captured_real_frame() -> None:
    # Same capture: "000 [6] 01 85 20 80 07 FF".
    reply = decode_reply(bytes.fromhex("01 85 20 80 07 FF"), AK80_9, expected_id=1)
    assert reply.motor_id == 1
    assert reply.position == pytest.approx(-12.5 + 0x8520 * 25 / 65535)
    assert reply.velocity == pytest.approx(-50 + 0x800 * 100 / 4095)
    assert reply.torque == pytest.approx(-18 + 0x7FF * 36 / 4095)
    assert (reply.temperature_raw, reply.error_code) == (None, None)


def test_reply_edges_decode_exactly() -> None:
    low = decode_reply(bytes.fromhex("05 00 00 00 00 00"), AK80_9)
    high = decode_reply(bytes.fromhex("05 FF FF FF FF FF"), AK80_9)
    assert (low.position, low.velocity, low.torque) == (-12.5, -50.0, -18.0)
    assert (high.position, high.velocity, high.torque) == (12.5, 50.0, 18.0)


def test_reply_fields_come_from_their_nibbles() -> None:
    reply = decode_reply(bytes.fromhex("09 12 34 56 78 9A"), AK80_9)
    assert reply.position == pytest.approx(-12.5 + 0x1234 * 25 / 65535)
    assert reply.velocity == pytest.approx(-50 + 0x567 * 100 / 4095)
    assert reply.torque == pytest.approx(-18 + 0x89A * 36 / 4095)


def test_eight_byte_cubemars_reply_carries_temperature_and_error() -> None:
    reply = decode_reply(bytes.fromhex("02 80 00 80 08 00 28 03"), AK80_9)
    assert (reply.motor_id, reply.temperature_raw, reply.error_code) == (2, 0x28, 3)


def test_reply_encodes_to_literal_bytes() -> None:
    enc = encode_reply(MitReply(1, -12.5, 50.0, 0.0), AK80_9)
    assert enc.data == bytes.fromhex("01 00 00 FF F7 FF")
    enc8 = encode_reply(MitReply(1, -12.5, 50.0, 0.0, temperature_raw=40, error_code=0), AK80_9)
    assert enc8.data == bytes.fromhex("01 00 00 FF F7 FF 28 00")


def test_reply_encoding_clamps_and_counts() -> None:
    assert encode_reply(MitReply(1, 13.0, 0.0, -19.0), AK80_9).clamped == ("position", "torque")


@pytest.mark.parametrize(
    "reply",
    [
        MitReply(256, 0.0, 0.0, 0.0),
        MitReply(1, 0.0, 0.0, 0.0, temperature_raw=40),
        MitReply(1, 0, 0, 0, 300, 0),
    ],
)
def test_reply_encoding_rejects_bad_bytes(reply: MitReply) -> None:
    with pytest.raises(ValueError):
        encode_reply(reply, AK80_9)


# --- malformed frames -------------------------------------------------------


@pytest.mark.parametrize("length", [0, 1, 5, 7, 9])
def test_reply_of_wrong_length_is_malformed(length: int) -> None:
    with pytest.raises(MalformedFrameError):
        decode_reply(bytes(length), AK80_9)


def test_reply_from_another_motor_is_an_unexpected_id() -> None:
    with pytest.raises(UnexpectedIdError) as info:
        decode_reply(bytes.fromhex("01 85 20 80 07 FF"), AK80_9, expected_id=2)
    assert (info.value.received, info.value.expected) == (1, (2,))


@pytest.mark.parametrize("length", [0, 6, 7, 9])
def test_command_of_wrong_length_is_malformed(length: int) -> None:
    with pytest.raises(MalformedFrameError):
        decode_command(bytes(length), AK80_9)


@pytest.mark.parametrize("special", list(MitSpecial))
def test_special_frame_is_not_decoded_as_a_command(special: MitSpecial) -> None:
    with pytest.raises(MalformedFrameError):
        decode_command(special.value, AK80_9)


def test_reply_message_checks_frame_kind_and_master_id() -> None:
    good = can.Message(arbitration_id=0, data=bytes.fromhex("01 85 20 80 07 FF"), is_extended_id=False)
    assert reply_from_message(good, AK80_9, expected_id=1, master_id=0).motor_id == 1
    with pytest.raises(UnexpectedIdError):
        reply_from_message(good, AK80_9, master_id=0x10)
    extended = can.Message(arbitration_id=0, data=good.data, is_extended_id=True)
    with pytest.raises(MalformedFrameError):
        reply_from_message(extended, AK80_9)


def test_decoding_failures_share_the_can_protocol_error_base() -> None:
    with pytest.raises(CanProtocolError):
        decode_reply(b"", AK80_9)
    with pytest.raises(CanProtocolError):
        decode_reply(b"\x01" * 6, AK80_9, expected_id=9)


# --- limits -----------------------------------------------------------------


@pytest.mark.parametrize(
    ("model", "v_max", "t_max"),
    [
        ("AK10-9", 50.0, 65.0),
        ("AK60-6", 45.0, 15.0),
        ("AK70-10", 50.0, 25.0),
        ("AK80-6", 76.0, 12.0),
        ("AK80-9", 50.0, 18.0),
        ("AK80-64", 8.0, 144.0),
        ("mini-cheetah", 65.0, 18.0),
    ],
)
def test_model_limits_are_the_published_values(model: str, v_max: float, t_max: float) -> None:
    limits = MitLimits.for_model(model)
    assert limits == MIT_MODEL_LIMITS[model]
    assert (limits.p_min, limits.p_max) == (-12.5, 12.5)
    assert (limits.v_min, limits.v_max, limits.t_min, limits.t_max) == (-v_max, v_max, -t_max, t_max)
    assert (limits.kp_min, limits.kp_max, limits.kd_min, limits.kd_max) == (0.0, 500.0, 0.0, 5.0)


def test_unknown_model_names_the_known_ones() -> None:
    with pytest.raises(ConfigError, match="AK80-9"):
        MitLimits.for_model("AK99-1")


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"p_min": 12.5}, "p_min"),
        ({"v_max": -60.0}, "v_min"),
        ({"kd_max": math.nan}, "kd_max"),
        ({"t_min": -math.inf}, "t_min"),
    ],
)
def test_invalid_limits_raise_a_config_error(changes: dict[str, float], field: str) -> None:
    with pytest.raises(ConfigError) as info:
        dataclasses.replace(AK80_9, **changes)
    assert info.value.field == field


def test_limits_are_frozen_and_steps_are_one_lsb() -> None:
    with pytest.raises(dataclasses.FrozenInstanceError):
        AK80_9.p_max = 1.0  # type: ignore[misc]
    assert AK80_9.step("position") == pytest.approx(25 / 65535)
    assert AK80_9.step("torque") == pytest.approx(36 / 4095)


# --- round trips ------------------------------------------------------------


def assert_within_one_step(sent: float, received: float, step: float) -> None:
    # Truncation: the decoded value is at most one step below the sent one, never above.
    assert sent - step * (1 + 1e-9) <= received <= sent + step * 1e-9


def test_command_round_trip_is_within_one_step() -> None:
    cmd = MitCommand(1.234, -3.21, 12.3, 0.45, -2.5)
    back = decode_command(encode_command(cmd, AK80_9).data, AK80_9)
    for name in FIELDS:
        assert_within_one_step(getattr(cmd, name), getattr(back, name), AK80_9.step(name))


def in_range(limits: MitLimits, field: str) -> st.SearchStrategy[float]:
    lo, hi = limits.range_of(field)
    return st.floats(min_value=lo, max_value=hi, allow_nan=False)


@given(
    model=st.sampled_from(sorted(MIT_MODEL_LIMITS)),
    fractions=st.tuples(*(st.floats(min_value=0.0, max_value=1.0) for _ in FIELDS)),
)
def test_property_command_round_trip_error_is_at_most_one_step(
    model: str, fractions: tuple[float, ...]
) -> None:
    limits = MIT_MODEL_LIMITS[model]
    values = {}
    for name, fraction in zip(FIELDS, fractions):
        lo, hi = limits.range_of(name)
        values[name] = min(max(lo + fraction * (hi - lo), lo), hi)
    try:
        enc = encode_command(MitCommand(**values), limits)
    except ReservedFrameError:
        return
    assert enc.clamped == ()
    back = decode_command(enc.data, limits)
    for name in FIELDS:
        assert_within_one_step(values[name], getattr(back, name), limits.step(name))


@given(
    position=st.floats(allow_nan=False, allow_infinity=False, min_value=-1e6, max_value=1e6),
    velocity=in_range(AK80_9, "velocity"),
    torque=st.floats(allow_nan=False, allow_infinity=False, min_value=-1e6, max_value=1e6),
)
def test_property_reply_round_trip_clamps_then_quantises(
    position: float, velocity: float, torque: float
) -> None:
    enc = encode_reply(MitReply(4, position, velocity, torque), AK80_9)
    outside = {
        name: not AK80_9.range_of(name)[0] <= v <= AK80_9.range_of(name)[1]
        for name, v in (("position", position), ("torque", torque))
    }
    expected_clamped = tuple(name for name, out in outside.items() if out)
    assert enc.clamped == expected_clamped
    back = decode_reply(enc.data, AK80_9, expected_id=4)
    for name, sent in (("position", position), ("velocity", velocity), ("torque", torque)):
        lo, hi = AK80_9.range_of(name)
        assert_within_one_step(min(max(sent, lo), hi), getattr(back, name), AK80_9.step(name))


# --- python-can virtual bus (bus_pair: conftest.py) ------------------------------


def test_round_trip_through_a_virtual_bus(bus_pair: tuple[can.BusABC, can.BusABC]) -> None:
    host, motor = bus_pair
    motor_id, master_id = 3, 0

    host.send(special_message(motor_id, MitSpecial.ENTER_MOTOR_MODE))
    cmd = MitCommand(position=0.5, velocity=-1.0, kp=20.0, kd=0.5, torque=2.0)
    host.send(command_message(motor_id, encode_command(cmd, AK80_9)))

    first = motor.recv(timeout=1.0)
    assert first is not None and first.arbitration_id == motor_id
    assert special_kind(payload_of(first)) is MitSpecial.ENTER_MOTOR_MODE

    second = motor.recv(timeout=1.0)
    assert second is not None and special_kind(payload_of(second)) is None
    received = decode_command(payload_of(second), AK80_9)
    for name in FIELDS:
        assert_within_one_step(getattr(cmd, name), getattr(received, name), AK80_9.step(name))

    state = MitReply(motor_id, position=0.49, velocity=-0.9, torque=1.8)
    motor.send(
        can.Message(arbitration_id=master_id, data=encode_reply(state, AK80_9).data, is_extended_id=False)
    )
    answer = host.recv(timeout=1.0)
    assert answer is not None
    reply = reply_from_message(answer, AK80_9, expected_id=motor_id, master_id=master_id)
    assert reply.motor_id == motor_id
    for name in ("position", "velocity", "torque"):
        assert_within_one_step(getattr(state, name), getattr(reply, name), AK80_9.step(name))


@given(st.floats(-20.0, 20.0))
def test_command_torque_reads_what_decode_command_reads(torque: float) -> None:
    limits = MitLimits.for_model("AK80-9")
    data = encode_command(MitCommand(0.0, 0.0, 0.0, 0.0, torque), limits).data
    assert command_torque(data, limits) == decode_command(data, limits).torque
