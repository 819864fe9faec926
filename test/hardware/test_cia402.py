"""The CiA 402 drive: codec, SDO configuration, state machine, CST ticks, against the twin.

The faults of the bus and of the drive (late, corrupted PDOs, bus-off, a drive that refuses or leaves
operation enabled, configure refusals) are in test_cia402_faults.py.
"""

from __future__ import annotations

import math

import pytest
from twin_rig import CIA402, LINEAR_PARAMS, Rig, RigFactory, run, wait_until

from sea_control.core.errors import ConfigError
from sea_control.hardware.can_config import CanBackendConfig
from sea_control.hardware.cia402 import (
    EMCY_HEARTBEAT,
    SI_UNIT_MILLI_RPM,
    STATUSWORD,
    Cia402Config,
    State402,
    decode_rpdo1,
    decode_tpdo1,
    describe_velocity_unit,
    encode_rpdo1,
    encode_tpdo1,
    state_of,
    velocity_unit_code,
    velocity_unit_of,
)
from sea_control.hardware.errors import BackendError, DeviceTimeout, DriveFault, MalformedFrameError
from sea_control.hardware.twin import TwinFaults
from sea_control.hardware.twin_cia402 import EMCY_INJECTED_FAULT

RPM = 2 * math.pi / 60
"""rad/s per rpm."""


@pytest.fixture
def rig(make_rig: RigFactory) -> Rig:
    """The CiA 402 backend against the twin on the linear bed; closed and stopped at the end."""
    return make_rig(params=LINEAR_PARAMS, **CIA402)


# ---------------------------------------------------------------- codec
@pytest.mark.parametrize("state", list(State402))
def test_every_statusword_shows_its_state(state: State402) -> None:
    assert state_of(STATUSWORD[state]) is state


def test_a_statusword_that_is_no_state_is_malformed() -> None:
    with pytest.raises(MalformedFrameError, match="no CiA 402 state"):
        state_of(0x0004)  # operation enabled without ready/switched on


def test_pdo_payloads_round_trip_and_saturate() -> None:
    assert decode_rpdo1(encode_rpdo1(0x000F, -1234)) == (0x000F, -1234)
    assert decode_rpdo1(encode_rpdo1(0x000F, 10**6)) == (0x000F, 32767)
    assert decode_tpdo1(encode_tpdo1(0x0237, 2**31 + 5, 17)) == (
        0x0237,
        -(2**31) + 5,
        17,
    )  # the counter wraps
    with pytest.raises(MalformedFrameError):
        decode_tpdo1(bytes(7))


def test_si_unit_velocity_codes_decode_to_rad_per_second() -> None:
    """60A9h: prefix (power of ten), numerator (B4h revolution, 10h radian), denominator (47h min, 03h s)."""
    assert SI_UNIT_MILLI_RPM == 0xFDB44700
    assert velocity_unit_of(0xFDB44700) == pytest.approx(1e-3 * RPM, rel=1e-12)
    assert velocity_unit_of(0x00B44700) == pytest.approx(RPM, rel=1e-12)  # rpm, EPOS4's default
    assert velocity_unit_of(0xFFB44700) == pytest.approx(0.1 * RPM, rel=1e-12)
    assert velocity_unit_of(0x00100300) == 1.0  # rad/s
    assert velocity_unit_of(0x00010300) is None  # m/s: no angular velocity
    assert velocity_unit_of(0xFDB44701) is None  # the reserved byte is not 0
    assert velocity_unit_code(2 * math.pi / 60000) == 0xFDB44700  # the config default, as the yaml writes it
    assert velocity_unit_code(RPM) == 0x00B44700
    assert velocity_unit_code(1.0) is None  # 1 rad/s is no power of ten of rpm
    assert describe_velocity_unit(0xFDB44700) == "0xFDB44700 (0.001 rev/min)"
    assert "no angular velocity unit" in describe_velocity_unit(0x00010300)


def test_config_refuses_what_would_fault_or_collide() -> None:
    with pytest.raises(ConfigError, match="heartbeat_consumer_ms"):
        Cia402Config(heartbeat_period_ms=20, heartbeat_consumer_ms=30)
    with pytest.raises(ConfigError, match="master_node_id"):
        Cia402Config(node_id=5, master_node_id=5)
    with pytest.raises(ConfigError, match="cia402.node_id"):
        CanBackendConfig.from_mapping({**CIA402, "stiffness": 1.0, "cia402": {"node_id": 2}})
    with pytest.raises(ConfigError, match="cia402.heartbeat_consumer_ms"):
        CanBackendConfig.from_mapping({**CIA402, "stiffness": 1.0, "reply_timeout_s": 0.02})
    with pytest.raises(ConfigError, match="cia402.rated_torque_mnm"):
        CanBackendConfig.from_mapping({**CIA402, "stiffness": 1.0, "cia402": {"rated_torque_mnm": -1}})


# ---------------------------------------------------------------- configure (SDO through canopen)
def test_configure_writes_mode_heartbeat_and_mapping_by_sdo(rig: Rig) -> None:
    rig.backend.open()
    drive = rig.cia402
    assert drive.node.sdo[0x6060].raw == 10  # read on the twin's own object dictionary
    assert drive.raw(0x1016, 1) == 127 << 16 | rig.config.cia402.heartbeat_consumer_ms
    assert drive.raw(0x1017) == 100
    assert drive.raw(0x1A00, 0) == 3 and drive.raw(0x1A01, 1) == 0x606C0020
    assert drive.raw(0x60A9) == SI_UNIT_MILLI_RPM  # read and compared, not written
    assert rig.backend.drive.t_max == pytest.approx(2.0)  # 6072h 2000 per mille of 1 N·m
    assert drive.nmt_state.name == "OPERATIONAL" and drive.state is State402.SWITCH_ON_DISABLED


@pytest.mark.parametrize(
    ("told", "match"),
    [
        ({"rated_torque_mnm": 500}, "6076h motor rated torque"),
        ({"counts_per_revolution": 4096}, "608Fh position encoder resolution"),
        (
            {"velocity_unit_rad_s": RPM},
            r"60A9h SI unit velocity: 0xFDB44700 \(0.001 rev/min\) = 0.00010472 rad/s per unit, config says "
            r"velocity_unit_rad_s = 0.10472 rad/s per unit \(0x00B44700 \(1 rev/min\)\)",
        ),
    ],
    ids=["6076h", "608Fh", "60A9h"],
)
def test_configure_refuses_scalings_the_drive_does_not_have(
    make_rig: RigFactory, told: dict[str, float], match: str
) -> None:
    rig = make_rig(params=LINEAR_PARAMS, **CIA402, told={"cia402": told})  # the driver was told otherwise
    with pytest.raises(BackendError, match=match):
        rig.backend.open()
    assert rig.backend.lifecycle.value == "closed"


def test_configure_refuses_a_drive_whose_velocity_unit_differs(rig: Rig) -> None:
    """The drive reports 606Ch in rpm (EPOS4's default 60A9h); the config says 0.001 rpm: 1000× off."""
    rig.cia402.node.sdo[0x60A9].raw = 0x00B44700
    with pytest.raises(BackendError) as err:
        rig.backend.open()
    message = str(err.value)
    assert "CiA 402 drive 60A9h SI unit velocity: 0x00B44700 (1 rev/min)" in message  # the object, read
    assert "config says velocity_unit_rad_s = 0.00010472 rad/s per unit (0xFDB44700" in message  # expected
    assert "can.cia402.velocity_unit_rad_s" in err.value.hint
    assert rig.backend.lifecycle.value == "closed" and rig.cia402.state is State402.SWITCH_ON_DISABLED


def test_a_drive_in_rpm_is_accepted_when_the_config_says_so_and_reads_right(make_rig: RigFactory) -> None:
    """The twin sends 606Ch in its 60A9h's unit: told that unit, the backend scales velocity by it."""
    rig = make_rig(params=LINEAR_PARAMS, **CIA402, told={"cia402": {"velocity_unit_rad_s": RPM}})
    rig.cia402.node.sdo[0x60A9].raw = 0x00B44700
    rig.backend.open()
    rig.backend.enable()
    for _ in range(200):
        state = rig.backend.exchange(30.0)
    lsb = RPM * 0.02  # one rpm at the screw [m/s]
    assert abs(state.omega_a) > 10 * lsb, "the bed must move for the check to mean something"
    assert state.omega_a == pytest.approx(rig.twin.plant.x[1], abs=lsb)


def test_a_drive_that_does_not_answer_sdo_fails_configure_with_a_hint(make_rig: RigFactory) -> None:
    rig = make_rig(start=False, params=LINEAR_PARAMS, **{**CIA402, "open_timeout_s": 0.05})  # nobody answers
    with pytest.raises(BackendError, match="no SDO answer") as err:
        rig.backend.open()
    assert "node id 3" in err.value.hint


# ---------------------------------------------------------------- state machine and the tick
def test_enable_walks_the_state_machine_and_cst_applies_the_torque(rig: Rig) -> None:
    b = rig.backend
    b.open()
    b.enable()
    assert rig.cia402.state is State402.OPERATION_ENABLED
    state = run(b, [20.0] * 50)[-1]  # N at the screw: 0.4 N·m at the motor
    assert rig.twin.motor_torque == pytest.approx(0.4, abs=1e-3)
    assert state.tau_a == pytest.approx(20.0)
    assert state.theta_a > 0.0 and state.omega_a > 0.0
    health = b.health()
    assert health["drive.state"] == "operation enabled" and health["lost.drive"] == 0
    assert health["late.drive"] == 0 and health["late.encoder"] == 0
    assert health["drive.heartbeats_sent"] >= 1  # every 10 ms of wall clock, from the tick
    b.disable()
    assert rig.cia402.state is State402.READY_TO_SWITCH_ON and rig.twin.motor_torque == 0.0


def test_torque_is_clamped_to_the_drives_max_torque(rig: Rig) -> None:
    rig.backend.open()
    rig.backend.enable()
    rig.backend.exchange(500.0)  # 10 N·m at the motor, 6072h allows 2
    assert rig.twin.motor_torque == pytest.approx(2.0)
    assert rig.backend.health()["clamped.torque"] == 1


def test_emergency_stop_quick_stops_at_once_by_sdo(rig: Rig) -> None:
    b = rig.backend
    b.open()
    b.enable()
    run(b, [20.0] * 2)
    b.emergency_stop()
    assert rig.twin.settle()
    assert rig.twin.motor_torque == 0.0 and rig.cia402.state is State402.QUICK_STOP_ACTIVE  # before any SYNC
    b.exchange(20.0)
    assert rig.cia402.state is State402.SWITCH_ON_DISABLED and rig.twin.motor_torque == 0.0
    b.enable()  # from switch on disabled again
    assert rig.cia402.state is State402.OPERATION_ENABLED


# ---------------------------------------------------------------- the drive's own faults
def test_a_drive_fault_trips_the_backend_and_activate_resets_it(make_rig: RigFactory) -> None:
    rig = make_rig(TwinFaults(drive_fault_at=30), params=LINEAR_PARAMS, **CIA402)
    b = rig.backend
    b.open()
    b.enable()
    with pytest.raises(DriveFault, match="fault") as err:
        run(b, [20.0] * 40)
    assert f"0x{EMCY_INJECTED_FAULT:04X}" in str(err.value)
    assert rig.twin.motor_torque == 0.0
    with pytest.raises(DriveFault):
        b.exchange(0.0)  # latched until close
    b.close()
    b.open()
    b.enable()  # fault reset, then the enable path
    assert rig.cia402.state is State402.OPERATION_ENABLED


def test_the_drive_faults_by_itself_and_takes_its_torque_off_when_the_driver_stops_its_heartbeat(
    make_rig: RigFactory,
) -> None:
    """The driver dies or its loop freezes: no ticks, no heartbeat; the drive's consumer (25 ms, the
    shipped time) faults it (6007h = 1: abort connection is a fault), and the fault reaction takes the
    torque off."""
    rig = make_rig(
        params=LINEAR_PARAMS, **CIA402, cia402=Cia402Config(heartbeat_consumer_ms=25), reply_timeout_s=0.005
    )
    b = rig.backend
    b.open()
    b.enable()
    run(b, [20.0] * 30)
    assert rig.twin.motor_torque > 0.3
    wait_until(lambda: rig.twin.motor_torque == 0.0, 5.0, "the drive taking its torque off")
    drive = rig.cia402
    assert drive.last_fault_at is not None and drive.last_heartbeat_at is not None
    silent = drive.last_fault_at - drive.last_heartbeat_at  # both the twin's own clock readings
    assert silent > 0.025, f"faulted {silent * 1e3:.1f} ms after the last heartbeat: before its consumer time"
    assert drive.heartbeat_faults == 1 and drive.emcys[-1].code == EMCY_HEARTBEAT
    wait_until(lambda: drive.state is State402.FAULT, 5.0, "the end of the fault reaction")
    with pytest.raises(DriveFault, match="0x8130"):
        b.exchange(0.0)


def test_lost_and_corrupted_pdos_are_counted_and_survived(make_rig: RigFactory) -> None:
    faults = TwinFaults(seed=3, drop_drive=0.05, corrupt_rate=0.05, corrupt_kind="unknown_id")
    rig = make_rig(faults, params=LINEAR_PARAMS, **CIA402, reply_timeout_s=0.01)
    b = rig.backend
    b.open()
    b.enable()
    run(b, [10.0] * 300)
    h = b.health()
    assert h["lost.drive"] > 0 and h["malformed.unknown_id"] > 0 and h["faults"] == 0


def test_a_silent_drive_fails_the_start_up_check(make_rig: RigFactory) -> None:
    rig = make_rig(TwinFaults(silent_drive=True), params=LINEAR_PARAMS, **{**CIA402, "open_timeout_s": 0.05})
    with pytest.raises(DeviceTimeout, match="CiA 402 node 3"):
        rig.backend.open()


def test_the_velocity_reading_is_the_plants(rig: Rig) -> None:
    rig.backend.open()
    rig.backend.enable()
    state = run(rig.backend, [30.0] * 100)[-1]
    lsb = 2 * math.pi / 60000 * 0.02  # one 0.001 rpm at the screw [m/s]
    assert state.omega_a == pytest.approx(rig.twin.plant.x[1], abs=lsb)
