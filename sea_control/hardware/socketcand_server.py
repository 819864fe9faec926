"""A minimal socketcand server: a python-can ``virtual`` channel reachable from other processes.

python-can's ``virtual`` interface connects the buses of one process only. To run
the twin in a process of its own, so that the driver can be killed with SIGKILL
while the simulated drive keeps running its CAN watchdog, this serves a virtual
channel over TCP in the socketcand protocol's raw mode (linux-can/socketcand,
``doc/protocol.md``), which python-can's ``socketcand`` interface speaks as a
client::

    server: < hi >               client: < open can0 >   server: < ok >
    client: < rawmode >          server: < ok >
    client: < send 080 0  >      server: < frame 000 1797000000.123456 4A01FF7FF800 >

Each client gets a bus of its own on the channel, as socketcand gives each its
own CAN socket: a frame one client sends reaches the twin and the other clients,
not itself. A frame is written to a client's socket in the thread that sent it
on the channel, so the twin's reply is on the wire before the frame that caused
it has been handled (no thread hand-off in the server).

Not served: the broadcast-manager and control modes, filters set over the
protocol, error-frame details (socketcand's ``< error >`` carries only the id;
python-can's client turns it into a bare error frame).
"""

from __future__ import annotations

import logging
import socket
import threading
from collections.abc import Iterator
from typing import Self

import can

from .twin import Running
from .virtual_bus import deliver_in_senders_thread, open_bus

__all__ = ["SocketcandServer", "format_frame", "parse_send"]

log = logging.getLogger(__name__)

_MAX_COMMAND = 200  # longest protocol element a client may send before the server drops the connection


def format_frame(msg: can.Message) -> bytes:
    """A frame on the channel as socketcand sends it in raw mode (id, time, data as one hex string)."""
    ident = f"{msg.arbitration_id:08X}" if msg.is_extended_id else f"{msg.arbitration_id:03X}"
    stamp = f"{msg.timestamp:.6f}"
    if msg.is_error_frame:
        return f"< error {ident} {stamp} >".encode("ascii")
    # The trailing space keeps an empty payload parseable by python-can's client.
    return f"< frame {ident} {stamp} {bytes(msg.data).hex().upper()} >".encode("ascii")


def parse_send(element: str) -> can.Message:
    """The frame of a ``< send ID DLC B0 B1 ... >`` element (hex fields).

    Raises
    ------
    ValueError
        If the element is not a well-formed send: id, length and every byte hex,
        length 0..8 and equal to the number of bytes given.
    """
    parts = element[1:-1].split()
    if len(parts) < 3 or parts[0] != "send":
        raise ValueError(f"not a send: {element!r}")
    ident, dlc, data = int(parts[1], 16), int(parts[2], 16), bytes(int(b, 16) for b in parts[3:])
    if not 0 <= dlc <= 8 or len(data) != dlc:
        raise ValueError(f"length {dlc} with {len(data)} data bytes: {element!r}")
    extended = len(parts[1]) > 3
    if ident > (0x1FFFFFFF if extended else 0x7FF):
        raise ValueError(f"id {parts[1]} out of range: {element!r}")
    return can.Message(arbitration_id=ident, data=data, dlc=dlc, is_extended_id=extended)


class SocketcandServer(Running):
    """Serve python-can virtual ``channel`` to socketcand clients as bus ``bus_name``.

    Parameters
    ----------
    channel
        The virtual channel to serve (the twin's).
    bus_name
        The bus name a client must ``open`` (python-can's ``channel`` argument of
        the ``socketcand`` interface), e.g. ``can0``.
    host, port
        Where to listen; port 0 picks a free one (see :attr:`address`). The
        default host is loopback: the twin is for this machine.

    Examples
    --------
    >>> server = SocketcandServer("sea_twin").start()                    # doctest: +SKIP
    >>> bus = can.Bus(interface="socketcand", channel="can0",
    ...               host="127.0.0.1", port=server.address[1])           # doctest: +SKIP
    """

    def __init__(self, channel: str, bus_name: str = "can0", host: str = "127.0.0.1", port: int = 0) -> None:
        self.channel = channel
        self.bus_name = bus_name
        self._bind = (host, port)
        self._listener: socket.socket | None = None
        self._thread: threading.Thread | None = None
        self._clients: set[socket.socket] = set()
        self._lock = threading.Lock()
        self.counts: dict[str, int] = dict.fromkeys(("clients", "received", "sent", "malformed"), 0)

    @property
    def address(self) -> tuple[str, int]:
        """The (host, port) the server listens on."""
        if self._listener is None:
            raise RuntimeError("the server is not started")
        host, port = self._listener.getsockname()[:2]
        return host, port

    def start(self) -> Self:
        """Listen and accept clients in a background thread."""
        if self._listener is None:
            self._listener = socket.create_server(self._bind)
            self._thread = threading.Thread(
                target=self._accept, name=f"socketcand[{self.bus_name}]", daemon=True
            )
            self._thread.start()
        return self

    def stop(self) -> None:
        """Stop listening and close every client connection; idempotent."""
        listener, self._listener = self._listener, None
        if listener is not None:
            _close(listener)  # shutdown() wakes the accept() blocked in the thread
        with self._lock:
            clients = list(self._clients)
        for conn in clients:
            _close(conn)
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None

    # ------------------------------------------------------------------ connections
    def _accept(self) -> None:
        listener = self._listener
        assert listener is not None
        while True:
            try:
                conn, peer = listener.accept()
            except OSError:
                return  # closed by stop()
            conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            with self._lock:
                self._clients.add(conn)
                self.counts["clients"] += 1
            threading.Thread(
                target=self._serve, args=(conn, peer), name=f"socketcand[{peer[1]}]", daemon=True
            ).start()

    def _serve(self, conn: socket.socket, peer: tuple[str, int]) -> None:
        """One client: the handshake, then its sends onto the channel until it hangs up."""
        bus = None
        try:
            elements = _elements(conn)
            conn.sendall(b"< hi >")
            opened = next(elements, "")
            if opened != f"< open {self.bus_name} >":
                refusal = f"< error could not open bus: expected '< open {self.bus_name} >', got {opened!r} >"
                conn.sendall(refusal.encode("ascii"))
                return
            conn.sendall(b"< ok >")
            if next(elements, "") != "< rawmode >":
                conn.sendall(b"< error only rawmode is served >")
                return
            bus = open_bus("virtual", self.channel, 1_000_000)
            send_lock = threading.Lock()

            def to_client(msg: can.Message) -> None:
                with send_lock:
                    try:
                        conn.sendall(format_frame(msg))
                        self.counts["sent"] += 1
                    except OSError:
                        pass  # the client left; its reader thread ends the session

            # Frames flow only after the last "< ok >": python-can's client reads each handshake
            # answer with one recv() and must find it alone.
            conn.sendall(b"< ok >")
            deliver_in_senders_thread(bus, to_client)
            log.info("socketcand: client %s:%d on %s", *peer, self.bus_name)
            for element in elements:
                try:
                    msg = parse_send(element)
                except ValueError as err:
                    self.counts["malformed"] += 1
                    log.warning("socketcand: ignored %s", err)
                    continue
                self.counts["received"] += 1
                bus.send(msg)
        except OSError as err:
            log.info("socketcand: client %s:%d: %s", *peer, err)
        finally:
            if bus is not None:
                bus.shutdown()
            with self._lock:
                self._clients.discard(conn)
            _close(conn)


def _elements(conn: socket.socket) -> Iterator[str]:
    """The ``< ... >`` elements a client sends, in order, until it closes the connection."""
    buffer = b""
    while True:
        chunk = conn.recv(4096)
        if not chunk:
            return
        buffer += chunk
        while (end := buffer.find(b">")) >= 0:
            start = buffer.find(b"<")
            element, buffer = buffer[start : end + 1] if 0 <= start < end else b"", buffer[end + 1 :]
            if element:
                yield element.decode("ascii", "replace")
        if len(buffer) > _MAX_COMMAND:
            raise OSError(f"more than {_MAX_COMMAND} bytes without an element end")


def _close(conn: socket.socket) -> None:
    try:
        conn.shutdown(socket.SHUT_RDWR)
    except OSError:
        pass
    conn.close()
