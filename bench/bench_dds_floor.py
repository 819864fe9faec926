"""The floor under the live suite: its three processes' message pattern with no control work.

Usage::

    .venv/bin/python bench/bench_dds_floor.py [--duration 30] [--json out/bench_dds_floor.json]

Three processes talk as the suite's nodes do, on the same QoS, Fast DDS profile, executors and
SCHED_FIFO priorities, in a private ROS domain on localhost, but do nothing else:

- ``driver``: a SCHED_FIFO 50 thread ticks at 1 kHz on absolute deadlines, takes ``motor_command``
  as CDR bytes from a subscription no executor spins (as ``sea_driver`` does), and publishes a
  ``joint_states`` stamped with the tick (``sea_msgs_py.wire``); no CAN exchange, no limits;
- ``controller``: raw subscriptions to ``joint_states`` and ``torque_setpoint`` on the nodes'
  executor (SCHED_FIFO 46); each state is decoded and answered at once with a command carrying its
  stamp; no law, no checks, no diagnostics;
- ``impedance``: a raw subscription to ``joint_states`` (SCHED_FIFO 40), answered with a
  ``torque_setpoint``.

It reports each process's CPU (% of a core, psutil, over the measured window), the driver's
state→command latency (the command's DDS reception stamp minus the state's stamp, p50/p99/max)
and the fraction of ticks whose take found the answer to the previous tick. What the suite
spends above these figures (``bench/bench_suite.py``, same host, same hour) is the nodes' own
work; what it spends up to them is the middleware's, which no change inside the nodes removes.
Prints a table and writes JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
ROLES = ("driver", "controller", "impedance")
PRIORITY = {"driver": 50, "controller": 46, "impedance": 40}  # the shipped configs' realtime.priority
NAMESPACE = "/bench_floor"


def _percentiles(values: list[int]) -> dict[str, float]:
    if not values:
        return {"p50": float("nan"), "p99": float("nan"), "max": float("nan")}
    ordered = sorted(values)
    return {
        "p50": ordered[len(ordered) // 2] / 1e3,
        "p99": ordered[min(len(ordered) - 1, int(len(ordered) * 0.99))] / 1e3,
        "max": ordered[-1] / 1e3,
    }


def role_main(role: str, seconds: float) -> None:
    """One process of the pattern; the driver prints its JSON result on stdout at the end."""
    import rclpy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64

    import sea_msgs_py as contract
    from sea_control.core.types import SeaState
    from rclpy.executors import ExternalShutdownException

    from sea_control.nodes.process import make_executor, realtime

    rclpy.init()
    node = rclpy.create_node(f"floor_{role}", namespace=NAMESPACE)
    states = contract.StateWire(contract.STATE_JOINTS, SeaState)
    commands = contract.CommandWire(contract.STATE_JOINTS[0])
    if role == "driver":
        pub = node.create_publisher(JointState, contract.JOINT_STATES, contract.STATE_QOS)
        sub = node.create_subscription(
            JointState, contract.MOTOR_COMMAND, lambda _: None, contract.COMMAND_QOS, raw=True
        )
        result = _driver_loop(node, pub, sub, states, commands, seconds)
        print(json.dumps(result), flush=True)
    else:
        ready = time.monotonic()
        if role == "controller":
            cmd_pub = node.create_publisher(JointState, contract.MOTOR_COMMAND, contract.COMMAND_QOS)

            def on_state(data: bytes) -> None:
                _, stamp_ns = states.decode(data)
                cmd_pub.publish(commands.encode(0.0, stamp_ns))

            node.create_subscription(
                JointState, contract.JOINT_STATES, on_state, contract.STATE_QOS, raw=True
            )
            node.create_subscription(
                Float64, contract.TORQUE_SETPOINT, contract.decode_float64, contract.SETPOINT_QOS, raw=True
            )
        else:
            setpoint_pub = node.create_publisher(Float64, contract.TORQUE_SETPOINT, contract.SETPOINT_QOS)

            def on_state(data: bytes) -> None:
                states.decode(data)
                setpoint_pub.publish(contract.encode_float64(1.0))

            node.create_subscription(
                JointState, contract.JOINT_STATES, on_state, contract.STATE_QOS, raw=True
            )
        realtime(node, PRIORITY[role])  # the executor's thread, as run_node does
        executor = make_executor()
        executor.add_node(node)
        try:
            while time.monotonic() - ready < seconds + 10.0 and rclpy.ok():
                executor.spin_once(timeout_sec=0.05)
        except ExternalShutdownException:  # SIGTERM from the parent once the driver is done
            pass
    node.destroy_node()
    rclpy.try_shutdown()


def _driver_loop(node: Any, pub: Any, sub: Any, states: Any, commands: Any, seconds: float) -> dict[str, Any]:
    """Tick at 1 kHz: take the newest command, publish a state; trace latency and answered ticks."""
    from sea_control.core.types import SeaState
    from sea_control.nodes.process import realtime

    out: dict[str, Any] = {}

    def loop() -> None:
        out["realtime"] = realtime(node, PRIORITY["driver"])  # "SCHED_FIFO 50", or why it was refused
        state = SeaState(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        latencies: list[int] = []
        answered = ticks = 0
        previous = 0
        period = 1_000_000
        warm_until = time.monotonic_ns() + 3_000_000_000
        end = warm_until + int(seconds * 1e9)
        deadline = time.monotonic_ns()
        while True:
            deadline += period
            now = time.monotonic_ns()
            if now > end:
                break
            if deadline > now:
                time.sleep((deadline - now) / 1e9)
            else:
                deadline = now  # an overrun: tick at once, no catch-up burst
            measuring = time.monotonic_ns() >= warm_until
            got = None
            with sub.handle:
                while (taken := sub.handle.take_message(sub.msg_type, True)) is not None:
                    got = taken
            if got is not None and measuring:
                data, info = got
                _, stamp_ns = commands.decode(data)
                if stamp_ns == previous:
                    answered += 1
                latencies.append(int(info.get("received_timestamp") or 0) - stamp_ns)
            stamp = time.time_ns()
            pub.publish(states.encode(state, stamp))
            previous = stamp
            ticks += measuring
        out.update(ticks=ticks, answered=answered, latency_us=_percentiles(latencies))

    thread = threading.Thread(target=loop, name="floor_loop")
    thread.start()
    thread.join()
    return out


def run(seconds: float) -> dict[str, Any]:
    """Start the three roles, measure CPU over the window, collect the driver's figures."""
    import psutil

    env = {
        **os.environ,
        "ROS_DOMAIN_ID": str(os.getpid() % 100 + 101),
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
        "FASTRTPS_DEFAULT_PROFILES_FILE": str(REPO / "config" / "fastdds_localhost.xml"),
        "PYTHONPATH": os.pathsep.join(filter(None, (str(REPO), os.environ.get("PYTHONPATH")))),
    }
    procs: dict[str, subprocess.Popen[str]] = {}
    try:
        for role in ("controller", "impedance", "driver"):  # the driver last: its window starts now
            procs[role] = subprocess.Popen(
                [sys.executable, __file__, "--role", role, "--duration", str(seconds)],
                env=env,
                stdout=subprocess.PIPE,
                text=True,
            )
        ps = {role: psutil.Process(p.pid) for role, p in procs.items()}
        time.sleep(3.5)  # the driver's warm-up (3 s) and discovery
        start = {role: sum(p.cpu_times()[:2]) for role, p in ps.items()}
        t0 = time.monotonic()
        time.sleep(seconds - 1.0)
        cpu = {
            role: 100.0 * (sum(p.cpu_times()[:2]) - start[role]) / (time.monotonic() - t0)
            for role, p in ps.items()
        }
        driver_out, _ = procs["driver"].communicate(timeout=seconds + 30)
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.terminate()
        for p in procs.values():
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
    driver = json.loads(driver_out.strip().splitlines()[-1])
    return {
        "host": platform.node(),
        "date": time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime()),
        "duration_s": seconds,
        "cpu_percent": cpu,
        "answered_percent": 100.0 * driver["answered"] / max(driver["ticks"], 1),
        "ticks": driver["ticks"],
        "latency_us": driver["latency_us"],
        "driver_realtime": driver["realtime"],
    }


def table(r: dict[str, Any]) -> str:
    lat = r["latency_us"]
    rows = [
        ("host / date", f"{r['host']} / {r['date']}"),
        ("duration [s]", f"{r['duration_s']:g}"),
        ("the loop's scheduling", r["driver_realtime"]),
        ("ticks applying an answer to the previous tick", f"{r['answered_percent']:.2f} % of {r['ticks']}"),
        (
            "state->command latency p50/p99/max [us]",
            f"{lat['p50']:.0f} / {lat['p99']:.0f} / {lat['max']:.0f}",
        ),
        *((f"CPU {role} [% of a core]", f"{r['cpu_percent'][role]:.1f}") for role in ROLES),
    ]
    return "\n".join(f"{k:<50s}{v}" for k, v in rows)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=30.0, help="measured seconds (default 30)")
    parser.add_argument("--json", default=str(REPO / "out" / "bench_dds_floor.json"))
    parser.add_argument("--role", choices=ROLES, help=argparse.SUPPRESS)  # a child process
    opts = parser.parse_args(argv)
    if opts.role:
        role_main(opts.role, opts.duration)
        return 0
    result = run(opts.duration)
    print(table(result))
    out = Path(opts.json)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2))
    print(f"written {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
