"""The in-process bus of the twin: python-can's ``virtual`` interface with a cheaper copy per frame.

python-can's :class:`~can.interfaces.virtual.VirtualBus` gives every receiver its own copy of a
sent frame with ``copy.deepcopy``: 10.0 µs a frame against 1.5 µs for building the same
:class:`can.Message` (``bench/bench_can.py``, host ``vm``), and the twin's tick carries four
frames. :class:`LeanVirtualBus` sends exactly as the virtual interface does (the same channels,
timestamps, ``is_rx`` and queue-full error; it talks with plain virtual buses on a channel) but
copies by the constructor. A SocketCAN bus copies in the kernel; this only trims the simulation.
"""

from __future__ import annotations

import queue
import time
from typing import Any

import can
from can.exceptions import CanOperationError
from can.interfaces.virtual import VirtualBus

__all__ = ["LeanVirtualBus", "open_bus"]


class LeanVirtualBus(VirtualBus):
    """A ``virtual`` bus whose :meth:`send` copies each frame with the constructor, not deepcopy."""

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        self._check_if_open()
        timestamp = msg.timestamp if self.preserve_timestamps else time.time()
        all_sent = True
        for bus_queue in self.channel:
            if bus_queue is self.queue and not self.receive_own_messages:
                continue
            copy = can.Message(
                timestamp=timestamp,
                arbitration_id=msg.arbitration_id,
                is_extended_id=msg.is_extended_id,
                is_remote_frame=msg.is_remote_frame,
                is_error_frame=msg.is_error_frame,
                channel=self.channel_id,
                dlc=msg.dlc,
                data=bytearray(msg.data),
                is_fd=msg.is_fd,
                is_rx=bus_queue is not self.queue,
                bitrate_switch=msg.bitrate_switch,
                error_state_indicator=msg.error_state_indicator,
                check=False,  # the sender's Message was checked when it was built
            )
            try:
                bus_queue.put(copy, block=True, timeout=timeout)
            except queue.Full:
                all_sent = False
        if not all_sent:
            raise CanOperationError("Could not send message to one or more recipients")


def open_bus(interface: str, channel: str, bitrate: int, **kwargs: Any) -> can.BusABC:
    """``can.Bus(...)``, with :class:`LeanVirtualBus` for the ``virtual`` interface."""
    if interface == "virtual":
        return LeanVirtualBus(channel=channel, bitrate=bitrate, **kwargs)
    return can.Bus(interface=interface, channel=channel, bitrate=bitrate, **kwargs)
