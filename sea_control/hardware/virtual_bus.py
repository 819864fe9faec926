"""The in-process bus of the twin: python-can's ``virtual`` interface, cheaper per frame.

python-can's :class:`~can.interfaces.virtual.VirtualBus` gives every receiver its own copy of a
sent frame with ``copy.deepcopy``: 10.0 µs a frame against 1.5 µs for building the same
:class:`can.Message` (``bench/bench_can.py``, host ``vm``), and the twin's tick carries four
frames. :class:`LeanVirtualBus` sends exactly as the virtual interface does (the same channels,
timestamps, ``is_rx`` and queue-full error; it talks with plain virtual buses on a channel) but
copies by the constructor, and its :meth:`~LeanVirtualBus.recv` takes a frame already queued
without python-can's generic receive loop. A synchronous receiver
(:func:`deliver_in_senders_thread`) handles each frame in the sender's thread, before ``send()``
returns; one that only reads it (the twin) may take the sender's frame itself, uncopied. A
SocketCAN bus copies in the kernel; all of this only trims the simulation.
"""

from __future__ import annotations

import queue
import time
from typing import Any, Callable

import can
from can.exceptions import CanOperationError
from can.interfaces.virtual import VirtualBus

__all__ = ["LeanVirtualBus", "SenderThreadInbox", "deliver_in_senders_thread", "open_bus"]


class SenderThreadInbox(queue.Queue):  # type: ignore[type-arg]
    """A receive queue that hands each frame to ``handler`` at once instead of storing it.

    ``takes_original``: the handler only reads the frame during the call, so a
    :class:`LeanVirtualBus` passes it the sender's frame (its ``timestamp``, ``channel`` and
    ``is_rx`` are then the sender's) instead of a copy.
    """

    def __init__(self, handler: Callable[[can.Message], None], takes_original: bool = False) -> None:
        super().__init__()
        self._handler = handler
        self.takes_original = takes_original

    def put(self, item: can.Message, block: bool = True, timeout: float | None = None) -> None:
        self._handler(item)


def deliver_in_senders_thread(
    bus: can.BusABC, handler: Callable[[can.Message], None], takes_original: bool = False
) -> None:
    """Make a python-can virtual bus deliver every frame sent on its channel to ``handler``, synchronously.

    The virtual interface sends by putting a copy into each other bus's queue
    in its channel's list; swapping this bus's queue for a :class:`SenderThreadInbox`
    turns that put into a call. ``bus.shutdown()`` still removes it.
    """
    if not isinstance(bus, VirtualBus):
        raise TypeError(f"a synchronous twin needs a python-can VirtualBus, got {type(bus).__name__}")
    inbox = SenderThreadInbox(handler, takes_original)
    channel = bus.channel
    channel[channel.index(bus.queue)] = inbox
    bus.queue = inbox


class LeanVirtualBus(VirtualBus):
    """A ``virtual`` bus whose :meth:`send` copies each frame with the constructor, not deepcopy."""

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        self._check_if_open()
        timestamp = msg.timestamp if self.preserve_timestamps else time.time()
        all_sent = True
        for bus_queue in self.channel:
            if bus_queue is self.queue and not self.receive_own_messages:
                continue
            if isinstance(bus_queue, SenderThreadInbox) and bus_queue.takes_original:
                bus_queue.put(msg)  # read during the call, before this send returns: no copy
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

    def recv(self, timeout: float | None = None) -> can.Message | None:
        """As :meth:`can.BusABC.recv`; without filters, a frame already queued (or none, at
        ``timeout`` 0) is answered at once, skipping the generic loop and its per-frame log call."""
        if self._filters is None:
            self._check_if_open()
            inbox = self.queue
            if inbox.queue:  # the deque under the Queue: a hint, get_nowait decides
                try:
                    return inbox.get_nowait()
                except queue.Empty:
                    pass
            if timeout == 0.0:
                return None
        return super().recv(timeout)


def open_bus(interface: str, channel: str, bitrate: int, **kwargs: Any) -> can.BusABC:
    """``can.Bus(...)``, with :class:`LeanVirtualBus` for the ``virtual`` interface."""
    if interface == "virtual":
        return LeanVirtualBus(channel=channel, bitrate=bitrate, **kwargs)
    return can.Bus(interface=interface, channel=channel, bitrate=bitrate, **kwargs)
