"""The SDO session's client takes the answer to its own request, not a stale one still on the bus."""

from __future__ import annotations

import threading
import uuid
from collections.abc import Iterator

import can
import pytest

from sea_control.hardware.canopen_sdo import is_answer_to, sdo_session, serve_sdo, twin_local_node
from sea_control.hardware.cia402_drive import Cia402Config, Cia402Drive, default_eds
from sea_control.hardware.errors import BackendError, DeviceTimeout
from sea_control.hardware.virtual_bus import open_bus

NODE = 3
STALE_QUICK_STOP_ANSWER = bytes([0x60, 0x40, 0x60, 0x00, 0, 0, 0, 0])
"""The drive's answer to a 6040h:00 download, the backend's fire-and-forget quick stop."""


class StaleFirstServer:
    """A drive's SDO server that sends ``stale`` answers before the real one, as a late answer to an
    earlier request arrives just after the next request went out.
    """

    def __init__(self, channel: str, stale: int) -> None:
        self.bus = can.Bus(interface="virtual", channel=channel)
        self.node = twin_local_node(NODE, default_eds(), self.bus.send)
        self.stale = stale
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            msg = self.bus.recv(0.01)
            if msg is None or msg.arbitration_id != 0x600 + NODE:
                continue
            for _ in range(self.stale):
                self.bus.send(
                    can.Message(
                        arbitration_id=0x580 + NODE, data=STALE_QUICK_STOP_ANSWER, is_extended_id=False
                    )
                )
            serve_sdo(self.node, bytes(msg.data))

    def close(self) -> None:
        self._stop.set()
        self._thread.join(2.0)
        self.bus.shutdown()


@pytest.fixture
def channel() -> Iterator[str]:
    yield f"test-{uuid.uuid4().hex}"


def session(bus: can.BusABC):  # type: ignore[no-untyped-def]
    return sdo_session(bus, NODE, default_eds(), 0.5, "drive", "check the drive", "compare the EDS")


@pytest.mark.parametrize("stale", [1, 2])
def test_stale_answers_before_each_real_one_are_dropped_and_counted(channel: str, stale: int) -> None:
    server = StaleFirstServer(channel, stale)
    bus = open_bus("virtual", channel, 1_000_000)
    try:
        with session(bus) as node:
            device_type = node.sdo[0x1000].raw  # an upload
            node.sdo[0x6060].raw = 10  # a download: a stale download answer has another index
            assert node.sdo[0x6060].raw == 10
            assert device_type == server.node.sdo[0x1000].raw
            assert server.node.sdo[0x6060].raw == 10
            assert node.network.stale == 3 * stale
    finally:
        bus.shutdown()
        server.close()


def test_a_silent_drive_still_times_out_with_the_hint(channel: str) -> None:
    bus = open_bus("virtual", channel, 1_000_000)
    try:
        with pytest.raises(DeviceTimeout, match="check the drive"):
            with session(bus) as node:
                assert node.sdo[0x1000].raw is None
    finally:
        bus.shutdown()


@pytest.mark.parametrize(
    ("request_", "response", "answers"),
    [
        ("40 00 10 00", "43 00 10 00", True),  # upload 1000h:00, expedited answer
        ("40 00 10 00", "60 40 60 00", False),  # an answer to a 6040h download
        ("40 00 10 00", "43 00 10 01", False),  # another subindex
        ("40 00 10 00", "80 00 10 00", True),  # aborted, for this object
        ("40 00 10 00", "80 40 60 00", False),  # aborted, for another
        ("2f 60 60 00", "60 60 60 00", True),  # download 6060h:00
        ("2f 60 60 00", "60 40 60 00", False),
        ("2f 60 60 00", "43 60 60 00", False),  # an upload answer for the same object
        ("60 00 00 00", "00 41 42 43", True),  # an upload segment: no multiplexer to check
    ],
)
def test_an_initiate_is_answered_only_for_its_own_multiplexer(
    request_: str, response: str, answers: bool
) -> None:
    pad = bytes(4)
    assert is_answer_to(bytes.fromhex(request_) + pad, bytes.fromhex(response) + pad) is answers


def test_the_drive_reports_the_stale_answers_its_configure_dropped(channel: str) -> None:
    server = StaleFirstServer(channel, stale=1)
    bus = open_bus("virtual", channel, 1_000_000)
    drive = Cia402Drive(Cia402Config(node_id=NODE), timeout=0.5)
    try:
        # The plain server's 6061h (its EDS default, not CST) stops configure after three requests
        # (1000h, 6060h written, 6061h read): a failed configure still counts what it dropped.
        with pytest.raises(BackendError, match="6061h"):
            drive.configure(bus, 0.5)
        assert drive.health()["drive.sdo_stale_answers"] == 3
    finally:
        bus.shutdown()
        server.close()
