"""Process plumbing: the executor choice, its start-up error, and what a crash prints."""

from __future__ import annotations

import os
import signal
import subprocess
import sys

import psutil
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor

from sea_control.core.errors import ConfigError
from sea_control.nodes.process import EXECUTOR_ENV, make_executor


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


def test_a_node_that_crashes_in_c_prints_every_threads_python_stack(make_suite) -> None:
    suite = make_suite(roles=("impedance",))
    proc = suite.processes["impedance"]
    psutil.Process(proc.popen.pid).rlimit(psutil.RLIMIT_CORE, (0, 0))  # no core file where cores are on
    proc.popen.send_signal(signal.SIGABRT)  # as glibc's heap checks abort
    assert proc.popen.wait(30) == -signal.SIGABRT
    out = proc.output()
    assert "Fatal Python error: Aborted" in out and "Current thread 0x" in out, out
    assert "in spin_until" in out, out  # where its executor thread was
