"""The device backend the driver's 1 kHz loop talks to: one abstract class, two implementations.

The lifecycle maps one to one onto the driver node's transitions::

    closed --open()--> open --enable()--> enabled
       ^                 ^  <--disable()--   |
       |                 |  <--emergency_stop()
       +----close()------+------close()-------+
    any --fault--> faulted --close()--> closed

``exchange(tau)`` is one tick in every state but *closed* and *faulted*: it
commands ``tau`` when *enabled* and zero torque otherwise, and returns that
tick's :class:`~sea_control.core.types.SeaState`. A fault (a device silent for
N ticks, bus-off, an implausible encoder) is raised from ``exchange()`` as a
:class:`~sea_control.hardware.errors.BackendFault` after the backend has
already commanded zero torque and left motor mode; it stays latched (every
later ``exchange()`` raises it again) until ``close()``, and ``open()`` then
starts afresh. ``health()`` is a flat dict of counters for diagnostics.

Implementations: :class:`~sea_control.hardware.plant_backend.PlantBackend` (the
core plant called directly) and :class:`~sea_control.hardware.can_backend.CanBackend`
(real frames over python-can, against hardware or the twin).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from enum import Enum
from types import TracebackType
from typing import Self

from sea_control.core.types import SeaState

from .errors import BackendError

__all__ = ["Lifecycle", "Health", "Backend"]

Health = dict[str, float | int | str]
"""Flat diagnostics: name -> number or short text."""


class Lifecycle(Enum):
    """Where a backend is in its lifecycle (see the module docstring)."""

    CLOSED = "closed"
    OPEN = "open"
    ENABLED = "enabled"
    FAULTED = "faulted"


class Backend(ABC):
    """Abstract device backend: configure, activate, tick, deactivate, clean up.

    Subclasses implement ``open``, ``enable``, ``disable``, ``emergency_stop``, ``close``,
    ``exchange`` and ``health``; this class keeps the lifecycle state, and ``_require``
    refuses calls that make no sense in it, with a hint.
    """

    def __init__(self) -> None:
        self._lifecycle = Lifecycle.CLOSED

    @property
    def lifecycle(self) -> Lifecycle:
        """Current lifecycle state."""
        return self._lifecycle

    @property
    def velocity_pinned(self) -> bool:
        """The last sample's velocity sat at the edge the device can report (the true speed is unknown)."""
        return False

    def _require(self, *allowed: Lifecycle, action: str) -> None:
        """Raise :class:`BackendError` with a hint unless the lifecycle is one of ``allowed``."""
        if self._lifecycle in allowed:
            return
        if self._lifecycle is Lifecycle.FAULTED:
            raise BackendError(
                f"{action}() while faulted",
                "the backend faulted (see health()); close() then open() to recover",
            )
        wanted = " or ".join(s.value for s in allowed)
        raise BackendError(
            f"{action}() while {self._lifecycle.value}",
            f"{action}() needs the backend {wanted}; follow open() -> enable() -> disable() -> close()",
        )

    # ----------------------------------------------------------------- lifecycle
    @abstractmethod
    def open(self) -> None:
        """Open the bus and check that every device answers (the driver's configure).

        Raises
        ------
        BusOpenError
            If the bus cannot be opened.
        DeviceTimeout
            If a device does not answer; the message names it.
        """

    @abstractmethod
    def enable(self) -> None:
        """Enter motor mode at zero torque (the driver's activate)."""

    @abstractmethod
    def disable(self) -> None:
        """Command zero torque, then exit motor mode (the driver's deactivate); a no-op when faulted."""

    @abstractmethod
    def emergency_stop(self) -> None:
        """Exit motor mode at once, without waiting for any answer; the backend stays open."""

    @abstractmethod
    def close(self) -> None:
        """Leave the motor at zero torque outside motor mode and release the bus; idempotent."""

    # ----------------------------------------------------------------- the tick
    @abstractmethod
    def exchange(self, tau: float) -> SeaState:
        """One tick: command ``tau`` (zero unless enabled), collect the replies, return the sample.

        Raises
        ------
        BackendFault
            When the tick ends in a fault (zero torque and exit were sent first).
        BackendError
            When called while closed.
        """

    @abstractmethod
    def health(self) -> Health:
        """Counters and states for diagnostics (cheap; call at 1-10 Hz)."""

    # ----------------------------------------------------------------- context manager
    def __enter__(self) -> Self:
        self.open()
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()
