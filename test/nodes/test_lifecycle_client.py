"""``sea_lifecycle`` against the real driver: labels resolved as ``ros2 lifecycle set`` does.

A label is looked up in the node's available transitions, so ``shutdown``
works from *active* (it is transition 7 there, not 5), and a transition not
available from the current state is refused without being sent (sending
``configure`` to an active rclpy 7.1.6 node raises inside its service).
"""

from __future__ import annotations

import os
import subprocess
import sys
import time

import sea_msgs_py as contract
from sea_node_harness import wait_for

TARGET = f"{contract.NAMESPACE}/{contract.DRIVER_NODE}"


def _sea_lifecycle(ros_env: dict[str, str], *steps: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [
            sys.executable,
            "-m",
            "sea_control.nodes.lifecycle_client",
            "--node",
            TARGET,
            "--timeout",
            "30",
            *steps,
        ],
        env={**os.environ, **ros_env},
        capture_output=True,
        text=True,
        timeout=120,
    )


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


def test_await_subscriber_lets_a_new_subscriber_see_the_first_transition(make_suite, probe, ros_env) -> None:
    """``--await-subscriber``: configure only once the driver's own writer has the subscriber, so the
    volatile ``transition_event`` reaches it from the first event (configuring, then inactive).
    Before: the client trusted its own graph, and a loaded driver matched the recorder after the
    transitions (0 of 4 events recorded in a CI run under a CPU hog)."""
    from lifecycle_msgs.msg import TransitionEvent

    make_suite(roles=("driver",), activate=False)
    cli = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "sea_control.nodes.lifecycle_client",
            "--node",
            TARGET,
            "--timeout",
            "30",
            "--await-subscriber",
            "30",
            "configure",
        ],
        env={**os.environ, **ros_env},
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        time.sleep(1.0)  # the client is waiting; now a subscriber appears
        events = probe.record(f"{TARGET}/transition_event", TransitionEvent, 10)
        out, _ = cli.communicate(timeout=60)
    finally:
        if cli.poll() is None:
            cli.kill()
            cli.wait()
    assert cli.returncode == 0, out
    got = wait_for(
        lambda: (lambda ms: ms if len(ms) >= 2 else None)(list(events.since(0.0))),
        10.0,
        "both events of configure",
    )
    assert [m.goal_state.label for m in got[:2]] == ["configuring", "inactive"], [
        m.goal_state.label for m in got
    ]
    diag = probe.diag("sea_driver: loop", after=time.monotonic())
    assert diag["node"] == TARGET and int(diag["transition_event_subscribers"]) >= 1
    events.close()


def test_await_commander_activates_once_the_controller_is_vetted_and_warns_without_one(
    make_suite, probe, ros_env
) -> None:
    """``--await-commander`` (run_suite.sh's autostart): ``activate`` waits until the driver vets its
    ``command_source``. Without a controller it warns after the timeout and activates anyway (zero
    torque until commands arrive); with one, it activates without the warning."""
    make_suite(roles=("driver",), activate=False)
    alone = _sea_lifecycle(ros_env, "--await-commander", "2", "configure", "activate")
    assert alone.returncode == 0, alone.stdout + alone.stderr
    assert "saw no publisher of its command_source after 2 s; activating anyway" in alone.stderr, alone.stderr
    assert probe.lifecycle_state() == "active"
    _sea_lifecycle(ros_env, "deactivate")
    make_suite(roles=("controller",), activate=False)
    paired = _sea_lifecycle(ros_env, "--await-commander", "60", "activate")
    assert paired.returncode == 0 and "saw no publisher" not in paired.stderr, paired.stdout + paired.stderr
    diag = probe.diag("sea_driver: commands", after=time.monotonic())
    assert f"{contract.NAMESPACE}/{contract.TORQUE_CONTROLLER_NODE}" in diag["commanders"].split(", "), diag
