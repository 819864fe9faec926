"""Strangers and silence on the inputs of the torque controller and the impedance node.

Real node processes: the probe (or a second node in the test process) plays
the stranger. rclpy cannot attribute a sample to its publisher, so the nodes
check the ROS graph (:class:`sea_control.nodes.sources.SourceGuard`): while a
stranger publishes, no sample of that topic is used, and diagnostics say so.
"""

from __future__ import annotations

import threading
import time

import rclpy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

import sea_msgs_py as contract
from sea_node_harness import fresh_diag


class Spoofer:
    """Publishes ``msg`` (stamped now, for JointState) on ``topic`` from ``node`` every ``period`` s."""

    def __init__(self, node, topic: str, msg, qos, period: float = 0.002) -> None:
        self._node, self._msg = node, msg
        self._pub = node.create_publisher(type(msg), topic, qos)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, args=(period,), daemon=True)
        self._thread.start()

    def _run(self, period: float) -> None:
        while not self._stop.wait(period):
            if isinstance(self._msg, JointState):
                self._msg.header.stamp = contract.ns_to_stamp(time.time_ns())
            self._pub.publish(self._msg)

    def close(self) -> None:
        self._stop.set()
        self._thread.join()
        self._node.destroy_publisher(self._pub)


def test_driver_death_is_an_error_in_controller_and_impedance(make_suite, probe) -> None:
    """Before: both still reported OK ("running") 3 s after the driver was killed."""
    suite = make_suite()
    for name in (contract.TORQUE_CONTROLLER_NODE, contract.IMPEDANCE_NODE):
        fresh_diag(probe, name, lambda d: "no joint_states" not in d["message"], f"{name} to see states")
    suite.kill("driver")
    for name in (contract.TORQUE_CONTROLLER_NODE, contract.IMPEDANCE_NODE):
        diag = fresh_diag(
            probe,
            name,
            lambda d: d["level"] == 2 and "no joint_states from sea_driver" in d["message"],
            f"{name} to report the missing states as an ERROR",
        )
        assert float(diag["state_age_s"]) > 0.2


def test_impedance_drops_states_from_a_stranger_and_reports_a_second_setpoint_source(
    make_suite, probe
) -> None:
    make_suite(roles=("driver", "impedance"))
    fresh_diag(
        probe,
        contract.IMPEDANCE_NODE,
        lambda d: d["level"] < 2 and int(d["setpoints"]) > 100,
        "the impedance node running",
    )
    fake = JointState(name=["actuator", "load"], position=[0.01, 0.0], velocity=[0.0, 0.0], effort=[0.0, 0.0])
    spoofer = Spoofer(probe.node, contract.JOINT_STATES, fake, contract.STATE_QOS)
    try:
        diag = fresh_diag(
            probe,
            contract.IMPEDANCE_NODE,
            lambda d: "sea_test_probe" in d["message"] and int(d["dropped_states"]) > 100,
            "the stranger named in the impedance node's diagnostics",
        )
        assert diag["level"] == 2, diag
        later = fresh_diag(
            probe,
            contract.IMPEDANCE_NODE,
            lambda d: int(d["dropped_states"]) > int(diag["dropped_states"]) + 100,
            "more dropped states",
        )
        assert int(later["setpoints"]) == int(diag["setpoints"]), (
            "setpoints were computed from a stranger's states"
        )
    finally:
        spoofer.close()
    # Not ERROR any more (a loaded machine may still WARN about degraded timing).
    fresh_diag(
        probe,
        contract.IMPEDANCE_NODE,
        lambda d: d["level"] < 2 and "sea_test_probe" not in d["message"],
        "no ERROR once the stranger left",
    )

    intruder = rclpy.create_node("sea_test_intruder", namespace=contract.NAMESPACE, context=probe.context)
    second = Spoofer(intruder, contract.TORQUE_SETPOINT, Float64(data=3.0), contract.SETPOINT_QOS, 0.01)
    try:
        diag = fresh_diag(
            probe,
            contract.IMPEDANCE_NODE,
            lambda d: "sea_test_intruder" in d["message"],
            "the second torque_setpoint source named by the impedance node",
        )
        assert diag["level"] == 2 and "second torque_setpoint source" in diag["message"], diag
    finally:
        second.close()
        intruder.destroy_node()
    fresh_diag(
        probe,
        contract.IMPEDANCE_NODE,
        lambda d: d["level"] < 2 and "sea_test_intruder" not in d["message"],
        "no ERROR once the second source left",
    )


def test_setpoint_take_over_as_documented_with_ros2_topic_pub(make_suite, probe) -> None:
    """docs/controller_safety.md: ``ros2 param set ... setpoint_source my_setpoint`` then
    ``ros2 topic pub -n my_setpoint -r 50 /sea/torque_setpoint ...`` (a node of that name in ``/``,
    system-default QoS, as ros2topic's pub verb creates). At 50 Hz the setpoint holds; at the verb's
    default 1 Hz it is stale (0) most of the time (setpoint_timeout 0.1 s), hence the documented rate."""
    from rclpy.qos import QoSProfile

    make_suite(roles=("driver", "controller"), overrides={"driver": {"load.type": "fixed"}})
    [result] = probe.set_params(contract.TORQUE_CONTROLLER_NODE, {"setpoint_source": "my_setpoint"})
    assert result.successful, result.reason
    internals = probe.record(contract.CONTROLLER_STATE)
    cli = rclpy.create_node("my_setpoint", context=probe.context)
    try:
        for period, stale_expected in ((0.02, False), (1.0, True)):
            pub = Spoofer(
                cli, f"{contract.NAMESPACE}/torque_setpoint", Float64(data=5.0), QoSProfile(depth=10), period
            )
            try:
                first = fresh_diag(
                    probe,
                    contract.TORQUE_CONTROLLER_NODE,
                    lambda d: (
                        "my_setpoint" in d["setpoint_publishers"]
                        and (stale_expected or d["setpoint_stale"] == "False")
                    ),
                    "the CLI node's setpoint in use",
                )
                later = fresh_diag(
                    probe,
                    contract.TORQUE_CONTROLLER_NODE,
                    lambda d: int(d["states"]) > int(first["states"]) + 2000,
                    "2 s of states",
                )
            finally:
                pub.close()
            stale = int(later["stale_setpoint_samples"]) - int(first["stale_setpoint_samples"])
            if stale_expected:
                assert stale > 1000, f"at 1 Hz only {stale} of ~2000 samples were stale"
            else:
                # A stall of this test process's publishing thread (it also runs the probe) lets
                # samples go stale on a loaded machine (904 of 2000 seen once at load 5); at 1 Hz
                # about 90 % are, whatever the load.
                assert stale < 1000, (stale, later["message"])
                recent = [
                    contract.msg_to_internals(m)["setpoint"] for m in internals.since(time.monotonic() - 0.5)
                ]
                assert recent and sum(v > 4.9 for v in recent) > 0.9 * len(recent), recent[:5]
    finally:
        internals.close()
        cli.destroy_node()
