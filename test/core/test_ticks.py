"""``TickCounter``: driver ticks from jittered stamps, against the rounding it replaced."""

from __future__ import annotations

import random

import pytest

from sea_control.core.ticks import TickCounter

DT = 1_000_000  # 1 kHz [ns]


def counts(stamps: list[int]) -> list[int]:
    counter = TickCounter(DT)
    return [counter.ticks(b - a) for a, b in zip(stamps, stamps[1:])]


def rounded(stamps: list[int]) -> list[int]:
    """What the node counted before: the stamps' difference rounded to periods."""
    return [max(1, round((b - a) / DT)) for a, b in zip(stamps, stamps[1:])]


def test_a_late_tick_is_not_a_lost_one() -> None:
    stamps = [k * DT + 20_000 for k in range(6)]
    stamps[3] += 600_000  # woke 0.62 ms after its deadline
    assert rounded(stamps) == [1, 1, 2, 1, 1]  # the phantom loss (and a sample counted 1 it is not)
    assert counts(stamps) == [1, 1, 1, 1, 1]


@pytest.mark.parametrize("late_before", [0, 600_000, 850_000])
def test_lost_ticks_are_counted_next_to_a_late_one(late_before: int) -> None:
    ticks = [0, 1, 2, 4, 5, 8, 9]  # tick 3 lost, then 6 and 7
    stamps = [k * DT + 20_000 for k in ticks]
    stamps[2] += late_before  # the tick before the first loss was late
    assert counts(stamps) == [1, 1, 2, 1, 3, 1]


def test_the_count_follows_the_driver_grid_after_an_overrun() -> None:
    """An overrun restarts the driver's deadlines at the late tick: the grid moves by 0.35 ms."""
    stamps = [k * DT + 20_000 for k in range(10)]
    shifted = [stamps[-1] + DT + 1_350_000 + k * DT for k in range(300)]  # one deadline skipped
    stamps += shifted
    stamps[-1] += 650_000  # a late tick on the new grid, 0.3 s on
    got = counts(stamps)
    assert got[9] == 2  # the skipped deadline
    assert got[10:] == [1] * (len(got) - 10)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_random_lateness_and_losses_sum_to_the_ticks_that_passed(seed: int) -> None:
    """Lateness mostly ~20 us, 1 % of ticks 0.3-0.85 ms late, 5 % of states lost."""
    rng = random.Random(seed)
    ticks = [k for k in range(20_000) if k == 0 or rng.random() > 0.05]
    stamps = [
        k * DT + (rng.randint(300_000, 850_000) if rng.random() < 0.01 else rng.randint(12_000, 60_000))
        for k in ticks
    ]
    assert counts(stamps) == [b - a for a, b in zip(ticks, ticks[1:])]
    assert rounded(stamps) != [b - a for a, b in zip(ticks, ticks[1:])]  # the rounding miscounted


def test_dt_must_be_positive() -> None:
    with pytest.raises(ValueError, match="dt_ns"):
        TickCounter(0)
