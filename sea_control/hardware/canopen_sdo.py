"""The `canopen` glue both sides of the bus share: an SDO client on a lent bus, an SDO server on the twin's.

:func:`sdo_session` is how an adapter reads and writes its device by SDO at configure
(:class:`~sea_control.hardware.cia402_drive.Cia402Drive`, the encoder check of
:mod:`~sea_control.hardware.cia406_sdo`); :func:`twin_local_node` is how a simulated device
(:mod:`~sea_control.hardware.twin_cia402`, :mod:`~sea_control.hardware.twin_cia406`) serves its
object dictionary. `canopen` is imported on first use, so a start that needs no SDO does not load it.

The session's client takes only the answers to its own request. canopen's ``SdoClient`` takes the
first frame on its COB-ID, so an answer still on its way to an earlier request (the backend's
fire-and-forget quick stop by SDO at a fault or at close, a reopen right after) was read as the
answer to the next one and failed configure ("Unexpected response 0x60"). An initiate response
repeats its request's multiplexer (index, subindex; CiA 301, the SDO initiate protocols), so one
that does not is dropped and counted.
"""

from __future__ import annotations

import functools
import logging
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING

import can

from .errors import BackendError, DeviceTimeout

if TYPE_CHECKING:
    from canopen import LocalNode, Network, RemoteNode

__all__ = ["dropped_answers", "sdo_session", "twin_local_node", "serve_sdo"]

log = logging.getLogger(__name__)

_INITIATE_ANSWER = {1: 3, 2: 2}
"""Client command specifier of an initiate download / upload -> the server's answering specifier."""
_ABORT = 4
"""The abort transfer specifier, client and server alike."""


def is_answer_to(request: bytes, response: bytes) -> bool:
    """Whether ``response`` can answer ``request``: an initiate is answered (or aborted) for its own
    multiplexer; segment and other requests carry none, so any response can answer them.
    """
    expected = _INITIATE_ANSWER.get(request[0] >> 5)
    if expected is None:
        return True
    return response[0] >> 5 in (expected, _ABORT) and response[1:4] == request[1:4]


@functools.cache
def _matching_network() -> Callable[[can.BusABC, int], Network]:
    """A canopen ``Network`` that drops SDO answers that are not to the outstanding request."""
    from canopen import Network

    class SdoMatchingNetwork(Network):
        """Tracks the last SDO request to node ``node_id``; counts (``stale``) and drops other answers."""

        def __init__(self, bus: can.BusABC, node_id: int) -> None:
            super().__init__(bus)
            self.stale = 0
            self._request_id, self._answer_id = 0x600 + node_id, 0x580 + node_id
            self._request = b""

        def send_message(self, can_id: int, data: bytes, remote: bool = False) -> None:
            if can_id == self._request_id:
                self._request = bytes(data)  # before it goes out: its answer may come at once
            super().send_message(can_id, data, remote)

        def notify(self, can_id: int, data: bytearray, timestamp: float) -> None:
            if can_id == self._answer_id and self._request and not is_answer_to(self._request, bytes(data)):
                self.stale += 1
                log.info(
                    "SDO 0x%03X: dropped an answer (%s) to an earlier request while waiting for %s",
                    can_id,
                    bytes(data[:4]).hex(" "),
                    self._request[:4].hex(" "),
                )
                return
            super().notify(can_id, data, timestamp)

    return SdoMatchingNetwork


@contextmanager
def sdo_session(
    bus: can.BusABC, node_id: int, eds: str, timeout: float, name: str, hint: str, abort_hint: str
) -> Iterator[RemoteNode]:
    """A canopen ``RemoteNode`` for SDO with node ``node_id`` (object dictionary ``eds``) on the lent ``bus``.

    canopen's notifier reads the bus for the session only; each SDO request waits ``timeout``
    (at least 50 ms) for its answer, and answers to earlier requests are dropped (module docstring).

    Raises
    ------
    DeviceTimeout
        ``name`` did not answer an SDO request; ``hint`` says what to check.
    BackendError
        ``name`` aborted an SDO request; ``abort_hint`` says what to do.
    """
    import canopen

    network = _matching_network()(bus, node_id)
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


def dropped_answers(node: RemoteNode) -> int:
    """The answers to earlier requests that the session of ``node`` dropped (:func:`sdo_session`)."""
    return int(getattr(node.network, "stale", 0))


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
