"""Each fault of the CiA 402 path, as test_faults.py does for the MIT drive: its reaction, the health()
entry naming it, the torque the drive is left with, and the way back.

The bus (late and corrupted PDOs, error-passive, bus-off with either policy), the drive (it refuses
to enable, or leaves operation enabled during the run) and configure (the SDO read-backs that refuse a
drive: device type, mode display, PDO mapping, heartbeat consumer). A fault quick-stops the drive by
SDO where the bus allows; off the bus, the drive's heartbeat consumer is what takes its torque off.
"""

from __future__ import annotations

import struct
import time
from collections.abc import Callable, Iterator
from typing import Any

import can
import pytest
from twin_rig import fault_within, CIA402, LINEAR_PARAMS, Rig, RigFactory, run, wait_until

from sea_control.hardware.backend import Lifecycle
from sea_control.hardware.bus_health import CAN_ERR_BUSOFF
from sea_control.hardware.can_backend import CanBackend
from sea_control.hardware.cia402 import EMCY_HEARTBEAT, Cia402Config, Controlword, State402, decode_rpdo1
from sea_control.hardware.errors import BackendError, BackendFault, BusOffError, DeviceTimeout, DriveFault
from sea_control.hardware.twin import TwinFaults

NODE = 3
DRIVE = f"drive (CiA 402 node {NODE})"
RPDO1_ID = 0x200 + NODE
TAU = 20.0
"""N at the screw: 0.4 N·m at the motor, 400 per mille of the twin's rated torque."""
MOTOR_TORQUE = 0.4

FAST = {"reply_timeout_s": 0.005}
"""For tests where PDOs go missing on purpose: each loss costs one reply timeout."""

SCHEDULING_SLACK = 2
"""Extra losses allowed where a timeout is short: the twin's thread can be late on a loaded machine."""


def cia402_rig(make_rig: RigFactory, faults: TwinFaults | None = None, **config: Any) -> Rig:
    """The CiA 402 drive (node 3) on the linear bed, against the twin."""
    return make_rig(faults, params=LINEAR_PARAMS, **{**CIA402, **config})


class Sniffer:
    """Every frame on a rig's channel, in the order the bus carried them, as ``candump`` shows them."""

    def __init__(self, channel: str) -> None:
        self.bus = can.Bus(interface="virtual", channel=channel)
        self.frames: list[can.Message] = []

    def take(self) -> list[can.Message]:
        """The frames so far."""
        while (msg := self.bus.recv(0.0)) is not None:
            self.frames.append(msg)
        return self.frames

    def rpdos(self, after: Callable[[can.Message], bool] | None = None) -> list[tuple[int, int]]:
        """(controlword, target torque per mille) of each RPDO1 sent (after the first frame ``after``)."""
        frames = self.take()
        if after is not None:
            start = next(i for i, msg in enumerate(frames) if after(msg))
            frames = frames[start + 1 :]
        return [
            decode_rpdo1(bytes(m.data))
            for m in frames
            if m.arbitration_id == RPDO1_ID and not m.is_error_frame
        ]


@pytest.fixture
def sniff() -> Iterator[Callable[[Rig], Sniffer]]:
    """Listen to a rig's channel; the listening buses are shut down afterwards."""
    made: list[Sniffer] = []

    def factory(rig: Rig) -> Sniffer:
        sniffer = Sniffer(rig.config.channel)
        made.append(sniffer)
        return sniffer

    yield factory
    for sniffer in made:
        sniffer.bus.shutdown()


def is_bus_off(msg: can.Message) -> bool:
    return bool(msg.is_error_frame and msg.arbitration_id & CAN_ERR_BUSOFF)


def assert_quick_stopped(rig: Rig) -> None:
    """The drive got the fault's quick stop (6040h by SDO) and applies no torque."""
    assert rig.twin.settle()
    drive = rig.cia402
    assert drive.controlword == Controlword.QUICK_STOP, "the quick stop did not reach the drive"
    assert drive.state in (State402.QUICK_STOP_ACTIVE, State402.SWITCH_ON_DISABLED)
    assert rig.twin.motor_torque == 0.0


def recover(rig: Rig) -> None:
    """The documented way back from a fault: clear the cause, close, open, enable (fault reset), tick."""
    rig.twin.set_faults(TwinFaults())
    rig.backend.close()
    rig.backend.open()
    rig.backend.enable()
    run(rig.backend, [TAU] * 3)
    assert rig.backend.health()["status"] == "ok"
    assert rig.cia402.state is State402.OPERATION_ENABLED
    assert rig.twin.motor_torque == pytest.approx(MOTOR_TORQUE, abs=1e-3)


def enabled(rig: Rig) -> CanBackend:
    """Open and enable the rig's backend, torque applied for a few ticks."""
    backend = rig.backend
    backend.open()
    backend.enable()
    run(backend, [TAU] * 5)
    assert rig.twin.motor_torque == pytest.approx(MOTOR_TORQUE, abs=1e-3)
    return backend


# ---------------------------------------------------------------- delayed and late PDOs


def test_pdos_delayed_within_the_timeout_are_absorbed_and_show_as_latency(make_rig: RigFactory) -> None:
    rig = cia402_rig(make_rig, reply_timeout_s=1.0)  # a loaded machine can stall the twin's thread 0.2 s
    backend = enabled(rig)
    rig.twin.set_faults(TwinFaults(delay_drive_s=0.003))
    run(backend, [TAU] * 20)
    health = backend.health()
    assert rig.twin.counts["delayed"] == 40, "TPDO1 and TPDO2 of each tick"
    assert health["lost.drive"] == health["late.drive"] == 0 and health["faults"] == 0
    assert health["latency_max_us.drive"] >= 3000.0
    assert rig.cia402.state is State402.OPERATION_ENABLED


@pytest.mark.parametrize("synchronous", [True, False], ids=["sync-twin", "threaded-twin"])
def test_pdos_later_than_the_timeout_count_late_and_fault(make_rig: RigFactory, synchronous: bool) -> None:
    """Ticks spaced by a period (20 ms) as in the driver's loop; the TPDOs come 8 ms late, timeout 2 ms.

    Each late TPDO arrives between two ticks and is drained as late; its tick held; three in a row fault.
    """
    rig = cia402_rig(make_rig, reply_timeout_s=0.002, max_consecutive_losses=3, synchronous=synchronous)
    backend = enabled(rig)
    rig.twin.set_faults(TwinFaults(delay_drive_s=0.008))
    period, deadline = 0.020, time.perf_counter()
    fault = None
    for _ in range(30):
        deadline += period
        time.sleep(max(0.0, deadline - time.perf_counter()))  # pacing, as the loop does
        try:
            backend.exchange(TAU)
        except DeviceTimeout as err:
            fault = err
            break
    assert fault is not None and fault.device == DRIVE and "3 ticks in a row" in str(fault)
    health = backend.health()
    assert health["late.drive"] >= 1 and health["lost.drive"] >= 3 and health["lifecycle"] == "faulted"
    assert_quick_stopped(rig)
    recover(rig)


# ---------------------------------------------------------------- corrupted PDOs


def test_wrong_length_pdos_are_counted_held_and_survived(make_rig: RigFactory) -> None:
    """A truncated TPDO1 (7 bytes) or TPDO2 (3) replaces the real one: malformed, its tick lost (held)."""
    rig = cia402_rig(make_rig, reply_timeout_s=0.02, max_consecutive_losses=50)
    backend = enabled(rig)
    rig.twin.set_faults(TwinFaults(seed=1, corrupt_rate=0.1, corrupt_kind="wrong_length"))
    samples = run(backend, [TAU] * 150)
    health = backend.health()
    corrupted = rig.twin.counts["corrupted"]
    assert corrupted > 10
    assert health["malformed.wrong_length"] == corrupted
    lost = health["lost.drive"] + health["lost.encoder"]
    assert 0 < lost <= corrupted + SCHEDULING_SLACK  # both TPDOs of a tick spoilt: one lost tick
    assert health["lost.drive"] > 0
    held = [k for k in range(1, len(samples)) if samples[k].theta_a == samples[k - 1].theta_a]
    assert len(held) >= health["lost.drive"], "a lost drive tick holds the actuator's last position"
    assert health["lifecycle"] == "enabled" and health["faults"] == 0
    rig.twin.set_faults(TwinFaults())
    run(backend, [TAU] * 10)
    assert backend.health()["malformed.wrong_length"] == corrupted
    assert rig.cia402.state is State402.OPERATION_ENABLED


# ---------------------------------------------------------------- bus states


def test_error_passive_is_reported_and_control_goes_on(make_rig: RigFactory) -> None:
    rig = cia402_rig(make_rig)
    backend = enabled(rig)
    rig.twin.set_faults(TwinFaults(error_passive_at=5, error_passive_for=10))  # SYNCs from here: ticks
    states = []
    for _ in range(20):
        backend.exchange(TAU)
        states.append(backend.health()["bus_state"])
    health = backend.health()
    assert states == ["active"] * 4 + ["passive"] * 10 + ["active"] * 6
    assert health["error_frames"] == 2 and health["faults"] == 0 and health["lost.drive"] == 0
    assert rig.cia402.state is State402.OPERATION_ENABLED
    assert rig.twin.motor_torque == pytest.approx(MOTOR_TORQUE, abs=1e-3)


def test_bus_off_with_the_fault_policy_leaves_the_drive_to_its_heartbeat_consumer(
    make_rig: RigFactory,
) -> None:
    rig = cia402_rig(make_rig, **FAST, cia402=Cia402Config(heartbeat_consumer_ms=100))
    backend = enabled(rig)
    rig.twin.set_faults(TwinFaults(bus_off_at=5, bus_off_s=0.5))
    with pytest.raises(BusOffError, match="bus-off"):
        run(backend, [TAU] * 10)
    health = backend.health()
    assert health["bus_off_events"] == 1 and health["bus_state"] == "bus-off"
    assert "bus-off" in str(health["last_fault"]) and health["lifecycle"] == "faulted"
    # Off the bus, the quick stop cannot reach the drive: its heartbeat consumer takes the torque off.
    drive = rig.cia402
    wait_until(lambda: drive.heartbeat_faults >= 1, 5.0, "the drive's heartbeat consumer")
    assert rig.twin.bus_off, "the consumer acted while the bus was off"
    assert drive.controlword != Controlword.QUICK_STOP, "the quick stop cannot have reached the drive"
    assert rig.twin.motor_torque == 0.0 and drive.emcys[-1].code == EMCY_HEARTBEAT
    # The way back: close, wait for the bus, open, enable (which resets the drive's fault).
    backend.close()
    wait_until(lambda: not rig.twin.bus_off, 5.0, "the twin's bus-off restart")
    recover(rig)
    assert backend.health()["bus_state"] == "active"


def test_bus_off_restart_within_the_consumer_time_resumes_at_zero_torque_first(
    make_rig: RigFactory, sniff: Callable[[Rig], Sniffer]
) -> None:
    """A bus-off shorter than the drive's heartbeat consumer (2 s here): it stays in operation enabled.

    Every RPDO from the bus-off until the restart has finished carries zero torque; the torque
    resumes on the tick after. (What the twin's drive holds at the restart's last tick is not
    checked: its zero-torque RPDO can fall into the end of the bus-off, as on a real bus, and the
    drive then holds its last target until the next RPDO.)"""
    rig = cia402_rig(make_rig, **FAST, bus_off_policy="restart", max_restarts=2, restart_timeout_s=2.0)
    sniffer = sniff(rig)
    backend = enabled(rig)
    rig.twin.set_faults(TwinFaults(bus_off_at=5, bus_off_s=0.03))
    statuses = []
    for _ in range(500):
        backend.exchange(TAU)
        statuses.append(str(backend.health()["status"]))
        if backend.health()["recoveries"]:
            break
    health = backend.health()
    assert any(s.startswith("recovering") for s in statuses)
    assert health["recovery_attempts"] == 1 and health["recoveries"] == 1 and health["status"] == "ok"
    assert health["bus_state"] == "active" and health["faults"] == 0
    during = sniffer.rpdos(after=is_bus_off)
    assert during and all(torque == 0 for _, torque in during), f"torque during the restart: {during}"
    drive = rig.cia402
    assert drive.state is State402.OPERATION_ENABLED and drive.heartbeat_faults == 0
    run(backend, [TAU] * 2)
    resumed = sniffer.rpdos(after=is_bus_off)[len(during) :]
    assert len(resumed) == 2 and all(torque > 0 for _, torque in resumed), resumed
    assert rig.twin.motor_torque == pytest.approx(MOTOR_TORQUE, abs=1e-3)
    assert backend.health()["drive.state"] == "operation enabled"


def test_bus_off_restart_longer_than_the_consumer_time_faults_and_never_re_enables(
    make_rig: RigFactory, sniff: Callable[[Rig], Sniffer]
) -> None:
    """A bus-off longer than 1016h (as a SocketCAN restart-ms of 100 ms is against 25 ms): the drive
    faults by itself while the bus is off. The restart resumes the bus, but not the drive: zero torque
    and "disable voltage" go out, then a DriveFault that says why."""
    rig = cia402_rig(
        make_rig,
        **FAST,
        cia402=Cia402Config(heartbeat_consumer_ms=50),
        bus_off_policy="restart",
        max_restarts=1,
        restart_timeout_s=2.0,
    )
    sniffer = sniff(rig)
    backend = enabled(rig)
    rig.twin.set_faults(TwinFaults(bus_off_at=5, bus_off_s=0.4))
    fault = fault_within(backend, 1000, TAU)
    assert isinstance(fault, DriveFault) and fault.device == DRIVE
    message = str(fault)
    assert "not in operation enabled after the bus restart: fault (statusword 0x0218)" in message
    assert "EMCY 0x8130" in message and "heartbeat consumer (1016h, 50 ms) faulted it" in message
    assert "a bus restart does not re-enable a CiA 402 drive" in message
    health = backend.health()
    assert health["recoveries"] == 1 and health["faults"] == 1 and health["lifecycle"] == "faulted"
    assert rig.cia402.heartbeat_faults == 1 and rig.twin.motor_torque == 0.0
    after = sniffer.rpdos(after=is_bus_off)
    assert after, "ticks went on after the bus-off"
    assert all(torque == 0 for _, torque in after), f"torque commanded after the bus-off: {after}"
    assert after[-1][0] == Controlword.DISABLE_VOLTAGE, "no enable operation after the restart"
    recover(rig)


# ---------------------------------------------------------------- the drive refuses or leaves


def test_a_drive_that_never_reaches_operation_enabled_times_out_with_zero_torque(
    make_rig: RigFactory, sniff: Callable[[Rig], Sniffer]
) -> None:
    """The power stage does not enable (STO open, DC bus low): the drive answers, stays switched on."""
    rig = cia402_rig(make_rig)
    sniffer = sniff(rig)
    backend = rig.backend
    backend.open()
    rig.cia402.refuse_enable = True
    timeout = backend.config.open_timeout_s
    started = time.perf_counter()
    with pytest.raises(DriveFault) as err:
        backend.enable()
    took = time.perf_counter() - started
    message = str(err.value)
    assert err.value.device == DRIVE
    assert "enable operation: the drive answers but is switched on (statusword 0x0233)" in message
    assert f"after {timeout * 1e3:g} ms (open_timeout_s), not operation enabled" in message
    assert "STO" in err.value.hint
    assert took >= timeout, f"gave up after {took * 1e3:.0f} ms, before open_timeout_s"
    assert backend.lifecycle is Lifecycle.OPEN, "a refused enable leaves the backend open, not enabled"
    assert_quick_stopped(rig)
    state = backend.exchange(TAU)  # not enabled: zero torque
    assert state.tau_a == 0.0
    rpdos = sniffer.rpdos()
    assert rpdos and all(torque == 0 for _, torque in rpdos), "torque commanded to a drive not enabled"
    rig.cia402.refuse_enable = False  # the cause cleared: enable again
    backend.enable()
    run(backend, [TAU] * 2)
    assert rig.twin.motor_torque == pytest.approx(MOTOR_TORQUE, abs=1e-3)


@pytest.mark.parametrize(
    ("controlword", "state"),
    [
        (Controlword.QUICK_STOP, State402.SWITCH_ON_DISABLED),
        (Controlword.SHUTDOWN, State402.READY_TO_SWITCH_ON),
    ],
    ids=["quick-stop", "shutdown"],
)
def test_a_drive_leaving_operation_enabled_during_the_run_faults_the_backend(
    make_rig: RigFactory, controlword: Controlword, state: State402
) -> None:
    """Another master (the vendor's tool on the same bus) writes the controlword by SDO mid-run."""
    rig = cia402_rig(make_rig)
    backend = enabled(rig)
    download = struct.pack("<BHBH2x", 0x2B, 0x6040, 0, controlword)
    with can.Bus(interface="virtual", channel=rig.config.channel) as tool:
        tool.send(can.Message(arbitration_id=0x600 + NODE, data=download, is_extended_id=False))
    drive = rig.cia402
    wait_until(
        lambda: drive.state is not State402.OPERATION_ENABLED, 5.0, "the drive leaving operation enabled"
    )
    assert rig.twin.motor_torque == 0.0
    fault = fault_within(backend, 5, TAU)
    assert isinstance(fault, DriveFault) and fault.device == DRIVE
    assert f"left operation enabled: {state.value}" in str(fault)
    assert backend.health()["lifecycle"] == "faulted" and backend.health()["drive.state"] == state.value
    assert rig.twin.settle()
    assert drive.state is not State402.OPERATION_ENABLED and rig.twin.motor_torque == 0.0
    with pytest.raises(DriveFault):
        backend.exchange(TAU)  # latched until close
    recover(rig)


# ---------------------------------------------------------------- configure refusals


@pytest.mark.parametrize(
    ("overrides", "match", "hint"),
    [
        (
            {(0x1000, 0): 0x00020196},  # a CiA 406 encoder answers on the drive's node id
            "CiA 402 drive 1000h device type: 0x00020196 is not a CiA 402 drive",
            "another device answers on it",
        ),
        (
            {(0x6502, 0): 0x00000080},  # supported drive modes: cyclic synchronous position only
            "CiA 402 drive 6061h modes of operation display: 0 after writing 10 (CST)",
            "6502h bit 9",
        ),
        (
            {(0x1A00, 2): 0x606C0020},  # TPDO1 keeps velocity where position goes: same length
            "CiA 402 drive PDO 0x183 mapping: read back ['60410010', '606C0020', '60770010'], "
            "transmission type 1",
            "did not take the mapping",
        ),
        (
            {(0x1801, 2): 0xFE},  # TPDO2 event-driven, not synchronous
            "CiA 402 drive PDO 0x283 mapping: read back ['606C0020'], transmission type 254",
            "did not take the mapping",
        ),
        (
            {(0x1016, 1): 0},  # the consumer heartbeat time not kept: nothing supervises the driver
            "CiA 402 drive 1016h consumer heartbeat time: did not keep the value written",
            "a dead driver leaves its torque on",
        ),
    ],
    ids=["1000h-device-type", "6061h-mode-display", "1A00h-mapping", "1801h-transmission-type", "1016h"],
)
def test_configure_refuses_a_drive_whose_read_back_differs(
    make_rig: RigFactory, overrides: dict[tuple[int, int], int], match: str, hint: str
) -> None:
    rig = cia402_rig(make_rig)
    drive = rig.cia402
    for (index, subindex), value in overrides.items():
        if index == 0x6502:
            drive.node.sdo[index].raw = value  # the drive's own (read-only) object: what it supports
        else:
            drive.read_overrides[index, subindex] = value  # acknowledged writes, another value read
    with pytest.raises(BackendError) as err:
        rig.backend.open()
    assert not isinstance(err.value, BackendFault), "a configure refusal, not a fault of a running drive"
    assert match in str(err.value)
    assert hint in err.value.hint
    assert rig.backend.lifecycle is Lifecycle.CLOSED
    assert drive.state is State402.SWITCH_ON_DISABLED and rig.twin.motor_torque == 0.0
    with pytest.raises(BackendError, match="closed"):
        rig.backend.exchange(TAU)
