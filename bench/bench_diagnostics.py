"""Benchmark of one driver ``/diagnostics`` report: rclpy message objects against plain tuples + CDR.

Run from the repository root (a few seconds)::

    .venv/bin/python bench/bench_diagnostics.py [--values 111]

A benchmark, not a test: it asserts nothing. It builds the driver's four
statuses from a report whose backend health is padded to ``--values``
key/values in all (the CAN twin's report has ~111), and times, best of 5 × 200
calls each: building the statuses as the nodes do (:func:`driver_statuses`,
plain tuples), the same statuses as rclpy ``DiagnosticStatus``/``KeyValue``
objects made from them (the former path plus the tuples), and turning each into
bytes (:func:`~sea_control.nodes.diagnostics.encode_statuses` against rclpy's
``serialize_message``). The live costs are several times these
(docs/performance.md, "Diagnostics as bytes").
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path
from typing import Any, Callable

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.serialization import serialize_message

from sea_control.nodes.diagnostics import Status, encode_statuses
from sea_control.nodes.driver_diagnostics import DriverReport, driver_statuses

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test" / "nodes"))
from test_driver_diagnostics import report as healthy_report  # noqa: E402 (the tests' report)


def report(values: int) -> DriverReport:
    """The unit tests' active driver on the twin, its health padded to ``values`` key/values in all."""
    base = healthy_report()
    have = sum(len(s.values) for s in driver_statuses(base))
    health = {**base.health, **{f"drive.counter_{i}": i * 1.37 for i in range(max(0, values - have))}}
    return dataclasses.replace(base, health=health)


def as_messages(statuses: list[Status]) -> list[DiagnosticStatus]:
    """The same statuses as rclpy message objects (what the nodes built before)."""
    return [
        DiagnosticStatus(
            level=s.level,
            name=s.name,
            message=s.message,
            hardware_id=s.hardware_id,
            values=[KeyValue(key=k, value=v) for k, v in s.values],
        )
        for s in statuses
    ]


def best_us(fn: Callable[[], Any], rounds: int = 5, calls: int = 200) -> float:
    """The fastest of ``rounds`` mean call times [µs]."""
    best = float("inf")
    for _ in range(rounds):
        t = time.perf_counter()
        for _ in range(calls):
            fn()
        best = min(best, (time.perf_counter() - t) / calls * 1e6)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--values", type=int, default=111, help="key/values in the report (default 111)")
    args = parser.parse_args()
    r = report(args.values)
    statuses = list(driver_statuses(r))
    messages = as_messages(statuses)
    arr = DiagnosticArray(status=messages)
    rows = [
        ("statuses as plain tuples (driver_statuses)", best_us(lambda: list(driver_statuses(r)))),
        ("the tuples, then rclpy messages from them", best_us(lambda: as_messages(list(driver_statuses(r))))),
        ("bytes: encode_statuses (sea_control.cdr)", best_us(lambda: encode_statuses(1, statuses))),
        ("bytes: serialize_message", best_us(lambda: serialize_message(arr))),
    ]
    print(f"driver report: {len(statuses)} statuses, {sum(len(s.values) for s in statuses)} key/values")
    for name, us in rows:
        print(f"  {name:45s} {us:7.0f} us")


if __name__ == "__main__":
    main()
