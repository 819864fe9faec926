"""sea_msgs_py.wire: the control path's CDR bytes agree with rclpy's messages, both ways, bad input
included."""

from __future__ import annotations

import math

import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

import sea_msgs_py as contract
from sea_control.core.types import SeaState
from sea_control import cdr

NAMES = ("left_actuator", "left_load")
STAMP = 1_734_600_000_123_456_789
STATE = SeaState(STAMP * 1e-9, 0.01, 0.2, 0.003, -0.1, 4.0, 1075.0 * (0.01 - 0.003))


def test_state_bytes_are_the_exact_cdr_of_the_message() -> None:
    data = contract.StateWire(NAMES).encode(STATE, STAMP)
    assert data == cdr.encode_joint_state(
        STAMP,
        NAMES,
        (STATE.theta_a, STATE.theta_l),
        (STATE.omega_a, STATE.omega_l),
        (STATE.tau_a, STATE.tau_l),
    )
    msg = deserialize_message(data, JointState)
    assert contract.msg_to_state(msg, NAMES) == STATE
    assert contract.stamp_to_ns(msg.header.stamp) == STAMP


def test_state_decoded_from_rclpy_bytes_equals_msg_to_state() -> None:
    wire = contract.StateWire(NAMES)
    data = serialize_message(contract.state_to_msg(STATE, STAMP, names=NAMES))
    assert wire.layout.read(data) is not None  # the fast path, despite rclpy's padding and trailing bytes
    assert wire.decode(data) == (STATE, STAMP)


def _state_msg(**fields) -> JointState:
    msg = contract.state_to_msg(STATE, STAMP, names=NAMES)
    for name, value in fields.items():
        setattr(msg, name, value)
    return msg


@pytest.mark.parametrize(
    "fields",
    [
        {"name": ["left_actuator"]},
        {"name": ["left_load", "left_actuator"]},
        {"name": ["actuator", "load"]},  # another SEA's joints
        {"position": [0.0]},
        {"effort": [0.0, 0.0, 0.0]},
        {"velocity": [math.nan, 0.0]},
        {"effort": [0.0, math.inf]},
        {"position": [1e308, 1e308], "velocity": [1e308, 1e308]},  # finite, though their sum is not
    ],
)
def test_any_other_layout_gives_what_msg_to_state_gives(fields) -> None:
    msg = _state_msg(**fields)
    try:
        expected: object = (contract.msg_to_state(msg, NAMES), STAMP)
    except contract.InvalidMessage as err:
        expected = err
    data = serialize_message(msg)
    if isinstance(expected, contract.InvalidMessage):
        with pytest.raises(contract.InvalidMessage) as raised:
            contract.StateWire(NAMES).decode(data)
        assert str(raised.value) == str(expected)
    else:
        assert contract.StateWire(NAMES).decode(data) == expected


def test_a_frame_id_takes_the_slow_path_and_is_accepted() -> None:
    msg = _state_msg()
    msg.header.frame_id = "sea"
    data = serialize_message(msg)
    wire = contract.StateWire(NAMES)
    assert wire.layout.read(data) is None
    assert wire.decode(data) == (STATE, STAMP)


@pytest.mark.parametrize("data", [b"", b"\x00\x01\x00\x00", b"\x00\x01\x00\x00" + b"\xff" * 40, bytes(200)])
def test_garbage_is_an_invalid_message_not_a_crash(data) -> None:
    with pytest.raises(contract.InvalidMessage):
        contract.StateWire(NAMES).decode(data)
    with pytest.raises(contract.InvalidMessage):
        contract.CommandWire(NAMES[0]).decode(data)


def test_command_bytes_round_trip_with_rclpy() -> None:
    wire = contract.CommandWire(NAMES[0])
    data = wire.encode(-2.5, STAMP)
    assert contract.msg_to_command(deserialize_message(data, JointState), NAMES[0]) == (-2.5, STAMP)
    rclpy_bytes = serialize_message(contract.command_to_msg(-2.5, contract.ns_to_stamp(STAMP), name=NAMES[0]))
    assert wire.layout.read(rclpy_bytes) is not None
    assert wire.decode(rclpy_bytes) == (-2.5, STAMP)


@pytest.mark.parametrize(
    "build",
    [
        lambda: JointState(name=["left_load"], effort=[1.0]),
        lambda: JointState(name=["left_actuator"], effort=[1.0, 2.0]),
        lambda: JointState(name=["left_actuator"], effort=[1.0], position=[0.0]),
        lambda: JointState(name=["left_actuator"], effort=[math.nan]),
    ],
)
def test_bad_commands_give_the_reason_msg_to_command_gives(build) -> None:
    msg = build()
    with pytest.raises(contract.InvalidMessage) as expected:
        contract.msg_to_command(msg, NAMES[0])
    with pytest.raises(contract.InvalidMessage) as raised:
        contract.CommandWire(NAMES[0]).decode(serialize_message(msg))
    assert str(raised.value) == str(expected.value)


@pytest.mark.parametrize("value", [0.0, -3.25, 1e300, math.inf])
def test_float64_both_ways(value) -> None:
    assert contract.encode_float64(value) == serialize_message(Float64(data=value))[:12]
    assert deserialize_message(contract.encode_float64(value), Float64).data == value
    assert contract.decode_float64(serialize_message(Float64(data=value))) == value
