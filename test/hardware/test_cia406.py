"""Byte-level tests of the CiA 406 encoder codec: TPDO, NMT, heartbeat, a virtual bus."""

from __future__ import annotations

import math

import can
import pytest
from hypothesis import given
from hypothesis import strategies as st

from sea_control.core.config import from_mapping
from sea_control.core.errors import ConfigError
from sea_control.hardware.cia406 import (
    NMT_COB_ID,
    Cia406Config,
    EncoderSample,
    NmtCommand,
    NmtState,
    decode_heartbeat,
    decode_message,
    decode_tpdo,
    encode_tpdo,
    heartbeat_cob_id,
    nmt_frame,
    nmt_message,
    tpdo_cob_id,
    tpdo_message,
)
from sea_control.hardware.errors import (
    MalformedFrameError,
    NonFiniteValueError,
    RawValueOutOfRangeError,
    UnexpectedIdError,
    ValueOutOfRangeError,
)
from sea_control.hardware.frames import make_message, payload_of

ROTARY = Cia406Config(node_id=3, counts_per_revolution=4096)
RPM = 2 * math.pi / 60
ROTARY_SPEED = Cia406Config(node_id=3, counts_per_revolution=4096, velocity_lsb=RPM)
LINEAR = Cia406Config(node_id=0x21, counts_per_metre=1e6, signed=True)  # 1 µm per count


# --- identifiers ------------------------------------------------------------


def test_default_cob_ids() -> None:
    assert tpdo_cob_id(3) == 0x183
    assert [tpdo_cob_id(0x7F, n) for n in (1, 2, 3, 4)] == [0x1FF, 0x2FF, 0x3FF, 0x4FF]
    assert heartbeat_cob_id(3) == 0x703
    assert NMT_COB_ID == 0x000


@pytest.mark.parametrize("node_id", [0, 128, -1])
def test_cob_ids_reject_invalid_nodes(node_id: int) -> None:
    with pytest.raises(ValueError):
        tpdo_cob_id(node_id)
    with pytest.raises(ValueError):
        heartbeat_cob_id(node_id)


# --- NMT ----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("command", "node_id", "expected"),
    [
        (NmtCommand.START_REMOTE_NODE, 3, "01 03"),
        (NmtCommand.STOP_REMOTE_NODE, 3, "02 03"),
        (NmtCommand.ENTER_PRE_OPERATIONAL, 0x7F, "80 7F"),
        (NmtCommand.RESET_NODE, 3, "81 03"),
        (NmtCommand.RESET_COMMUNICATION, 3, "82 03"),
        (NmtCommand.START_REMOTE_NODE, 0, "01 00"),
    ],
)
def test_nmt_frames(command: NmtCommand, node_id: int, expected: str) -> None:
    assert nmt_frame(command, node_id) == bytes.fromhex(expected)
    msg = nmt_message(command, node_id)
    assert (msg.arbitration_id, bytes(msg.data), msg.dlc, msg.is_extended_id) == (
        0,
        bytes.fromhex(expected),
        2,
        False,
    )


def test_nmt_rejects_invalid_node() -> None:
    with pytest.raises(ValueError):
        nmt_frame(NmtCommand.START_REMOTE_NODE, 128)


@pytest.mark.parametrize(
    ("byte", "state"),
    [
        (0x00, NmtState.BOOT_UP),
        (0x04, NmtState.STOPPED),
        (0x05, NmtState.OPERATIONAL),
        (0x7F, NmtState.PRE_OPERATIONAL),
        (0x85, NmtState.OPERATIONAL),  # node-guarding toggle bit set
    ],
)
def test_heartbeat_states(byte: int, state: NmtState) -> None:
    assert decode_heartbeat(bytes((byte,))) is state


@pytest.mark.parametrize("payload", ["", "05 00", "03", "7E"])
def test_bad_heartbeats_are_malformed(payload: str) -> None:
    with pytest.raises(MalformedFrameError):
        decode_heartbeat(bytes.fromhex(payload))


# --- TPDO layout --------------------------------------------------------------


def test_position_is_little_endian_unsigned32() -> None:
    sample = decode_tpdo(bytes.fromhex("78 56 34 12"), ROTARY)
    assert sample == EncoderSample(3, 0x12345678 * 2 * math.pi / 4096, None, 0x12345678, None)


def test_position_range_edges_unsigned_and_signed() -> None:
    assert decode_tpdo(bytes(4), ROTARY).position == 0.0
    assert decode_tpdo(bytes.fromhex("FF FF FF FF"), ROTARY).raw_position == 0xFFFFFFFF
    signed = Cia406Config(node_id=3, counts_per_revolution=4096, signed=True)
    assert decode_tpdo(bytes.fromhex("FF FF FF FF"), signed).raw_position == -1
    assert decode_tpdo(bytes.fromhex("00 00 00 80"), signed).raw_position == -(1 << 31)
    assert decode_tpdo(bytes.fromhex("FF FF FF 7F"), signed).raw_position == (1 << 31) - 1


def test_one_revolution_is_two_pi() -> None:
    assert decode_tpdo(bytes.fromhex("00 10 00 00"), ROTARY).position == pytest.approx(2 * math.pi)


def test_speed_follows_position_as_int16() -> None:
    sample = decode_tpdo(bytes.fromhex("00 04 00 00 FE FF"), ROTARY_SPEED)
    assert sample.position == pytest.approx(math.pi / 2)
    assert sample.raw_velocity == -2
    assert sample.velocity == pytest.approx(-2 * RPM)
    edges = [
        decode_tpdo(bytes.fromhex(f"00 00 00 00 {v}"), ROTARY_SPEED).raw_velocity for v in ("00 80", "FF 7F")
    ]
    assert edges == [-32768, 32767]


def test_direction_and_offset() -> None:
    config = Cia406Config(node_id=3, counts_per_revolution=4096, offset_counts=1000, direction=-1)
    assert decode_tpdo((1000).to_bytes(4, "little"), config).position == 0.0
    assert decode_tpdo((2024).to_bytes(4, "little"), config).position == pytest.approx(-math.pi / 2)
    assert encode_tpdo(-math.pi / 2, config) == (2024).to_bytes(4, "little")


def test_linear_signed_position_in_metres() -> None:
    assert encode_tpdo(-0.005, LINEAR) == bytes.fromhex("78 EC FF FF")  # -5000 counts
    assert decode_tpdo(bytes.fromhex("78 EC FF FF"), LINEAR).position == pytest.approx(-0.005)


def test_encode_literal_frames() -> None:
    assert encode_tpdo(0.0, ROTARY) == bytes(4)
    assert encode_tpdo(0x12345678 * 2 * math.pi / 4096, ROTARY) == bytes.fromhex("78 56 34 12")
    assert encode_tpdo(math.pi / 2, ROTARY_SPEED, velocity=-2 * RPM) == bytes.fromhex("00 04 00 00 FE FF")


def test_tpdo_message_is_a_standard_frame() -> None:
    msg = tpdo_message(0.0, ROTARY_SPEED, velocity=0.0)
    assert (msg.arbitration_id, msg.dlc, msg.is_extended_id) == (0x183, 6, False)


# --- encoding errors ----------------------------------------------------------


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_values_raise(bad: float) -> None:
    with pytest.raises(NonFiniteValueError):
        encode_tpdo(bad, ROTARY)
    with pytest.raises(NonFiniteValueError):
        encode_tpdo(0.0, ROTARY_SPEED, velocity=bad)


def test_unrepresentable_values_raise_instead_of_wrapping() -> None:
    with pytest.raises(ValueOutOfRangeError):
        encode_tpdo(-1e-3, ROTARY)  # negative count on an unsigned encoder
    with pytest.raises(ValueOutOfRangeError):
        encode_tpdo(2.0**32 * 2 * math.pi / 4096, ROTARY)
    with pytest.raises(ValueOutOfRangeError):
        encode_tpdo(0.0, ROTARY_SPEED, velocity=32768 * RPM)
    limited = Cia406Config(node_id=3, counts_per_revolution=4096, measuring_range=1 << 12)
    with pytest.raises(ValueOutOfRangeError):
        encode_tpdo(2 * math.pi, limited)


def test_velocity_must_match_the_mapping() -> None:
    with pytest.raises(ValueError):
        encode_tpdo(0.0, ROTARY, velocity=1.0)
    with pytest.raises(ValueError):
        encode_tpdo(0.0, ROTARY_SPEED)


# --- malformed frames ---------------------------------------------------------


@pytest.mark.parametrize(
    ("config", "length"), [(ROTARY, 3), (ROTARY, 5), (ROTARY, 8), (ROTARY_SPEED, 4), (ROTARY_SPEED, 8)]
)
def test_wrong_dlc_is_malformed(config: Cia406Config, length: int) -> None:
    with pytest.raises(MalformedFrameError):
        decode_tpdo(bytes(length), config)


def test_position_beyond_the_measuring_range_is_out_of_range() -> None:
    config = Cia406Config(node_id=3, counts_per_revolution=4096, measuring_range=1 << 29)
    assert decode_tpdo(((1 << 29) - 1).to_bytes(4, "little"), config).raw_position == (1 << 29) - 1
    with pytest.raises(RawValueOutOfRangeError) as info:
        decode_tpdo((1 << 29).to_bytes(4, "little"), config)
    assert isinstance(info.value, MalformedFrameError)


def test_decode_message_dispatches_on_cob_id() -> None:
    sample = decode_message(make_message(0x183, bytes.fromhex("00 04 00 00 00 00")), ROTARY_SPEED)
    assert isinstance(sample, EncoderSample) and sample.position == pytest.approx(math.pi / 2)
    assert decode_message(make_message(0x703, b"\x05"), ROTARY_SPEED) is NmtState.OPERATIONAL


@pytest.mark.parametrize("cob_id", [0x184, 0x283, 0x583, 0x000, 0x704])
def test_unknown_cob_id_is_unexpected(cob_id: int) -> None:
    with pytest.raises(UnexpectedIdError) as info:
        decode_message(make_message(cob_id, bytes(4)), ROTARY)
    assert info.value.received == cob_id
    assert info.value.expected == (0x183, 0x703)


def test_tpdo_number_moves_the_cob_id() -> None:
    config = Cia406Config(node_id=3, counts_per_revolution=4096, tpdo=2)
    assert decode_message(make_message(0x283, bytes(4)), config).raw_position == 0  # type: ignore[union-attr]
    with pytest.raises(UnexpectedIdError):
        decode_message(make_message(0x183, bytes(4)), config)


# --- configuration ------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"node_id": 0}, "node_id"),
        ({"node_id": 128}, "node_id"),
        ({"node_id": True}, "node_id"),
        ({"counts_per_revolution": 0.0}, "counts_per_revolution"),
        ({"counts_per_revolution": math.nan}, "counts_per_revolution"),
        ({"counts_per_revolution": None}, "counts_per_revolution"),
        ({"counts_per_metre": 1e6}, "counts_per_revolution"),
        ({"direction": 0}, "direction"),
        ({"velocity_lsb": -1.0}, "velocity_lsb"),
        ({"signed": True, "measuring_range": 4096}, "measuring_range"),
        ({"measuring_range": 0}, "measuring_range"),
        ({"tpdo": 5}, "tpdo"),
        ({"offset_counts": 1.5}, "offset_counts"),
    ],
)
def test_invalid_configs_raise_a_config_error(kwargs: dict[str, object], field: str) -> None:
    base: dict[str, object] = {"node_id": 3, "counts_per_revolution": 4096}
    with pytest.raises(ConfigError) as info:
        Cia406Config(**(base | kwargs))  # type: ignore[arg-type]
    assert info.value.field == field


def test_linear_resolution_is_validated_and_scales_to_metres() -> None:
    with pytest.raises(ConfigError) as info:
        Cia406Config(node_id=3, counts_per_metre=math.inf)
    assert info.value.field == "counts_per_metre"
    assert LINEAR.position_lsb == pytest.approx(1e-6)
    assert ROTARY.position_lsb == pytest.approx(2 * math.pi / 4096)


def test_config_reads_from_a_plain_mapping() -> None:
    config = from_mapping(Cia406Config, {"node_id": 3, "counts_per_revolution": 4096, "velocity_lsb": RPM})
    assert config == ROTARY_SPEED
    with pytest.raises(ConfigError):
        from_mapping(Cia406Config, {"node_id": 3, "counts_per_rev": 4096})


# --- round trips --------------------------------------------------------------


@given(position=st.floats(min_value=0.0, max_value=(2**32 - 1) * 2 * math.pi / 4096 - 1e-3))
def test_property_rotary_round_trip_within_half_a_count(position: float) -> None:
    back = decode_tpdo(encode_tpdo(position, ROTARY), ROTARY).position
    assert abs(back - position) <= 0.5 * ROTARY.position_lsb * (1 + 1e-9) + 1e-12 * abs(position)


@given(
    position=st.floats(min_value=-2.0, max_value=2.0),
    velocity=st.floats(min_value=-3000.0, max_value=3000.0),
    direction=st.sampled_from([1, -1]),
    offset=st.integers(min_value=-(10**6), max_value=10**6),
)
def test_property_linear_round_trip_within_half_a_count(
    position: float, velocity: float, direction: int, offset: int
) -> None:
    config = Cia406Config(
        node_id=1,
        counts_per_metre=1e6,
        signed=True,
        direction=direction,
        offset_counts=offset,
        velocity_lsb=0.1,
    )
    sample = decode_tpdo(encode_tpdo(position, config, velocity=velocity), config)
    assert abs(sample.position - position) <= 0.5e-6 * (1 + 1e-9)
    assert sample.velocity is not None and abs(sample.velocity - velocity) <= 0.05 * (1 + 1e-9)


# --- python-can virtual bus (bus_pair: conftest.py) ------------------------------


def test_round_trip_through_a_virtual_bus(bus_pair: tuple[can.BusABC, can.BusABC]) -> None:
    master, encoder = bus_pair
    config = ROTARY_SPEED

    master.send(nmt_message(NmtCommand.START_REMOTE_NODE, config.node_id))
    nmt = encoder.recv(timeout=1.0)
    assert nmt is not None and nmt.arbitration_id == NMT_COB_ID
    assert payload_of(nmt) == bytes((NmtCommand.START_REMOTE_NODE, config.node_id))

    encoder.send(make_message(heartbeat_cob_id(config.node_id), bytes((NmtState.OPERATIONAL,))))
    encoder.send(tpdo_message(1.25, config, velocity=-3.0))

    heartbeat = master.recv(timeout=1.0)
    assert heartbeat is not None and decode_message(heartbeat, config) is NmtState.OPERATIONAL
    tpdo = master.recv(timeout=1.0)
    assert tpdo is not None
    sample = decode_message(tpdo, config)
    assert isinstance(sample, EncoderSample)
    assert sample.position == pytest.approx(1.25, abs=0.5 * config.position_lsb)
    assert sample.velocity == pytest.approx(-3.0, abs=0.5 * RPM)
