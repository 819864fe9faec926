"""The driver when things go wrong: bad lifecycle requests, a failing executor, stalls, strangers, bad
limits, names.

Each test runs the real driver process on the CAN twin (docs/safety.md says
what each check does and does not protect against). Where the test commands
the motor itself, the driver's ``command_source`` names the test's probe node.
"""

from __future__ import annotations

import os
import signal
import sys
import time

import pytest
from lifecycle_msgs.srv import ChangeState

import sea_msgs_py as contract
from ros_support import Proc, SpunNode
from sea_node_harness import Commander, Suite, wait_for

PROBE = "sea_test_probe"
DRIVER = f"{contract.NAMESPACE}/{contract.DRIVER_NODE}"
HOLD = {"watchdog_timeout": 0.5, "load.type": "fixed", "command_source": PROBE}
"""Commands stay in force 0.5 s (the bound), so the test's 100 Hz commander holds a torque without
answering every tick."""


@pytest.fixture
def recorded(probe):
    """A joint_states recorder and a commander from the probe; both closed after the test."""
    states = probe.record(contract.JOINT_STATES)
    commander = Commander(probe.node, states)
    yield states, commander
    commander.close()
    states.close()


def holds(states, value: float, what: str, timeout: float = 10.0) -> None:
    """Wait until the last 50 ms of samples (at least 5) all applied ``value``."""

    def check() -> bool:
        recent = [m.effort[0] for m in states.since(time.monotonic() - 0.05)]
        return len(recent) >= 5 and all(abs(v - value) < 1e-9 for v in recent)

    wait_for(check, timeout, what)


def diag_when(probe, name: str, predicate, what: str, timeout: float = 10.0) -> dict[str, str]:
    """The first fresh ``/diagnostics`` status ``name`` whose values satisfy ``predicate``."""
    return wait_for(
        lambda: (lambda d: d if predicate(d) else None)(probe.diag(name, after=time.monotonic() - 0.01)),
        timeout,
        what,
    )


def applied_besides(probe, states, commander, tau: float, crafted: float, stamp, counter: str) -> list[float]:
    """The commander holds ``tau``; 20 commands of ``crafted`` stamped ``stamp()`` are sent beside it,
    30 ms apart, until the driver's ``counter`` has counted 5 of them. Returns the torques applied since."""
    commander.tau = tau
    holds(states, tau, "the current command applied")
    start = time.monotonic()
    for _ in range(20):
        commander.publish(contract.command_to_msg(crafted, stamp()))
        time.sleep(0.03)
    diag_when(probe, "sea_driver: commands", lambda d: int(d[counter]) >= 5, f"{counter} commands counted")
    return [m.effort[0] for m in states.since(start)]


def change_state_by_id(probe, transition_id: int) -> bool:
    """A raw ChangeState request by id, as ``ros2 service call`` or an old client sends it."""
    request = ChangeState.Request()
    request.transition.id = transition_id
    return bool(probe.call(ChangeState, f"{DRIVER}/change_state", request, 20.0).success)


def driver_with_args(suite: Suite, *ros_args: str) -> Proc:
    """Start the driver of ``suite`` with extra ``--ros-args`` (as ``ros2 run ... --ros-args -r __node:=X``
    would)."""
    cmd = [
        sys.executable,
        "-m",
        "sea_control.nodes.driver",
        "--ros-args",
        "-r",
        f"__ns:={contract.NAMESPACE}",
        *ros_args,
    ]
    for f in suite.files:
        cmd += ["--params-file", str(f)]
    proc = Proc(cmd, suite.tmp / "driver.log", suite.env)
    suite.processes["driver"] = proc  # type: ignore[assignment]  # stopped with the suite
    return proc


# ------------------------------------------------------------------------------------------- issue 8, item 1
def test_unavailable_transition_is_refused_and_the_driver_stays_active(make_suite, probe, recorded) -> None:
    suite = make_suite(roles=("driver",), overrides={"driver": HOLD})
    states, commander = recorded
    commander.tau = 2.0
    holds(states, 2.0, "active driver to apply the command")
    # configure (1) and shutdown-from-unconfigured (5) do not exist from active: rclpy 7.1.6 raised
    # out of the executor and the process died without its zero-torque step.
    assert not change_state_by_id(probe, 1)
    assert not change_state_by_id(probe, 5)
    assert suite.processes["driver"].alive(), suite.processes["driver"].output()
    assert probe.lifecycle_state() == "active"
    holds(states, 2.0, "driver to keep applying the command after refusing")
    assert "transition 1 refused: not available from 'active'" in suite.processes["driver"].output()


def run_sea_lifecycle(env: dict[str, str], *steps: str) -> tuple[int, str]:
    proc = __import__("subprocess").run(
        [
            sys.executable,
            "-m",
            "sea_control.nodes.lifecycle_client",
            "--node",
            DRIVER,
            "--timeout",
            "20",
            *steps,
        ],
        env={**os.environ, **env},
        capture_output=True,
        text=True,
        timeout=120,
    )
    return proc.returncode, proc.stdout + proc.stderr


def test_sea_lifecycle_resolves_labels_so_shutdown_works_from_active(
    make_suite, probe, ros_env, recorded
) -> None:
    suite = make_suite(roles=("driver",), overrides={"driver": HOLD})
    states, commander = recorded
    commander.tau = 2.0
    holds(states, 2.0, "active driver to apply the command")
    rc, out = run_sea_lifecycle(ros_env, "configure")
    assert rc == 1 and "not available" in out and "deactivate" in out, out
    assert probe.lifecycle_state() == "active"
    rc, out = run_sea_lifecycle(ros_env, "shutdown")
    assert rc == 0, out
    driver = suite.processes["driver"]
    assert probe.lifecycle_state() == "finalized", driver.output()
    assert "backend released after zero torque" in driver.output()
    assert states.latest().effort[0] == 0.0, "the last sample before shutdown must show zero torque"


_FAILING_EXECUTOR = """
import sys
from sea_control.nodes import driver
publish = driver.SeaDriver._publish_diagnostics
def failing(self):
    # once a command was applied (not at activation: CI s3, loaded)
    if self._active and (self._stats.on_time or self._stats.late):
        raise RuntimeError("injected failure in an executor callback")
    return publish(self)
driver.SeaDriver._publish_diagnostics = failing
driver.main()
"""


def test_an_executor_failure_still_zeroes_the_torque_before_the_backend_is_released(
    make_suite, probe, recorded
) -> None:
    suite = make_suite(roles=(), overrides={"driver": HOLD})
    cmd = [sys.executable, "-c", _FAILING_EXECUTOR, "--ros-args", "-r", f"__ns:={contract.NAMESPACE}"]
    for f in suite.files:
        cmd += ["--params-file", str(f)]
    driver = Proc(cmd, suite.tmp / "driver.log", suite.env)
    suite.processes["driver"] = driver  # type: ignore[assignment]
    suite.wait_ready("driver")
    states, commander = recorded
    commander.tau = 2.0
    assert probe.lifecycle("configure") and probe.lifecycle("activate"), driver.output()
    # The first diagnostics callback after a command was applied raises out of the executor: the process ends.
    code = driver.wait(30.0)
    out = driver.output()
    assert code != 0 and "injected failure" in out, out
    assert "backend released after zero torque" in out, out
    applied = [m.effort[0] for m in states.since(0.0)]
    assert 2.0 in applied, "the command was applied before the failure"
    assert applied[-1] == 0.0, f"last samples before release: {applied[-10:]}"


# ------------------------------------------------------------------------------------------- issue 10, item 1
def test_shipped_config_runs_the_drive_timeout_and_an_unset_one_warns(make_suite, probe) -> None:
    suite = make_suite(roles=("driver",), overrides={"driver": HOLD})
    backend = diag_when(
        probe, "sea_driver: backend", lambda d: "drive_can_timeout_s" in d, "backend diagnostics"
    )
    assert float(backend["drive_can_timeout_s"]) == pytest.approx(0.025) and backend["level"] == 0, backend
    assert "drive CAN timeout 25 ms (run by the twin)" in suite.processes["driver"].output()
    suite.stop()
    unset = make_suite(roles=("driver",), overrides={"driver": {**HOLD, "can.drive_can_timeout_s": 0.0}})
    backend = diag_when(
        probe, "sea_driver: backend", lambda d: d.get("drive_can_timeout_s") == "0", "backend diagnostics"
    )
    assert backend["level"] == 1 and "not set" in backend["message"], backend
    assert "DRIVE CAN TIMEOUT NOT SET" in unset.processes["driver"].output()


def test_after_a_stall_the_loop_resumes_without_a_catch_up_burst(make_suite, probe, recorded) -> None:
    suite = make_suite(roles=("driver",), overrides={"driver": HOLD})
    states, commander = recorded
    commander.tau = 2.0
    holds(states, 2.0, "active driver to apply the command")

    def exchanges_minus_samples() -> tuple[int, int]:
        """CAN exchanges of the backend minus published samples, and skipped ticks.

        The report reads the two counters a few ticks apart (the loop runs on meanwhile; 6 ticks
        on a slow host), so the least difference of three reports is taken: a catch-up burst
        would leave a lasting offset of up to 200 in every report.
        """
        reports = []
        for _ in range(3):
            after = time.monotonic()
            loop = probe.diag("sea_driver: loop", after=after)
            backend = probe.diag("sea_driver: backend", after=after)
            reports.append((int(backend["ticks"]) - int(loop["ticks"]), int(loop["skipped_ticks"])))
        return min(r[0] for r in reports), reports[-1][1]

    before, skipped_before = exchanges_minus_samples()
    pid = suite.processes["driver"].popen.pid
    os.kill(pid, signal.SIGSTOP)
    time.sleep(0.3)
    os.kill(pid, signal.SIGCONT)
    after, skipped_after = wait_for(
        lambda: (lambda v: v if v[1] > skipped_before else None)(exchanges_minus_samples()),
        10.0,
        "the stall to show as skipped ticks",
    )
    assert skipped_after - skipped_before >= 100, "SIGSTOP for 0.3 s must skip ticks"
    # A catch-up burst sends up to 200 exchanges without samples; a little slack for the report.
    assert after - before <= 3, f"{after - before} exchanges without a sample after the stall"


# ------------------------------------------------------------------------------------------- issue 10, item 2
def test_a_second_commander_is_a_latched_fault_naming_it(make_suite, probe, ros_env, recorded) -> None:
    suite = make_suite(roles=("driver",), overrides={"driver": HOLD})
    states, commander = recorded
    commander.tau = 2.0
    holds(states, 2.0, "the configured commander's command applied")
    stranger = SpunNode("sea_stranger", int(ros_env["ROS_DOMAIN_ID"]), contract.NAMESPACE)
    try:
        intruder = Commander(stranger.node, states)
        intruder.tau = 10.0
        start = time.monotonic()
        safety = diag_when(probe, "sea_driver: safety", lambda d: d["fault"], "second-commander fault")
        assert "second commander" in safety["fault"] and "/sea/sea_stranger" in safety["fault"], safety
        holds(states, 0.0, "the fault to zero the torque")
        # Until the graph check vetted the new publisher, the driver took nothing from the topic.
        assert all(m.effort[0] != 10.0 for m in states.since(start)), "a stranger's command reached the motor"
        assert int(probe.diag("sea_driver: commands", after=time.monotonic())["unvetted"]) > 0
        commands = probe.diag("sea_driver: commands", after=time.monotonic())
        assert commands["level"] == 2 and "/sea/sea_stranger" in commands["message"], commands
        refused = probe.trigger(contract.CLEAR_ESTOP_SERVICE)
        assert not refused.success and "sea_stranger" in refused.message
        intruder.close()
    finally:
        stranger.close()
    wait_for(
        lambda: probe.trigger(contract.CLEAR_ESTOP_SERVICE).success,
        20.0,
        "fault to clear once the stranger left",
        period=0.2,
    )
    holds(states, 2.0, "the configured commander's command applied again")
    assert suite.processes["driver"].alive()


def test_an_older_command_never_replaces_a_newer_one(make_suite, probe, recorded) -> None:
    make_suite(roles=("driver",), overrides={"driver": HOLD})
    states, commander = recorded

    def old_state():
        # A state ~0.1 s old, within the 0.5 s watchdog. The probe spins at normal priority: under a
        # CPU hog it can go 0.2 s without a state (CI run t5), so wait for one, bounded.
        recent = wait_for(
            lambda: states.since(time.monotonic() - 0.2), 10.0, "a state received in the last 0.2 s"
        )
        return recent[len(recent) // 2].header.stamp

    # Keep-last-1: an old command arriving in the tick of a periodic one is overwritten, so not all 20 count.
    seen = applied_besides(probe, states, commander, 2.0, 9.0, old_state, "out_of_order")
    assert seen and 9.0 not in seen, "an older command replaced a newer one"


# ------------------------------------------------------------------------------------------- issue 10, item 7
def test_a_command_is_aged_by_the_state_it_answers_not_by_the_wall_clock(make_suite, probe, recorded) -> None:
    """A stamp that is fresh on the wall clock but answers no published state is never applied."""
    make_suite(roles=("driver",), overrides={"driver": HOLD})
    states, commander = recorded

    def between_samples():
        return contract.ns_to_stamp(contract.stamp_to_ns(states.latest().header.stamp) + 300_000)

    seen = applied_besides(probe, states, commander, 1.0, 7.0, between_samples, "unmatched")
    assert seen and 7.0 not in seen, "a command answering no published state was applied"


# ------------------------------------------------------------------------------------------- issue 10, item 5
def test_configure_refuses_a_velocity_limit_the_drive_cannot_report(make_suite, probe) -> None:
    suite = make_suite(
        roles=("driver",), overrides={"driver": {**HOLD, "limits.velocity": 2.0}}, activate=False
    )
    assert not probe.lifecycle("configure")
    assert probe.lifecycle_state() == "unconfigured"
    out = suite.processes["driver"].output()
    assert "limits.velocity" in out and "could never trip" in out and "AK80-9" in out, out


# ------------------------------------------------------------------------------------------- issue 8, item 5
@pytest.mark.parametrize("name", [contract.DRIVER_NODE, "sea_driver_left"])
def test_a_process_wide_node_remap_does_not_rename_the_command_helper(
    make_suite, probe, recorded, name: str
) -> None:
    suite = make_suite(roles=(), overrides={"driver": HOLD})
    # The suite's params files address /**/sea_driver: a driver renamed otherwise gets the test's values here.
    driver_with_args(
        suite, "-r", f"__node:={name}", "-p", f"command_source:={PROBE}", "-p", "watchdog_timeout:=0.5"
    )

    def graph() -> list[str]:
        return [n for n, ns in probe.node.get_node_names_and_namespaces() if ns == contract.NAMESPACE]

    wait_for(
        lambda: name in graph() and f"_{name}_commands" in graph(),
        60.0,
        f"{name} and its helper in the graph",
    )
    nodes = graph()
    assert nodes.count(name) == 1 and nodes.count(f"_{name}_commands") == 1, nodes
    for transition in (1, 3):  # configure, activate
        request = ChangeState.Request()
        request.transition.id = transition
        assert probe.call(ChangeState, f"{contract.NAMESPACE}/{name}/change_state", request, 20.0).success
    states, commander = recorded
    commander.tau = 1.5
    holds(states, 1.5, "commands to reach the renamed driver through its helper")
