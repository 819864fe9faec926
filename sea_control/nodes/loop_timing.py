"""The driver's 1 kHz clock, ROS-free: an absolute-deadline loop and its timing trace.

Each tick is due at a fixed multiple of the period from the start, not one period after the last
wake-up, so lateness never accumulates. A tick that ends past the next deadline (an overrun: a stall,
SIGSTOP, a publish that waited for the middleware) resumes at the current tick and counts the ticks
it skipped: it never runs catch-up ticks, because a burst of exchanges after a stall would apply the
held torque again (docs/safety.md, "Stalls"). The current tick runs at once, late, if its deadline
passed less than :data:`LATE_START_SHARE` of a period ago and the tick that overran had started on
its own deadline; otherwise the loop sleeps to the next deadline. So one late tick replaces a
skipped one (an exchange 1.0-1.5 periods after the last instead of 2), and an overload that makes
every tick overrun still leaves idle time at least every second tick.

Other threads of the process run their longer Python work in the loop's idle time
(:meth:`DeadlineLoop.in_slack`, a step at a time from a :class:`SlackQueue`): a thread holding the
GIL when a deadline comes keeps the loop waiting for it up to the interpreter's switch interval
(docs/performance.md, "The driver's late wake-ups, traced", "Housekeeping in the loop's idle time").
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

from .stats import Histogram

__all__ = ["LATE_NS", "LATE_START_SHARE", "DeadlineLoop", "LoopTiming", "SlackQueue"]

LATE_NS = 300_000
"""A wake-up later than this is counted and attributed (a GIL wait is 0.35-0.5 ms at the median)."""

LATE_START_SHARE = 0.5
"""After an overrun, the current tick starts at once if its deadline passed less than this share of a
period ago (docs/safety.md, "Stalls"; docs/performance.md, "A late tick instead of a skipped one")."""


@dataclass
class LoopTiming:
    """Wake-up lateness, period error, overruns and skipped ticks of a :class:`DeadlineLoop`."""

    overruns: int = 0
    """Ticks that ended past the next deadline."""
    skipped_ticks: int = 0
    """Deadlines passed without a tick."""
    late_starts: int = 0
    """Ticks started at once after an overrun, late by less than :data:`LATE_START_SHARE` of a period."""
    lateness: Histogram = field(default_factory=lambda: Histogram(bin_ns=1_000))
    """Wake-up minus deadline [ns]."""
    period_error: Histogram = field(default_factory=lambda: Histogram(bin_ns=1_000))
    """|wake-up minus the previous wake-up minus the period| [ns]."""
    late_wakeups: int = 0
    """Wake-ups from the sleep later than :data:`LATE_NS` (late starts not included)."""
    late_behind_housekeeping: int = 0
    """... of them, with a :meth:`DeadlineLoop.in_slack` callback running after the deadline."""
    housekeeping: Histogram = field(default_factory=lambda: Histogram(bin_ns=1_000))
    """Wall time of each :meth:`DeadlineLoop.in_slack` callback [ns]."""
    since_ns: int = 0
    """When :meth:`DeadlineLoop.reset` began this window (the loop's clock [ns])."""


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
        self._previous = self.timing  # the window before the last reset
        self._clock = clock
        self._sleep = sleep
        self._slack = threading.Condition(threading.Lock())
        self._ends = 0  # ticks that ended before the next deadline (under _slack)
        self._deadline = 0  # the next tick's deadline once a tick ended (read under _slack)
        self._running = False
        self._housekeeping = [0, 0, 0]  # callbacks running, last start, last end [ns]

    def reset(self, timing: LoopTiming | None = None) -> None:
        """Begin a new timing window now, ``timing`` or a fresh one (one attribute store: safe while
        the loop runs; build ``timing`` beforehand where a stall matters, its histograms take ~1 ms).
        Deadlines the loop missed before this instant stay in the old window."""
        timing = timing if timing is not None else LoopTiming()
        timing.since_ns = self._clock()
        self._previous, self.timing = self.timing, timing

    def run(self, tick: Callable[[], None], stop: threading.Event) -> None:
        """Sleep to each deadline, spin the last ``spin_ns``, call ``tick``; return once ``stop`` is set."""
        with self._slack:
            self._running = True
        try:
            self._run(tick, stop)
        finally:
            with self._slack:
                self._running = False
                self._slack.notify_all()

    def wait_for_slack(self, timeout: float, offset_ns: int = 0) -> bool:
        """Block until ``offset_ns`` into the period of the loop's next tick that ends before the
        following deadline (True), or for at most ``timeout`` s of waiting for one (False; at once if
        the loop is not running).

        A housekeeping callback that waits for this runs in the loop's idle time instead of holding
        the GIL across a deadline; the offset also lets the work that the tick set off (the other
        nodes' answer to the state it published) finish first.
        """
        with self._slack:
            if not self._running:
                return False
            seen = self._ends
            ended = self._slack.wait_for(lambda: self._ends != seen or not self._running, timeout)
            if not (ended and self._running):
                return False
            start = self._deadline - self.period_ns + offset_ns
        wait = start - self._clock()
        if wait > 0:
            self._sleep(wait * 1e-9)
        return True

    def in_slack(self, callback: Callable[[], None], timeout: float, offset_ns: int) -> None:
        """Call ``callback`` after :meth:`wait_for_slack` (or at its timeout), marked as housekeeping
        for :attr:`LoopTiming.late_behind_housekeeping` and timed in :attr:`LoopTiming.housekeeping`."""
        self.wait_for_slack(timeout, offset_ns)
        marks = self._housekeeping
        marks[0] += 1
        marks[1] = self._clock()
        try:
            callback()
        finally:
            marks[2] = self._clock()
            marks[0] -= 1
            self.timing.housekeeping.add(marks[2] - marks[1])

    def _late_wakeup(self, timing: LoopTiming, deadline: int) -> None:
        """Count a late wake-up, and whether housekeeping held the GIL in it (running, or ended after
        the deadline: back-to-back steps hand it on, so when one began does not matter)."""
        timing.late_wakeups += 1
        running, _, ended = self._housekeeping
        if running or ended > deadline:
            timing.late_behind_housekeeping += 1

    def _tick_ended(self, deadline: int) -> None:
        """Wake the :meth:`wait_for_slack` waiters; never blocks (a waiter holding the lock misses one)."""
        if self._slack.acquire(blocking=False):
            try:
                self._deadline = deadline
                self._ends += 1
                self._slack.notify_all()
            finally:
                self._slack.release()

    def _run(self, tick: Callable[[], None], stop: threading.Event) -> None:
        period, spin = self.period_ns, self.spin_ns
        mono, sleep = self._clock, self._sleep
        deadline = mono() + period
        previous_wake = 0
        late_start_ns = int(period * LATE_START_SHARE)
        started_late = False  # this tick was started at once after an overrun
        while not stop.is_set():
            remaining = deadline - mono() - spin
            if remaining > 0:
                sleep(remaining * 1e-9)
            while mono() < deadline:
                pass
            wake = mono()
            timing = self.timing
            timing.lateness.add(wake - deadline)
            if started_late:
                timing.late_starts += 1
            elif wake - deadline > LATE_NS:
                self._late_wakeup(timing, deadline)
            if previous_wake:
                timing.period_error.add(abs(wake - previous_wake - period))
            previous_wake = wake
            tick()
            deadline += period
            now = mono()
            if now >= deadline:
                # Late: resume at the current tick, no catch-up (module docstring). The lockstep twin
                # and the plant backend pause meanwhile (their time falls behind the stamps by the stall).
                passed = (now - deadline) // period  # deadlines passed before the current tick's
                current = deadline + passed * period
                if now - current < late_start_ns and not started_late:
                    self._count_skipped(deadline, passed)  # start the current tick now, late
                    deadline, started_late = current, True
                else:
                    self._count_skipped(deadline, passed + 1)
                    deadline, started_late = current + period, False
            else:
                started_late = False
                self._tick_ended(deadline)

    def _count_skipped(self, deadline: int, missed: int) -> None:
        """Count an overrun that skipped ``missed`` deadlines from ``deadline`` on, in the window each
        deadline fell in (an overrun across a reset counts in both). A window's counts then start
        at its reset, as the driver's rate does: its activation resets the window right after a
        collector pause that stalls the loop."""
        current = self.timing
        if missed == 0:  # the overrunning tick's successor starts late, none skipped
            current.overruns += 1
            return
        before = min(missed, max(0, -((deadline - current.since_ns) // self.period_ns)))
        if before:
            self._previous.overruns += 1
            self._previous.skipped_ticks += before
        if before < missed:
            current.overruns += 1
            current.skipped_ticks += missed - before


class SlackQueue:
    """Housekeeping work for a loop's idle time, run one step per :meth:`step` call.

    An item is a callable (one step) or an iterator whose every ``next()`` is one step (a
    generator function's body between its ``yield``s). The caller, an executor callback, returns
    between steps, so the executor serves its services there instead of waiting out a long piece
    of work (the driver's diagnostics take ~1.3 ms of CPU live, longer than an idle window).
    """

    def __init__(self) -> None:
        self._items: list[tuple[str, Iterator[None] | Callable[[], None]]] = []

    @property
    def pending(self) -> int:
        """Items queued, the one in progress included."""
        return len(self._items)

    def add(self, key: str, item: Iterator[None] | Callable[[], None]) -> bool:
        """Queue ``item`` after the others, unless an item of ``key`` is still queued (False)."""
        if any(k == key for k, _ in self._items):
            return False
        self._items.append((key, item))
        return True

    def step(self, loop: DeadlineLoop, timeout: float, offset_ns: int) -> None:
        """Run the oldest item's next step in ``loop``'s idle time (:meth:`DeadlineLoop.in_slack`)."""
        if self._items:
            loop.in_slack(self._next_step, timeout, offset_ns)

    def _next_step(self) -> None:
        item = self._items[0][1]
        if callable(item):
            self._items.pop(0)
            item()
            return
        try:
            next(item)
        except StopIteration:
            self._items.pop(0)
        except BaseException:
            self._items.pop(0)  # a failed generator is finished: never step it again
            raise
