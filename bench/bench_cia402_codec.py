"""Benchmark: the CiA 402 drive's TPDO1 decoded by canopen against the hand codec; its tick's cost.

Run from the repository root (a few seconds)::

    .venv/bin/python bench/bench_cia402_codec.py [--calls N]

Why: issue 12 asks to use the `canopen` library for SDO/EDS/NMT at configure and to keep the hand
codec on the 1 kHz path only if measurements still say so. Both decode the same 8-byte TPDO1
(statusword, position actual, torque actual) to the three integers; canopen's path is the one its
``PdoMap.on_message`` takes for a received frame (``map.data`` set, each variable's ``raw`` read).
Each call is timed on its own with ``time.perf_counter_ns`` after 1,000 warm-up calls; p50/p99/max
in µs and the median ratio are printed, with the host's name. Then ``CanBackend.exchange()`` with
the CiA 402 drive against the synchronous twin, beside the MIT drive, 2,000 ticks each paced at
1 kHz after 200 warm-up ticks (the frames of a tick: 5 against 4). A benchmark: it asserts nothing.
"""

from __future__ import annotations

import argparse
import platform
import time

import canopen
import numpy as np

from sea_control.hardware.cia402 import TPDO1, decode_tpdo1, encode_tpdo1
from sea_control.hardware.cia402_drive import default_eds

NODE = 3


def _canopen_map() -> object:
    """canopen's TPDO1 map of the shipped EDS, mapped as the backend maps it."""
    node = canopen.RemoteNode(NODE, canopen.import_od(default_eds(), NODE))
    node.associate_network(canopen.Network())
    pdo = node.tpdo[1]
    pdo.clear()
    for e in TPDO1:
        pdo.add_variable(e.index, e.subindex, e.bits)
    return pdo


def _time(fn, calls: int) -> np.ndarray:
    for _ in range(1000):
        fn()
    out = np.empty(calls)
    clock = time.perf_counter_ns
    for i in range(calls):
        t0 = clock()
        fn()
        out[i] = clock() - t0
    return out / 1000.0


def _exchange(drive: str, ticks: int) -> np.ndarray:
    """Wall time [µs] of each paced ``exchange()`` of an enabled backend against the twin."""
    from sea_control.core.plant import PlantParams, SeaPlant
    from sea_control.hardware.lockstep import twin_backend, twin_config

    can = {
        "drive": drive,
        "transmission": 0.02,
        "encoder": {"node_id": 2, "counts_per_metre": 1e6, "signed": True},
    }
    plant = SeaPlant(PlantParams(inertia=0.5, damping=10.0, stiffness=1075.0, torque_limit=100.0), None, 1e-3)
    out = np.empty(ticks)
    with twin_backend(plant, twin_config(can, 1075.0, 1000.0)) as backend:
        next_at = time.perf_counter()
        for i in range(-200, ticks):
            next_at += 1e-3
            time.sleep(max(next_at - time.perf_counter(), 0.0))
            t0 = time.perf_counter_ns()
            backend.exchange(5.0)
            if i >= 0:
                out[i] = time.perf_counter_ns() - t0
    return out / 1000.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=20000)
    args = parser.parse_args()
    data = encode_tpdo1(0x0237, 123456, -42)
    pdo = _canopen_map()

    def with_canopen() -> tuple[int, ...]:
        pdo.data = bytearray(data)  # what PdoMap.on_message stores for a received frame
        return tuple(var.raw for var in pdo.map)

    assert with_canopen() == decode_tpdo1(data)
    results = {
        "hand codec (struct)": _time(lambda: decode_tpdo1(data), args.calls),
        "canopen PdoMap": _time(with_canopen, args.calls),
    }
    print(
        f"TPDO1 decode, {args.calls} calls each, host {platform.node()} (python {platform.python_version()}, "
        f"canopen {canopen.__version__})"
    )
    print("| decoder | p50 µs | p99 µs | max µs |\n|---|---|---|---|")
    for name, us in results.items():
        print(f"| {name} | {np.percentile(us, 50):.2f} | {np.percentile(us, 99):.2f} | {us.max():.1f} |")
    hand, lib = (np.percentile(us, 50) for us in results.values())
    print(f"median ratio canopen / hand codec: {lib / hand:.1f}x")
    print("\n| exchange() paced at 1 kHz | p50 µs | p99 µs | max µs |\n|---|---|---|---|")
    for drive in ("mit", "cia402"):
        us = _exchange(drive, 2000)
        print(f"| {drive} | {np.percentile(us, 50):.1f} | {np.percentile(us, 99):.1f} | {us.max():.1f} |")


if __name__ == "__main__":
    main()
