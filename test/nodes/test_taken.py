"""``TakenSubscription``: samples taken by the owner, on a hidden helper that follows its namespace."""

from __future__ import annotations

import time

import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64

import sea_msgs_py as contract
from sea_control.nodes.taken import TakenSubscription
from sea_node_harness import wait_for

RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


def test_samples_are_taken_oldest_first_with_their_reception_stamps(probe) -> None:
    owner = rclpy.create_node("owner", namespace="/taken_test", context=probe.context)
    taken = TakenSubscription(owner, "values", Float64, "values", RELIABLE)
    try:
        assert taken.topic == "/taken_test/values"  # resolved by the owner
        wait_for(
            lambda: ("_owner_values", "/taken_test") in probe.node.get_node_names_and_namespaces(),
            20.0,
            "the helper in the owner's namespace",
        )
        pub = probe.node.create_publisher(Float64, "/taken_test/values", RELIABLE)
        wait_for(lambda: taken.publisher_count() == 1, 20.0, "the probe's writer matched")
        assert taken.take() == []  # nothing delivered yet
        before = time.time_ns()
        for value in (1.0, 2.0, 3.0):
            pub.publish(Float64(data=value))
        got: list[tuple[bytes, int]] = []
        wait_for(lambda: got.extend(taken.take()) or len(got) >= 3, 10.0, "three samples taken")
        after = time.time_ns()
        assert [contract.decode_float64(data) for data, _ in got] == [1.0, 2.0, 3.0]
        assert all(before <= stamp <= after for _, stamp in got), (before, [s for _, s in got], after)
        assert taken.take() == []  # each sample is taken once
        probe.node.destroy_publisher(pub)
    finally:
        taken.destroy()
        owner.destroy_node()
    wait_for(
        lambda: ("_owner_values", "/taken_test") not in probe.node.get_node_names_and_namespaces(),
        20.0,
        "the helper gone after destroy()",
    )
