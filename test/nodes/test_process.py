"""Process plumbing: the executor choice and its start-up error."""

from __future__ import annotations

import os
import subprocess
import sys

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
