"""The driver's 1 kHz clock, ROS-free: an absolute-deadline loop and its timing trace.

Each tick is due at a fixed multiple of the period from the start, not one period after the last
wake-up, so lateness never accumulates. A tick that ends past the next deadline (a stall, SIGSTOP)
resumes at the current tick and counts the ticks it skipped: it never runs catch-up ticks, because a
burst of exchanges after a stall would apply the held torque again (docs/safety.md).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from .stats import Histogram

__all__ = ["DeadlineLoop", "LoopTiming"]


@dataclass
class LoopTiming:
    """Wake-up lateness, period error, overruns and skipped ticks of a :class:`DeadlineLoop`."""

    overruns: int = 0
    skipped_ticks: int = 0
    lateness: Histogram = field(default_factory=lambda: Histogram(bin_ns=1_000))
    """Wake-up minus deadline [ns]."""
    period_error: Histogram = field(default_factory=lambda: Histogram(bin_ns=1_000))
    """|wake-up minus the previous wake-up minus the period| [ns]."""


class DeadlineLoop:
    """Call ``tick`` once per period on absolute deadlines until ``stop`` is set.

    Parameters
    ----------
    period_ns
        The tick period [ns].
    spin_ns
        Busy-wait this long before each deadline instead of sleeping (precision at the cost of CPU;
        0: sleep only).
    clock, sleep
        The monotonic clock [ns] and the sleep [s] (the tests drive the loop on a simulated clock).
    """

    def __init__(
        self,
        period_ns: int,
        spin_ns: int = 0,
        clock: Callable[[], int] = time.monotonic_ns,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        if period_ns <= 0:
            raise ValueError(f"period_ns must be > 0, not {period_ns}")
        self.period_ns = period_ns
        self.spin_ns = max(spin_ns, 0)
        self.timing = LoopTiming()
        self._clock = clock
        self._sleep = sleep

    def reset(self) -> None:
        """Begin a new timing window (one attribute store: safe while the loop runs)."""
        self.timing = LoopTiming()

    def run(self, tick: Callable[[], None], stop: threading.Event) -> None:
        """Sleep to each deadline, spin the last ``spin_ns``, call ``tick``; return once ``stop`` is set."""
        period, spin = self.period_ns, self.spin_ns
        mono, sleep = self._clock, self._sleep
        deadline = mono() + period
        previous_wake = 0
        while not stop.is_set():
            remaining = deadline - mono() - spin
            if remaining > 0:
                sleep(remaining * 1e-9)
            while mono() < deadline:
                pass
            wake = mono()
            timing = self.timing
            timing.lateness.add(wake - deadline)
            if previous_wake:
                timing.period_error.add(abs(wake - previous_wake - period))
            previous_wake = wake
            tick()
            deadline += period
            now = mono()
            if now >= deadline:
                # Late: resume at the current tick, no catch-up (module docstring). The lockstep twin
                # and the plant backend pause meanwhile (their time falls behind the stamps by the stall).
                timing = self.timing  # a reset may have begun a new window (and its gc pause) meanwhile
                timing.overruns += 1
                missed = (now - deadline) // period + 1
                timing.skipped_ticks += missed
                deadline += missed * period
