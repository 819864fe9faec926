"""The `canopen` glue both sides of the bus share: an SDO client on a lent bus, an SDO server on the twin's.

:func:`sdo_session` is how an adapter reads and writes its device by SDO at configure
(:class:`~sea_control.hardware.cia402_drive.Cia402Drive`, the encoder check of
:mod:`~sea_control.hardware.cia406_sdo`); :func:`twin_local_node` is how a simulated device
(:mod:`~sea_control.hardware.twin_cia402`, :mod:`~sea_control.hardware.twin_cia406`) serves its
object dictionary. `canopen` is imported on first use, so a start that needs no SDO does not load it.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING

import can

from .errors import BackendError, DeviceTimeout

if TYPE_CHECKING:
    from canopen import LocalNode, RemoteNode

__all__ = ["sdo_session", "twin_local_node", "serve_sdo"]


@contextmanager
def sdo_session(
    bus: can.BusABC, node_id: int, eds: str, timeout: float, name: str, hint: str, abort_hint: str
) -> Iterator[RemoteNode]:
    """A canopen ``RemoteNode`` for SDO with node ``node_id`` (object dictionary ``eds``) on the lent ``bus``.

    canopen's notifier reads the bus for the session only; each SDO request waits ``timeout``
    (at least 50 ms) for its answer.

    Raises
    ------
    DeviceTimeout
        ``name`` did not answer an SDO request; ``hint`` says what to check.
    BackendError
        ``name`` aborted an SDO request; ``abort_hint`` says what to do.
    """
    import canopen

    network = canopen.Network(bus)
    notifier = can.Notifier(bus, network.listeners, 0.01)
    try:
        node = canopen.RemoteNode(node_id, canopen.import_od(eds, node_id))
        network.add_node(node)
        node.sdo.RESPONSE_TIMEOUT = max(timeout, 0.05)
        yield node
    except canopen.SdoCommunicationError as err:
        raise DeviceTimeout(name, f"no SDO answer ({err})", hint) from err
    except canopen.SdoAbortedError as err:
        raise BackendError(f"{name}: SDO aborted: {err}", abort_hint) from err
    finally:
        notifier.stop(1.0)


class _Sender:
    """The bus a canopen ``Network`` sends on: the twin device's transmit function."""

    def __init__(self, transmit: Callable[[can.Message], None]) -> None:
        self._transmit = transmit

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        self._transmit(msg)


def twin_local_node(node_id: int, eds: str, transmit: Callable[[can.Message], None]) -> LocalNode:
    """A canopen ``LocalNode`` serving SDO as node ``node_id`` from ``eds``, answering through ``transmit``.

    Its NMT is the twin device's own: LocalNode hands 1017h writes to its NMT slave, which would
    start a python-can periodic task; a twin device sends its heartbeat on the twin's clock instead.
    Feed it the requests with :func:`serve_sdo`.
    """
    import canopen

    network = canopen.Network(_Sender(transmit))  # type: ignore[arg-type]
    node = canopen.LocalNode(node_id, canopen.import_od(eds, node_id))
    network.add_node(node)
    node._write_callbacks.remove(node.nmt.on_write)
    return node


def serve_sdo(node: LocalNode, data: bytes) -> None:
    """Hand one SDO request (COB-ID 0x600 + node id) to ``node``; its answer goes out at once."""
    node.network.notify(node.sdo.rx_cobid, bytearray(data), time.time())
