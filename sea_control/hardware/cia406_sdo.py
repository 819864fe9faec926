"""The CiA 406 encoder's configuration, checked by SDO at configure (canopen), and its twin's SDO server.

What the backend's TPDO decoder assumes, read from the encoder before the loop runs:

- 1000h device type: profile 406;
- 1A00h + (tpdo - 1) mapping: the position (6004h, or 6010h INTEGER32 when ``signed``), then 6030h
  sub 1 speed when ``velocity_lsb`` is set, and nothing else;
- 1800h + (tpdo - 1) sub 2 transmission type 1 (synchronous, every SYNC); another value is
  written to 1 and read back, as a master sets its encoders up;
- 6001h measuring units per revolution equal to ``counts_per_revolution`` (rotary encoders;
  a linear encoder's resolution has no standard object).

The object dictionary used is the twin encoder's EDS (standard CiA 301/406 objects only), so any
CiA 406 encoder can be checked with it.
"""

from __future__ import annotations

from importlib import resources
from typing import Any, Callable

import can

from .cia406 import Cia406Config
from .errors import BackendError, DeviceTimeout

__all__ = ["encoder_eds", "expected_mapping", "check_encoder", "twin_encoder_node"]

_SYNCHRONOUS = 1


def encoder_eds() -> str:
    """Path of the CiA 406 encoder EDS shipped with the package."""
    return str(resources.files("sea_control.hardware") / "data" / "sea_cia406_encoder.eds")


def expected_mapping(config: Cia406Config) -> tuple[int, ...]:
    """The TPDO mapping entries (``iiii ss bb``) the decoder reads."""
    position = 0x60100020 if config.signed else 0x60040020
    return (position, 0x60300110) if config.velocity_lsb is not None else (position,)


def check_encoder(bus: can.BusABC, config: Cia406Config, timeout: float) -> None:
    """Check (and set the transmission type of) the encoder by SDO; the bus is lent for the call.

    Raises
    ------
    BackendError
        Naming the object that differs and what to do, or that the encoder does not answer SDO.
    """
    import canopen

    name = f"encoder (CANopen node {config.node_id})"
    network = canopen.Network(bus)
    notifier = can.Notifier(bus, network.listeners, 0.01)
    try:
        node = canopen.RemoteNode(config.node_id, canopen.import_od(encoder_eds(), config.node_id))
        network.add_node(node)
        node.sdo.RESPONSE_TIMEOUT = max(timeout, 0.05)
        _check(node.sdo, config, name)
    except canopen.SdoCommunicationError as err:
        raise DeviceTimeout(
            name,
            f"no SDO answer ({err})",
            f"check that the encoder is powered and node id {config.node_id}, and the bitrate",
        ) from err
    except canopen.SdoAbortedError as err:
        raise BackendError(
            f"{name}: SDO aborted: {err}", "the encoder lacks a standard CiA 406 object"
        ) from err
    finally:
        notifier.stop(1.0)


def _check(sdo: Any, config: Cia406Config, name: str) -> None:
    device_type = sdo[0x1000].raw
    if device_type & 0xFFFF != 406:
        raise BackendError(
            f"{name}: 1000h device type 0x{device_type:08X} is not a CiA 406 encoder",
            "check can.encoder.node_id: another device answers on it",
        )
    mapping_index, comm_index = 0x1A00 + config.tpdo - 1, 0x1800 + config.tpdo - 1
    count = sdo[mapping_index][0].raw
    got = tuple(sdo[mapping_index][i].raw for i in range(1, count + 1))
    want = expected_mapping(config)
    if got != want:
        raise BackendError(
            f"{name}: TPDO{config.tpdo} maps {[f'{e:08X}' for e in got]}, the config reads {[f'{e:08X}' for e in want]}",
            "set can.encoder.signed and velocity_lsb to what the encoder sends, or remap its TPDO",
        )
    if sdo[comm_index][2].raw != _SYNCHRONOUS:
        sdo[comm_index][2].raw = _SYNCHRONOUS
        if sdo[comm_index][2].raw != _SYNCHRONOUS:
            raise BackendError(
                f"{name}: TPDO{config.tpdo} transmission type is not synchronous (1) and cannot be set",
                "set it in the encoder's tool: the backend samples it at every SYNC",
            )
    if config.counts_per_revolution is not None:
        per_rev = sdo[0x6001].raw
        if per_rev != config.counts_per_revolution:
            raise BackendError(
                f"{name}: 6001h measuring units per revolution {per_rev}, config says {config.counts_per_revolution:g}",
                "set can.encoder.counts_per_revolution to the encoder's (a mismatch rescales the deflection)",
            )


def twin_encoder_node(config: Cia406Config, transmit: Callable[[can.Message], None]) -> Any:
    """A canopen ``LocalNode`` serving the twin encoder's SDO, holding what ``config`` describes."""
    import canopen

    class _Sender:
        def send(self, msg: can.Message, timeout: float | None = None) -> None:
            transmit(msg)

    network = canopen.Network(_Sender())  # type: ignore[arg-type]
    node: Any = canopen.LocalNode(config.node_id, canopen.import_od(encoder_eds(), config.node_id))
    network.add_node(node)
    node._write_callbacks.remove(node.nmt.on_write)  # the twin's NMT is its own (see twin_cia402)
    mapping = expected_mapping(config)
    index = 0x1A00 + config.tpdo - 1
    if index in node.object_dictionary:
        node.sdo[index][0].raw = len(mapping)
        for i, entry in enumerate(mapping, 1):
            node.sdo[index][i].raw = entry
    if config.counts_per_revolution is not None:
        node.sdo[0x6001].raw = round(config.counts_per_revolution)
    return node
