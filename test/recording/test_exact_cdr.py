"""Simulated recordings are byte-deterministic exact CDR that independent readers decode.

rclpy's ``serialize_message`` left padding uninitialised and appended stray bytes after a JointState
with empty arrays (``motor_command``, ``controller_state``): two identical runs differed, and rosbags
refused half the messages ("CDR message size mismatch"). The encoders of
:mod:`sea_control.cdr` are checked here byte for byte against rosbags' serializer, and a
simulated recording is read back with rosbags' reader, mcap-ros2-support and rclpy.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

import sea_msgs_py as contract
from sea_control.core.scenario import load_scenarios
from sea_control.core.simulator import simulate
from sea_control.core.types import SeaState
from sea_control.paths import scenario_dir
from sea_control import cdr
from sea_control.recording import Recording
from sea_control.recording.simulated import write_sim_recording


@pytest.fixture(scope="module")
def impedance_result():
    sc = load_scenarios(scenario_dir() / "table2_ipc_settings.yaml")["table2/baseline"]
    return simulate(dataclasses.replace(sc, duration=0.5))


@pytest.fixture(scope="module")
def typestore():
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


def _rosbags_joint_state(store, stamp_ns, name, position=(), velocity=(), effort=()):
    t = store.types
    sec, nanosec = divmod(stamp_ns, 1_000_000_000)
    header = t["std_msgs/msg/Header"](
        stamp=t["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec), frame_id=""
    )
    return t["sensor_msgs/msg/JointState"](
        header=header,
        name=list(name),
        position=np.array(position, dtype=float),
        velocity=np.array(velocity, dtype=float),
        effort=np.array(effort, dtype=float),
    )


@pytest.mark.parametrize(
    "name,position,velocity,effort",
    [
        (["actuator", "load"], [0.1, -2.5], [3.0, 4.0], [5.0, 6.0]),  # joint_states
        (["actuator"], [], [], [1.5]),  # motor_command: empty arrays first
        (["setpoint", "theta_am", "j_hat"], [1.0, 2.0, 3.0], [], []),  # controller_state: empty arrays last
        (["a", "bb", "ccc", "dddd", "eeeee"], [1.0] * 5, [2.0], []),  # every string padding length
        ([], [], [], []),
    ],
)
def test_encoder_is_byte_identical_to_rosbags_and_decodes_in_rclpy(
    typestore, name, position, velocity, effort
):
    from rclpy.serialization import deserialize_message, serialize_message
    from sensor_msgs.msg import JointState

    stamp = 1_700_000_000_123_456_789
    ours = cdr.encode_joint_state(stamp, name, position, velocity, effort)
    reference = typestore.serialize_cdr(
        _rosbags_joint_state(typestore, stamp, name, position, velocity, effort), "sensor_msgs/msg/JointState"
    )
    assert ours == bytes(reference)
    msg = deserialize_message(ours, JointState)
    assert (list(msg.name), list(msg.position), list(msg.velocity), list(msg.effort)) == (
        name,
        position,
        velocity,
        effort,
    )
    assert cdr.joint_state(ours) == (stamp, name, tuple(position), tuple(velocity), tuple(effort))
    # What rclpy writes for the same message: the same fields, but not these exact bytes.
    assert deserialize_message(serialize_message(msg), JointState) == msg


def test_float64_and_diagnostics_are_byte_identical_to_rosbags(typestore):
    t = typestore.types
    assert cdr.encode_float64(-0.25) == bytes(
        typestore.serialize_cdr(t["std_msgs/msg/Float64"](data=-0.25), "std_msgs/msg/Float64")
    )
    status = t["diagnostic_msgs/msg/DiagnosticStatus"](
        level=2,
        name="sea_sim: loop",
        message="m",
        hardware_id="hw",
        values=[t["diagnostic_msgs/msg/KeyValue"](key="ticks", value="500")],
    )
    header = t["std_msgs/msg/Header"](stamp=t["builtin_interfaces/msg/Time"](sec=3, nanosec=7), frame_id="")
    reference = typestore.serialize_cdr(
        t["diagnostic_msgs/msg/DiagnosticArray"](header=header, status=[status]),
        "diagnostic_msgs/msg/DiagnosticArray",
    )
    assert cdr.encode_diagnostic_array(
        3_000_000_007, [(2, "sea_sim: loop", "m", "hw", [("ticks", "500")])]
    ) == bytes(reference)


def test_two_runs_give_identical_files(impedance_result, tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    a, b = tmp_path / "a" / "run.mcap", tmp_path / "b" / "run.mcap"  # the bag metadata names the file
    write_sim_recording(impedance_result, a)
    write_sim_recording(impedance_result, b)
    assert a.read_bytes() == b.read_bytes()


def test_rosbags_reads_and_reserializes_every_simulated_message(impedance_result, tmp_path):
    """rosbags' reader (definitions from the file) decodes every message; its serializer gives our bytes
    back."""
    from rosbags.highlevel import AnyReader

    path = tmp_path / "sim.mcap"
    write_sim_recording(impedance_result, path)
    n = impedance_result["t"].size
    seen: dict[str, int] = {}
    js = []
    with AnyReader([path]) as reader:
        for connection, _, raw in reader.messages():
            msg = reader.deserialize(raw, connection.msgtype)
            assert bytes(reader.typestore.serialize_cdr(msg, connection.msgtype)) == raw, connection.topic
            seen[connection.topic] = seen.get(connection.topic, 0) + 1
            if connection.topic == "/sea/joint_states":
                js.append(msg)
    assert seen == {
        "/sea/joint_states": n,
        "/sea/torque_setpoint": n,
        "/sea/motor_command": n,
        "/sea/controller_state": n,
        "/sea/passivity_state": n,
        "/diagnostics": n // 500,
    }
    assert np.array_equal([m.effort[1] for m in js], impedance_result["tau_l"])


def test_simulated_messages_are_what_the_contract_builds(impedance_result, tmp_path):
    """Every message equals the one sea_msgs_py's conversions build (deserialized with rclpy), and
    mcap-ros2 decodes it."""
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64

    s = impedance_result.signals
    start_ns = 1_700_000_000_000_000_000
    path = tmp_path / "sim.mcap"
    write_sim_recording(impedance_result, path, start_ns=start_ns)
    k = {
        "/sea/joint_states": 0,
        "/sea/motor_command": 0,
        "/sea/passivity_state": 0,
        "/sea/torque_setpoint": 0,
    }
    imp_keys = [key for key in s if key.startswith("imp.")]
    for m in Recording.open(path).messages(decode=False):
        if m.topic not in k:
            continue
        i = k[m.topic]
        k[m.topic] += 1
        stamp = start_ns + int(round(s["t"][i] * 1e9))
        if m.topic == "/sea/torque_setpoint":
            assert deserialize_message(m.data, Float64).data == s["tau_ld"][i]
            continue
        got = deserialize_message(m.data, JointState)
        if m.topic == "/sea/joint_states":
            state = SeaState(
                *(float(s[c][i]) for c in ("t", "theta_a", "omega_a", "theta_l", "omega_l", "tau_a", "tau_l"))
            )
            want = contract.state_to_msg(state, stamp)
        elif m.topic == "/sea/motor_command":
            want = contract.command_to_msg(float(s["command"][i]), contract.ns_to_stamp(stamp))
        else:
            want = contract.internals_to_msg(
                {key[4:]: s[key][i] for key in imp_keys}, contract.ns_to_stamp(stamp)
            )
        assert got == want, (m.topic, i)
    assert set(k.values()) == {s["t"].size}
    # controller_state has the live torque controller's layout (sea_control/nodes/torque_controller.py)
    first = next(Recording.open(path).messages(topics=["/sea/controller_state"]))
    telemetry = [key[5:] for key in s if key.startswith("ctrl.")]
    assert list(first.message.name) == [*contract.CONTROLLER_STATE_LEADING, *telemetry]
    assert list(first.message.position[:3]) == [s["tau_ld"][0], s["tau_l"][0], s["tau_a"][0]]
    with open(path, "rb") as f:
        decoded = sum(1 for _ in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages())
    assert decoded == 5 * s["t"].size + s["t"].size // 500
