"""Error frames and controller states: what the CAN controller says about the bus.

python-can hands error frames over as messages with ``is_error_frame`` set.
On SocketCAN (and in the twin, which imitates it) the arbitration id carries
the error class bits of ``linux/can/error.h`` and ``data[1]`` the controller
status, so the state changes can be read from the frame:

========================  ==========  =========================================
class bit (arbitration)   value       meaning
========================  ==========  =========================================
``CAN_ERR_CRTL``          0x004       controller status in ``data[1]``
``CAN_ERR_BUSOFF``        0x040       the controller went bus-off
``CAN_ERR_RESTARTED``     0x100       the controller restarted (error active)
========================  ==========  =========================================

``data[1]`` bits: RX/TX warning 0x04/0x08, RX/TX passive 0x10/0x20, back to
error active 0x40. Other interfaces report states through ``bus.state``
(python-can :class:`can.BusState`); their error frames are counted only.
"""

from __future__ import annotations

from enum import Enum

import can

__all__ = [
    "CAN_ERR_CRTL",
    "CAN_ERR_BUSOFF",
    "CAN_ERR_RESTARTED",
    "CRTL_WARNING",
    "CRTL_PASSIVE",
    "CRTL_ACTIVE",
    "BusHealthState",
    "state_from_error_frame",
    "state_from_bus_state",
    "error_frame",
]

CAN_ERR_CRTL = 0x004
CAN_ERR_BUSOFF = 0x040
CAN_ERR_RESTARTED = 0x100
CRTL_WARNING = 0x04 | 0x08
CRTL_PASSIVE = 0x10 | 0x20
CRTL_ACTIVE = 0x40


class BusHealthState(Enum):
    """Fault confinement state of our CAN controller (ISO 11898-1), as reported."""

    ACTIVE = "active"
    WARNING = "warning"
    PASSIVE = "passive"
    BUS_OFF = "bus-off"


def state_from_error_frame(msg: can.Message) -> BusHealthState | None:
    """The controller state an error frame announces, or ``None`` if it announces none.

    Bus-off wins over everything else in the same frame; a restart or an
    "active again" status returns :attr:`BusHealthState.ACTIVE`.
    """
    cls = msg.arbitration_id
    if cls & CAN_ERR_BUSOFF:
        return BusHealthState.BUS_OFF
    if cls & CAN_ERR_RESTARTED:
        return BusHealthState.ACTIVE
    if cls & CAN_ERR_CRTL and len(msg.data) > 1:
        status = msg.data[1]
        if status & CRTL_PASSIVE:
            return BusHealthState.PASSIVE
        if status & CRTL_WARNING:
            return BusHealthState.WARNING
        if status & CRTL_ACTIVE:
            return BusHealthState.ACTIVE
    return None


def state_from_bus_state(state: can.BusState) -> BusHealthState:
    """Map python-can's :class:`can.BusState` (ACTIVE, PASSIVE, ERROR = bus-off) to ours."""
    if state is can.BusState.ERROR:
        return BusHealthState.BUS_OFF
    if state is can.BusState.PASSIVE:
        return BusHealthState.PASSIVE
    return BusHealthState.ACTIVE


def error_frame(error_class: int, controller_status: int = 0) -> can.Message:
    """Build a SocketCAN-style error frame (used by the twin to inject bus events)."""
    data = bytearray(8)
    data[1] = controller_status
    return can.Message(
        arbitration_id=error_class, is_error_frame=True, is_extended_id=False, data=bytes(data), dlc=8
    )
