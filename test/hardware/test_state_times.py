"""The supervisor's command ageing on the monotonic clock (``StateTimes``), across wall-clock steps.

No processes: the ageing is the driver's own arithmetic, run here with a
simulated wall clock that steps while the monotonic clock runs on.
"""

from __future__ import annotations

from sea_control.hardware.supervisor import StateTimes

TICK = 1_000_000  # 1 kHz
WINDOW = 21 * TICK  # watchdog_timeout 20 ms + one tick, as the driver sizes it


def run(
    ticks: int, step_at: int, step_ns: int, times: StateTimes, wall0: int = 1_800_000_000 * 10**9
) -> list[tuple[int, int]]:
    """Publish ``ticks`` states; the wall clock steps by ``step_ns`` at tick ``step_at``. Returns
    (stamp, mono) per tick."""
    out = []
    for k in range(ticks):
        mono = 5 * 10**9 + k * TICK
        stamp = wall0 + k * TICK + (step_ns if k >= step_at else 0)
        times.add(stamp, mono)
        out.append((stamp, mono))
    return out


def test_a_backward_wall_clock_step_does_not_make_a_stale_command_fresh() -> None:
    times = StateTimes(WINDOW)
    ticks = run(100, step_at=95, step_ns=-10 * 10**9, times=times)
    stamp, mono = ticks[90]  # a command answering the state of tick 90, before the step
    now_stamp, now_mono = ticks[-1]
    assert now_stamp - stamp < 0, (
        "by the wall clock the command looks 10 s in the future: 'fresh' to a wall-clock watchdog"
    )
    assert now_mono - times.sampled_at(stamp) == 9 * TICK, "its true age, on the monotonic clock"
    late_stamp, _ = ticks[70]  # answering a state older than the window: forgotten, never applied
    assert times.sampled_at(late_stamp) is None


def test_a_forward_wall_clock_step_does_not_make_a_fresh_command_stale() -> None:
    times = StateTimes(WINDOW)
    ticks = run(100, step_at=98, step_ns=+3600 * 10**9, times=times)
    stamp, _ = ticks[97]
    now_stamp, now_mono = ticks[-1]
    assert now_stamp - stamp > 3600 * 10**9, "by the wall clock an hour old"
    assert now_mono - times.sampled_at(stamp) == 2 * TICK


def test_a_stamp_seen_again_after_a_step_back_is_the_newest_sample() -> None:
    times = StateTimes(WINDOW)
    times.add(1000, 10 * TICK)
    times.add(1000, 11 * TICK)  # the wall clock stepped back onto the same stamp
    assert times.sampled_at(1000) == 11 * TICK
    times.add(2000, 10 * TICK + WINDOW + 1)  # the first entry leaves the window, the second not yet
    assert times.sampled_at(1000) == 11 * TICK
