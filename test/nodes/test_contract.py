"""sea_msgs_py: layouts, conversions and validation (no DDS needed)."""

from __future__ import annotations

import math
import subprocess
import sys

import pytest
from sensor_msgs.msg import JointState

import sea_msgs_py as contract
from sea_control.core.types import SeaState

STATE = SeaState(12.5, 0.01, 0.2, 0.003, -0.1, 4.0, 1075.0 * (0.01 - 0.003))


def test_state_round_trip_and_layout() -> None:
    msg = contract.state_to_msg(STATE, 12_500_000_000)
    assert list(msg.name) == ["actuator", "load"]
    assert list(msg.position) == [STATE.theta_a, STATE.theta_l]
    assert list(msg.velocity) == [STATE.omega_a, STATE.omega_l]
    assert list(msg.effort) == [STATE.tau_a, STATE.tau_l]
    assert contract.msg_to_state(msg) == STATE
    assert contract.state_to_msg(STATE, 1, msg) is msg  # reused in the 1 kHz loop


@pytest.mark.parametrize(
    "mutate, reason",
    [
        (lambda m: setattr(m, "name", ["actuator"]), "name"),
        (lambda m: setattr(m, "name", ["load", "actuator"]), "name"),
        (lambda m: setattr(m, "position", [0.0]), "position"),
        (lambda m: setattr(m, "effort", [0.0, 0.0, 0.0]), "effort"),
        (lambda m: setattr(m, "velocity", [math.nan, 0.0]), "velocity[0]"),
        (lambda m: setattr(m, "effort", [0.0, math.inf]), "effort[1]"),
    ],
)
def test_bad_states_are_rejected_with_a_reason(mutate, reason) -> None:
    msg = contract.state_to_msg(STATE, 1)
    mutate(msg)
    with pytest.raises(contract.InvalidMessage, match=reason.replace("[", r"\[").replace("]", r"\]")):
        contract.msg_to_state(msg)


def test_command_round_trip() -> None:
    stamp = contract.ns_to_stamp(1_234_567_890_123)
    tau, stamp_ns = contract.msg_to_command(contract.command_to_msg(2.5, stamp))
    assert (tau, stamp_ns) == (2.5, 1_234_567_890_123)


@pytest.mark.parametrize(
    "build, reason",
    [
        (lambda: JointState(name=["load"], effort=[1.0]), "name"),
        (lambda: JointState(name=["actuator"], effort=[]), "exactly 1"),
        (lambda: JointState(name=["actuator"], effort=[1.0, 2.0]), "exactly 1"),
        (lambda: JointState(name=["actuator"], effort=[1.0], position=[0.0]), "empty"),
        (lambda: JointState(name=["actuator"], effort=[math.nan]), "finite"),
        (lambda: JointState(name=["actuator"], effort=[-math.inf]), "finite"),
    ],
)
def test_bad_commands_are_rejected_with_a_reason(build, reason) -> None:
    with pytest.raises(contract.InvalidMessage, match=reason):
        contract.msg_to_command(build())


def test_internals_are_self_describing() -> None:
    values = {"energy": 0.01, "f": 0.5, "stiffness_rendered": 1000.0}
    msg = contract.internals_to_msg(values, contract.ns_to_stamp(5))
    assert list(msg.name) == list(values) and not msg.velocity and not msg.effort
    assert contract.msg_to_internals(msg) == values


def test_qualified_names() -> None:
    assert contract.qualified(contract.JOINT_STATES) == "/sea/joint_states"
    assert contract.qualified(contract.ESTOP_SERVICE) == "/sea/sea_driver/estop"
    assert contract.qualified(contract.DIAGNOSTICS) == "/diagnostics"


def test_the_contract_imports_nothing_of_sea_control() -> None:
    """sea_msgs_py is the root the nodes and the core depend on, never the reverse."""
    code = "import sys, sea_msgs_py; print(sorted(m for m in sys.modules if m.startswith('sea_control')))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]", out


def test_the_contract_sample_and_the_core_state_agree_field_for_field() -> None:
    assert contract.JointSample._fields == SeaState._fields
    msg = contract.state_to_msg(STATE, 12_500_000_000)
    assert type(contract.msg_to_state(msg)) is contract.JointSample
    assert type(contract.msg_to_state(msg, make=SeaState)) is SeaState
    assert contract.msg_to_state(msg, make=SeaState) == STATE
    wire = contract.StateWire(make=SeaState)
    state, stamp = wire.decode(wire.encode(STATE, 12_500_000_000))
    assert type(state) is SeaState and state == STATE and stamp == 12_500_000_000
