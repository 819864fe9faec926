"""A tiny publisher process for the live recording tests: N known JointStates, then exit.

``python publisher_node.py TOPIC N RATE_HZ [--forever]`` waits (by discovery)
until a subscriber appears, publishes ``N`` messages whose content is a pure
function of their index (:func:`expected`), waits until a reliable subscriber
acknowledged them all, and exits 0. ``--forever`` keeps publishing (index
continues) until SIGTERM/SIGINT, for the kill -9 and full-disk tests.
"""

from __future__ import annotations

import signal
import sys
import time

import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

START_NS = 1_750_000_000_000_000_000


def expected(k: int, period_ns: int) -> dict:
    """Content of message ``k``: stamp, names and values derived from ``k``."""
    return {
        "stamp_ns": START_NS + k * period_ns,
        "name": ["actuator", "load"],
        "position": [0.001 * k, -0.5 * k],
        "velocity": [float(k), 2.0],
        "effort": [k / 3.0, -k / 7.0],
    }


def main() -> int:
    topic, n, rate = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
    forever = "--forever" in sys.argv
    period_ns = int(round(1e9 / rate))
    stop = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.append(1))
    rclpy.init(signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    node = rclpy.create_node("recording_test_publisher")
    pub = node.create_publisher(
        JointState, topic, QoSProfile(depth=max(n, 10), reliability=ReliabilityPolicy.RELIABLE)
    )
    deadline = time.monotonic() + 30.0
    while pub.get_subscription_count() == 0 and not stop:
        if time.monotonic() > deadline:
            print("no subscriber within 30 s", file=sys.stderr)
            return 3
        time.sleep(0.01)
    msg = JointState()
    k = 0
    next_t = time.monotonic()
    while (k < n or forever) and not stop:
        e = expected(k, period_ns)
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(e["stamp_ns"], 1_000_000_000)
        msg.name, msg.position, msg.velocity, msg.effort = (
            e["name"],
            e["position"],
            e["velocity"],
            e["effort"],
        )
        pub.publish(msg)
        k += 1
        next_t += 1.0 / rate
        delay = next_t - time.monotonic()
        if delay > 0:
            time.sleep(delay)
    ok = pub.wait_for_all_acked(rclpy.duration.Duration(seconds=10.0)) if not forever else True
    print(f"published {k}", flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0 if ok else 4


if __name__ == "__main__":
    sys.exit(main())
