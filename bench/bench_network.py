"""Latency of the suite's network streams across hosts, and how long they take to resume after a partition.

Usage (root: it makes network namespaces, as the multi-host tests do)::

    .venv/bin/python bench/bench_network.py [--seconds 30] [--repeats 3] [--json out/bench_network.json]

Two hosts, ``rt`` and ``ws``, are network namespaces on one bridge (``test/netns_hosts.py``), both on
the shipped ``config/fastdds_multihost.xml``. ``bench/net_probe.py pub`` on ``rt`` publishes
``torque_setpoint`` and ``joint_states`` at 1 kHz with the suite's QoS, stamped with the send time;
one receiver on ``ws`` (UDP across the veth link) and one on ``rt`` itself (shared memory) take
them in the same run, so the cross-host cost is read beside the same-host one. Latency is
one-way: receive wall clock minus send time (the namespaces share the host's clock), including
rclpy's executor on both ends. Then, per partition length (0.5 s: inside the 3 s lease; 5 s:
beyond it, so the participants are dropped and must be rediscovered), ``--repeats`` times: the
``ws`` switch port goes down for that long, and the resume time is the first ``ws`` reception
after the link is back minus the moment it came back.

This measures DDS alone, not the nodes' own re-identification (``GraphAnnouncer``, the
SourceGuards' 20 ms refresh), which the multi-host tests cover. The hosts share this machine's
cores: on two real PCs the receiver would not compete with the publisher for CPU.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "test"))  # the namespace hosts are the tests' own fixture
from netns_hosts import Network, unavailable  # noqa: E402

PROBE = [sys.executable, str(REPO / "bench" / "net_probe.py")]


def _env(address: str) -> dict[str, str]:
    return {
        **os.environ,
        "ROS_DOMAIN_ID": "77",
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET",
        "FASTRTPS_DEFAULT_PROFILES_FILE": str(REPO / "config" / "fastdds_multihost.xml"),
        "SEA_DDS_INTERFACE": address,
        "PYTHONPATH": str(REPO),
    }


def _start(host: Any, mode: str, seconds: float) -> subprocess.Popen[str]:
    return subprocess.Popen(
        host.command([*PROBE, mode, f"{seconds:g}"]),
        env=_env(host.address),
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )


def _result(proc: subprocess.Popen[str]) -> dict[str, Any]:
    out, _ = proc.communicate(timeout=120)
    return json.loads(out.strip().splitlines()[-1])


def _stats(latency_us: list[float], expected: int) -> dict[str, float]:
    a = np.asarray(latency_us)
    return {
        "p50_us": float(np.percentile(a, 50)),
        "p99_us": float(np.percentile(a, 99)),
        "max_us": float(a.max()),
        "received": int(a.size),
        "expected": expected,
    }


def latency(net: Network, seconds: float) -> dict[str, Any]:
    """One publisher on rt, a receiver on ws and one on rt, for ``seconds`` after a 3 s warm-up."""
    receivers = {
        "cross_host": _start(net["ws"], "sub", seconds + 6),
        "same_host": _start(net["rt"], "sub", seconds + 6),
    }
    time.sleep(2.0)
    publisher = _start(net["rt"], "pub", seconds + 3)
    publisher.wait(timeout=seconds + 60)
    report: dict[str, Any] = {}
    for path, proc in receivers.items():
        got = _result(proc)
        for topic, data in got.items():
            keep = (
                [
                    lat
                    for lat, t in zip(data["latency_us"], data["received_ns"])
                    if t > data["received_ns"][0] + 3e9
                ]
                if data["received_ns"]
                else []
            )
            report[f"{topic}.{path}"] = _stats(keep, int(seconds * 1000))
    return report


def resume(net: Network, partition: float, repeats: int) -> list[float]:
    """Seconds from the link coming back to the first sample on ws, per partition of ``partition`` s."""
    spacing = partition + 8.0
    total = 4.0 + repeats * spacing + 2.0
    receiver = _start(net["ws"], "sub", total + 1)
    publisher = _start(net["rt"], "pub", total)
    time.sleep(4.0)
    ups = []
    for _ in range(repeats):
        net["ws"].link(False)
        time.sleep(partition)
        net["ws"].link(True)
        ups.append(time.time_ns())
        time.sleep(spacing - partition)
    publisher.wait(timeout=60)
    received = np.asarray(_result(receiver)["setpoint"]["received_ns"])
    out = []
    for up in ups:
        later = received[received > up]
        out.append(float((later[0] - up) * 1e-9) if later.size else float("nan"))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=30.0, help="latency window [s]")
    parser.add_argument("--repeats", type=int, default=3, help="partitions per length")
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()
    why = unavailable()
    if why:
        raise SystemExit(f"bench_network: {why}")
    report: dict[str, Any] = {
        "host": platform.node(),
        "cpus": os.cpu_count(),
        "kernel": platform.release(),
        "loadavg_start": Path("/proc/loadavg").read_text().split()[:3],
        "seconds": args.seconds,
        "repeats": args.repeats,
    }
    with Network("rt", "ws") as net:
        report["latency"] = latency(net, args.seconds)
        report["resume_s"] = {f"{p:g}": resume(net, p, args.repeats) for p in (0.5, 5.0)}
    print(
        f"host {report['host']}, {report['cpus']} CPUs, kernel {report['kernel']}, "
        f"load {' '.join(report['loadavg_start'])}; "
        f"{args.seconds:g} s at 1 kHz per stream"
    )
    print(f"{'stream':<22}{'p50 µs':>9}{'p99 µs':>9}{'max µs':>10}{'received':>10}")
    for name, s in report["latency"].items():
        print(
            f"{name:<22}{s['p50_us']:>9.0f}{s['p99_us']:>9.0f}{s['max_us']:>10.0f}{s['received']:>7}/{s['expected']}"
        )
    for p, times in report["resume_s"].items():
        print(f"resume after a {p} s partition: " + ", ".join(f"{t * 1e3:.0f} ms" for t in times))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
