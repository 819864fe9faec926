"""The driver's diagnostics statuses (:mod:`sea_control.nodes.driver_diagnostics`), built without a node."""

from __future__ import annotations

import dataclasses

from diagnostic_msgs.msg import DiagnosticStatus

from sea_control.hardware.errors import DeviceTimeout
from sea_control.hardware.supervisor import SafetySupervisor
from sea_control.nodes.driver_diagnostics import DriverReport, DriverStats, driver_statuses
from sea_control.nodes.loop_timing import LoopTiming

OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR


def report(**changes: object) -> DriverReport:
    """An active driver on the twin, healthy, with a drive CAN timeout set."""
    base = DriverReport(
        hardware_id="twin MIT AK80-9 id 1, CiA 406 node 2 (/sea/sea_driver)",
        node="/sea/sea_driver",
        lifecycle="active",
        stats=DriverStats(ticks=1001, started_ns=1, last_tick_ns=1 + 10**9, active_ticks=1000, on_time=990),
        timing=LoopTiming(),
        safety=SafetySupervisor(),
        health={"lifecycle": "enabled", "status": "ok", "budget.load_percent": 41.0},
        backend_kind="twin",
        drive_timeout_s=0.03,
        budget_warn_percent=80.0,
        watchdog_timeout_ns=20_000_000,
        command_source="/sea/sea_torque_controller",
        command_topic="/sea/motor_command",
    )
    return dataclasses.replace(base, **changes)  # type: ignore[arg-type]


def statuses(r: DriverReport) -> dict[str, DiagnosticStatus]:
    return {s.name.removeprefix("sea_driver: "): s for s in driver_statuses(r)}


def values(s: DiagnosticStatus) -> dict[str, str]:
    return {kv.key: kv.value for kv in s.values}


def test_a_healthy_active_driver_reports_ok_everywhere_with_its_rate_and_answer_fraction() -> None:
    got = statuses(report())
    assert list(got) == ["loop", "commands", "safety", "backend"]
    assert {k: s.level for k, s in got.items()} == dict.fromkeys(got, OK)
    assert got["loop"].message == "active, 1000.0 Hz"
    assert values(got["commands"])["answered_previous_tick_fraction"] == "0.99"
    assert got["backend"].message == "twin: enabled"
    assert all(s.hardware_id == report().hardware_id for s in got.values())


def test_overruns_warn_on_the_loop() -> None:
    got = statuses(report(timing=LoopTiming(overruns=3, skipped_ticks=7, late_starts=1)))
    assert got["loop"].level == WARN and got["loop"].message.endswith("3 overruns")
    assert (values(got["loop"])["skipped_ticks"], values(got["loop"])["late_starts"]) == ("7", "1")


def test_the_commands_status_names_the_most_urgent_problem_first() -> None:
    safety = SafetySupervisor()
    safety.watchdog_tripped = True
    stats = DriverStats(invalid=2)
    both = report(safety=safety, stats=stats, last_invalid="NaN effort")
    assert statuses(both)["commands"].message.startswith("watchdog: no fresh command within 20 ms")
    assert statuses(report(stats=stats, last_invalid="NaN effort"))["commands"].message == (
        "2 invalid commands rejected (last: NaN effort)"
    )
    second = statuses(report(safety=safety, commander_problem="/sea/motor_command has publishers besides x"))
    assert second["commands"].level == ERROR and second["commands"].message.startswith("second commander")
    assert statuses(report(duplicates=2))["commands"].level == WARN
    inactive = statuses(report(lifecycle="inactive", safety=safety))["commands"]
    assert (inactive.level, inactive.message) == (OK, "not active: zero torque")


def test_a_latched_fault_or_estop_is_an_error_on_safety() -> None:
    safety = SafetySupervisor()
    safety.estop = True
    assert statuses(report(safety=safety))["safety"].level == ERROR
    safety.fault = "deflection 0.06 beyond 0.05"
    s = statuses(report(safety=safety))["safety"]
    assert (s.level, s.message) == (ERROR, "FAULT: deflection 0.06 beyond 0.05: zero torque")
    assert values(s)["fault"] == "deflection 0.06 beyond 0.05"


def test_the_backend_status_orders_fault_recovery_bus_load_and_a_missing_drive_timeout() -> None:
    fault = DeviceTimeout("drive (MIT motor id 1)", "silent for 5 ticks", hint="check the drive's power")
    s = statuses(report(backend_fault=fault))["backend"]
    assert s.level == ERROR and s.message.startswith(
        "FAULT DeviceTimeout: drive (MIT motor id 1): silent for 5 ticks"
    )
    assert "check the drive's power" in s.message
    assert statuses(report(health={"status": "fault: bus-off"}))["backend"].level == ERROR
    assert statuses(report(health={"status": "recovering: bus-off"}))["backend"].level == WARN
    busy = statuses(report(health={"status": "ok", "budget.load_percent": 91.0}))["backend"]
    assert (busy.level, busy.message) == (WARN, "CAN bus load 91.0 % per tick")
    unset = statuses(report(drive_timeout_s=0.0))["backend"]
    assert unset.level == WARN and "a dead driver leaves the torque on" in unset.message
    assert statuses(report(drive_timeout_s=0.0, backend_kind="plant"))["backend"].level == OK
    assert statuses(report(health={}))["backend"].message == "no backend (unconfigured)"
    assert values(statuses(report())["backend"])["drive_can_timeout_s"] == "0.03"
