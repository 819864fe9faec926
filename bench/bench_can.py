"""Benchmark of the CAN path: codec cost, the driver tick over the virtual bus, and bus load.

Run from the repository root (about 15 s)::

    .venv/bin/python bench/bench_can.py
    .venv/bin/python bench/bench_can.py --quick              # smoke run
    .venv/bin/python bench/bench_can.py --json /tmp/can.json

A benchmark, not a test: it asserts nothing; it prints distributions from a
single run and writes them as JSON (default ``bench/results/can.json``).

1. Codec cost [µs], p50/p99/max of 20,000 calls after 2,000 warm-up calls,
   each timed on its own with ``time.perf_counter_ns``: MIT command encode
   (and the ``can.Message`` around it), MIT reply decode (from a message),
   CiA 406 TPDO encode and decode; and ``PlantBackend.exchange`` for reference.
2. ``CanBackend.exchange()`` against the twin on a python-can ``virtual`` bus,
   enabled, torque-only commands (a 2 Hz sine): per tick, the wall time
   (send SYNC and command, the twin answers, decode) and the CPU time of the
   calling thread (``time.thread_time_ns``), both against the 1000 µs period.
   With the synchronous twin (the default) the twin's work (a plant step, its
   codecs) runs inside ``send()`` and so is in the CPU time; with the threaded
   twin it runs in the twin's thread and the wall time includes the hand-off.
   With the twin in a process of its own (``sea twin``'s :class:`TwinServer`,
   reached over python-can's ``socketcand`` interface on loopback TCP) the
   wall time includes two TCP hops and the other process's wake-ups.
   Four runs: synchronous back to back (5,000 ticks); synchronous, threaded and
   in another process, paced at 1 kHz with absolute deadlines like the driver
   (sleep, then spin the last 100 µs; 2,000 ticks each); 5 ms reply timeout, no fault on losses
   (``over_500us`` counts the ticks a 0.5 ms timeout would have lost). On
   hardware the devices answer in their own silicon and the wall time is bus
   time plus adapter latency. The 1-minute load average is recorded: on a
   shared machine, compare runs only at similar load.
3. Bus load per tick: the worst-case budget (frames, bits, % of 1 Mbit/s at
   1 kHz) and what the last tick carried.
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import gc
import json
import multiprocessing
import os
import platform
import sys
import time
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Callable, Sequence

import can
from can.interfaces.virtual import VirtualBus
import numpy as np

from sea_control.core.loads import FixedLoad
from sea_control.core.plant import PlantParams, SeaPlant
from sea_control.hardware.can_backend import CanBackend
from sea_control.hardware.can_config import CanBackendConfig
from sea_control.hardware.cia406 import Cia406Config, decode_tpdo, encode_tpdo
from sea_control.hardware.mit_protocol import (
    MitCommand,
    MitReply,
    command_message,
    encode_command,
    encode_reply,
    reply_from_message,
)
from sea_control.hardware.plant_backend import PlantBackend
from sea_control.hardware.twin import SeaTwin
from sea_control.hardware.virtual_bus import LeanVirtualBus
from sea_control.hardware.twin_server import TwinServer

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_JSON = ROOT / "bench" / "results" / "can.json"
PERIOD_US = 1000.0
SPIN_NS = 100_000  # the driver's default spin_wait_us
REPLY_TIMEOUT_S = 0.005  # the twin's thread is late now and then (see CanBackendConfig.reply_timeout_s)
ENCODER = Cia406Config(
    node_id=2, counts_per_revolution=131072.0, offset_counts=65536, measuring_range=131072, velocity_lsb=1e-3
)


def summarise(ns: Sequence[int] | np.ndarray) -> dict[str, float]:
    """Distribution of durations given in ns, in µs."""
    us = np.asarray(ns, dtype=np.float64) / 1000.0
    return {
        "n": int(us.size),
        "p50_us": float(np.percentile(us, 50)),
        "p99_us": float(np.percentile(us, 99)),
        "max_us": float(us.max()),
        "mean_us": float(us.mean()),
    }


def time_calls(fn: Callable[[], Any], calls: int, warmup: int) -> dict[str, float]:
    """Time ``fn()`` ``calls`` times after ``warmup`` untimed calls."""
    for _ in range(warmup):
        fn()
    clock = time.perf_counter_ns
    out = [0] * calls
    for i in range(calls):
        t0 = clock()
        fn()
        out[i] = clock() - t0
    return summarise(out)


def bench_codecs(calls: int, warmup: int) -> list[dict[str, Any]]:
    """Per-call cost of each codec path the tick uses."""
    cfg = CanBackendConfig(stiffness=400.0, encoder=ENCODER)
    lim = cfg.limits
    cmd = MitCommand(0.0, 0.0, 0.0, 0.0, 3.21)
    reply_msg = can.Message(
        arbitration_id=0, data=encode_reply(MitReply(1, 0.7, -2.0, 3.2), lim).data, is_extended_id=False
    )
    tpdo = encode_tpdo(0.0123, ENCODER, 0.5)
    sim = PlantBackend(
        SeaPlant(PlantParams(inertia=0.05, damping=0.5, stiffness=400.0), FixedLoad(), cfg.period)
    )
    sim.open()
    sim.enable()
    rows = [
        ("PlantBackend.exchange (reference, no bus)", lambda: sim.exchange(1.0)),
        ("MIT command encode + can.Message", lambda: command_message(1, encode_command(cmd, lim))),
        ("MIT reply decode from can.Message", lambda: reply_from_message(reply_msg, lim, expected_id=1)),
        ("CiA 406 TPDO encode (position + speed)", lambda: encode_tpdo(0.0123, ENCODER, 0.5)),
        ("CiA 406 TPDO decode (position + speed)", lambda: decode_tpdo(tpdo, ENCODER)),
    ]
    return [{"codec": name, **time_calls(fn, calls, warmup)} for name, fn in rows]


TWINS = ("synchronous", "threaded", "process")
"""Where the twin answers: in the sending thread, in a thread of this process, in another process."""


def _serve_twin(params: PlantParams, cfg: CanBackendConfig, port: Any, stop: Any) -> None:
    """Child process of the ``process`` run: the twin behind a socketcand server until ``stop`` is set."""
    with TwinServer(SeaPlant(params, FixedLoad(), cfg.period), cfg) as served:
        port.put(served.server.address[1])
        stop.wait()


@contextmanager
def twin_for(kind: str, params: PlantParams, cfg: CanBackendConfig) -> Iterator[CanBackendConfig]:
    """The twin of ``kind`` answering; yields the config the backend opens (socketcand for ``process``)."""
    if kind != "process":
        twin = SeaTwin(
            SeaPlant(params, FixedLoad(), cfg.period), cfg, synchronous=kind == "synchronous"
        ).start()
        try:
            yield cfg
        finally:
            twin.stop()
        return
    ctx = multiprocessing.get_context("spawn")
    port, stop = ctx.Queue(), ctx.Event()
    child = ctx.Process(target=_serve_twin, args=(params, cfg, port, stop), daemon=True)
    child.start()
    try:
        options = f"host=127.0.0.1,port={port.get(timeout=30.0)},tcp_tune=true"
        yield dataclasses.replace(cfg, interface="socketcand", channel="can0", bus_options=options)
    finally:
        stop.set()
        child.join(10.0)


def bench_exchange(ticks: int, warmup: int, paced: bool, twin: str) -> tuple[dict[str, Any], dict[str, Any]]:
    """Wall and CPU time of ``exchange()`` per tick, and the backend's health afterwards."""
    params = PlantParams(inertia=0.05, damping=0.5, stiffness=400.0, torque_limit=18.0)
    cfg = CanBackendConfig(
        stiffness=params.stiffness,
        channel=f"bench-{uuid.uuid4().hex}",
        encoder=ENCODER,
        reply_timeout_s=REPLY_TIMEOUT_S,
        max_consecutive_losses=1_000_000,  # measure losses, never fault
    )
    with twin_for(twin, params, cfg) as client:
        return _run_ticks(CanBackend(client), ticks, warmup, paced, twin)


def _run_ticks(
    backend: CanBackend, ticks: int, warmup: int, paced: bool, twin: str
) -> tuple[dict[str, Any], dict[str, Any]]:
    """Open and enable ``backend``, time ``ticks`` exchanges after ``warmup``, close it; results
    and health."""
    cfg = backend.config
    wall = [0] * ticks
    cpu = [0] * ticks
    overruns = 0
    try:
        backend.open()
        backend.enable()
        clock, cpu_clock = time.perf_counter_ns, time.thread_time_ns
        period_ns = int(cfg.period * 1e9)
        deadline = clock()
        for k in range(warmup + ticks):
            if paced:  # as the driver: sleep, then spin the last SPIN_NS to the deadline
                deadline += period_ns
                rest = deadline - clock() - SPIN_NS
                if rest > 0:
                    time.sleep(rest * 1e-9)
                while clock() < deadline:
                    pass
            tau = 2.0 * np.sin(2 * np.pi * 2.0 * k * cfg.period)
            t0, c0 = clock(), cpu_clock()
            backend.exchange(float(tau))
            t1, c1 = clock(), cpu_clock()
            if k >= warmup:
                wall[k - warmup], cpu[k - warmup] = t1 - t0, c1 - c0
            if (
                paced and t1 > deadline + period_ns
            ):  # missed the next deadline: skip to the one after, as the driver
                overruns += k >= warmup
                deadline += (t1 - deadline) // period_ns * period_ns
        backend.disable()
        health = backend.health()
    finally:
        backend.close()
    result = {
        "ticks": ticks,
        "paced_1khz": paced,
        "twin": twin,
        "wall": summarise(wall),
        "cpu": summarise(cpu),
        "wall_p99_share_of_period": summarise(wall)["p99_us"] / PERIOD_US,
        "over_500us": int(np.count_nonzero(np.asarray(wall) > 500_000)),
        "overruns": int(overruns),
        "lost": int(health["lost.drive"]) + int(health["lost.encoder"]),
        "late": int(health["late.drive"]) + int(health["late.encoder"]),
    }
    return result, health


def bus_load(health: dict[str, Any]) -> dict[str, Any]:
    """The budget and the measured last tick from a backend's health."""
    keys = (
        "budget.frames_per_tick",
        "budget.bits_per_tick",
        "budget.bits_per_tick_nominal",
        "budget.bus_time_us",
        "budget.load_percent",
        "load.frames_last_tick",
        "load.bits_last_tick",
    )
    return {k: health[k] for k in keys} | {"bitrate": health["bitrate"]}


def print_table(result: dict[str, Any]) -> None:
    """Human-readable summary."""
    print(f"\n1. Codec cost per call [µs] ({result['codecs'][0]['n']} calls each)")
    print(f"   {'codec':42s} {'p50':>7s} {'p99':>7s} {'max':>8s}")
    for row in result["codecs"]:
        print(f"   {row['codec']:42s} {row['p50_us']:7.2f} {row['p99_us']:7.2f} {row['max_us']:8.1f}")
    print(f"\n2. exchange() per tick against the twin [µs], budget {PERIOD_US:.0f} µs")
    print(
        f"   {'run':32s} {'wall p50':>9s} {'wall p99':>9s} {'cpu p50':>8s} {'cpu p99':>8s} {'>500us':>7s} "
        f"{'overruns':>9s} {'lost':>5s}"
    )
    for row in result["exchange"]:
        name = ("paced at 1 kHz" if row["paced_1khz"] else "back to back") + f", twin {row['twin']}"
        print(
            f"   {name:32s} {row['wall']['p50_us']:9.1f} {row['wall']['p99_us']:9.1f} "
            f"{row['cpu']['p50_us']:8.1f} {row['cpu']['p99_us']:8.1f} "
            f"{row['over_500us']:7d} {row['overruns']:9d} {row['lost']:5d}"
        )
    load = result["bus_load"]
    print(
        f"\n3. Bus load per tick at {load['bitrate'] / 1e6:g} Mbit/s, 1 kHz: "
        f"{load['budget.frames_per_tick']} frames, "
        f"{load['budget.bits_per_tick']} bits worst case ({load['budget.bits_per_tick_nominal']} nominal), "
        f"{load['budget.bus_time_us']:.0f} µs, {load['budget.load_percent']:.0f} % of the bus; "
        f"last tick carried {load['load.frames_last_tick']} frames, {load['load.bits_last_tick']} bits"
    )


def bench_virtual_copy(ticks: int, rounds: int) -> dict[str, Any]:
    """CPU per back-to-back tick with the twin's :class:`LeanVirtualBus` against python-can's own
    ``VirtualBus.send`` (deepcopy per receiver), alternated ``rounds`` times in this process."""
    lean_send = LeanVirtualBus.send
    cpu: dict[str, list[float]] = {"lean": [], "python-can": []}
    try:
        for _ in range(rounds):
            for name, send in (("python-can", VirtualBus.send), ("lean", lean_send)):
                LeanVirtualBus.send = send  # type: ignore[method-assign]
                run, _ = bench_exchange(ticks, 200, paced=False, twin="synchronous")
                cpu[name].append(run["cpu"]["p50_us"])
    finally:
        LeanVirtualBus.send = lean_send  # type: ignore[method-assign]
    lean, plain = min(cpu["lean"]), min(cpu["python-can"])
    return {
        "rounds": rounds,
        "ticks": ticks,
        "cpu_p50_us": cpu,
        "best_ratio_lean_to_python_can": lean / plain,
    }


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smoke run: fewer calls and ticks")
    parser.add_argument("--json", type=Path, default=DEFAULT_JSON, help="where to write the results")
    args = parser.parse_args(argv)
    calls, warmup, ticks, paced_ticks = (
        (2_000, 200, 500, 300) if args.quick else (20_000, 2_000, 5_000, 2_000)
    )
    codecs = bench_codecs(calls, warmup)
    back_to_back, health = bench_exchange(ticks, 200, paced=False, twin="synchronous")
    runs = [back_to_back] + [bench_exchange(paced_ticks, 200, paced=True, twin=kind)[0] for kind in TWINS]
    copy = bench_virtual_copy(ticks // 2, 2 if args.quick else 3)
    environment = {
        "timestamp": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "quick": args.quick,
        "python": platform.python_version(),
        "python_can": can.__version__,
        "platform": platform.platform(),
        "gc_enabled": gc.isenabled(),
        "cpu_count": os.cpu_count(),
        "load_average_1min": os.getloadavg()[0],
    }
    result: dict[str, Any] = {
        "environment": environment,
        "codecs": codecs,
        "exchange": runs,
        "bus_load": bus_load(health),
        "virtual_copy": copy,
    }
    print(f"load average {environment['load_average_1min']:.2f} on {os.cpu_count()} CPUs")
    print_table(result)
    print(
        "\ntwin's virtual bus, CPU p50 per back-to-back tick, best of "
        f"{copy['rounds']} alternated runs: lean {min(copy['cpu_p50_us']['lean']):.0f} µs, "
        f"python-can deepcopy {min(copy['cpu_p50_us']['python-can']):.0f} µs "
        f"(ratio {copy['best_ratio_lean_to_python_can']:.2f})"
    )
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(result, indent=2) + "\n")
    print(f"\nwrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
