"""The CiA 406 encoder adapter: NMT start, a synchronous TPDO per SYNC, heartbeat, plausibility checks.

Codec: :mod:`~sea_control.hardware.cia406`; SDO check at configure:
:mod:`~sea_control.hardware.cia406_sdo`. A reading is rejected (held) when it jumps by more than
``max_step`` in one tick; an unsigned count that rolls over its measuring range (a single-turn
encoder passing its zero) is unwrapped; a TPDO without a speed is differentiated; with
``stuck_ticks`` the same count that many ticks while the actuator moved ``stuck_motion`` is a fault.
"""

from __future__ import annotations

import can

from .cia406 import (
    Cia406Config,
    EncoderSample,
    NmtCommand,
    decode_heartbeat,
    decode_tpdo,
    heartbeat_cob_id,
    nmt_message,
    tpdo_cob_id,
)
from .cia406_sdo import check_encoder
from .encoder import Encoder
from .errors import WrongLengthError

__all__ = ["Cia406Encoder"]


class Cia406Encoder(Encoder):
    """A CiA 406 encoder, ``config`` (node id, scaling, TPDO layout).

    Parameters
    ----------
    config
        The encoder's layout and scaling.
    max_step, stuck_ticks, stuck_motion
        The plausibility checks (``CanBackendConfig.encoder_max_step`` and ``encoder_stuck_*``).
    sdo_check
        Check the encoder by SDO at configure.
    """

    def __init__(
        self,
        config: Cia406Config,
        max_step: float,
        stuck_ticks: int = 0,
        stuck_motion: float = 0.05,
        sdo_check: bool = True,
    ) -> None:
        super().__init__()
        self.config = config
        self.name = f"encoder (CANopen node {config.node_id})"
        self._tpdo_id = tpdo_cob_id(config.node_id, config.tpdo)
        self._heartbeat_id = heartbeat_cob_id(config.node_id)
        self.reply_ids = (self._tpdo_id, self._heartbeat_id)
        self.rx_dlcs = (config.dlc,)
        self._span = 0.0 if config.signed else (config.measuring_range or 1 << 32) * config.position_lsb
        self._max_step, self._stuck_limit, self._stuck_motion = max_step, stuck_ticks, stuck_motion
        self._sdo_check = sdo_check
        self.reset()

    def reset(self) -> None:
        self.position = self.velocity = 0.0
        self.counts = {"encoder.jumps": 0}
        self.nmt_state = "unknown"
        self._sample: EncoderSample | None = None
        self._tick = 0
        self._turns = 0
        self._stuck_raw: int | None = None
        self.stuck_ticks = 0
        self._stuck_from = 0.0

    def configure(self, bus: can.BusABC, timeout: float) -> None:
        if self._sdo_check:
            check_encoder(bus, self.config, timeout)

    def start_frames(self) -> list[can.Message]:
        """Pre-operational, then operational: a CiA 406 encoder sends its TPDO on entering Operational."""
        node = self.config.node_id
        return [
            nmt_message(NmtCommand.ENTER_PRE_OPERATIONAL, node),
            nmt_message(NmtCommand.START_REMOTE_NODE, node),
        ]

    def decode(self, ident: int, data: bytes) -> bool | None:
        if ident == self._tpdo_id:
            if len(data) != self.config.dlc:
                raise WrongLengthError("TPDO", data)
            self._sample = decode_tpdo(data, self.config)
            return True
        if ident == self._heartbeat_id:
            if len(data) != 1:
                raise WrongLengthError("heartbeat", data)
            self.nmt_state = decode_heartbeat(data).name.lower()
            return False
        return None

    def discard(self) -> None:
        self._sample = None

    def take_first(self) -> bool:
        sample, self._sample = self._sample, None
        if sample is None:
            return False
        self.position, self.velocity = sample.position, sample.velocity or 0.0
        return True

    def accept(self, tick: int, period: float, actuator_position: float) -> str:
        """Take the tick's sample unless it jumped (see the module docstring)."""
        sample, self._sample = self._sample, None
        if sample is None:
            return "lost"
        turns, span = self._turns, self._span
        position = sample.position + turns * span
        if span and abs(position - self.position) > 0.5 * span:  # the count rolled over its range
            turns += 1 if position < self.position else -1
            position = sample.position + turns * span
        if abs(position - self.position) > self._max_step:
            self.counts["encoder.jumps"] += 1
            return "jump"
        self._turns = turns
        if sample.velocity is not None:
            self.velocity = sample.velocity
        elif self._tick:
            self.velocity = (position - self.position) / ((tick - self._tick) * period)
        self.position = position
        self._tick = tick
        if self._stuck_limit:
            if sample.raw_position != self._stuck_raw:
                self._stuck_raw, self.stuck_ticks, self._stuck_from = (
                    sample.raw_position,
                    0,
                    actuator_position,
                )
            else:
                self.stuck_ticks += 1
        return "ok"

    def fault(self, actuator_position: float) -> str:
        if self._stuck_limit and self.stuck_ticks >= self._stuck_limit:
            moved = abs(actuator_position - self._stuck_from)
            if moved > self._stuck_motion:
                return (
                    f"stuck: the same count for {self.stuck_ticks} ticks while the actuator moved {moved:.3g}"
                )
        return ""

    def hint(self) -> str:
        c = self.config
        return (
            f"check that the encoder is powered, node id {c.node_id}, the bitrate, and that "
            f"TPDO{c.tpdo} maps 6004h ({c.dlc} bytes) with synchronous transmission"
        )

    def health(self) -> dict[str, int | float | str]:
        return {**self.counts, "encoder.stuck_ticks": self.stuck_ticks, "encoder.nmt_state": self.nmt_state}
