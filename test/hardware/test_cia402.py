"""The CiA 402 drive: codec, SDO configuration, state machine, CST ticks and every fault, against the twin."""

from __future__ import annotations

import math
import time
from dataclasses import replace
from typing import Any, Iterator

import can
import pytest

from sea_control.core.errors import ConfigError
from sea_control.core.plant import PlantParams, SeaPlant
from sea_control.hardware.can_backend import CanBackend
from sea_control.hardware.can_config import CanBackendConfig
from sea_control.hardware.cia402 import (
    EMCY_HEARTBEAT,
    STATUSWORD,
    Cia402Config,
    State402,
    decode_rpdo1,
    decode_tpdo1,
    encode_rpdo1,
    encode_tpdo1,
    state_of,
)
from sea_control.hardware.errors import BackendError, DeviceTimeout, DriveFault, MalformedFrameError
from sea_control.hardware.lockstep import twin_config
from sea_control.hardware.twin import SeaTwin, TwinFaults
from sea_control.hardware.twin_cia402 import EMCY_INJECTED_FAULT

LINEAR = {
    "drive": "cia402",
    "transmission": 0.02,
    "encoder_measures": "deflection",
    "encoder": {"node_id": 2, "counts_per_metre": 1e6, "signed": True},
}
PARAMS = PlantParams(inertia=0.5, damping=10.0, stiffness=1075.0, torque_limit=100.0)


def _config(**cia402: Any) -> CanBackendConfig:
    return twin_config({**LINEAR, "cia402": cia402}, 1075.0, 1000.0, 0.005)


class Rig:
    """The CiA 402 backend against the twin on a virtual bus; closed and stopped at the end."""

    def __init__(
        self,
        config: CanBackendConfig,
        faults: TwinFaults | None = None,
        twin_config: CanBackendConfig | None = None,
    ) -> None:
        self.plant = SeaPlant(PARAMS, None, 1e-3)
        self.twin = SeaTwin(self.plant, twin_config or config, faults).start()
        self.backend = CanBackend(config)

    @property
    def drive(self) -> Any:
        assert self.twin.cia402 is not None
        return self.twin.cia402


@pytest.fixture
def rig() -> Iterator[Rig]:
    r = Rig(_config())
    try:
        yield r
    finally:
        r.backend.close()
        r.twin.stop()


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


def test_config_refuses_what_would_fault_or_collide() -> None:
    with pytest.raises(ConfigError, match="heartbeat_consumer_ms"):
        Cia402Config(heartbeat_period_ms=20, heartbeat_consumer_ms=30)
    with pytest.raises(ConfigError, match="master_node_id"):
        Cia402Config(node_id=5, master_node_id=5)
    with pytest.raises(ConfigError, match="cia402.node_id"):
        CanBackendConfig.from_mapping({**LINEAR, "stiffness": 1.0, "cia402": {"node_id": 2}})
    with pytest.raises(ConfigError, match="cia402.heartbeat_consumer_ms"):
        CanBackendConfig.from_mapping({**LINEAR, "stiffness": 1.0, "reply_timeout_s": 0.02})
    with pytest.raises(ConfigError, match="cia402.rated_torque_mnm"):
        CanBackendConfig.from_mapping({**LINEAR, "stiffness": 1.0, "cia402": {"rated_torque_mnm": -1}})


# ---------------------------------------------------------------- configure (SDO through canopen)
def test_configure_writes_mode_heartbeat_and_mapping_by_sdo(rig: Rig) -> None:
    rig.backend.open()
    node = rig.drive.node
    assert node.sdo[0x6060].raw == 10  # read on the twin's own object dictionary
    assert rig.drive.raw(0x1016, 1) == 127 << 16 | 25
    assert rig.drive.raw(0x1017) == 100
    assert rig.drive.raw(0x1A00, 0) == 3 and rig.drive.raw(0x1A01, 1) == 0x606C0020
    assert rig.backend.drive.t_max == pytest.approx(2.0)  # 6072h 2000 per mille of 1 N·m
    assert rig.drive.nmt_state.name == "OPERATIONAL" and rig.drive.state is State402.SWITCH_ON_DISABLED


@pytest.mark.parametrize(
    ("cia402", "match"),
    [
        ({"rated_torque_mnm": 500}, "6076h motor rated torque"),
        ({"counts_per_revolution": 4096}, "608Fh position encoder resolution"),
    ],
)
def test_configure_refuses_scalings_the_drive_does_not_have(cia402: dict[str, int], match: str) -> None:
    drive = _config()
    told = replace(
        drive, cia402=replace(drive.cia402, **cia402)
    )  # what the driver was told, on the twin's channel
    r = Rig(told, twin_config=drive)
    try:
        with pytest.raises(BackendError, match=match):
            r.backend.open()
        assert r.backend.lifecycle.value == "closed"
    finally:
        r.backend.close()
        r.twin.stop()


def test_a_drive_that_does_not_answer_sdo_fails_configure_with_a_hint() -> None:
    config = _config()
    bus = can.Bus(interface="virtual", channel=config.channel)  # nobody answers on this channel
    try:
        backend = CanBackend(replace(config, open_timeout_s=0.05))
        with pytest.raises(BackendError, match="no SDO answer") as err:
            backend.open()
        assert "node id 3" in err.value.hint
    finally:
        bus.shutdown()


# ---------------------------------------------------------------- state machine and the tick
def test_enable_walks_the_state_machine_and_cst_applies_the_torque(rig: Rig) -> None:
    b = rig.backend
    b.open()
    b.enable()
    assert rig.drive.state is State402.OPERATION_ENABLED
    for _ in range(50):
        state = b.exchange(20.0)  # N at the screw: 0.4 N·m at the motor
    assert rig.twin.motor_torque == pytest.approx(0.4, abs=1e-3)
    assert state.tau_a == pytest.approx(20.0)
    assert state.theta_a > 0.0 and state.omega_a > 0.0
    health = b.health()
    assert health["drive.state"] == "operation enabled" and health["lost.drive"] == 0
    assert health["late.drive"] == 0 and health["late.encoder"] == 0
    assert health["drive.heartbeats_sent"] >= 1  # every 10 ms of wall clock, from the tick
    b.disable()
    assert rig.drive.state is State402.READY_TO_SWITCH_ON and rig.twin.motor_torque == 0.0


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
    b.exchange(20.0)
    b.exchange(20.0)
    b.emergency_stop()
    rig.twin.settle()
    assert rig.twin.motor_torque == 0.0 and rig.drive.state is State402.QUICK_STOP_ACTIVE  # before any SYNC
    b.exchange(20.0)
    assert rig.drive.state is State402.SWITCH_ON_DISABLED and rig.twin.motor_torque == 0.0
    b.enable()  # from switch on disabled again
    assert rig.drive.state is State402.OPERATION_ENABLED


# ---------------------------------------------------------------- faults
def test_a_drive_fault_trips_the_backend_and_activate_resets_it() -> None:
    r = Rig(_config(), TwinFaults(drive_fault_at=30))
    try:
        b = r.backend
        b.open()
        b.enable()
        with pytest.raises(DriveFault, match="fault") as err:
            for _ in range(40):
                b.exchange(20.0)
        assert f"0x{EMCY_INJECTED_FAULT:04X}" in str(err.value)
        assert r.twin.motor_torque == 0.0
        with pytest.raises(DriveFault):
            b.exchange(0.0)  # latched until close
        b.close()
        b.open()
        b.enable()  # fault reset, then the enable path
        assert r.drive.state is State402.OPERATION_ENABLED
    finally:
        r.backend.close()
        r.twin.stop()


def test_the_drive_quick_stops_by_itself_when_the_driver_stops_its_heartbeat(rig: Rig) -> None:
    """The driver dies or its loop freezes: no ticks, no heartbeat; the drive's consumer (25 ms) faults it."""
    b = rig.backend
    b.open()
    b.enable()
    for _ in range(30):
        b.exchange(20.0)
        time.sleep(0.001)
    assert rig.twin.motor_torque > 0.3
    stopped = time.perf_counter()
    deadline = stopped + 1.0
    while rig.twin.motor_torque != 0.0 and time.perf_counter() < deadline:
        time.sleep(0.001)
    took = time.perf_counter() - stopped
    assert rig.twin.motor_torque == 0.0, "the drive kept its torque without the driver's heartbeat"
    assert took >= 0.015, f"torque off after {took * 1e3:.1f} ms: before the consumer time could pass"
    assert rig.drive.heartbeat_faults == 1 and rig.drive.emcys[-1].code == EMCY_HEARTBEAT
    with pytest.raises(DriveFault, match="0x8130"):
        b.exchange(0.0)


def test_lost_and_corrupted_pdos_are_counted_and_survived() -> None:
    r = Rig(_config(), TwinFaults(seed=3, drop_drive=0.05, corrupt_rate=0.05, corrupt_kind="unknown_id"))
    try:
        b = r.backend
        b.open()
        b.enable()
        for _ in range(300):
            b.exchange(10.0)
        h = b.health()
        assert h["lost.drive"] > 0 and h["malformed.unknown_id"] > 0 and h["faults"] == 0
    finally:
        r.backend.close()
        r.twin.stop()


def test_a_silent_drive_fails_the_start_up_check() -> None:
    r = Rig(replace(_config(), open_timeout_s=0.05), TwinFaults(silent_drive=True))
    try:
        with pytest.raises(DeviceTimeout, match="CiA 402 node 3"):
            r.backend.open()
    finally:
        r.backend.close()
        r.twin.stop()


def test_the_velocity_reading_is_the_plants(rig: Rig) -> None:
    rig.backend.open()
    rig.backend.enable()
    for _ in range(100):
        state = rig.backend.exchange(30.0)
    lsb = 2 * math.pi / 60000 * 0.02  # one 0.001 rpm at the screw [m/s]
    assert state.omega_a == pytest.approx(rig.plant.x[1], abs=lsb)
