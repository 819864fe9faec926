"""The whole suite: command watchdog after the controller dies, restart, the rotary setup."""

from __future__ import annotations

import time
import xml.etree.ElementTree as ET

import sea_msgs_py as contract
from sea_node_harness import CONFIG, LEASE_S, wait_for

WATCHDOG_NS = 20_000_000  # watchdog_timeout in the config file


def test_watchdog_zeroes_torque_when_controller_dies_and_restart_resumes(make_suite, probe) -> None:
    suite = make_suite("sea_linear_mrac_ipc.yaml")
    states = probe.record(contract.JOINT_STATES)
    try:
        wait_for(
            lambda: sum(1 for m in states.since(time.monotonic() - 0.2) if m.effort[0] != 0.0) > 50,
            20.0,
            "closed loop running",
        )
        killed = time.monotonic()
        suite.kill("controller")  # returns once the process is gone
        dead_ns = time.time_ns()  # every command in flight answers a state stamped before this

        def zero_since_kill() -> list | None:
            tail = states.since(killed)[-50:]
            return tail if len(tail) == 50 and all(m.effort[0] == 0.0 for m in tail) else None

        wait_for(zero_since_kill, 10.0, "watchdog to zero the torque")

        def after_timeout() -> list | None:
            samples = states.since(killed)
            late = [
                m
                for prev, m in zip(samples, samples[1:])
                if contract.stamp_to_ns(prev.header.stamp) > dead_ns + WATCHDOG_NS
            ]
            return late if len(late) >= 50 else None

        # The driver applies a command at most watchdog_timeout after the state it answers: once a
        # tick starts (its sample's stamp) past that, the torque it applies is zero, and the next
        # sample reports it (the CAN sample carries the torque commanded in the previous tick).
        late = wait_for(after_timeout, 10.0, "samples following one stamped after the watchdog timeout")
        assert all(m.effort[0] == 0.0 for m in late), "torque applied after the watchdog timeout"
        diag = wait_for(
            lambda: (lambda d: d if "watchdog" in d["message"] else None)(
                probe.diag("sea_driver: commands", after=time.monotonic())
            ),
            5.0,
            "watchdog reported in diagnostics",
        )
        assert diag["level"] == 1 and diag["watchdog_tripped"] == "True"

        suite.restart("controller")
        try:
            wait_for(
                lambda: sum(1 for m in states.since(time.monotonic() - 0.2) if m.effort[0] != 0.0) > 50,
                20.0,
                "control to resume",
            )
        except AssertionError as err:
            now = time.monotonic()
            raise AssertionError(
                f"{err}; driver: {probe.diag('sea_driver: commands', after=now)} "
                f"{probe.diag('sea_driver: safety', after=now)}; "
                f"controller: {probe.diag('sea_torque_controller', after=now)}"
            ) from None
        diag = wait_for(
            lambda: (lambda d: d if d["watchdog_tripped"] == "False" else None)(
                probe.diag("sea_driver: commands", after=time.monotonic())
            ),
            5.0,
            "watchdog to clear",
        )
        assert "watchdog" not in diag["message"], diag["message"]
    finally:
        states.close()


def test_rotary_knee_setup_runs_closed_loop_without_fault(make_suite, probe) -> None:
    make_suite("sea_rotary_knee.yaml")
    states = probe.record(contract.JOINT_STATES)
    try:
        wait_for(
            lambda: sum(1 for m in states.since(time.monotonic() - 0.5) if m.effort[0] != 0.0) > 100,
            20.0,
            "the controller's commands to be applied",
        )
        assert probe.diag("sea_driver: safety", after=time.monotonic())["level"] == 0
        # Start-up included: samples dropped while the graph does not yet name their publisher are a
        # WARN (discovery), not the ERROR of a stranger.
        impedance = probe.diag("sea_impedance", after=time.monotonic())
        assert int(impedance["setpoints"]) > 100, impedance
        # OK, or the honest WARNs of late samples on a loaded machine (the iPC then renders Z_d*) and of
        # discovery; never ERROR.
        warns = [
            w
            for w in impedance["message"].split("; ")
            if not w.startswith(("degraded timing", "rendering Z_d* meanwhile")) and "identified" not in w
        ]
        assert impedance["level"] == 0 or (impedance["level"] == 1 and not warns), (
            impedance["level"],
            impedance["message"],
            impedance["energy"],
        )
    finally:
        states.close()


def test_every_node_publishes_its_topics_as_the_registry_says(make_suite, probe) -> None:
    """``sea_msgs_py.TOPICS`` is what the recorder and the simulator's recordings take as the suite's
    topics: the live publishers must offer exactly those types and QoS."""
    make_suite()
    nodes = {contract.DRIVER_NODE, contract.TORQUE_CONTROLLER_NODE, contract.IMPEDANCE_NODE}
    for t in contract.TOPICS:
        name = t.qualified()
        wait_for(
            lambda: any(i.node_name in nodes for i in probe.node.get_publishers_info_by_topic(name)),
            20.0,
            f"a publisher of {name}",
        )
        for info in probe.node.get_publishers_info_by_topic(name):
            if info.node_name not in nodes:
                continue  # the probe's own, or a ROS tool's
            assert not t.publisher or info.node_name == t.publisher, (name, info.node_name)
            assert info.topic_type == t.type_name, (name, info.topic_type)
            assert (info.qos_profile.reliability, info.qos_profile.durability) == (
                t.qos.reliability,
                t.qos.durability,
            ), (name, info.node_name, info.qos_profile)
            # the depth is the writer's own history, not part of the match: rmw reports it as offered
            assert info.qos_profile.depth in (0, t.qos.depth), (name, info.qos_profile.depth)


def test_the_restart_rule_is_the_shipped_profiles_lease() -> None:
    """docs/safety.md's restart after a crash waits the lease the profiles set (the harness does too)."""
    ns = {"f": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}
    for name in ("fastdds_localhost.xml", "fastdds_multihost.xml"):
        root = ET.parse(CONFIG / name).getroot()
        lease = root.find(".//f:leaseDuration/f:sec", ns)
        assert lease is not None and float(lease.text or "") == LEASE_S, name
