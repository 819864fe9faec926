"""The driver killed with SIGKILL: the drive's own supervision zeroes the torque.

MIT drive: its CAN watchdog (issue 10, item 1). CiA 402 drive: its heartbeat consumer (1016h),
which the driver sets by SDO at configure; without the driver's heartbeat it faults by itself.

The twin runs in a process of its own (``sea twin``, a socketcand server on loopback) and the
driver reaches it with ``backend: can`` over python-can's ``socketcand`` interface, as it would
reach a drive on a real bus: killing the driver takes nothing with it but the driver, and the
drive's CAN timeout runs on its own clock.
"""

from __future__ import annotations

import json
import signal
import sys
import time
from pathlib import Path

import pytest
import yaml

import sea_msgs_py as contract
from ros_support import Proc, wait_for
from sea_node_harness import CONFIG, Commander, nested
from test_driver import wait_applied

CONFIG_FILE = "sea_linear_mrac_ipc.yaml"
DRIVE_TIMEOUT_S = 0.025  # the shipped configs' can.drive_can_timeout_s
HELD = 5.0  # N, the command in force when the driver dies
# One 12-bit MIT torque code of the AK80-9 (+-18 N m) at the 0.02 m/rad screw: 36/4095/0.02 = 0.44 N.
# The driver's error feedback alternates neighbouring codes, so a snapshot is within one code.
CODE = 36 / 4095 / 0.02


class TwinProcess(Proc):
    """``sea twin`` on the config plus ``overrides``; JSON lines on stdout (ready, then a status per
    SIGUSR1)."""

    def __init__(self, tmp: Path, env: dict[str, str], overrides: dict, files: tuple[str, ...] = ()) -> None:
        extra = tmp / "twin_overrides.yaml"
        extra.write_text(yaml.safe_dump({"/**/sea_driver": {"ros__parameters": nested(overrides)}}))
        params = [str(CONFIG / f) for f in (CONFIG_FILE, *files)] + [str(extra)]
        super().__init__(
            [sys.executable, "-m", "sea_control.cli", "twin", *params, "--port", "0"], tmp / "twin.log", env
        )
        self.ready = wait_for(lambda: self._lines("ready"), 30.0, "sea twin to listen")[-1]

    def _lines(self, key: str) -> list[dict]:
        if not self.alive():
            raise AssertionError(f"sea twin exited with {self.popen.returncode}:\n{self.output()}")
        out = []
        for line in self.output().splitlines():
            if line.startswith("{"):
                item = json.loads(line)
                if key in item:
                    out.append(item[key])
        return out

    def status(self) -> dict:
        """The drive's state now (the twin prints it on SIGUSR1)."""
        seen = len(self._lines("status"))
        self.popen.send_signal(signal.SIGUSR1)
        return wait_for(
            lambda: (lambda s: s[-1] if len(s) > seen else None)(self._lines("status")), 10.0, "twin status"
        )


CIA402 = ("drives/cia402_cst.yaml",)


def wait_held(twin: TwinProcess, suite, states, what: str) -> None:
    """Until HELD is applied; on a timeout, say what the twin and the driver said meanwhile."""
    try:
        wait_applied(states, HELD, what)
    except AssertionError as err:
        raise AssertionError(
            f"{err}\ntwin status: {twin.status()}\ndriver:\n{suite.processes['driver'].output()[-4000:]}"
        ) from None


@pytest.fixture
def twin_and_driver(make_suite, probe, ros_env, tmp_path, request):
    drive_timeout, files = request.param if isinstance(request.param, tuple) else (request.param, ())
    common = {"load.type": "fixed", "can.drive_can_timeout_s": drive_timeout}
    twin = TwinProcess(tmp_path, ros_env, common, files)
    try:
        suite = make_suite(
            CONFIG_FILE,
            roles=("driver",),
            extra_files=files,
            overrides={
                "driver": {
                    **common,
                    "backend": "can",
                    "watchdog_timeout": 0.5,
                    "command_source": "sea_test_probe",
                    "can.interface": "socketcand",
                    "can.channel": twin.ready["bus"],
                    "can.bus_options": twin.ready["bus_options"],
                    # The twin process answers over loopback TCP at normal priority: right after activation a
                    # loaded host delayed its replies past 5 ms for 5 ticks in a row, and the driver faulted
                    # (correctly) before the test began. 50 ticks of tolerance keep the test on the SIGKILL.
                    "can.reply_timeout_s": 0.005,
                    "can.max_consecutive_losses": 50,
                }
            },
        )
        states = probe.record(contract.JOINT_STATES)
        commander = Commander(probe.node, states)
        yield twin, suite, states, commander
        commander.close()
        states.close()
    finally:
        twin.stop(signal.SIGTERM)


@pytest.mark.parametrize("twin_and_driver", [DRIVE_TIMEOUT_S], indirect=True)
def test_sigkill_of_the_driver_ends_in_zero_torque_by_the_drives_can_timeout(twin_and_driver) -> None:
    twin, suite, states, commander = twin_and_driver
    commander.tau = HELD
    wait_held(twin, suite, states, f"{HELD} N applied through the socketcand twin")
    before = twin.status()
    assert before["motor_mode"] and before["actuator_torque"] == pytest.approx(HELD, abs=CODE), before
    killed = time.time()
    suite.kill("driver")
    after = wait_for(
        lambda: (lambda s: s if s["actuator_torque"] == 0.0 else None)(twin.status()),
        10.0,
        "the drive to zero the dead driver's torque",
        period=0.1,
    )
    # It was the drive's CAN timeout that zeroed it, one timeout after the last command the drive
    # read (its thread checks every 5 ms; docs/safety.md has the measured spread). A driver stall
    # longer than the timeout on a loaded machine trips it as well, as it should, so count from
    # before. A starved twin may still read frames the driver wrote to the TCP socket before it
    # died, so that last command can come after the kill.
    assert (
        after["twin"]["can_timeouts"] > before["twin"]["can_timeouts"]
        and after["last_can_timeout_wall"] > killed
    ), after
    silent = after["last_can_timeout_wall"] - after["last_command_wall"]
    backlog = f"last command read {(after['last_command_wall'] - killed) * 1e3:.1f} ms after the kill"
    assert silent >= DRIVE_TIMEOUT_S, f"zeroed {silent * 1e3:.1f} ms after the last command; {backlog}"


@pytest.mark.parametrize("twin_and_driver", [0.0], indirect=True)
def test_without_the_drives_can_timeout_the_torque_stays_after_sigkill(twin_and_driver) -> None:
    """Why the shipped configs set it: with the firmware's default (0, off) the dead driver's torque stays."""
    twin, suite, states, commander = twin_and_driver
    log = suite.processes["driver"].output()
    assert "DRIVE CAN TIMEOUT NOT SET" in log, log
    commander.tau = HELD
    wait_held(twin, suite, states, f"{HELD} N applied through the socketcand twin")
    suite.kill("driver")
    after = wait_for(
        lambda: (lambda s: s if s["time"] - s["last_command_wall"] > 0.3 else None)(twin.status()),
        10.0,
        "the drive to go 0.3 s without a command",
        period=0.1,
    )
    assert after["actuator_torque"] == pytest.approx(HELD, abs=CODE) and after["twin"]["can_timeouts"] == 0, (
        after
    )


@pytest.mark.parametrize("twin_and_driver", [(0.0, CIA402)], indirect=True)
def test_sigkill_of_the_driver_faults_the_cia402_drive_by_its_heartbeat_consumer(twin_and_driver) -> None:
    """The CiA 402 drive needs no CAN timeout stated: the driver's heartbeat stops with it, and the drive's
    consumer (25 ms, written and read back at configure) faults it, torque off, EMCY 0x8130."""
    twin, suite, states, commander = twin_and_driver
    commander.tau = HELD
    wait_held(twin, suite, states, f"{HELD} N applied through the socketcand twin's CiA 402 drive")
    before = twin.status()
    assert before["drive_state"] == "operation enabled" and before["actuator_torque"] == pytest.approx(
        HELD, abs=0.1
    ), before
    killed = time.time()
    suite.kill("driver")
    after = wait_for(
        lambda: (lambda s: s if s["actuator_torque"] == 0.0 and s["drive_state"] == "fault" else None)(
            twin.status()
        ),
        10.0,
        "the CiA 402 drive to take the dead driver's torque off and end in fault",
        period=0.1,
    )
    assert after["heartbeat_faults"] == before["heartbeat_faults"] + 1 and "0x8130" in after["emcys"], after
    assert after["last_fault_wall"] > killed, after
    # One consumer time after the last heartbeat the drive read (the twin checks every 5 ms or per frame).
    silent = after["last_fault_wall"] - after["last_heartbeat_wall"]
    assert silent >= 0.025, f"faulted {silent * 1e3:.1f} ms after the last heartbeat"
