"""Node names and namespaces: ``ros2 run`` without remapping lands the suite in ``/sea``; a remap moves it."""

from __future__ import annotations

import signal
import sys
import time

import pytest

from ros_support import Proc
from sea_node_harness import LINEAR_PI, wait_for


@pytest.mark.parametrize(
    "module, name",
    [
        ("driver", "sea_driver"),
        ("torque_controller", "sea_torque_controller"),
        ("impedance", "sea_impedance"),
    ],
)
@pytest.mark.parametrize(
    "remap, namespace", [([], "/sea"), (["-r", "__ns:=/left"], "/left")], ids=["default", "remapped"]
)
def test_nodes_default_to_the_sea_namespace_and_follow_a_remap(
    probe, ros_env, tmp_path, module, name, remap, namespace
) -> None:
    proc = Proc(
        [sys.executable, "-m", f"sea_control.nodes.{module}", "--ros-args", *remap],
        tmp_path / "node.log",
        ros_env,
    )
    try:
        wait_for(
            lambda: (name, namespace) in probe.node.get_node_names_and_namespaces(),
            60.0,
            f"{namespace}/{name} in the graph",
        )
        assert (name, "/") not in probe.node.get_node_names_and_namespaces()
    finally:
        assert proc.stop(signal.SIGTERM) == 0, proc.output()


def test_a_joint_prefix_names_the_joints_and_diagnostics_name_the_device(make_suite, probe) -> None:
    """Issue 8, item 13: a joint-name prefix per SEA, and a per-device hardware_id in diagnostics."""
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState

    import sea_msgs_py as contract

    suite = make_suite(roles=("driver",), activate=False, overrides={"driver": {"joint_prefix": "left_"}})
    seen: list[JointState] = []
    ids: set[str] = set()
    sub = probe.node.create_subscription(JointState, "/sea/joint_states", seen.append, contract.STATE_QOS)
    diag = probe.node.create_subscription(
        DiagnosticArray,
        "/diagnostics",
        lambda m: ids.update(s.hardware_id for s in m.status if s.name.startswith("sea_driver")),
        contract.DIAGNOSTICS_QOS,
    )
    try:
        assert probe.lifecycle("configure")
        wait_for(lambda: len(seen) >= 10, 30.0, "10 joint_states")
        assert list(seen[-1].name) == ["left_actuator", "left_load"]
        wait_for(lambda: any("twin" in i for i in ids), 10.0, "the configured device's hardware_id")
        device = next(i for i in ids if "twin" in i)
        assert "MIT" in device and "CiA 406" in device and "/sea/sea_driver" in device, device
    finally:
        probe.node.destroy_subscription(sub)
        probe.node.destroy_subscription(diag)
    assert suite.processes["driver"].alive()
    assert contract.msg_to_state(seen[-1], contract.joint_names("left_"))  # the prefixed layout converts


def test_a_prefixed_sea_closes_its_loop(make_suite, probe) -> None:
    """Driver and controller with joint_prefix 'left_' track a setpoint."""
    import sea_msgs_py as contract
    from test_torque_controller import PROBE_SOURCE, SetpointSource, wait_tracking

    left = {"joint_prefix": "left_"}
    make_suite(
        LINEAR_PI,
        roles=("driver", "controller"),
        overrides={"driver": {**left, "load.type": "fixed"}, "controller": {**left, **PROBE_SOURCE}},
    )
    internals = probe.record(contract.CONTROLLER_STATE)
    source = SetpointSource(probe, 4.0)
    try:
        wait_tracking(internals, 4.0, 0.5)
    finally:
        source.close()
        internals.close()


def test_a_controller_with_another_prefix_rejects_the_states(make_suite, probe) -> None:
    """A controller without the driver's prefix takes its states for another SEA's: invalid, no command."""
    make_suite(
        LINEAR_PI,
        roles=("driver", "controller"),
        overrides={"driver": {"joint_prefix": "left_", "load.type": "fixed"}},
    )

    def invalid() -> dict | None:
        d = probe.diag("sea_torque_controller", after=time.monotonic() - 0.01)
        return d if int(d["invalid_states"]) > 100 else None

    diag = wait_for(invalid, 20.0, "the controller to reject left_ states")
    assert "actuator" in diag["message"] or "invalid" in diag["message"], diag["message"]
