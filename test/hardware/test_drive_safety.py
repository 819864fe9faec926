"""The drive's own safety on the CAN path: its CAN timeout when the driver's frames stop; the range edge."""

from __future__ import annotations

import time

import pytest
from twin_rig import RigFactory, run, wait_until

from sea_control.hardware.can_config import CanBackendConfig


def test_the_drive_zeroes_its_torque_when_the_driver_frames_stop_mid_run(make_rig: RigFactory) -> None:
    """The driver dies or freezes mid-run; the twin runs on, its CAN timeout (the config's) zeroes torque."""
    rig = make_rig(drive_can_timeout_s=0.025)
    assert rig.twin.drive_can_timeout_s == 0.025, "the twin runs the timeout the config states"
    backend = rig.backend
    backend.open()
    backend.enable()
    run(backend, [3.0] * 20)
    assert rig.twin.motor_torque == pytest.approx(3.0, abs=0.05), "torque applied while frames come"
    # No frame from here on: the backend is not closed, as with a dead process.
    wait_until(lambda: rig.twin.motor_torque == 0.0, 5.0, "the drive zeroing its torque")
    assert rig.twin.counts["can_timeouts"] == 1
    # Not before its timeout: the twin's own clock readings of the last command and of the timeout.
    last, zeroed = rig.twin.last_command_at, rig.twin.last_can_timeout_at
    assert last is not None and zeroed is not None
    assert zeroed - last >= 0.025, f"zeroed {(zeroed - last) * 1e3:.1f} ms after the last frame: too early"
    assert rig.twin.motor_mode, (
        "the timeout zeroes the command; the drive stays in motor mode (as the firmware does)"
    )


def test_without_a_drive_timeout_the_torque_stays_on(make_rig: RigFactory) -> None:
    """What docs/safety.md warns about: an AK drive at its default (0) holds the last torque."""
    rig = make_rig()
    backend = rig.backend
    backend.open()
    backend.enable()
    run(backend, [3.0] * 20)
    time.sleep(0.1)
    assert rig.twin.motor_torque == pytest.approx(3.0, abs=0.05) and rig.twin.counts["can_timeouts"] == 0


def test_measurable_speed_is_the_mit_velocity_range_times_the_transmission() -> None:
    config = CanBackendConfig(stiffness=1075.0, mit_model="AK80-9", transmission=0.02)
    assert config.measurable_speed == pytest.approx(1.0)  # +-50 rad/s * 0.02 m/rad


def test_a_velocity_reading_at_the_range_edge_is_flagged(make_rig: RigFactory) -> None:
    """Through a 0.02 m/rad screw an AK80-9 reports at most 1 m/s: a faster actuator pins the reading."""
    rig = make_rig(transmission=0.02)
    backend = rig.backend
    backend.open()
    backend.enable()
    assert not backend.velocity_pinned
    pinned = []
    for _ in range(200):
        state = backend.exchange(18.0)
        pinned.append(backend.velocity_pinned)
        if backend.velocity_pinned:
            assert abs(state.omega_a) == pytest.approx(rig.config.measurable_speed, rel=1e-3)
    assert any(pinned), "the speed reading never reached the range edge"
    assert backend.health()["saturated.velocity"] == sum(pinned)
