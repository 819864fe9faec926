"""Fixtures of the backend tests."""

from __future__ import annotations

import uuid
from collections.abc import Iterator
from typing import Any

import can
import pytest
from twin_rig import Rig, RigFactory, build_rig


@pytest.fixture
def make_rig() -> Iterator[RigFactory]:
    """Build rigs with :func:`twin_rig.build_rig`; every backend is closed, every twin stopped afterwards."""
    rigs: list[Rig] = []

    def factory(*args: Any, **kwargs: Any) -> Rig:
        rig = build_rig(*args, **kwargs)
        rigs.append(rig)
        return rig

    yield factory
    for rig in rigs:
        rig.backend.close()
        rig.twin.stop()


@pytest.fixture
def bus_pair() -> Iterator[tuple[can.BusABC, can.BusABC]]:
    """Two ends of a python-can ``virtual`` bus of this test alone: (host, device)."""
    channel = f"test_{uuid.uuid4().hex}"
    host = can.Bus(interface="virtual", channel=channel, receive_own_messages=False)
    device = can.Bus(interface="virtual", channel=channel, receive_own_messages=False)
    try:
        yield host, device
    finally:
        host.shutdown()
        device.shutdown()
