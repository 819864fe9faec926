"""Plant periods due at each driver tick: a simulated SEA that keeps wall time through driver overruns.

A real actuator moves on while its driver is late: the drive holds the last torque (until its own
timeout) and the load goes on. A simulated one stepped once per tick pauses instead, so through a
driver overrun the state stamps (wall time) run ahead of the plant, and the controller, which counts
the ticks it missed from the stamps, steps its reference model through time the plant never had
(docs/mrac_robustness.md, "Lost ticks and loop overruns"). With a clock, the twin and the plant
backend step the periods of wall time that passed; without one they stay in lockstep, one period per
tick, as the offline simulator and the CAN tests need.
"""

from __future__ import annotations

from typing import Callable

from sea_control.core.config import require

__all__ = ["WallPeriods"]

#: Fraction of a period a tick may come early and still count as the next period (float round-off).
_TOLERANCE = 0.05


class WallPeriods:
    """How many plant periods each tick owes, by a wall clock (or 1 each, in lockstep).

    Parameters
    ----------
    period
        The plant's period [s].
    clock
        Monotonic seconds (``time.monotonic``), or None for lockstep.
    max_periods
        The most periods one tick steps; beyond, plant time is dropped (counted), so a driver
        stopped for seconds does not cost seconds of integration on its first tick back. The
        default, 50 (~0.7 ms of the core plant's 14 µs steps: within one period), is past the
        drives' own 25 ms timeout, after which they apply zero torque anyway.
    """

    def __init__(self, period: float, clock: Callable[[], float] | None, max_periods: int = 50) -> None:
        require(period > 0.0, "period", f"must be > 0, not {period!r}")
        require(max_periods >= 1, "max_periods", f"must be >= 1, not {max_periods!r}")
        self.period = period
        self.clock = clock
        self.max_periods = max_periods
        self.extra = 0
        """Periods stepped beyond one per tick (the driver's overruns, made up)."""
        self.dropped = 0
        """Periods beyond ``max_periods`` that were not stepped."""
        self.reset()

    def reset(self) -> None:
        """Start again: the next tick is the first (no time owed before it)."""
        self._t0: float | None = None
        self._done = 0

    def due(self) -> int:
        """The periods to step at this tick: 1 in lockstep, else the whole periods since the last tick.

        Anchored to the first tick's time, so lateness below one period owes nothing; a tick earlier
        than the anchor implies (the anchor was a late tick) moves the anchor, never below 1.
        """
        if self.clock is None:
            return 1
        now = self.clock()
        if self._t0 is None:
            self._t0, self._done = now, 1
            return 1
        due = int((now - self._t0) / self.period + _TOLERANCE) + 1 - self._done
        if due < 1:
            due = 1
            self._t0 = now - self._done * self.period
        elif due > self.max_periods:
            self.dropped += due - self.max_periods
            due = self.max_periods
            self._t0 = now - (self._done + due - 1) * self.period
        self._done += due
        self.extra += due - 1
        return due
