"""The simulated SEA keeps wall time through driver overruns: WallPeriods, the twin, the plant backend."""

from __future__ import annotations

import pytest

from sea_control.core.config import ConfigError
from sea_control.core.plant import SeaPlant
from sea_control.hardware.plant_backend import PlantBackend
from sea_control.hardware.wall_periods import WallPeriods
from twin_rig import PARAMS, build_rig

DT = 1e-3


class Clock:
    """A settable monotonic clock [s]."""

    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def test_lockstep_without_a_clock_owes_one_period_per_tick() -> None:
    periods = WallPeriods(DT, None)
    assert [periods.due() for _ in range(5)] == [1] * 5
    assert periods.extra == periods.dropped == 0


def test_on_time_and_late_ticks_owe_one_period_and_an_overrun_owes_the_skipped_ones() -> None:
    clock = Clock()
    periods = WallPeriods(DT, clock)
    due = []
    for at_ms in (0.0, 1.0, 2.4, 3.0, 4.95, 5.0, 9.3, 10.0):  # late by 0.4 and 0.95; 3 ticks skipped
        clock.now = 100.0 + at_ms * 1e-3
        due.append(periods.due())
    assert due == [1, 1, 1, 1, 1, 1, 4, 1]
    assert periods.extra == 3


def test_a_late_first_tick_moves_the_anchor_rather_than_owing_nothing_later() -> None:
    clock = Clock()
    periods = WallPeriods(DT, clock)
    due = []
    for at_ms in (0.7, 1.0, 2.0, 3.0, 6.0):  # the first tick 0.7 ms late, then on the grid
        clock.now = 100.0 + at_ms * 1e-3
        due.append(periods.due())
    assert due == [1, 1, 1, 1, 3]


def test_a_long_stop_is_capped_and_counted_then_time_runs_on_from_there() -> None:
    clock = Clock()
    periods = WallPeriods(DT, clock, max_periods=10)
    periods.due()
    clock.now += 2.0  # the driver stopped for 2 s
    assert periods.due() == 10
    assert periods.dropped == 1990
    clock.now += DT
    assert periods.due() == 1
    periods.reset()
    clock.now += 5.0
    assert periods.due() == 1  # after a reset no time is owed


@pytest.mark.parametrize("kwargs", [{"period": 0.0}, {"period": DT, "max_periods": 0}])
def test_bad_arguments_are_refused(kwargs: dict) -> None:
    with pytest.raises(ConfigError):
        WallPeriods(clock=None, **kwargs)  # type: ignore[arg-type]


def test_the_twin_steps_the_skipped_periods_under_the_held_torque() -> None:
    """Ticks at 0, 1, 2 ms, then at 6 ms: the plant is 7 periods on, the last 4 under one torque.

    A SYNC steps the torque in force since the previous one: none at the first, then the command
    (the MIT drive's error feedback dithers it by a code from tick to tick, so it is read off the plant).
    """
    clock = Clock()
    rig = build_rig(clock=clock)
    stepped: list[float] = []
    step = rig.twin.plant.step
    rig.twin.plant.step = lambda tau: (stepped.append(tau), step(tau))[1]  # type: ignore[method-assign]
    try:
        rig.backend.open()
        rig.backend.enable()
        stepped.clear()
        for at_ms in (0.0, 1.0, 2.0, 6.0):
            clock.now = 100.0 + at_ms * 1e-3
            rig.backend.exchange(2.0)
    finally:
        rig.backend.close()
        rig.twin.stop()
    assert rig.twin.periods.extra == 3
    assert len(stepped) == 7 and abs(stepped[0]) < 0.01  # the MIT wire has no exact zero
    assert stepped[3:] == [stepped[3]] * 4 and stepped[3] == pytest.approx(
        2.0 / rig.config.transmission, rel=0.01
    )


def test_the_plant_backend_steps_the_skipped_periods_under_the_previous_torque() -> None:
    clock = Clock()
    backend = PlantBackend(SeaPlant(PARAMS, None, DT), clock=clock)
    backend.open()
    backend.enable()
    reference = SeaPlant(PARAMS, None, DT)
    for at_ms, tau, steps in ((0.0, 1.0, [1.0]), (1.0, 2.0, [2.0]), (5.0, 3.0, [2.0, 2.0, 2.0, 3.0])):
        clock.now = 100.0 + at_ms * 1e-3
        state = backend.exchange(tau)
        for u in steps:
            reference.step(u)
        assert state == reference.measure()
    assert backend.health()["extra_periods"] == 3
