"""The CiA 406 encoder's configuration, checked by SDO at configure (canopen) against what the decoder reads.

What the backend's TPDO decoder assumes, read from the encoder before the loop runs:

- 1000h device type: profile 406;
- 1A00h + (tpdo - 1) mapping: the position (6004h, or 6010h INTEGER32 when ``signed``), then 6030h
  sub 1 speed when ``velocity_lsb`` is set, and nothing else;
- 1800h + (tpdo - 1) sub 2 transmission type 1 (synchronous, every SYNC); another value is
  written to 1 and read back, as a master sets its encoders up;
- 6001h measuring units per revolution equal to ``counts_per_revolution`` (rotary encoders;
  a linear encoder's resolution has no standard object).

The object dictionary used is the twin encoder's EDS (standard CiA 301/406 objects only), so any
CiA 406 encoder can be checked with it; the twin encoder
(:class:`~sea_control.hardware.twin_cia406.Cia406TwinEncoder`) serves it holding what
:func:`expected_mapping` says.
"""

from __future__ import annotations

from importlib import resources
from typing import Any

import can

from .canopen_sdo import sdo_session
from .cia406 import Cia406Config
from .errors import BackendError

__all__ = ["encoder_eds", "expected_mapping", "check_encoder"]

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
        Naming the object that differs and what to do, or that the encoder does not answer SDO
        (a :class:`~sea_control.hardware.errors.DeviceTimeout`).
    """
    name = f"encoder (CANopen node {config.node_id})"
    with sdo_session(
        bus,
        config.node_id,
        encoder_eds(),
        timeout,
        name,
        f"check that the encoder is powered and node id {config.node_id}, and the bitrate",
        "the encoder lacks a standard CiA 406 object",
    ) as node:
        _check(node.sdo, config, name)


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
            f"{name}: TPDO{config.tpdo} maps {[f'{e:08X}' for e in got]}, "
            f"the config reads {[f'{e:08X}' for e in want]}",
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
                f"{name}: 6001h measuring units per revolution {per_rev}, "
                f"config says {config.counts_per_revolution:g}",
                "set can.encoder.counts_per_revolution to the encoder's (a mismatch rescales the deflection)",
            )
