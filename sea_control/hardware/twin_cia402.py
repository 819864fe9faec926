"""The twin's CiA 402 drive: the power state machine, CST torque at SYNC, SDO server, heartbeat consumer.

It answers what :class:`~sea_control.hardware.cia402_drive.Cia402Drive` sends, as an
EPOS4-class drive does: SDO requests are served by a `canopen` ``LocalNode`` built from the
shipped EDS (so the backend's configure reads and writes a real object dictionary);
NMT start/stop/pre-operational/reset; an RPDO1 (controlword, target torque) received while
operational is latched and takes effect at the next SYNC, which the drive answers with TPDO1
and TPDO2; a controlword written by SDO (the backend's quick stop) takes effect at once. In
operation enabled it applies ``target × rated torque / 1000``, clamped to 6072h; in every
other state zero. The heartbeat consumer (1016h) faults the drive (EMCY 0x8130, fault
reaction, zero torque) when the driver's heartbeat stops for the consumer time while the
drive is operational. The PDOs are sent only with the mapping this package writes; any other
mapping leaves the drive silent (a master that mapped something else fails its start-up check).
Velocities go out in the unit its 60A9h states (SI unit velocity, 0.001 rpm in the EDS); 6061h shows
the mode of 6060h only if 6502h (supported drive modes) lists it, else 0.

Faults a test injects on the drive itself, besides :class:`~sea_control.hardware.twin.TwinFaults`:
:attr:`Cia402TwinDrive.read_overrides` (objects that read back a fixed value whatever was written:
another device type, a fixed PDO mapping, a consumer time not kept) and
:attr:`Cia402TwinDrive.refuse_enable` (the power stage does not enable).
"""

from __future__ import annotations

import logging
import time
from typing import Any, Callable

import can

from .can_config import CanBackendConfig
from .canopen_sdo import serve_sdo, twin_local_node
from .cia402 import (
    EMCY_HEARTBEAT,
    RPDO1,
    STATUSWORD,
    TPDO1,
    TPDO2,
    Emergency,
    State402,
    decode_rpdo1,
    emcy_cob_id,
    encode_emcy,
    encode_tpdo1,
    encode_tpdo2,
    rpdo1_cob_id,
    tpdo1_cob_id,
    tpdo2_cob_id,
    velocity_unit_of,
)
from .cia402_drive import default_eds
from .cia406 import NMT_COB_ID, NmtCommand, NmtState, heartbeat_cob_id
from .frames import make_message
from .twin_device import TwinDrive

__all__ = ["Cia402TwinDrive", "EMCY_INJECTED_FAULT"]

log = logging.getLogger(__name__)

EMCY_INJECTED_FAULT = 0x2310
"""EMCY code of an injected drive fault (CiA 402 "continuous over-current")."""

_S = State402
_ON_STATES = (_S.READY_TO_SWITCH_ON, _S.SWITCHED_ON, _S.OPERATION_ENABLED)


class Cia402TwinDrive(TwinDrive):
    """A simulated CiA 402 drive on the twin's bus.

    Parameters
    ----------
    config
        The backend's configuration (``cia402`` block, transmission).
    transmit
        Sends a frame now unless the drive is injected silent (SDO answers, heartbeats, EMCYs).
    reply
        Sends a PDO answer through the twin's fault filters (drop, delay, corrupt, silent).
    motor_state
        Returns the motor's (position [rad], velocity [rad/s]) now.
    """

    def __init__(
        self,
        config: CanBackendConfig,
        transmit: Callable[[can.Message], None],
        reply: Callable[[can.Message], None],
        motor_state: Callable[[], tuple[float, float]],
    ) -> None:
        self.config = config.cia402
        node = self.config.node_id
        self._transmit, self._reply, self._motor_state = transmit, reply, motor_state
        self.node = twin_local_node(node, self.config.eds or default_eds(), transmit)
        self.node.add_read_callback(self._on_read)  # type: ignore[no-untyped-call]
        self.node.add_write_callback(self._on_write)  # type: ignore[no-untyped-call]
        self._ids = {0x600 + node: self._on_sdo, rpdo1_cob_id(node): self._on_rpdo, NMT_COB_ID: self._on_nmt}
        self.state = _S.SWITCH_ON_DISABLED
        self.nmt_state = NmtState.PRE_OPERATIONAL
        self.controlword = 0
        self.target = 0  # per mille, in force since the last SYNC
        self._latched: tuple[int, int] | None = None
        self.last_heartbeat_at: float | None = None
        self.heartbeat_faults = 0
        self.last_fault_at: float | None = None  # time.perf_counter() of the last fault
        self.emcys: list[Emergency] = []
        self._next_heartbeat = 0.0
        self.read_overrides: dict[tuple[int, int], int] = {}
        """Injected: (index, subindex) -> the value an SDO read (and the drive itself) sees, whatever was
        written (a drive that acknowledges a write it does not keep, another device type)."""
        self.refuse_enable = False
        """Injected: "enable operation" leaves the drive in switched on (STO open, DC bus low)."""

    # ------------------------------------------------------------------ what it applies
    @property
    def torque(self) -> float:
        """Motor torque applied now [N·m]: the target in operation enabled, else zero."""
        if self.state is not _S.OPERATION_ENABLED:
            return 0.0
        limit = int(self.raw(0x6072))
        return max(-limit, min(limit, self.target)) * self.config.torque_lsb

    @property
    def velocity_unit(self) -> float:
        """rad/s per unit of its 606Ch: what its 60A9h states (the config's, for a 60A9h it cannot read)."""
        unit = velocity_unit_of(int(self.raw(0x60A9)))
        return self.config.velocity_unit_rad_s if unit is None else unit

    # ------------------------------------------------------------------ frames in
    def handle(self, ident: int, data: bytes) -> bool:
        """Take a frame addressed to the drive; False if it is not the drive's."""
        if ident == heartbeat_cob_id(self.config.master_node_id) and data:
            self.last_heartbeat_at = time.perf_counter()
            return True
        handler = self._ids.get(ident)
        if handler is None:
            return False
        handler(data)
        return True

    def _on_sdo(self, data: bytes) -> None:
        serve_sdo(self.node, data)

    def _on_rpdo(self, data: bytes) -> None:
        if self.nmt_state is NmtState.OPERATIONAL and self._mapped(0x1600, RPDO1) and len(data) == 4:
            self._latched = decode_rpdo1(data)

    def _on_nmt(self, data: bytes) -> None:
        if len(data) != 2 or data[1] not in (0, self.config.node_id):
            return
        command = data[0]
        if command == NmtCommand.START_REMOTE_NODE:
            self.nmt_state = NmtState.OPERATIONAL
        elif command == NmtCommand.STOP_REMOTE_NODE:
            self.nmt_state = NmtState.STOPPED
            self._fault_if_on("NMT stop")
        elif command == NmtCommand.ENTER_PRE_OPERATIONAL:
            self.nmt_state = NmtState.PRE_OPERATIONAL
            self._fault_if_on("NMT pre-operational")
        elif command in (NmtCommand.RESET_NODE, NmtCommand.RESET_COMMUNICATION):
            self.nmt_state = NmtState.PRE_OPERATIONAL
            self.state, self.target, self._latched = _S.SWITCH_ON_DISABLED, 0, None
            self._transmit(make_message(heartbeat_cob_id(self.config.node_id), bytes((NmtState.BOOT_UP,))))

    # ------------------------------------------------------------------ the clock
    def inject_fault(self) -> None:
        """Fault by itself (EMCY 0x2310, fault reaction, zero torque)."""
        self._fault(Emergency(EMCY_INJECTED_FAULT, 0x03), "injected fault")

    def on_sync(self) -> None:
        """A SYNC: latch the RPDO, answer TPDO1/TPDO2."""
        if self.state is _S.QUICK_STOP_ACTIVE:
            self.state = _S.SWITCH_ON_DISABLED  # quick stop option 2: stopped, then switch on disabled
        if self._latched is not None:
            controlword, self.target = self._latched
            self._latched = None
            self._command(controlword)
        if self.nmt_state is not NmtState.OPERATIONAL:
            return
        node = self.config.node_id
        if self._mapped(0x1A00, TPDO1) and self._mapped(0x1A01, TPDO2):
            position, velocity = self._motor_state()
            cfg = self.config
            data1 = encode_tpdo1(
                STATUSWORD[self.state],
                round(position / cfg.position_lsb),
                round(self.torque / cfg.torque_lsb),
            )
            self._reply(make_message(tpdo1_cob_id(node), data1))
            self._reply(make_message(tpdo2_cob_id(node), encode_tpdo2(round(velocity / self.velocity_unit))))

    def misaddressed(self, msg: can.Message) -> can.Message:
        """The PDO on another node's COB-ID."""
        return make_message(msg.arbitration_id + 0x40, bytes(msg.data))

    def service(self, now: float) -> None:
        """Time-driven work: the fault reaction's end, the heartbeat consumer, the drive's own heartbeat."""
        if self.state is _S.FAULT_REACTION_ACTIVE:  # torque is off already: the reaction ends at once
            self.state = _S.FAULT
        consumer = int(self.raw(0x1016, 1))
        timeout_ms, master = consumer & 0xFFFF, consumer >> 16 & 0x7F
        last = self.last_heartbeat_at
        if (
            timeout_ms
            and master == self.config.master_node_id
            and self.nmt_state is NmtState.OPERATIONAL
            and last is not None
            and self.state in _ON_STATES
            and now - last > timeout_ms * 1e-3
        ):
            self.heartbeat_faults += 1
            self._fault(
                Emergency(EMCY_HEARTBEAT, 0x11), f"no heartbeat from node {master} for {timeout_ms} ms"
            )
        period = int(self.raw(0x1017)) * 1e-3
        if period and now >= self._next_heartbeat:
            self._next_heartbeat = now + period
            state = NmtState.OPERATIONAL if self.nmt_state is NmtState.OPERATIONAL else self.nmt_state
            self._transmit(make_message(heartbeat_cob_id(self.config.node_id), bytes((state,))))

    # ------------------------------------------------------------------ the state machine
    def _command(self, controlword: int) -> None:
        """One controlword, as IEC 61800-7-201 (CiA 402) defines the transitions."""
        previous, self.controlword = self.controlword, controlword
        s = self.state
        if s is _S.FAULT:
            if controlword & 0x80 and not previous & 0x80:
                self.state = _S.SWITCH_ON_DISABLED
            return
        if s in (_S.FAULT_REACTION_ACTIVE, _S.NOT_READY_TO_SWITCH_ON):
            return
        if not controlword & 0x02:  # disable voltage
            self.state = _S.SWITCH_ON_DISABLED
        elif not controlword & 0x04:  # quick stop
            self.state = _S.QUICK_STOP_ACTIVE if s is _S.OPERATION_ENABLED else _S.SWITCH_ON_DISABLED
        elif s is _S.QUICK_STOP_ACTIVE:
            return
        elif not controlword & 0x01:  # shutdown
            self.state = _S.READY_TO_SWITCH_ON
        elif not controlword & 0x08:  # switch on / disable operation
            if s in (_S.READY_TO_SWITCH_ON, _S.OPERATION_ENABLED, _S.SWITCHED_ON):
                self.state = _S.SWITCHED_ON
        elif s is _S.OPERATION_ENABLED or (s is _S.SWITCHED_ON and not self.refuse_enable):  # enable op.
            self.state = _S.OPERATION_ENABLED
        if self.state is not _S.OPERATION_ENABLED:
            self.target = 0

    def _fault_if_on(self, why: str) -> None:
        """Abort connection (6007h = 1): leaving operational while the power stage is on faults the drive."""
        if self.state in _ON_STATES and int(self.raw(0x6007)) == 1:
            self._fault(Emergency(0x8100, 0x11), why)

    def _fault(self, emcy: Emergency, why: str) -> None:
        self.state, self.target, self._latched = _S.FAULT_REACTION_ACTIVE, 0, None
        self.last_fault_at = time.perf_counter()
        self.emcys.append(emcy)
        self._transmit(make_message(emcy_cob_id(self.config.node_id), encode_emcy(emcy)))
        log.info("twin: CiA 402 drive fault (%s): %s", why, emcy)

    # ------------------------------------------------------------------ the object dictionary
    def raw(self, index: int, subindex: int = 0) -> int:
        """An integer object's value as the SDO server holds it (live values through the read callback)."""
        od = self.node._find_object(index, subindex)  # type: ignore[no-untyped-call]  # canopen's own lookup
        return int(od.decode_raw(self.node.get_data(index, subindex)))

    def _mapped(self, index: int, entries: tuple[Any, ...]) -> bool:
        count = int(self.raw(index, 0))
        return count == len(entries) and all(
            int(self.raw(index, i + 1)) == e.mapping for i, e in enumerate(entries)
        )

    def _on_read(self, index: int, subindex: int, od: Any) -> int | None:
        """Live values for SDO reads: injected overrides, statusword, mode display, actual values."""
        override = self.read_overrides.get((index, subindex))
        if override is not None:
            return override
        if index == 0x6041:
            return STATUSWORD[self.state]
        if index == 0x6061:  # 6502h bit m-1 lists mode m (bit 9: cyclic synchronous torque, 10)
            mode = int(self.raw(0x6060))
            return mode if 1 <= mode <= 32 and int(self.raw(0x6502)) >> (mode - 1) & 1 else 0
        if index in (0x6064, 0x606C, 0x6077):
            position, velocity = self._motor_state()
            cfg = self.config
            return round(
                {
                    0x6064: position / cfg.position_lsb,
                    0x606C: velocity / self.velocity_unit,
                    0x6077: self.torque / cfg.torque_lsb,
                }[index]
            )
        return None

    def _on_write(self, index: int, subindex: int, od: Any, data: bytes) -> None:
        """A controlword written by SDO acts at once (the backend's quick stop); a new 1016h re-arms the
        consumer, which starts with the next heartbeat received (CiA 301)."""
        if index == 0x6040:
            self._command(int(od.decode_raw(data)))
        elif index == 0x1016:
            self.last_heartbeat_at = None
