"""What a simulated device must do on the twin's bus: one abstract class, one device per protocol.

:class:`~sea_control.hardware.twin.SeaTwin` owns the plant, the bus and its thread, the fault
injection and the scheduled bus events, and routes each received frame to its devices; a
:class:`TwinDevice` owns its protocol: which frames are its own, what it answers and when. The
twin side of the adapters of :mod:`~sea_control.hardware.drive` and
:mod:`~sea_control.hardware.encoder`. Devices: :class:`~sea_control.hardware.twin_mit.MitTwinDrive`,
:class:`~sea_control.hardware.twin_cia402.Cia402TwinDrive` (drives) and
:class:`~sea_control.hardware.twin_cia406.Cia406TwinEncoder`.

A device sends through the functions the twin gives it: ``reply`` (a PDO or state reply, through
the injected faults: drop, delay, corrupt, silent) and, if it needs one, ``transmit`` (at once,
unless the device is injected silent: SDO answers, heartbeats, EMCYs).
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import can

__all__ = ["TwinDevice", "TwinDrive"]


class TwinDevice(ABC):
    """A simulated device on the twin's bus, as :class:`~sea_control.hardware.twin.SeaTwin` runs it."""

    @abstractmethod
    def handle(self, ident: int, data: bytes) -> bool:
        """Take one received data frame other than SYNC; False if it is not the device's.

        The twin offers an NMT frame to every device (node 0 addresses them all) and any other frame
        to each device in turn until one takes it.
        """

    @abstractmethod
    def on_sync(self) -> None:
        """A SYNC, after the plant stepped one period under the torque in force: the synchronous answers."""

    def service(self, now: float) -> None:  # noqa: B027 -- a device without time-driven work
        """Time-driven work at ``now`` (``time.perf_counter()``): a watchdog, heartbeats; none by default."""

    @abstractmethod
    def misaddressed(self, msg: can.Message) -> can.Message:
        """``msg`` as if sent from an id nobody expects (the ``unknown_id`` corruption of a reply)."""


class TwinDrive(TwinDevice):
    """A simulated drive: a device that applies a torque to the plant."""

    @property
    @abstractmethod
    def torque(self) -> float:
        """Motor torque the drive applies now [N·m]."""

    def inject_fault(self) -> None:  # noqa: B027 -- a drive without a fault of its own
        """Fault by itself now (``TwinFaults.drive_fault_at``), before the SYNC's answers; none by default."""
