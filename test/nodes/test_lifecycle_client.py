"""``sea_lifecycle`` against the real driver: labels resolved as ``ros2 lifecycle set`` does.

A label is looked up in the node's available transitions, so ``shutdown``
works from *active* (it is transition 7 there, not 5), and a transition not
available from the current state is refused without being sent (sending
``configure`` to an active rclpy 7.1.6 node raises inside its service).
"""

from __future__ import annotations

import subprocess
import sys

import sea_msgs_py as contract

TARGET = f"{contract.NAMESPACE}/{contract.DRIVER_NODE}"


def _sea_lifecycle(ros_env: dict[str, str], *steps: str) -> subprocess.CompletedProcess:
    import os

    return subprocess.run([sys.executable, "-m", "sea_control.nodes.lifecycle_client", "--node", TARGET, "--timeout", "30", *steps],
                          env={**os.environ, **ros_env}, capture_output=True, text=True, timeout=120)


def test_unavailable_transition_is_refused_and_the_driver_stays_active(make_suite, probe, ros_env) -> None:
    suite = make_suite(roles=("driver",))
    run = _sea_lifecycle(ros_env, "configure")
    assert run.returncode == 1, run.stdout + run.stderr
    assert "not available from state 'active'" in run.stderr and "deactivate" in run.stderr, run.stderr
    assert suite.processes["driver"].alive() and probe.lifecycle_state() == "active"


def test_shutdown_label_works_from_active(make_suite, probe, ros_env) -> None:
    suite = make_suite(roles=("driver",))
    run = _sea_lifecycle(ros_env, "shutdown")
    assert run.returncode == 0, run.stdout + run.stderr
    assert f"{TARGET}: shutdown ok" in run.stdout
    assert probe.lifecycle_state() == "finalized"
    assert suite.processes["driver"].alive()  # finalized, still answering, until it is stopped


def test_get_prints_the_state(make_suite, ros_env) -> None:
    make_suite(roles=("driver",), activate=False)
    run = _sea_lifecycle(ros_env, "get", "configure", "get")
    assert run.returncode == 0, run.stderr
    assert run.stdout.split() == ["unconfigured", f"{TARGET}:", "configure", "ok", "inactive"]
