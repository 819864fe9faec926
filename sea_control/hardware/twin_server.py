"""The twin in a process of its own: the simulated drive and encoder served over socketcand.

Inside the driver's process (``backend: twin``) the twin dies with the driver, so
it cannot show what the drive does when the driver is killed. ``sea twin``
runs the same :class:`~sea_control.hardware.twin.SeaTwin` (same plant, load and
``can`` block, taken from the driver's params files) behind a
:class:`~sea_control.hardware.socketcand_server.SocketcandServer` on loopback;
the driver reaches it with ``backend: can``, ``can.interface: socketcand``,
``can.channel: can0`` and ``can.bus_options: host=127.0.0.1,port=PORT,tcp_tune=true``.
The drive's CAN watchdog (``can.drive_can_timeout_s``) then runs on its own clock,
as it does in the firmware, whatever happens to the driver.

The twin is lockstep (one plant period per SYNC), so with the driver gone the
plant stands still: what this shows is the torque the drive applies, not motion.
"""

from __future__ import annotations

import os
import time
from typing import Any, Self

from sea_control.core.plant import SeaPlant

from .can_config import CanBackendConfig
from .socketcand_server import SocketcandServer
from .twin import Running, SeaTwin, TwinFaults

__all__ = ["TwinServer"]


class TwinServer(Running):
    """A :class:`SeaTwin` on a virtual channel, served to other processes as socketcand bus ``bus_name``.

    Parameters
    ----------
    plant, config, faults
        As for :class:`SeaTwin`; ``config`` must use the ``virtual`` interface
        (:func:`~sea_control.hardware.lockstep.twin_config` builds it from the driver's ``can`` block).
    bus_name, host, port
        What clients open and where the server listens (port 0: a free one).
    """

    def __init__(
        self,
        plant: SeaPlant,
        config: CanBackendConfig,
        faults: TwinFaults | None = None,
        bus_name: str = "can0",
        host: str = "127.0.0.1",
        port: int = 0,
    ) -> None:
        # Lockstep, unlike the driver's in-process twin: this process runs at normal priority and
        # gets the driver's frames over TCP, so its receive times carry its own scheduling lag, which
        # wall-time stepping turned into plant jumps (a speed fault within 0.1 s under a simulated
        # 40 % steal). A real drive takes the SYNC on time.
        self.twin = SeaTwin(plant, config, faults, config.drive_can_timeout_s, synchronous=True)
        self.server = SocketcandServer(config.channel, bus_name, host, port)

    def start(self) -> Self:
        """Start the twin, then accept clients."""
        self.twin.start()
        self.server.start()
        return self

    def stop(self) -> None:
        """Close the clients, then stop the twin; idempotent."""
        self.server.stop()
        self.twin.stop()

    def ready(self) -> dict[str, Any]:
        """What a client needs: where to connect and the options line for ``can.bus_options``."""
        host, port = self.server.address
        return {
            "pid": os.getpid(),
            "host": host,
            "port": port,
            "bus": self.server.bus_name,
            "bus_options": f"host={host},port={port},tcp_tune=true",
            "drive_can_timeout_s": self.twin.drive_can_timeout_s,
        }

    def status(self) -> dict[str, Any]:
        """The drive's state now, with wall-clock times (``time.time()``) another process can compare
        (a CiA 402 drive adds its state, heartbeat faults and EMCYs)."""
        twin = self.twin
        cfg = twin.config
        offset = time.time() - time.perf_counter()

        def wall(at: float | None) -> float | None:
            return None if at is None else at + offset

        drive = twin.cia402
        cia402 = (
            {}
            if drive is None
            else {
                "drive_state": drive.state.value,
                "heartbeat_faults": drive.heartbeat_faults,
                "last_heartbeat_wall": wall(drive.last_heartbeat_at),
                "last_fault_wall": wall(drive.last_fault_at),
                "emcys": [f"0x{e.code:04X}" for e in drive.emcys],
            }
        )
        return {
            **cia402,
            "motor_mode": twin.motor_mode,
            "motor_torque": twin.motor_torque,
            "actuator_torque": twin.motor_torque / cfg.transmission,
            "last_command_wall": wall(twin.last_command_at),
            "last_can_timeout_wall": wall(twin.last_can_timeout_at),
            "time": time.time(),
            "twin": {
                **twin.counts,
                "extra_periods": twin.periods.extra,
                "dropped_periods": twin.periods.dropped,
            },
            "server": dict(self.server.counts),
        }
