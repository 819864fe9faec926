"""Process plumbing: the executor choice, its start-up error, what a crash prints, what a stop leaves."""

from __future__ import annotations

import os
import signal
import subprocess
import sys

import psutil
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor

import sea_msgs_py as contract
from sea_control.core.errors import ConfigError
from sea_control.nodes.process import EXECUTOR_ENV, make_executor
from sea_control.paths import config_dir

# Builds one node as run_node does, destroys it, and prints the names of the threads of its DDS
# participant (Fast DDS names them dds.*; its shared-memory watchdog is process-wide) before and after.
DESTROY_ONE = """
import importlib, os, sys
import rclpy
from sea_control.nodes.process import build_node

def participant_threads():
    names = []
    for tid in os.listdir("/proc/self/task"):
        try:
            names.append(open(f"/proc/self/task/{tid}/comm").read().strip())
        except OSError:
            pass
    return sorted(n for n in names if n.startswith("dds.") and n != "dds.shm.wdog")

module, cls, params = sys.argv[1:4]
node = build_node(getattr(importlib.import_module(f"sea_control.nodes.{module}"), cls), module,
                  ["--ros-args", "--params-file", params])
print("built:", *participant_threads())
node.destroy_node()
print("destroyed:", *participant_threads())
rclpy.try_shutdown()
"""


def test_the_executor_is_the_events_executor_unless_single_is_asked(monkeypatch) -> None:
    monkeypatch.delenv(EXECUTOR_ENV, raising=False)
    rclpy.init()
    try:
        assert type(make_executor()).__name__ == "EventsExecutor"
        monkeypatch.setenv(EXECUTOR_ENV, "single")
        assert isinstance(make_executor(), SingleThreadedExecutor)
        monkeypatch.setenv(EXECUTOR_ENV, "multi")
        with pytest.raises(ConfigError, match="SEA_EXECUTOR: 'multi': expected 'events' or 'single'"):
            make_executor()
    finally:
        rclpy.try_shutdown()


@pytest.mark.parametrize("module", ["driver", "torque_controller"])
def test_a_node_with_an_unknown_executor_exits_2_naming_it(ros_env, module: str) -> None:
    run = subprocess.run(
        [sys.executable, "-m", f"sea_control.nodes.{module}"],
        env={**os.environ, **ros_env, EXECUTOR_ENV: "multi"},
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert run.returncode == 2, run.stderr
    assert "invalid configuration: SEA_EXECUTOR: 'multi'" in run.stderr and "Traceback" not in run.stderr, (
        run.stderr
    )


def test_a_node_that_crashes_in_c_prints_every_threads_python_stack(make_suite, probe) -> None:
    suite = make_suite(roles=("impedance",))
    proc = suite.processes["impedance"]
    # Spinning: a node is in the graph before its constructor returns (one gate run aborted it there).
    probe.get_params(contract.IMPEDANCE_NODE, ["stiffness"])
    psutil.Process(proc.popen.pid).rlimit(psutil.RLIMIT_CORE, (0, 0))  # no core file where cores are on
    proc.popen.send_signal(signal.SIGABRT)  # as glibc's heap checks abort
    assert proc.popen.wait(30) == -signal.SIGABRT
    out = proc.output()
    assert "Fatal Python error: Aborted" in out and "Current thread 0x" in out, out
    assert "in spin_until" in out, out  # where its executor thread was


@pytest.mark.parametrize(
    ("module", "cls"),
    [("driver", "SeaDriver"), ("torque_controller", "SeaTorqueController"), ("impedance", "SeaImpedance")],
)
def test_destroying_a_node_ends_its_dds_participant_before_the_exit(ros_env, module: str, cls: str) -> None:
    """Not at the exit: there Fast DDS's static destructor tore a leaked participant down under rmw's
    graph listener thread, and a driver stopped under a CPU hog died of SIGSEGV, or glibc's heap abort,
    after zeroing its torque (rclpy 7.1.6 leaves a lifecycle node's state machine, docs/safety.md)."""
    run = subprocess.run(
        [sys.executable, "-c", DESTROY_ONE, module, cls, str(config_dir() / "sea_linear_mrac_ipc.yaml")],
        env={**os.environ, **ros_env},
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert run.returncode == 0, run.stderr
    lines = dict(
        line.split(":", 1) for line in run.stdout.splitlines() if line.startswith(("built", "destroyed"))
    )
    assert "dds.ev" in lines["built"], run.stdout  # the participant's threads are seen, by these names
    assert lines["destroyed"].strip() == "", run.stdout
