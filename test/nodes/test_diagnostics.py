"""The nodes' ``/diagnostics`` helpers: plain statuses, published as CDR bytes a subscriber reads
as the standard DiagnosticArray."""

from __future__ import annotations

import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.qos import QoSProfile, ReliabilityPolicy

from ros_support import SpunNode, wait_for
from sea_control.nodes.diagnostics import Pair, key_values, publish_statuses, status


def test_values_are_strings_with_floats_to_six_digits_and_any_key_is_allowed() -> None:
    assert key_values(rate=999.123456, ticks=3, ok=True) == (
        Pair("rate", "999.123"),
        Pair("ticks", "3"),
        Pair("ok", "True"),
    )
    st = status("sea_x", DiagnosticStatus.WARN, "slow", "hw 1", name="a value named name", level=2)
    assert (st.name, st.level, st.message, st.hardware_id) == ("sea_x", DiagnosticStatus.WARN, "slow", "hw 1")
    assert dict(st.values) == {"name": "a value named name", "level": "2"}


def test_published_bytes_arrive_as_the_diagnostic_array_rclpy_would_have_built(ros_domain) -> None:  # type: ignore[no-untyped-def]
    statuses = [
        status("sea_driver: loop", DiagnosticStatus.OK, "active, 1000.0 Hz", "twin id 1", ticks=5, p50=1.5),
        status("sea_driver: safety", DiagnosticStatus.ERROR, "emergency stop latched: zero torque"),
        status("odd lengths é", DiagnosticStatus.STALE, "", "", k="", kk="v" * 7),
    ]
    expected = [  # written out: the encoder's field order, alignment and levels are what is checked
        DiagnosticStatus(
            level=b"\x00",
            name="sea_driver: loop",
            message="active, 1000.0 Hz",
            hardware_id="twin id 1",
            values=[KeyValue(key="ticks", value="5"), KeyValue(key="p50", value="1.5")],
        ),
        DiagnosticStatus(
            level=b"\x02", name="sea_driver: safety", message="emergency stop latched: zero torque"
        ),
        DiagnosticStatus(
            level=b"\x03",
            name="odd lengths é",
            values=[KeyValue(key="k", value=""), KeyValue(key="kk", value="vvvvvvv")],
        ),
    ]
    got: list[DiagnosticArray] = []
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    spun = SpunNode("diag_test", ros_domain.domain_id)
    try:
        spun.node.create_subscription(DiagnosticArray, "diag_test", got.append, qos)
        pub = spun.node.create_publisher(DiagnosticArray, "diag_test", qos)
        wait_for(lambda: pub.get_subscription_count() == 1, 10.0, "the subscription matched")
        before = time.time_ns()
        publish_statuses(spun.node, pub, *statuses)
        wait_for(lambda: got, 10.0, "the array arrived")
    finally:
        spun.close()
    (arr,) = got
    assert list(arr.status) == expected
    assert arr.header.frame_id == ""
    stamp_ns = arr.header.stamp.sec * 1_000_000_000 + arr.header.stamp.nanosec
    assert before <= stamp_ns <= time.time_ns()
