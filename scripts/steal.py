"""Simulate a hypervisor stealing CPU: a SCHED_FIFO 99 spinner per core, busy in bursts.

A normal-priority hog (``stress-ng --cpu 2``) cannot reach the suite's SCHED_FIFO threads; a
shared VM's hypervisor can, and the project's CI host once lost ~40 % of its CPU that way (CI of
stop 18: 49-70 % of ticks answered where a quiet host gives 95 %). This reproduces it: on each
core, bursts of ``--burst-ms`` ×(0.5…1.5) of spinning above every other thread, with sleeps that
make ``--percent`` of the time on average. Needs root (or CAP_SYS_NICE); the kernel's RT throttle
(``sched_rt_runtime_us``, 95 %) still bounds it. Used in docs/testing.md to shake out tests that
assumed the loop always runs.

    sudo python scripts/steal.py --percent 40 --seconds 600
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import random
import time


def _steal(cpu: int, percent: float, burst_s: float, seconds: float) -> None:
    """Spin on ``cpu`` at SCHED_FIFO 99 for ``percent`` of the time, in random bursts, for ``seconds``."""
    os.sched_setaffinity(0, {cpu})
    os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(99))
    rng = random.Random(cpu)
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        busy = burst_s * rng.uniform(0.5, 1.5)
        t0 = time.perf_counter()
        while time.perf_counter() - t0 < busy:
            pass
        time.sleep(busy * (100.0 - percent) / percent)


def main() -> None:
    """Start one spinner per CPU and wait for them."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--percent", type=float, default=40.0, help="CPU time taken per core [%%]")
    parser.add_argument("--burst-ms", type=float, default=4.0, help="mean burst length [ms]")
    parser.add_argument("--seconds", type=float, default=600.0, help="how long to run [s]")
    a = parser.parse_args()
    if not 0.0 < a.percent < 95.0:
        parser.error("--percent must be in (0, 95): the kernel throttles SCHED_FIFO at 95 %")
    spinners = [
        multiprocessing.Process(target=_steal, args=(cpu, a.percent, a.burst_ms * 1e-3, a.seconds))
        for cpu in sorted(os.sched_getaffinity(0))
    ]
    for p in spinners:
        p.start()
    for p in spinners:
        p.join()


if __name__ == "__main__":
    main()
