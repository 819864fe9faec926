"""The driver's deadline loop (:mod:`sea_control.nodes.loop_timing`) on a simulated clock."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator

import pytest

from sea_control.nodes.loop_timing import LATE_NS, DeadlineLoop, LoopTiming, SlackQueue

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


def test_a_tick_ending_less_than_half_a_period_late_is_followed_at_once_not_skipped() -> None:
    # A publish that waits 0.3 ms for the middleware (docs/performance.md): the next tick runs late
    # instead of 2 ms after the last, and the one after it is back on its deadline.
    clock = SimClock()
    loop = DeadlineLoop(MS, clock=clock.clock, sleep=clock.sleep)
    starts = run_ticks(loop, clock, 20, {5: int(1.3 * MS)})  # tick 5 begins at 6 ms, ends at 7.3
    assert (loop.timing.overruns, loop.timing.skipped_ticks, loop.timing.late_starts) == (1, 0, 1)
    assert starts[6] == pytest.approx(7.3 * MS, abs=100)
    assert starts[7] == pytest.approx(8 * MS, abs=10)
    assert len(starts) == 20 and starts[-1] == pytest.approx(20 * MS, abs=10)  # no tick lost
    assert loop.timing.late_wakeups == 0  # a late start is no late wake-up from the sleep
    assert loop.timing.lateness.max_ns == pytest.approx(0.3 * MS, abs=100)


@pytest.mark.parametrize("share", [0.5, 0.7])
def test_a_tick_ending_half_a_period_late_or_more_skips_to_the_next_deadline(share: float) -> None:
    clock = SimClock()
    loop = DeadlineLoop(MS, clock=clock.clock, sleep=clock.sleep)
    starts = run_ticks(loop, clock, 20, {5: int((1 + share) * MS)})
    assert (loop.timing.overruns, loop.timing.skipped_ticks, loop.timing.late_starts) == (1, 1, 0)
    assert starts[6] == pytest.approx(8 * MS, abs=10)


def test_an_overload_still_leaves_idle_time_at_least_every_second_tick() -> None:
    # Every tick lasts 1.2 periods: a late start is never followed by another one.
    clock = SimClock()
    sleeps = [0]

    def sleep(seconds: float) -> None:
        sleeps[0] += 1
        clock.sleep(seconds)

    loop = DeadlineLoop(MS, clock=clock.clock, sleep=sleep)
    stall = {i: int(1.2 * MS) for i in range(40)}
    starts = run_ticks(loop, clock, 40, stall)
    # Pairs: a tick on its deadline, its successor started late, then one deadline skipped.
    timing = loop.timing
    assert (timing.overruns, timing.late_starts, timing.skipped_ticks) == (40, 20, 20)
    assert sleeps[0] >= 20
    gaps = [b - a for a, b in zip(starts, starts[1:])]
    assert min(gaps) >= int(1.2 * MS), f"a tick began before the last one ended: {gaps}"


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
    built = LoopTiming()  # the driver builds the window's histograms before it enables the drive
    loop.reset(built)
    assert loop.timing is built


def test_ticks_skipped_before_a_reset_stay_in_the_old_window() -> None:
    # The driver's activation resets the window right after its collector pause stalled the loop;
    # the new window's counts, like its rate, start at the reset.
    clock = SimClock()
    loop = DeadlineLoop(MS, clock=clock.clock, sleep=clock.sleep)
    old, new = loop.timing, LoopTiming()
    stop = threading.Event()
    ticks = [0]

    def tick() -> None:
        ticks[0] += 1
        if ticks[0] == 6:  # begins at 6 ms, lasts 4.5: deadlines 7..10 pass, the reset at 8.5 ms
            clock.now += 5 * MS // 2
            loop.reset(new)
            clock.now += 2 * MS
        if ticks[0] == 20:
            stop.set()

    loop.run(tick, stop)
    assert (old.overruns, old.skipped_ticks) == (1, 2)  # deadlines 7 and 8
    assert (new.overruns, new.skipped_ticks) == (1, 2)  # 9 and 10
    assert new.lateness.n == 14 and new.since_ns == pytest.approx(8.5 * MS, abs=100)


def start_loop(
    loop: DeadlineLoop, clock: SimClock, overruns: int
) -> tuple[threading.Thread, threading.Event, list[int]]:
    """Run ``loop`` in a thread until the returned event is set: its first ``overruns`` ticks last 1.5
    periods, the rest end at once; each tick also takes 1 ms of real time so that other threads run.
    The list counts [ticks, on-time ticks begun]."""
    stop, started, counts = threading.Event(), threading.Event(), [0, 0]

    def tick() -> None:
        counts[0] += 1
        if counts[0] <= overruns:
            clock.now += 3 * MS // 2
        else:
            counts[1] += 1
        started.set()
        time.sleep(0.001)

    thread = threading.Thread(target=loop.run, args=(tick, stop))
    thread.start()
    assert started.wait(10)
    return thread, stop, counts


def test_a_slack_waiter_wakes_after_a_tick_that_ended_on_time_not_after_an_overrun() -> None:
    clock = SimClock()
    loop = DeadlineLoop(MS, clock=clock.clock, sleep=clock.sleep)
    assert not loop.wait_for_slack(10.0)  # not running: at once
    thread, stop, counts = start_loop(loop, clock, overruns=200)
    try:
        assert loop.wait_for_slack(10.0)
        assert counts[1] >= 1, f"woken after {counts[0]} ticks, all of them overruns"
    finally:
        stop.set()
        thread.join(10)
    assert not loop.wait_for_slack(10.0)


def test_a_slack_waiter_starts_at_its_offset_into_the_period() -> None:
    """The loop is held in its sleep after the first tick until the waiter has returned, so the sim
    clock moves only by the waiter's own sleep meanwhile."""
    clock = SimClock()
    starts: list[int] = []
    returned = threading.Event()
    loop_thread: list[int] = []

    def sleep(seconds: float) -> None:
        if starts and threading.get_ident() in loop_thread:
            returned.wait(10)
        clock.sleep(seconds)

    loop = DeadlineLoop(MS, clock=clock.clock, sleep=sleep)
    stop, entered = threading.Event(), threading.Event()

    def tick() -> None:
        if not starts:
            entered.set()
            time.sleep(0.05)  # let the waiter begin to wait for this tick's end
        starts.append(clock.now)

    def run() -> None:
        loop_thread.append(threading.get_ident())
        loop.run(tick, stop)

    thread = threading.Thread(target=run)
    thread.start()
    try:
        assert entered.wait(10)
        assert loop.wait_for_slack(30.0, offset_ns=MS // 2)
        into_period = clock.now - starts[-1]
        assert MS // 2 - 1_000 <= into_period < MS, into_period
    finally:
        returned.set()
        stop.set()
        thread.join(10)


def test_a_slack_queue_runs_one_step_per_call_each_in_its_own_idle_window() -> None:
    clock = SimClock()
    loop = DeadlineLoop(MS, clock=clock.clock, sleep=clock.sleep)
    seen: list[tuple[str, int]] = []
    thread, stop, ticks = start_loop(loop, clock, overruns=0)  # ticks[0]: ticks so far

    def steps() -> Iterator[None]:
        for _ in range(2):
            seen.append(("gen", ticks[0]))
            yield
        seen.append(("gen", ticks[0]))  # the last step ends the generator

    queue = SlackQueue()
    assert queue.add("gen", steps()) and queue.add("once", lambda: seen.append(("once", ticks[0])))
    assert not queue.add("gen", steps()), "one item of a key at a time"
    try:
        calls = 0
        while queue.pending:
            queue.step(loop, 10.0, 0)
            calls += 1
    finally:
        stop.set()
        thread.join(10)
    assert calls == 4 and [name for name, _ in seen] == ["gen", "gen", "gen", "once"]
    at = [t for _, t in seen]
    assert all(a < b for a, b in zip(at, at[1:])), f"ticks before each step: {at}"
    assert loop.timing.housekeeping.n == 4


def test_a_failing_step_leaves_the_queue() -> None:
    loop = DeadlineLoop(MS)  # not running: a step runs at once

    def failing() -> Iterator[None]:
        yield
        raise RuntimeError("a step failed")

    queue = SlackQueue()
    queue.add("failing", failing())
    queue.step(loop, 1.0, 0)
    with pytest.raises(RuntimeError, match="a step failed"):
        queue.step(loop, 1.0, 0)
    assert queue.pending == 0
    assert queue.add("failing", failing())


def test_stopping_the_loop_releases_a_slack_waiter() -> None:
    clock = SimClock()
    loop = DeadlineLoop(MS, clock=clock.clock, sleep=clock.sleep)
    thread, stop, counts = start_loop(loop, clock, overruns=10**9)  # never any idle time
    result: list[bool] = []
    waiter = threading.Thread(target=lambda: result.append(loop.wait_for_slack(60.0)))
    waiter.start()
    time.sleep(0.05)
    stop.set()
    thread.join(10)
    waiter.join(10)
    assert result == [False] and counts[1] == 0


def test_late_wake_ups_are_counted_and_those_behind_housekeeping_told_apart() -> None:
    """Sleeps 0-4 end on time; 5-11 oversleep past LATE_NS; in 7-9 a housekeeping callback runs
    meanwhile, from before the deadline until after it (as one holding the GIL would), in 10-11
    one begins and ends after the deadline (the second of two back-to-back steps)."""
    clock = SimClock()
    loop: DeadlineLoop
    sleeps = [0]

    def sleep(seconds: float) -> None:
        i = sleeps[0]
        sleeps[0] += 1

        def oversleep() -> None:
            clock.sleep(seconds)
            if i >= 5:
                clock.now += LATE_NS + 100_000

        if 7 <= i <= 9:
            loop.in_slack(oversleep, 0.0, 0)  # the loop is not idle to its waiters: runs at once
        else:
            oversleep()
            if i >= 10:
                loop.in_slack(lambda: None, 0.0, 0)

    loop = DeadlineLoop(MS, clock=clock.clock, sleep=sleep)
    run_ticks(loop, clock, 12, {})
    assert (loop.timing.late_wakeups, loop.timing.late_behind_housekeeping) == (7, 5)
    assert loop.timing.housekeeping.n == 5
    assert loop.timing.housekeeping.percentile(50) > LATE_NS + 100_000  # 7-9 ran past the deadline by that


def test_a_non_positive_period_is_refused() -> None:
    with pytest.raises(ValueError, match="period_ns"):
        DeadlineLoop(0)
