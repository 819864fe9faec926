"""The driver's deadline loop (:mod:`sea_control.nodes.loop_timing`) on a simulated clock."""

from __future__ import annotations

import threading

import pytest

from sea_control.nodes.loop_timing import DeadlineLoop

MS = 1_000_000


class SimClock:
    """A monotonic clock that only sleeps and ticks move; ``late_ns`` is each wake-up's oversleep."""

    def __init__(self, late_ns: int = 0) -> None:
        self.now = 0
        self.late_ns = late_ns

    def clock(self) -> int:
        self.now += 1  # reading the clock takes time: a spin loop ends
        return self.now

    def sleep(self, seconds: float) -> None:
        self.now += int(seconds * 1e9) + self.late_ns


def run_ticks(loop: DeadlineLoop, clock: SimClock, n: int, stall: dict[int, int]) -> list[int]:
    """Run ``n`` ticks; tick i lasts ``stall.get(i, 0)`` ns. Returns each tick's start time."""
    stop = threading.Event()
    starts: list[int] = []

    def tick() -> None:
        starts.append(clock.now)
        clock.now += stall.get(len(starts) - 1, 0)
        if len(starts) == n:
            stop.set()

    loop.run(tick, stop)
    return starts


def test_ticks_fall_on_absolute_deadlines_so_lateness_does_not_accumulate() -> None:
    clock = SimClock(late_ns=30_000)  # every sleep ends 30 µs late
    loop = DeadlineLoop(MS, clock=clock.clock, sleep=clock.sleep)
    starts = run_ticks(loop, clock, 200, {})
    # A relative loop would drift by 30 µs per tick (6 ms over 200 ticks); this one stays on its grid.
    assert all(abs(s - (i + 1) * MS) < 40_000 for i, s in enumerate(starts)), starts[-3:]
    assert loop.timing.overruns == 0 and loop.timing.skipped_ticks == 0
    assert loop.timing.lateness.n == 200
    assert 29_000 <= loop.timing.lateness.percentile(50) <= 32_000


def test_a_stall_skips_the_missed_ticks_instead_of_catching_up() -> None:
    clock = SimClock()
    loop = DeadlineLoop(MS, clock=clock.clock, sleep=clock.sleep)
    starts = run_ticks(loop, clock, 20, {5: int(4.5 * MS)})  # tick 5 lasts 4.5 periods
    gaps = [b - a for a, b in zip(starts, starts[1:])]
    assert min(gaps) >= MS - 10, f"catch-up burst after the stall: gaps {gaps}"
    assert loop.timing.overruns == 1
    assert loop.timing.skipped_ticks == 4  # deadlines 7..10 passed during the stall; 11 is the next
    assert starts[6] == pytest.approx(11 * MS, abs=10)


def test_spin_wait_wakes_on_the_deadline_though_the_sleep_overshoots() -> None:
    clock = SimClock(late_ns=50_000)
    loop = DeadlineLoop(MS, spin_ns=100_000, clock=clock.clock, sleep=clock.sleep)
    run_ticks(loop, clock, 50, {})
    assert loop.timing.lateness.max_ns < 1_000  # the sleep ends 50 µs before the deadline, the spin the rest


def test_reset_begins_a_new_window() -> None:
    clock = SimClock()
    loop = DeadlineLoop(MS, clock=clock.clock, sleep=clock.sleep)
    run_ticks(loop, clock, 10, {2: 3 * MS})
    assert loop.timing.overruns == 1
    loop.reset()
    assert loop.timing.overruns == 0 and loop.timing.lateness.n == 0


def test_a_non_positive_period_is_refused() -> None:
    with pytest.raises(ValueError, match="period_ns"):
        DeadlineLoop(0)
