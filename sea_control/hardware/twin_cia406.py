"""The twin's CiA 406 encoder: NMT, its synchronous TPDO of the plant's reading, and its SDO server.

It answers what :class:`~sea_control.hardware.cia406_encoder.Cia406Encoder` sends: NMT start ->
Operational and one TPDO, stop, pre-operational, reset (-> boot-up heartbeat); SYNC -> TPDO while
Operational; SDO from a canopen ``LocalNode`` holding the configuration the backend's check reads
(:mod:`~sea_control.hardware.cia406_sdo`). The TPDO carries the reading as the encoder would:
quantised to its counts, an unsigned count wrapped into its measuring range, the speed saturated
to its INTEGER16 field. One instance per encoder.
"""

from __future__ import annotations

from typing import Any, Callable

import can

from .canopen_sdo import serve_sdo, twin_local_node
from .cia406 import NMT_COB_ID, Cia406Config, NmtCommand, NmtState, encode_tpdo, heartbeat_cob_id, tpdo_cob_id
from .cia406_sdo import encoder_eds, expected_mapping
from .frames import make_message
from .twin_device import TwinDevice

__all__ = ["Cia406TwinEncoder"]


class Cia406TwinEncoder(TwinDevice):
    """A simulated CiA 406 encoder on the twin's bus.

    Parameters
    ----------
    config
        The encoder's node id, TPDO layout and scaling.
    transmit
        Sends an SDO answer now, unless the encoder is injected silent.
    announce
        Puts a frame on the bus now, silent or not: the boot-up heartbeat.
    reply
        Sends a TPDO through the twin's fault filters (drop, delay, corrupt, silent).
    reading
        Returns what the encoder senses now, (position, velocity) [rad, rad/s or m, m/s].
    """

    def __init__(
        self,
        config: Cia406Config,
        transmit: Callable[[can.Message], None],
        announce: Callable[[can.Message], None],
        reply: Callable[[can.Message], None],
        reading: Callable[[], tuple[float, float]],
    ) -> None:
        self.config = config
        self._announce, self._reply, self._reading = announce, reply, reading
        self._tpdo_id = tpdo_cob_id(config.node_id, config.tpdo)
        self._sdo_id = 0x600 + config.node_id
        self.node = twin_local_node(config.node_id, encoder_eds(), transmit)
        """The SDO server (a canopen LocalNode): the object dictionary as the encoder holds it."""
        self._hold_config()
        self.nmt_state = NmtState.PRE_OPERATIONAL
        self.stuck = False
        """An injected fault (``TwinFaults.encoder_stuck``): repeat the last TPDO whatever the position."""
        self._last_tpdo = b""

    def _hold_config(self) -> None:
        """Hold in the object dictionary what ``config`` describes: the TPDO mapping, 6001h."""
        config = self.config
        sdo: Any = self.node.sdo  # an entry is typed variable | array | record: the EDS fixes which
        mapping = expected_mapping(config)
        index = 0x1A00 + config.tpdo - 1
        if index in self.node.object_dictionary:
            sdo[index][0].raw = len(mapping)
            for i, entry in enumerate(mapping, 1):
                sdo[index][i].raw = entry
        if config.counts_per_revolution is not None:
            sdo[0x6001].raw = round(config.counts_per_revolution)

    # ------------------------------------------------------------------ frames in
    def handle(self, ident: int, data: bytes) -> bool:
        """Take NMT and the encoder's SDO requests; False for any other frame."""
        if ident == NMT_COB_ID:
            self._on_nmt(data)
        elif ident == self._sdo_id:
            serve_sdo(self.node, data)
        else:
            return False
        return True

    def _on_nmt(self, data: bytes) -> None:
        """NMT node control addressed to the encoder (or to all nodes)."""
        node = self.config.node_id
        if len(data) != 2 or data[1] not in (0, node):
            return
        command = data[0]
        if command == NmtCommand.START_REMOTE_NODE:
            if self.nmt_state is not NmtState.OPERATIONAL:
                self.nmt_state = NmtState.OPERATIONAL
                self._reply(self._tpdo())
        elif command == NmtCommand.STOP_REMOTE_NODE:
            self.nmt_state = NmtState.STOPPED
        elif command == NmtCommand.ENTER_PRE_OPERATIONAL:
            self.nmt_state = NmtState.PRE_OPERATIONAL
        elif command in (NmtCommand.RESET_NODE, NmtCommand.RESET_COMMUNICATION):
            self.nmt_state = NmtState.PRE_OPERATIONAL
            self._announce(make_message(heartbeat_cob_id(node), bytes((NmtState.BOOT_UP,))))

    # ------------------------------------------------------------------ the clock
    def on_sync(self) -> None:
        """The TPDO of the reading at this SYNC, while Operational."""
        if self.nmt_state is NmtState.OPERATIONAL:
            self._reply(self._tpdo())

    def misaddressed(self, msg: can.Message) -> can.Message:
        """The TPDO on another node's COB-ID."""
        other = self.config.node_id % 127 + 1
        return make_message(tpdo_cob_id(other, self.config.tpdo), bytes(msg.data))

    # ------------------------------------------------------------------ the TPDO
    def _tpdo(self) -> can.Message:
        """The TPDO now: the reading quantised, wrapped and saturated (or the last one, if stuck)."""
        if self.stuck and self._last_tpdo:
            return make_message(self._tpdo_id, self._last_tpdo)
        position, velocity = self._reading()
        data = encode_tpdo(self._wrapped(position), self.config, self._saturated(velocity))
        self._last_tpdo = data
        return make_message(self._tpdo_id, data)

    def _wrapped(self, position: float) -> float:
        """An unsigned encoder's count wraps at its measuring range (a single-turn absolute encoder)."""
        enc = self.config
        if enc.signed:
            return position
        modulus = enc.measuring_range or 1 << 32
        raw = round(enc.direction * position / enc.position_lsb) + enc.offset_counts
        return position - enc.direction * (raw // modulus) * modulus * enc.position_lsb

    def _saturated(self, velocity: float) -> float | None:
        """The INTEGER16 speed field saturates; ``None`` when the TPDO carries no speed."""
        lsb = self.config.velocity_lsb
        if lsb is None:
            return None
        top = 32767 * lsb
        return min(max(velocity, -top), top)
