"""The twin's lean virtual bus gives each receiver what python-can's ``virtual`` interface gives."""

from __future__ import annotations

import uuid

import can
import pytest

from sea_control.hardware.virtual_bus import LeanVirtualBus, open_bus


def _pair(lean_sender: bool) -> tuple[can.BusABC, can.BusABC, can.BusABC]:
    channel = f"lean-{uuid.uuid4().hex}"
    sender = LeanVirtualBus(channel=channel) if lean_sender else can.Bus(interface="virtual", channel=channel)
    return sender, can.Bus(interface="virtual", channel=channel), LeanVirtualBus(channel=channel)


@pytest.mark.parametrize("lean_sender", [True, False], ids=["lean", "python-can"])
def test_every_receiver_gets_an_independent_copy_with_the_virtual_interfaces_fields(
    lean_sender: bool,
) -> None:
    sender, plain, lean = _pair(lean_sender)
    try:
        msg = can.Message(arbitration_id=0x181, data=b"\x01\x02\x03", is_extended_id=False)
        sender.send(msg)
        got = [plain.recv(1.0), lean.recv(1.0)]
        msg.data[0] = 0xFF  # the sender reuses its message: no receiver may see that
        for g in got:
            assert g is not None and g is not msg
            assert (g.arbitration_id, bytes(g.data), g.dlc, g.is_extended_id) == (
                0x181,
                b"\x01\x02\x03",
                3,
                False,
            )
            assert g.is_rx and g.channel == sender.channel_id and g.timestamp > 0
        assert got[0].data is not got[1].data
        assert sender.recv(0.0) is None  # not its own, as the virtual interface
    finally:
        for b in (sender, plain, lean):
            b.shutdown()


def test_open_bus_builds_the_lean_bus_for_virtual_only() -> None:
    bus = open_bus("virtual", f"lean-{uuid.uuid4().hex}", 1_000_000)
    try:
        assert isinstance(bus, LeanVirtualBus)
    finally:
        bus.shutdown()
    with pytest.raises((can.CanError, ImportError, OSError, ValueError)):
        open_bus("no_such_interface", "x", 1_000_000)
