"""The twin's lean virtual bus gives each receiver what python-can's ``virtual`` interface gives."""

from __future__ import annotations

import uuid

import can
import pytest

from sea_control.hardware.virtual_bus import LeanVirtualBus, deliver_in_senders_thread, open_bus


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


@pytest.mark.parametrize("takes_original", [True, False], ids=["original", "copy"])
def test_a_synchronous_receiver_gets_the_frame_before_send_returns(takes_original: bool) -> None:
    """The twin (read-only) takes the sender's frame; the socketcand server (it forwards the
    timestamp) gets the virtual interface's copy."""
    channel = f"lean-{uuid.uuid4().hex}"
    sender, receiver = LeanVirtualBus(channel=channel), LeanVirtualBus(channel=channel)
    got: list[can.Message] = []
    deliver_in_senders_thread(receiver, got.append, takes_original=takes_original)
    try:
        msg = can.Message(arbitration_id=0x080, data=b"", is_extended_id=False)
        sender.send(msg)
        assert len(got) == 1, "handled inside send()"
        if takes_original:
            assert got[0] is msg
        else:
            assert got[0] is not msg and got[0].is_rx and got[0].timestamp > 0
    finally:
        sender.shutdown()
        receiver.shutdown()


def test_recv_takes_a_queued_frame_at_once_and_keeps_the_generic_rules() -> None:
    channel = f"lean-{uuid.uuid4().hex}"
    sender, lean = can.Bus(interface="virtual", channel=channel), LeanVirtualBus(channel=channel)
    try:
        assert lean.recv(0.0) is None
        for ident in (0x181, 0x182):
            sender.send(can.Message(arbitration_id=ident, data=b"\x01", is_extended_id=False))
        assert [lean.recv(0.0).arbitration_id, lean.recv(0.0).arbitration_id] == [0x181, 0x182]
        assert lean.recv(0.01) is None  # waited, as python-can's recv
        lean.set_filters([{"can_id": 0x182, "can_mask": 0x7FF}])  # with filters: python-can's loop
        for ident in (0x181, 0x182):
            sender.send(can.Message(arbitration_id=ident, data=b"\x01", is_extended_id=False))
        got = lean.recv(0.1)
        assert got is not None and got.arbitration_id == 0x182
    finally:
        sender.shutdown()
        lean.shutdown()
    with pytest.raises(can.CanOperationError):
        lean.recv(0.0)  # shut down: an error, not a stale frame
