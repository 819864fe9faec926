"""One end of ``bench_network.py``: publish or receive the suite's two network streams at 1 kHz.

``pub SECONDS``: publishes ``torque_setpoint`` (std_msgs/Float64 carrying the wall-clock send time
in seconds) and ``joint_states`` (sensor_msgs/JointState stamped with the send time) at 1 kHz, with
the suite's QoS, under the ``bench_net`` namespace, from a SCHED_FIFO 50 thread (the driver loop's
priority). ``sub SECONDS``: receives both on the nodes' executor (``make_executor``: rclpy's
EventsExecutor) under SCHED_FIFO 42 (the controller's), and prints one JSON line: per topic the
one-way latencies (receive wall clock minus send time, µs) and the receive times (ns), so the
caller can find the gap a fault left. Both ends read the same clock: network namespaces share the
host's CLOCK_REALTIME.
"""

from __future__ import annotations

import json
import os
import sys
import threading
import time

import rclpy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

import sea_msgs_py as contract
from sea_control.nodes.process import make_executor

NS = "/bench_net"


def publish(seconds: float) -> None:
    node = rclpy.create_node("net_probe_pub", namespace=NS)
    setpoints = node.create_publisher(Float64, contract.TORQUE_SETPOINT, contract.SETPOINT_QOS)
    states = node.create_publisher(JointState, contract.JOINT_STATES, contract.STATE_QOS)
    state = JointState(name=["actuator", "load"], position=[0.0, 0.0], velocity=[0.0, 0.0], effort=[0.0, 0.0])
    period = 1e-3
    next_tick = time.monotonic()
    end = next_tick + seconds
    while next_tick < end:
        now_ns = time.time_ns()
        state.header.stamp.sec, state.header.stamp.nanosec = divmod(now_ns, 1_000_000_000)
        states.publish(state)
        setpoints.publish(Float64(data=time.time()))
        next_tick += period
        time.sleep(max(0.0, next_tick - time.monotonic()))
    node.destroy_node()


def receive(seconds: float) -> None:
    node = rclpy.create_node("net_probe_sub", namespace=NS)
    got: dict[str, tuple[list[float], list[int]]] = {"setpoint": ([], []), "state": ([], [])}
    lock = threading.Lock()

    def on_setpoint(msg: Float64) -> None:
        now = time.time_ns()
        with lock:
            got["setpoint"][0].append((now * 1e-9 - msg.data) * 1e6)
            got["setpoint"][1].append(now)

    def on_state(msg: JointState) -> None:
        now = time.time_ns()
        sent = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        with lock:
            got["state"][0].append((now - sent) * 1e-3)
            got["state"][1].append(now)

    node.create_subscription(Float64, contract.TORQUE_SETPOINT, on_setpoint, contract.SETPOINT_QOS)
    node.create_subscription(JointState, contract.JOINT_STATES, on_state, contract.STATE_QOS)
    executor = make_executor()
    executor.add_node(node)
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
    with lock:
        print(json.dumps({k: {"latency_us": v[0], "received_ns": v[1]} for k, v in got.items()}), flush=True)
    node.destroy_node()


def main() -> None:
    mode, seconds = sys.argv[1], float(sys.argv[2])
    # as the suite's nodes: the publisher at the driver loop's priority, the receiver at the controller's
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(50 if mode == "pub" else 42))
    except OSError as err:
        print(f"net_probe: SCHED_FIFO refused ({err}); normal scheduling", file=sys.stderr)
    rclpy.init()
    try:
        (publish if mode == "pub" else receive)(seconds)
    finally:
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
