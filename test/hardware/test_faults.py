"""Each fault the twin injects: its reaction, the health() entry naming it, and the way back.

Reactions (the table of :mod:`sea_control.hardware.can_backend`): a lost,
late or malformed reply holds the device's last values; N in a row fault; a
fault commands zero torque and exits motor mode, stays latched, and
``close()`` + ``open()`` recover.
"""

from __future__ import annotations

import math
import time

import can
import pytest
from twin_rig import fault_within, Rig, RigFactory, run, wait_until

from sea_control.hardware.backend import Lifecycle
from sea_control.hardware.errors import BackendError, BusOffError, DeviceTimeout, SensorFault
from sea_control.hardware.twin import TwinFaults

FAST = {"reply_timeout_s": 0.005, "open_timeout_s": 0.05}
"""Rig settings for tests where replies go missing on purpose: each loss costs one timeout."""

SCHEDULING_SLACK = 2
"""Extra losses allowed where a timeout is short: the twin's thread can be late on a loaded machine."""


def assert_left_safe(rig: Rig) -> None:
    """The twin's drive is out of motor mode and applies no torque."""
    assert rig.twin.settle()
    assert not rig.twin.motor_mode, "drive left in motor mode"
    assert rig.twin.motor_torque == 0.0


def recover(rig: Rig) -> None:
    """The documented way back from a fault: clear the cause, close, open, enable, tick."""
    rig.twin.set_faults(TwinFaults())
    rig.backend.close()
    assert rig.backend.health()["lifecycle"] == "closed"
    rig.backend.open()
    rig.backend.enable()
    run(rig.backend, [1.0] * 5)
    assert rig.backend.health()["status"] == "ok"
    assert rig.twin.motor_mode


# ---------------------------------------------------------------- lost replies: hold, then fault


def test_dropped_replies_are_held_and_counted(make_rig: RigFactory) -> None:
    rig = make_rig(TwinFaults(seed=3, drop_drive=0.2), reply_timeout_s=0.03, max_consecutive_losses=20)
    with rig.backend as backend:
        backend.enable()
        samples = run(backend, [2.0 * math.sin(0.05 * k) for k in range(150)])
        health = backend.health()
        dropped = rig.twin.counts["dropped"]
        assert 10 < dropped < 50
        assert (
            dropped <= health["lost.drive"] <= dropped + SCHEDULING_SLACK
            and health["lost.encoder"] <= SCHEDULING_SLACK
        )
        held = [k for k in range(1, len(samples)) if samples[k].theta_a == samples[k - 1].theta_a]
        assert len(held) >= dropped, "a lost reply holds the actuator's last position"
        rig.twin.set_faults(TwinFaults())
        run(backend, [0.0] * 20)
        assert backend.health()["lost.drive"] <= dropped + SCHEDULING_SLACK
        assert backend.health()["consecutive_lost.drive"] == 0


@pytest.mark.parametrize(
    ("faults", "device"),
    [
        (TwinFaults(silent_drive=True), "drive (MIT motor id 1)"),
        (TwinFaults(silent_encoder=True), "encoder (CANopen node 2)"),
    ],
)
def test_a_silent_device_faults_after_n_ticks_and_the_drive_is_left_off(
    make_rig: RigFactory, faults: TwinFaults, device: str
) -> None:
    rig = make_rig(**FAST, max_consecutive_losses=4)
    backend = rig.backend
    backend.open()
    backend.enable()
    run(backend, [3.0] * 5)
    assert rig.twin.motor_torque > 2.9
    rig.twin.set_faults(faults)
    for _ in range(3):
        backend.exchange(3.0)  # held: no fault before the 4th loss in a row
    with pytest.raises(DeviceTimeout, match="4 ticks in a row") as err:
        backend.exchange(3.0)
    assert err.value.device == device
    health = backend.health()
    assert health["lifecycle"] == "faulted" and health["faults"] == 1
    assert device in str(health["last_fault"]) and str(health["status"]).startswith("fault: ")
    assert_left_safe(rig)  # a silent device still hears zero torque and exit motor mode
    with pytest.raises(DeviceTimeout):
        backend.exchange(3.0)  # latched until close()
    backend.disable()  # the driver's deactivate: nothing left to do
    with pytest.raises(BackendError, match=r"close\(\) then open\(\) to recover"):
        backend.enable()
    recover(rig)


# ---------------------------------------------------------------- delayed replies


def test_a_reply_delayed_within_the_timeout_is_absorbed_and_shows_as_latency(make_rig: RigFactory) -> None:
    rig = make_rig(TwinFaults(delay_drive_s=0.003), reply_timeout_s=0.2)
    with rig.backend as backend:
        backend.enable()
        run(backend, [1.0] * 20)
        health = backend.health()
    assert health["lost.drive"] == health["late.drive"] == 0
    assert health["latency_max_us.drive"] >= 3000.0


@pytest.mark.parametrize("synchronous", [True, False], ids=["sync-twin", "threaded-twin"])
def test_a_reply_later_than_the_timeout_counts_late_and_faults(
    make_rig: RigFactory, synchronous: bool
) -> None:
    """Ticks spaced by a period (20 ms) as in the driver's loop; replies come 8 ms late, timeout 2 ms.

    Each late reply arrives between two ticks and is drained as late; its tick held.
    """
    rig = make_rig(reply_timeout_s=0.002, max_consecutive_losses=3, synchronous=synchronous)
    backend = rig.backend
    backend.open()
    backend.enable()
    rig.twin.set_faults(TwinFaults(delay_drive_s=0.008))
    period, deadline = 0.020, time.perf_counter()
    fault = None
    for _ in range(20):
        deadline += period
        time.sleep(max(0.0, deadline - time.perf_counter()))
        try:
            backend.exchange(1.0)
        except DeviceTimeout as err:
            fault = err
            break
    assert fault is not None and fault.device == "drive (MIT motor id 1)"
    health = backend.health()
    assert health["late.drive"] >= 1 and health["lost.drive"] >= 3
    assert_left_safe(rig)
    recover(rig)


# ---------------------------------------------------------------- corrupted and malformed frames


@pytest.mark.parametrize("kind", ["wrong_length", "unknown_id"])
def test_corrupted_replies_are_counted_by_kind_and_survived(make_rig: RigFactory, kind: str) -> None:
    """A corrupted reply replaces the real one: counted as malformed, and its tick as lost (held)."""
    rig = make_rig(reply_timeout_s=0.03, max_consecutive_losses=50)
    with rig.backend as backend:
        backend.enable()
        rig.twin.set_faults(TwinFaults(seed=1, corrupt_rate=0.15, corrupt_kind=kind))
        run(backend, [1.0] * 100)
        health = backend.health()
        corrupted = rig.twin.counts["corrupted"]
        assert corrupted > 10
        assert health[f"malformed.{kind}"] == corrupted
        assert corrupted <= health["lost.drive"] + health["lost.encoder"] <= corrupted + SCHEDULING_SLACK
        assert health["lifecycle"] == "enabled"
        rig.twin.set_faults(TwinFaults())
        run(backend, [1.0] * 10)
        assert backend.health()[f"malformed.{kind}"] == corrupted


def test_foreign_and_malformed_frames_on_the_bus_are_counted_and_ignored(make_rig: RigFactory) -> None:
    rig = make_rig()
    cfg = rig.config
    garbage = [
        can.Message(arbitration_id=0x123, data=b"\x01\x02", is_extended_id=False),  # nobody's id
        can.Message(arbitration_id=0x1ABCDE, data=b"\x00", is_extended_id=True),  # extended id
        can.Message(arbitration_id=cfg.tpdo_id, is_remote_frame=True, dlc=4, is_extended_id=False),  # RTR
        can.Message(
            arbitration_id=cfg.mit_reply_id, data=b"\x01\x02\x03", is_extended_id=False
        ),  # short reply
        can.Message(arbitration_id=cfg.tpdo_id, data=(200000).to_bytes(4, "little"), is_extended_id=False),
    ]
    with rig.backend as backend, can.Bus(interface="virtual", channel=cfg.channel) as other:
        backend.enable()
        for msg in garbage:
            other.send(msg)
        samples = run(backend, [1.0] * 5)
        health = backend.health()
    assert health["malformed.unknown_id"] == 1
    assert health["malformed.bad_frame"] == 2
    assert health["malformed.wrong_length"] == 1
    assert health["malformed.out_of_range"] == 1, "count 200000 is beyond the 131072 measuring range"
    assert health["lost.drive"] == health["lost.encoder"] == 0
    assert all(abs(s.theta_a - s.theta_l) < 0.1 for s in samples)


def test_open_retries_past_a_corrupted_start_up_answer(make_rig: RigFactory) -> None:
    rig = make_rig(TwinFaults(seed=1, corrupt_rate=0.5), **FAST)  # seed 1: the first answer is spoilt
    rig.backend.open()
    assert rig.backend.lifecycle is Lifecycle.OPEN
    assert sum(v for k, v in rig.backend.health().items() if k.startswith("malformed.")) >= 1


# ---------------------------------------------------------------- implausible encoder


def test_an_encoder_glitch_is_rejected_and_held(make_rig: RigFactory) -> None:
    rig = make_rig(TwinFaults(seed=2, encoder_jump_counts=5000, encoder_jump_rate=0.1))
    with rig.backend as backend:
        backend.enable()
        samples = run(backend, [1.0] * 100)
        health = backend.health()
    assert health["encoder.jumps"] > 3 and health["lifecycle"] == "enabled"
    step = 5000 * rig.config.encoder.position_lsb
    assert all(abs(s.theta_a - s.theta_l) < 0.5 * step for s in samples), "no glitch reached a sample"


def test_a_persistent_encoder_jump_faults_as_a_sensor_fault(make_rig: RigFactory) -> None:
    rig = make_rig(max_consecutive_losses=5)
    backend = rig.backend
    backend.open()
    backend.enable()
    run(backend, [1.0] * 5)
    rig.twin.set_faults(TwinFaults(encoder_jump_counts=5000, encoder_jump_rate=1.0))
    fault = fault_within(backend, 10, 2.0)
    assert isinstance(fault, SensorFault) and fault.device == "encoder (CANopen node 2)"
    assert "jumped" in str(backend.health()["last_fault"]) and backend.health()["encoder.jumps"] == 5
    assert_left_safe(rig)
    recover(rig)


def test_a_stuck_encoder_faults_when_the_check_is_on(make_rig: RigFactory) -> None:
    rig = make_rig(encoder_stuck_ticks=30, encoder_stuck_motion=0.002)
    backend = rig.backend
    backend.open()
    backend.enable()
    run(backend, [1.0] * 5)
    rig.twin.set_faults(TwinFaults(encoder_stuck=True))
    fault = fault_within(backend, 300, tau=-8.0)  # the actuator swings ~0.04 rad; the reading does not
    assert isinstance(fault, SensorFault) and "stuck" in str(fault)
    assert backend.health()["encoder.stuck_ticks"] >= 30
    assert_left_safe(rig)
    recover(rig)


# ---------------------------------------------------------------- bus states


def test_error_passive_is_reported_and_control_goes_on(make_rig: RigFactory) -> None:
    rig = make_rig(TwinFaults(error_passive_at=5, error_passive_for=10))
    with rig.backend as backend:
        backend.enable()
        states = []
        for _ in range(20):
            backend.exchange(1.0)
            states.append(backend.health()["bus_state"])
        health = backend.health()
    assert states[5] == "passive" and states[13] == "passive" and states[-1] == "active"
    assert health["error_frames"] == 2 and health["faults"] == 0 and health["lost.drive"] == 0


def test_bus_off_with_the_fault_policy(make_rig: RigFactory) -> None:
    rig = make_rig(TwinFaults(bus_off_at=5, bus_off_s=0.1), **FAST, drive_can_timeout_s=0.02)
    backend = rig.backend
    backend.open()
    backend.enable()
    with pytest.raises(BusOffError, match="bus-off"):
        run(backend, [2.0] * 10)
    health = backend.health()
    assert health["ticks"] in (5, 6), "at the tick of the bus-off (or the next, if its error frame came late)"
    assert health["bus_off_events"] == 1 and health["bus_state"] == "bus-off"
    assert "bus-off" in str(health["last_fault"])
    # Off the bus, the stop frames cannot reach the drive: its own CAN timeout zeroes the torque.
    assert rig.twin.bus_off and rig.twin.motor_mode
    wait_until(lambda: rig.twin.counts["can_timeouts"] >= 1, 5.0, "the drive's CAN timeout")
    assert rig.twin.motor_torque == 0.0 and rig.twin.counts["can_timeouts"] == 1
    # The way back: close, wait for the bus (the twin restarts after 100 ms, like SocketCAN's
    # restart-ms), open (which sends exit motor mode), enable.
    backend.close()
    wait_until(lambda: not rig.twin.bus_off, 5.0, "the twin's bus-off restart")
    backend.open()
    assert_left_safe(rig)
    backend.enable()
    run(backend, [1.0] * 3)
    assert backend.health()["bus_state"] == "active"


def test_bus_off_with_the_restart_policy_resumes_at_zero_torque_first(make_rig: RigFactory) -> None:
    rig = make_rig(
        TwinFaults(bus_off_at=5, bus_off_s=0.03),
        **FAST,
        bus_off_policy="restart",
        max_restarts=2,
        restart_timeout_s=0.2,
    )
    with rig.backend as backend:
        backend.enable()
        statuses = []
        for _ in range(60):
            backend.exchange(3.0)
            statuses.append(str(backend.health()["status"]))
            if backend.health()["recoveries"]:
                break
        health = backend.health()
        assert any(s.startswith("recovering") for s in statuses)
        assert health["recovery_attempts"] == 1 and health["recoveries"] == 1 and health["status"] == "ok"
        assert health["bus_state"] == "active" and health["faults"] == 0
        assert rig.twin.command.torque == pytest.approx(0.0, abs=0.01), (
            "the first frames after recovery: zero torque"
        )
        run(backend, [3.0] * 2)
        assert rig.twin.motor_mode and rig.twin.motor_torque == pytest.approx(3.0, abs=0.01)


def test_bus_off_restart_gives_up_after_max_restarts(make_rig: RigFactory) -> None:
    rig = make_rig(
        TwinFaults(bus_off_at=3, bus_off_s=0.3),
        **FAST,
        bus_off_policy="restart",
        max_restarts=2,
        restart_timeout_s=0.02,
    )
    backend = rig.backend
    backend.open()
    backend.enable()
    fault = fault_within(backend, 100, 2.0)
    assert isinstance(fault, BusOffError) and "after 2 restart(s)" in str(fault)
    health = backend.health()
    assert health["recovery_attempts"] == 2 and health["lifecycle"] == "faulted"
    assert backend.lifecycle is Lifecycle.FAULTED
    wait_until(lambda: not rig.twin.bus_off, 5.0, "the twin's bus-off restart")
    recover(rig)
