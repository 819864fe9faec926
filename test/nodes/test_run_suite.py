"""``scripts/run_suite.sh``: starts the suite, stops it in order and waits for every node, with or
without ``ros2 run``.

``ros2 run`` is not on PyPI; ``test/tools/ros2`` stands in for it as ros2cli's
ros2run behaves (the wrapper has no SIGTERM handler: it dies at once while its
node is still stopping), which is what the script must cope with.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

import sea_msgs_py as contract
from ros_support import Proc
from sea_node_harness import REPO, wait_for

SCRIPT = REPO / "scripts" / "run_suite.sh"
NODES = ("sea_driver", "sea_torque_controller", "sea_impedance", "sea_recorder")
STAND_IN = REPO / "test" / "tools"
VENV_BIN = Path(sys.executable).parent


def _active(probe) -> bool:
    try:
        return probe.lifecycle_state() == "active"
    except (AssertionError, TimeoutError):
        return False


def _start(tmp_path: Path, ros_env: dict[str, str], *files: str, **env: str) -> Proc:
    return Proc(
        ["bash", str(SCRIPT), *(files or ("sea_linear_mrac_ipc.yaml",))],
        tmp_path / "run_suite.log",
        {**ros_env, "SEA_AUTOSTART": "1", **env},
    )


RECORDED = {"/sea/joint_states", "/sea/motor_command", "/sea/passivity_state", "/diagnostics"}


def _wait_active(probe, script: Proc) -> list[psutil.Process]:
    """Wait for the driver to be active; return the node processes the script started."""
    try:
        wait_for(lambda: _active(probe), 60.0, "run_suite.sh to bring the driver to active", period=0.2)
    except AssertionError as err:
        raise AssertionError(f"{err}; run_suite.sh said:\n{script.output()}") from None
    return [
        p
        for p in psutil.Process(script.popen.pid).children(recursive=True)
        if any(n in _cmdline(p) for n in NODES)
    ]


def _cmdline(p: psutil.Process) -> str:
    try:
        return " ".join(p.cmdline())
    except psutil.Error:  # exited meanwhile (e.g. sea_lifecycle, a zombie until the script reaps it)
        return ""


def _stop_and_check(script: Proc, nodes: list[psutil.Process]) -> str:
    """SIGTERM the script; when it returns, none of its nodes may be running. Returns its output."""
    script.popen.send_signal(signal.SIGTERM)
    code = script.wait(60.0)
    alive = [_cmdline(p) for p in nodes if p.is_running() and p.status() != psutil.STATUS_ZOMBIE]
    output = script.output()
    assert not alive, f"left running when run_suite.sh returned: {alive}\n{output}"
    assert code == 143, output
    return output


def test_run_suite_script_starts_and_stops_cleanly(probe, ros_env, tmp_path) -> None:
    recording = tmp_path / "run.mcap"
    script = _start(tmp_path, ros_env, SEA_RECORD_PATH=str(recording))
    try:
        nodes = _wait_active(probe, script)
        names = " ".join(_cmdline(p) for p in nodes)
        assert all(n in names for n in NODES), names

        # Until the recorder has taken each topic: the nodes start at different speeds, and a file of
        # 50 kB once held joint_states only, before the controller's first command.
        def recorded() -> bool:
            values = probe.diag("sea_recorder", after=time.monotonic())
            return all(int(values.get(f"{topic}.received", 0)) >= 10 for topic in RECORDED)

        wait_for(
            recorded, 30.0, f"the recorder to take 10 messages of each of {sorted(RECORDED)}", period=0.2
        )
        output = _stop_and_check(script, nodes)
    finally:
        script.stop(signal.SIGTERM, 40.0)  # on a failure above: the script and everything it started
    assert "driver first" in output and "backend released after zero torque" in output, output
    # Recorded by default, finalised on SIGTERM, readable by the plain reader.
    from sea_control.recording import Recording

    messages = list(Recording.open(recording).messages(decode=False))
    topics = {m.topic for m in messages}
    assert RECORDED <= topics
    # configure and activate, each as two transition events (to the transition state, then the goal):
    # the script lets the recorder subscribe before it configures.
    transitions = [m for m in messages if m.topic == "/sea/sea_driver/transition_event"]
    assert len(transitions) >= 4, f"{len(transitions)} transition events recorded"


def test_under_ros2_run_each_node_is_stopped_and_waited_for_in_order(probe, ros_env, tmp_path) -> None:
    """The driver has zeroed its torque and exited before the controller is stopped; the recorder goes
    last."""
    path = f"{STAND_IN}{os.pathsep}{VENV_BIN}{os.pathsep}{os.environ['PATH']}"
    script = _start(tmp_path, ros_env, PATH=path, SEA_RECORD_PATH=str(tmp_path / "run.mcap"))
    try:
        nodes = _wait_active(probe, script)
        assert any("tools/ros2" in _cmdline(p) for p in psutil.Process(script.popen.pid).children()), (
            "the nodes should run under the ros2 stand-in"
        )
        output = _stop_and_check(script, nodes)
    finally:
        script.stop(signal.SIGTERM, 60.0)
    order = ["backend released after zero torque", *(f"run_suite: stopped {n}" for n in NODES)]
    at = [output.find(line) for line in order]
    assert -1 not in at and at == sorted(at), f"stop order {dict(zip(order, at))}:\n{output}"


def test_a_failing_recorder_does_not_stop_control(probe, ros_env, tmp_path) -> None:
    """The recorder cannot create its file (the path is a directory) and exits; the control nodes go on."""
    script = _start(tmp_path, ros_env, SEA_RECORD_PATH=str(tmp_path))
    try:
        nodes = _wait_active(probe, script)
        wait_for(
            lambda: "control goes on unrecorded" in script.output(),
            30.0,
            "the script to report the recorder's failure",
        )
        assert "cannot create recording" in script.output()
        states = probe.record(contract.JOINT_STATES)
        try:
            states.wait_count(2000, after=0.0, timeout=30.0)  # 2 s of control after the recorder failed
        finally:
            states.close()
        assert script.alive(), script.output()
        assert probe.lifecycle_state() == "active", script.output()
        _stop_and_check(script, [p for p in nodes if p.is_running()])
    finally:
        script.stop(signal.SIGTERM, 40.0)


def test_an_override_file_after_the_config_changes_the_drive(probe, ros_env, tmp_path) -> None:
    """``run_suite.sh sea_linear_mrac_ipc.yaml drives/cia402_cst.yaml``: the same suite on a CiA 402 drive."""
    script = _start(tmp_path, ros_env, "sea_linear_mrac_ipc.yaml", "drives/cia402_cst.yaml", SEA_RECORD="0")
    try:
        nodes = _wait_active(probe, script)
        backend = probe.diag("sea_driver: backend", after=time.monotonic(), timeout=20.0)
        assert backend["drive"] == "cia402" and backend["drive.state"] == "operation enabled", backend
        _stop_and_check(script, nodes)
    finally:
        script.stop(signal.SIGTERM, 40.0)


def test_without_autostart_the_driver_is_configured_and_holds_zero_torque(probe, ros_env, tmp_path) -> None:
    """The default for a person next to the actuator: torque is enabled only by a deliberate activate."""
    script = _start(tmp_path, ros_env, SEA_AUTOSTART="0", SEA_RECORD="0")
    try:
        wait_for(lambda: "enable it with" in script.output(), 60.0, "the script to configure the driver")
        assert probe.lifecycle_state() == "inactive"
        states = probe.record(contract.JOINT_STATES)
        try:
            samples = states.wait_count(500, after=0.0, timeout=30.0)
        finally:
            states.close()
        assert all(m.effort[0] == 0.0 for m in samples), "an inactive driver applies zero torque"
        assert script.alive()
    finally:
        script.stop(signal.SIGTERM, 40.0)


@pytest.mark.parametrize(
    "args, env, says",
    [
        (["--roles", "driver,controler"], {}, "unknown role 'controler'"),
        (["--roles", ","], {}, "names no role"),
        (["--dds", "multihost"], {"SEA_DDS_INTERFACE": ""}, "needs SEA_DDS_INTERFACE"),
        (["--dds", "multihost"], {"SEA_DDS_INTERFACE": "192.0.2.77"}, "not an IPv4 address of this host"),
        (["--dds", "nowhere.xml"], {}, "no Fast DDS profile 'nowhere.xml'"),
        (["--colour"], {}, "unknown option --colour"),
        (["linear/pi.yaml"], {}, "it is an override, not a whole suite"),
        (["sea_linear_pi.yaml"], {}, "no params file 'sea_linear_pi.yaml'"),
    ],
)
def test_bad_roles_or_profiles_stop_the_script_before_any_node_starts(args, env, says, ros_env) -> None:
    done = subprocess.run(
        ["bash", str(SCRIPT), *args],
        env={**os.environ, **ros_env, **env},
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert done.returncode == 2 and says in done.stderr, done.stderr
    assert "starting" not in done.stderr and "recording to" not in done.stderr
