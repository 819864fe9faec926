"""The driver alone, commanded by the test: layout, lifecycle, e-stop, limits, malformed commands.

The driver runs on a fixed load with a long watchdog (0.5 s, the bound), so the test can
hold a command by republishing it at 100 Hz with the stamp of the newest state
(as a controller would) without answering every tick.
"""

from __future__ import annotations

import math
import statistics
import time

import pytest

import sea_msgs_py as contract
from sea_node_harness import Commander, wait_for

K = 1075.0
TORQUE_LIMIT = 60.0


@pytest.fixture
def driver(make_suite, probe):
    suite = make_suite(
        "sea_linear_mrac_ipc.yaml",
        roles=("driver",),
        overrides={
            "driver": {
                "watchdog_timeout": 0.5,
                "load.type": "fixed",
                "limits.torque": TORQUE_LIMIT,
                "command_source": "sea_test_probe",
            }
        },
    )
    states = probe.record(contract.JOINT_STATES)
    commander = Commander(probe.node, states)
    yield suite, states, commander
    commander.close()
    states.close()


def applied(states, after: float, n: int = 30) -> list[float]:
    """effort[0] (the applied motor torque) of the next ``n`` states after ``after``."""
    return [m.effort[0] for m in states.wait_count(n, after)[-n:]]


def applied_holds(states, value: float) -> bool:
    """Whether the last 50 ms of states (at least 5) all applied ``value``."""
    recent = [m.effort[0] for m in states.since(time.monotonic() - 0.05)]
    return len(recent) >= 5 and all(abs(v - value) < 1e-9 for v in recent)


def wait_applied(states, value: float, what: str, timeout: float = 10.0) -> None:
    wait_for(lambda: applied_holds(states, value), timeout, what)


def test_joint_states_layout_and_rate(driver, probe) -> None:
    _, states, _ = driver
    msgs = states.wait_count(1500, time.monotonic())
    for m in msgs:
        assert list(m.name) == list(contract.STATE_JOINTS)
        assert len(m.position) == len(m.velocity) == len(m.effort) == 2
        assert all(math.isfinite(v) for v in (*m.position, *m.velocity, *m.effort))
        assert m.effort[1] == pytest.approx(K * (m.position[0] - m.position[1]), abs=1e-9)
        contract.msg_to_state(m)  # the shared validator accepts what the driver sends
    stamps = [contract.stamp_to_ns(m.header.stamp) for m in msgs]
    assert all(b > a for a, b in zip(stamps, stamps[1:])), "stamps must increase"
    # Samples are stamped at their tick's wake-up on the driver's 1 ms grid: the gaps the probe sees
    # are whole ticks plus the difference of two wake-up latenesses (a loaded probe may drop samples).
    # Their median is on the grid; how far single gaps stray is the host's jitter (CI z1: 13 % of
    # gaps off by > 0.3 ms on a host losing CPU to its neighbours), measured by bench/, not a test.
    gaps = [(b - a) / 1e6 for a, b in zip(stamps, stamps[1:])]
    median = statistics.median(gaps)
    assert round(median) >= 1 and abs(median - round(median)) < 0.3, sorted(gaps)[:: max(1, len(gaps) // 20)]
    # The loop keeps a 1 kHz clock: every period is a tick or a counted skip. (How many ticks a slow
    # or loaded host actually runs is the benchmark's business, not a test's.)
    loop = probe.diag("sea_driver: loop", after=time.monotonic())
    ticks, skipped, rate = int(loop["ticks"]), int(loop["skipped_ticks"]), float(loop["mean_rate_hz"])
    assert ticks > 1000 and rate > 0, loop
    assert rate * (ticks - 1 + skipped) / (ticks - 1) == pytest.approx(1000.0, rel=0.02), loop


def test_lifecycle_inactive_means_zero_torque(driver, probe) -> None:
    suite, states, commander = driver
    commander.tau = 2.0
    wait_applied(states, 2.0, "active driver to apply the command")
    assert probe.lifecycle("deactivate")
    assert probe.lifecycle_state() == "inactive"
    wait_applied(states, 0.0, "inactive driver to hold zero torque")
    assert all(v == 0.0 for v in applied(states, time.monotonic(), 200)), "inactive: torque must stay zero"
    assert probe.lifecycle("activate")
    wait_applied(states, 2.0, "re-activated driver to apply the command")
    # cleanup releases the backend: no more samples; configure + activate recovers.
    assert probe.lifecycle("deactivate") and probe.lifecycle("cleanup")
    assert probe.lifecycle_state() == "unconfigured"
    quiet_from = time.time_ns()  # by stamp: a sample taken after cleanup returned, however late it arrives
    time.sleep(0.4)
    late = [contract.stamp_to_ns(m.header.stamp) - quiet_from for m in states.stamped_after(quiet_from)]
    assert not late, (
        f"an unconfigured driver must not publish samples: {len(late)} stamped {late[:5]} ns after cleanup"
    )
    assert probe.lifecycle("configure") and probe.lifecycle("activate")
    wait_applied(states, 2.0, "driver to resume after cleanup/configure/activate")


def test_invalid_backend_config_is_refused_and_recoverable(driver, probe) -> None:
    [result] = probe.set_params(contract.DRIVER_NODE, {"plant.inertia": -1.0})
    assert not result.successful and "range" in result.reason, result.reason
    assert probe.lifecycle("deactivate") and probe.lifecycle("cleanup")
    [result] = probe.set_params(contract.DRIVER_NODE, {"backend": "canbus"})
    assert not result.successful and "not one of twin, plant, can, sim" in result.reason, result.reason
    [result] = probe.set_params(contract.DRIVER_NODE, {"load.motion.amplitude": float("nan")})
    assert not result.successful and "finite" in result.reason, result.reason
    [result] = probe.set_params(contract.DRIVER_NODE, {"backend": "sim"})  # the deprecated name of twin
    assert result.successful, result.reason
    assert probe.lifecycle("configure") and probe.lifecycle("activate")
    assert probe.lifecycle_state() == "active"
    suite = driver[0]
    wait_for(
        lambda: "'sim' is the old name of 'twin'" in suite.processes["driver"].output(),
        10.0,
        "the deprecation warning",
    )


def test_estop_latches_zero_torque_until_cleared(driver, probe) -> None:
    _, states, commander = driver
    commander.tau = 3.0
    wait_applied(states, 3.0, "command applied before the e-stop")
    response = probe.trigger(contract.ESTOP_SERVICE)
    assert response.success
    wait_applied(states, 0.0, "e-stop to zero the torque")
    assert all(v == 0.0 for v in applied(states, time.monotonic(), 300)), (
        "e-stop must hold zero while commands keep coming"
    )
    safety = probe.diag("sea_driver: safety", after=time.monotonic())
    assert safety["estop"] == "True" and safety["level"] == 2
    assert probe.trigger(contract.CLEAR_ESTOP_SERVICE).success
    wait_applied(states, 3.0, "commands to apply again after clearing")
    assert probe.diag("sea_driver: safety", after=time.monotonic())["level"] == 0


def test_malformed_commands_are_rejected_counted_and_never_applied(driver, probe) -> None:
    _, states, commander = driver
    commander.tau = 1.0
    wait_applied(states, 1.0, "valid command applied")
    before = int(probe.diag("sea_driver: commands", after=time.monotonic())["invalid"])
    commander.tau = None  # the last valid command stays in force until the watchdog (0.5 s) zeroes it
    stamp = states.latest().header.stamp
    bad = []
    for value in (math.nan, math.inf, -math.inf):
        bad.append(contract.command_to_msg(value, stamp))
    wrong_name = contract.command_to_msg(5.0, stamp)
    wrong_name.name = ["load"]
    two_efforts = contract.command_to_msg(5.0, stamp)
    two_efforts.effort = [5.0, 5.0]
    with_position = contract.command_to_msg(5.0, stamp)
    with_position.position = [0.1]
    bad += [wrong_name, two_efforts, with_position]
    # Well-formed, but answering no state the driver published: counted as unmatched, never applied.
    future = contract.command_to_msg(5.0, contract.ns_to_stamp(time.time_ns() + 10_000_000_000))
    start = time.monotonic()
    for msg in [*bad, future]:
        commander.publish(msg)
        time.sleep(0.03)
    diag = wait_for(
        lambda: (
            lambda d: d if int(d["invalid"]) >= before + len(bad) and int(d["unmatched"]) >= 1 else None
        )(probe.diag("sea_driver: commands", after=time.monotonic() - 0.01)),
        10.0,
        "invalid and unmatched commands counted",
    )
    assert int(diag["invalid"]) == before + len(bad)
    assert diag["last_invalid_reason"] and diag["level"] == 1
    seen = [m.effort[0] for m in states.since(start)]
    assert seen and all(v in (1.0, 0.0) for v in seen), (
        "an invalid command reached the motor (1 N valid, 0 the watchdog)"
    )


def clear_fault_and_resume(probe, states, commander) -> None:
    """Clear until 1 N is applied again.

    Zeroed at a 50 mm deflection, the actuator swings on the spring at up to ~2.3 m/s: a clear
    taken at an instant within the limits may latch a speed fault again a tick later (seen in
    CI on a loaded machine). That is the driver doing its job, so the clear is repeated.
    """
    commander.tau = 1.0

    def resumed() -> bool:
        if not probe.trigger(contract.CLEAR_ESTOP_SERVICE).success:
            return False
        deadline = time.monotonic() + 1.0
        while time.monotonic() < deadline:
            if applied_holds(states, 1.0):
                return True
            time.sleep(0.01)
        return False  # latched again, or not applied yet: clear again

    wait_for(resumed, 20.0, "commands applied after clearing the fault", period=0.2)


def test_torque_clamp_and_speed_fault(driver, probe) -> None:
    _, states, commander = driver
    commander.tau = 1000.0
    start = time.monotonic()
    # 60 N steps the 0.5 kg actuator against the 1075 N/m spring: it passes limits.velocity
    # (0.9 m/s) within a few ms, long before the spring deflects 50 mm. (With the old 2 m/s
    # limit, above the 1 m/s the AK80-9 reply can report, this never tripped.)
    safety = wait_for(
        lambda: (lambda d: d if d["fault"] else None)(
            probe.diag("sea_driver: safety", after=time.monotonic() - 0.01)
        ),
        10.0,
        "speed fault",
    )
    assert "speed" in safety["fault"] and safety["level"] == 2, safety
    seen = [m.effort[0] for m in states.since(start)]
    assert max(seen) == TORQUE_LIMIT, "the clamp must hold whatever the controller sends"
    assert int(probe.diag("sea_driver: commands", after=time.monotonic())["clamped"]) > 0
    wait_applied(states, 0.0, "fault to zero the torque")
    clear_fault_and_resume(probe, states, commander)


def test_deflection_fault_on_a_slow_ramp(driver, probe) -> None:
    _, states, commander = driver
    # From 1 N up by 1 N every 20 ms (50 N/s): the spring follows at ~0.05 m/s, far below
    # limits.velocity, and deflects past 50 mm once the force passes 0.05 m * 1075 N/m = 53.75 N.
    for step in range(2, 59):
        commander.tau = float(step)
        time.sleep(0.02)
    safety = wait_for(
        lambda: (lambda d: d if d["fault"] else None)(
            probe.diag("sea_driver: safety", after=time.monotonic() - 0.01)
        ),
        10.0,
        "deflection fault",
    )
    assert "deflection" in safety["fault"] and safety["level"] == 2, safety
    wait_applied(states, 0.0, "fault to zero the torque")
    clear_fault_and_resume(probe, states, commander)


def test_safety_bounds_tighten_live_and_refuse_to_loosen_while_configured(driver, probe) -> None:
    """``ros2 param set`` never reports a success that changes nothing (issue 8, item 3)."""
    _, states, commander = driver
    commander.tau = 5.0
    wait_applied(states, 5.0, "5 N applied under the 60 N limit")
    [result] = probe.set_params(contract.DRIVER_NODE, {"limits.torque": 3.0})
    assert result.successful, result.reason
    wait_applied(states, 3.0, "the tightened 3 N clamp in force at once")
    [result] = probe.set_params(contract.DRIVER_NODE, {"limits.torque": 80.0})
    assert not result.successful and "loosening a safety bound" in result.reason, result.reason
    [result] = probe.set_params(contract.DRIVER_NODE, {"rate_hz": 500.0})
    assert not result.successful and "read at configure" in result.reason, result.reason
    [result] = probe.set_params(contract.DRIVER_NODE, {"watchdog_timeout": 10.0})  # beyond the 0.5 s bound
    assert not result.successful, result.reason
    [result] = probe.set_params(contract.DRIVER_NODE, {"command_source": "someone_else"})
    assert not result.successful and "read at start" in result.reason, result.reason
    assert probe.get_params(contract.DRIVER_NODE, ["limits.torque", "rate_hz"]) == {
        "limits.torque": 3.0,
        "rate_hz": 1000.0,
    }
    # Unconfigured, the same changes are taken and checked again at configure.
    commander.tau = None
    assert probe.lifecycle("deactivate") and probe.lifecycle("cleanup")
    results = probe.set_params(contract.DRIVER_NODE, {"limits.torque": TORQUE_LIMIT, "rate_hz": 1000.0})
    assert all(r.successful for r in results), [r.reason for r in results]
    assert probe.lifecycle("configure") and probe.lifecycle("activate")
    commander.tau = 5.0
    wait_applied(states, 5.0, "5 N applied again under the restored limit")
