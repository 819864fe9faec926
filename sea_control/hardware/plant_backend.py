"""The core plant as a backend: no bus, no frames, a few µs per tick.

For offline speed and as the reference the CAN path is checked against. Its
tick is ``plant.step(tau); plant.measure()``: the sample returned already
reflects ``tau``. The CAN path samples the devices before the new command
takes effect (as real hardware does), so it lags this backend by one tick; see
:mod:`~sea_control.hardware.twin`.
"""

from __future__ import annotations

from typing import Callable

from sea_control.core.plant import SeaPlant
from sea_control.core.types import SeaState

from .backend import Backend, Health, Lifecycle
from .errors import BackendError
from .wall_periods import WallPeriods

__all__ = ["PlantBackend"]


class PlantBackend(Backend):
    """Backend over a :class:`~sea_control.core.plant.SeaPlant`, with the CAN backend's lifecycle.

    Not enabled, the plant gets zero torque, like a drive outside motor mode.

    Parameters
    ----------
    plant
        The simulated SEA and its load; stepped once per :meth:`exchange`, or by ``clock``.
    clock
        Monotonic seconds: an exchange also steps the periods of wall time the driver skipped,
        under the torque of the previous one
        (:class:`~sea_control.hardware.wall_periods.WallPeriods`). None (default): lockstep.
    """

    def __init__(self, plant: SeaPlant, clock: Callable[[], float] | None = None) -> None:
        super().__init__()
        self.plant = plant
        self._ticks = 0
        self._emergency_stops = 0
        self._periods = WallPeriods(plant.dt, clock)
        self._applied = 0.0

    def open(self) -> None:
        """Mark the plant as connected (nothing can fail)."""
        self._require(Lifecycle.CLOSED, action="open")
        self._periods.reset()
        self._applied = 0.0
        self._lifecycle = Lifecycle.OPEN

    def enable(self) -> None:
        """Let :meth:`exchange` apply its torque."""
        self._require(Lifecycle.OPEN, Lifecycle.ENABLED, action="enable")
        self._lifecycle = Lifecycle.ENABLED

    def disable(self) -> None:
        """Back to zero torque."""
        self._require(Lifecycle.OPEN, Lifecycle.ENABLED, action="disable")
        self._lifecycle = Lifecycle.OPEN

    def emergency_stop(self) -> None:
        """Zero torque from the next tick on."""
        self._emergency_stops += 1
        if self._lifecycle is Lifecycle.ENABLED:
            self._lifecycle = Lifecycle.OPEN

    def close(self) -> None:
        """Disconnect; idempotent."""
        self._lifecycle = Lifecycle.CLOSED

    def exchange(self, tau: float) -> SeaState:
        """Step the plant one period under ``tau`` (zero unless enabled) and sample it."""
        if self._lifecycle is Lifecycle.CLOSED:
            raise BackendError("exchange() while closed", "call open() first")
        for _ in range(self._periods.due() - 1):  # periods the driver skipped: the torque held
            self.plant.step(self._applied)
        self._applied = tau if self._lifecycle is Lifecycle.ENABLED else 0.0
        self.plant.step(self._applied)
        self._ticks += 1
        return self.plant.measure()

    def health(self) -> Health:
        """Tick count and state; a plant has nothing else to report."""
        return {
            "backend": "plant",
            "lifecycle": self._lifecycle.value,
            "ticks": self._ticks,
            "emergency_stops": self._emergency_stops,
            "extra_periods": self._periods.extra,
            "dropped_periods": self._periods.dropped,
        }
