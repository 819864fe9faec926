"""The driver's backends: ``plant`` (the core plant directly), and the default ``sim`` (the CAN path
against the twin on a virtual bus) with its health in /diagnostics, twin faults, and the error path.

Each test starts the driver alone on a fixed load and commands it from the test, like test_driver.
"""

from __future__ import annotations

import time

import pytest

import sea_msgs_py as contract
from sea_node_harness import Commander, Suite, fresh_diag, wait_for
from test_driver import wait_applied

BACKEND = "sea_driver: backend"
SAFETY = "sea_driver: safety"
FIXED = {"backend": "twin", "watchdog_timeout": 0.5, "load.type": "fixed", "command_source": "sea_test_probe"}


@pytest.fixture
def driver_with(probe, ros_env, tmp_path):
    """Factory: the driver alone from the linear config plus ``overrides``; a Commander on its states."""
    made: list[tuple[Suite, object, Commander]] = []

    def make(overrides: dict, activate: bool = True):
        suite = Suite(
            probe,
            ros_env,
            "sea_linear_mrac_ipc.yaml",
            roles=("driver",),
            overrides={"driver": {**FIXED, **overrides}},
            activate=activate,
            log_dir=tmp_path,
        )
        states = probe.record(contract.JOINT_STATES)
        commander = Commander(probe.node, states)
        made.append((suite, states, commander))
        return suite, states, commander

    yield make
    for suite, states, commander in made:
        commander.close()
        states.close()
        suite.stop()


def test_plant_backend_still_works(driver_with, probe) -> None:
    _, states, commander = driver_with({"backend": "plant"})
    commander.tau = 2.0
    wait_applied(states, 2.0, "plant backend to apply the command")
    diag = fresh_diag(probe, BACKEND, lambda d: d["kind"] == "plant", "plant backend diagnostics")
    assert diag["level"] == 0 and diag["lifecycle"] == "enabled" and int(diag["ticks"]) > 0
    assert "budget.load_percent" not in diag  # no bus
    assert probe.lifecycle("deactivate")
    wait_applied(states, 0.0, "inactive plant backend to hold zero torque")


def test_sim_diagnostics_show_can_health_and_bus_budget(driver_with, probe) -> None:
    _, states, commander = driver_with({})
    commander.tau = 1.5
    wait_applied(states, 1.5, "CAN twin to apply the command")
    diag = fresh_diag(
        probe, BACKEND, lambda d: d["kind"] == "twin" and int(d["ticks"]) > 100, "CAN backend diagnostics"
    )
    assert diag["level"] == 0, diag["message"]
    assert diag["backend"] == "can" and diag["interface"] == "virtual" and diag["lifecycle"] == "enabled"
    assert diag["status"] == "ok" and diag["bus_state"] == "active"
    for key in (
        "frames_sent",
        "frames_received",
        "lost.drive",
        "lost.encoder",
        "late.drive",
        "malformed.wrong_length",
        "clamped.torque",
        "error_frames",
        "bus_off_events",
        "faults",
        "latency_max_us.drive",
    ):
        assert key in diag, key
    assert int(diag["lost.drive"]) == int(diag["lost.encoder"]) == int(diag["faults"]) == 0
    # One MIT command + SYNC out, an MIT reply and a TPDO in: 4 frames per tick at 1 Mbit/s.
    assert int(diag["budget.frames_per_tick"]) == 4
    assert 0.0 < float(diag["budget.load_percent"]) < 80.0
    assert int(diag["load.frames_last_tick"]) == 4


def test_twin_faults_take_the_error_path_and_recover(driver_with, probe) -> None:
    # A silent drive at configure: the start-up check fails, configure ends in on_error.
    _, states, commander = driver_with({"twin.silent_drive": True}, activate=False)
    assert not probe.lifecycle("configure"), "configure must fail when the drive does not answer"
    assert probe.lifecycle_state() == "unconfigured"
    diag = fresh_diag(probe, BACKEND, lambda d: d["level"] == 2, "backend fault in diagnostics")
    assert "DeviceTimeout" in diag["message"] and "drive" in diag["message"], diag["message"]
    safety = fresh_diag(probe, SAFETY, lambda d: d["level"] == 2, "fault in the safety diagnostics")
    assert "DeviceTimeout" in safety["fault"] and "zero torque" in safety["message"]

    # Recovery: fix the cause, configure again, activate.
    [result] = probe.set_params(contract.DRIVER_NODE, {"twin.silent_drive": False})
    assert result.successful, result.reason
    # A bus-off during operation, 8000 SYNCs (8 s) after configure (policy: fault): late enough that
    # a loaded machine has activated, applied the command and reported a clean safety status by then.
    [result] = probe.set_params(contract.DRIVER_NODE, {"twin.bus_off_at": 8000})
    assert result.successful, result.reason
    assert probe.lifecycle("configure") and probe.lifecycle("activate")
    commander.tau = 2.0
    wait_applied(states, 2.0, "recovered driver to apply the command")
    safety = probe.diag(SAFETY, after=time.monotonic())
    assert safety["level"] == 0, safety

    # The bus-off faults the backend: zero torque and exit motor mode are sent, the driver
    # leaves active through the error path and stops publishing samples.
    wait_for(
        lambda: probe.lifecycle_state() == "unconfigured", 25.0, "bus-off to take the error path", period=0.1
    )
    diag = fresh_diag(probe, BACKEND, lambda d: d["level"] == 2, "bus-off in diagnostics")
    assert "BusOffError" in diag["message"] and "bus-off" in diag["message"], diag["message"]
    assert int(diag["faults"]) == 1 and int(diag["bus_off_events"]) == 1 and diag["lifecycle"] == "closed"
    safety = probe.diag(SAFETY, after=time.monotonic())
    assert "BusOffError" in safety["fault"] and safety["level"] == 2
    quiet_from = (
        time.time_ns()
    )  # by stamp: a sample taken after the release was seen, however late it arrives
    time.sleep(0.3)
    assert not states.stamped_after(quiet_from), "a faulted, released driver must not publish samples"

    [result] = probe.set_params(contract.DRIVER_NODE, {"twin.bus_off_at": 0})
    assert result.successful, result.reason
    assert probe.lifecycle("configure") and probe.lifecycle("activate")
    wait_applied(states, 2.0, "driver to resume after the bus-off fault")
    backend = probe.diag(BACKEND, after=time.monotonic())
    assert backend["level"] == 0, backend
    safety = probe.diag(SAFETY, after=time.monotonic())
    assert safety["level"] == 0, safety


def test_can_backend_without_hardware_fails_configure_with_a_hint(driver_with, probe) -> None:
    # backend: can on socketcan can0 (the configs' hardware bus), which this machine does not have.
    _, _, _ = driver_with({"backend": "can"}, activate=False)
    assert not probe.lifecycle("configure"), "configure must fail without the CAN bus"
    assert probe.lifecycle_state() == "unconfigured"
    diag = fresh_diag(probe, BACKEND, lambda d: d["level"] == 2, "bus open failure in diagnostics")
    assert "BusOpenError" in diag["message"] and "socketcan" in diag["message"], diag["message"]
    [result] = probe.set_params(contract.DRIVER_NODE, {"backend": "plant"})
    assert result.successful, result.reason
    assert probe.lifecycle("configure") and probe.lifecycle("activate")


def test_the_suite_runs_a_cia402_drive_from_the_shipped_override(make_suite, probe) -> None:
    """sea_linear_mrac_ipc.yaml + drives/cia402_cst.yaml: the driver configures the twin's CiA 402 drive by
    SDO, activate walks its state machine, and the whole suite closes the loop through CST PDOs."""
    # A consumer time of 100 ms rather than the shipped 25: a host stall of the shared VM longer than
    # the consumer time faults the drive, by design, and would fail this test for the machine's sake.
    make_suite(
        "sea_linear_mrac_ipc.yaml",
        extra_files=("drives/cia402_cst.yaml",),
        overrides={"driver": {"backend": "twin", "can.cia402.heartbeat_consumer_ms": 100}},
    )
    states = probe.record(contract.JOINT_STATES)
    try:
        states.wait_count(1000, time.monotonic(), timeout=30.0)
        hw = fresh_diag(
            probe, BACKEND, lambda v: v.get("drive.state") == "operation enabled", "the drive to be enabled"
        )
        assert hw["drive"] == "cia402" and hw["drive.nmt_state"] == "operational"
        assert int(hw["drive.heartbeats_sent"]) > 0 and int(hw["faults"]) == 0
        effort = [m.effort[0] for m in states.since(0.0)[-500:]]
        assert max(abs(e) for e in effort) > 0.1, "no torque through the CiA 402 drive"
    finally:
        states.close()
