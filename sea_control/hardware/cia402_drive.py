"""The CiA 402 drive adapter: cyclic synchronous torque (CST, mode 10) over SYNC-driven PDOs.

At configure (:meth:`Cia402Drive.configure`) the `canopen` library does the acyclic work by SDO,
with the drive's EDS: NMT pre-operational; device type 402 (1000h); mode 10 (6060h, read back
in 6061h); the scalings this package was told (608Fh increments per revolution, 6076h rated
torque, 60A9h SI unit velocity) compared with the drive's, 6072h max torque read; the heartbeat
consumer 1016h set to the driver's heartbeat and read back, so the drive faults on its own when
the driver dies or its loop freezes (6007h abort connection option = 1, fault); the producer
heartbeat 1017h; and the PDO mapping of :mod:`~sea_control.hardware.cia402` written and read back.
The 1 kHz path keeps the hand codec: the PDO payloads are three fixed ``struct`` layouts.

A tick is RPDO1 (controlword, target torque), then SYNC: the drive applies the RPDO at the
SYNC and answers with TPDO1 (statusword, position, torque) and TPDO2 (velocity); once
``heartbeat_period_ms`` has passed the tick also sends the driver's heartbeat. Enabling walks the power
state machine (fault reset if needed, shutdown, switch on, enable operation), each command
sent with a paced SYNC (and the heartbeat, since the steps hold the loop) until the statusword
confirms it, for ``open_timeout_s`` at most. A stop writes "quick stop" to 6040h by expedited
SDO, which acts at once (a PDO waits for the next SYNC), and the following ticks send
"disable voltage". The statusword showing a fault, or leaving operation enabled while
enabled, is a :class:`~sea_control.hardware.errors.DriveFault`; so is a drive that answers but does
not reach a state of the enable path within ``open_timeout_s``. After a bus restart (bus-off policy
``restart``) a drive still in operation enabled resumes; one that left it meanwhile (its heartbeat
consumer faulted it) is not re-enabled: zero torque, then a DriveFault (:meth:`Cia402Drive.resume_frames`).
"""

from __future__ import annotations

import logging
import math
import struct
import time
from importlib import resources
from typing import Any, Iterator

import can

from .can_config import SYNC_COB_ID
from .canopen_sdo import dropped_answers, sdo_session
from .cia402 import (
    CST_MODE,
    EMCY_HEARTBEAT,
    RPDO1,
    SI_UNIT_MILLI_RPM,
    TPDO1,
    TPDO2,
    Cia402Config,
    Controlword,
    Emergency,
    PdoEntry,
    State402,
    decode_emcy,
    decode_tpdo1,
    decode_tpdo2,
    describe_velocity_unit,
    emcy_cob_id,
    encode_rpdo1,
    rpdo1_cob_id,
    state_of,
    tpdo1_cob_id,
    tpdo2_cob_id,
    velocity_unit_code,
    velocity_unit_of,
)
from .cia406 import NmtCommand, NmtState, heartbeat_cob_id, nmt_message
from .drive import Drive, Step
from .errors import BackendError, DeviceTimeout, DriveFault
from .frames import make_message

__all__ = ["Cia402Drive", "default_eds"]

log = logging.getLogger(__name__)

_SDO_DOWNLOAD_2 = 0x2B  # expedited download, 2 bytes
_ENABLE_PATH = (
    (Controlword.SHUTDOWN, State402.READY_TO_SWITCH_ON),
    (Controlword.SWITCH_ON, State402.SWITCHED_ON),
    (Controlword.ENABLE_OPERATION, State402.OPERATION_ENABLED),
)
_FAULT_STATES = (State402.FAULT, State402.FAULT_REACTION_ACTIVE)


def default_eds() -> str:
    """Path of the twin drive's EDS shipped with the package."""
    return str(resources.files("sea_control.hardware") / "data" / "sea_cst_drive.eds")


class Cia402Drive(Drive):
    """A CiA 402 drive in CST mode, node ``config.node_id``."""

    def __init__(self, config: Cia402Config, timeout: float) -> None:
        super().__init__()
        self.config = config
        node = config.node_id
        self.name = f"drive (CiA 402 node {node})"
        self.label = f"CiA 402 node {node}"
        self.answers_per_tick = 2
        self.tx_dlcs, self.rx_dlcs = (4,), (8, 4)
        self._ids = {
            tpdo1_cob_id(node): "tpdo1",
            tpdo2_cob_id(node): "tpdo2",
            emcy_cob_id(node): "emcy",
            heartbeat_cob_id(node): "heartbeat",
            0x580 + node: "sdo",
        }
        self.reply_ids = tuple(self._ids)
        self._rpdo_id = rpdo1_cob_id(node)
        self._sync = make_message(SYNC_COB_ID, b"")
        self._heartbeat = make_message(
            heartbeat_cob_id(config.master_node_id), bytes((NmtState.OPERATIONAL,))
        )
        self._heartbeat_period = config.heartbeat_period_ms * 1e-3
        self._timeout = timeout  # how long a state transition may take
        self._lsb = config.torque_lsb
        self.max_torque_permille = 32767
        self.t_max = 32767 * self._lsb
        self.t_min = -self.t_max
        self.reset()

    def reset(self) -> None:
        super().reset()
        self.counts = {
            "drive.emcy": 0,
            "drive.heartbeats_sent": 0,
            "drive.sdo_acks": 0,
            "drive.sdo_stale_answers": 0,
        }
        self.statusword = 0
        self.state = State402.NOT_READY_TO_SWITCH_ON
        self.nmt_state = "unknown"
        self.last_emcy: Emergency | None = None
        self.enabled = False
        self._cw = int(Controlword.DISABLE_VOLTAGE)
        self._got: dict[str, tuple[int, ...]] = {}
        self._next_heartbeat = 0.0
        self._answers = 0
        self._last_raw: int | None = None
        self._turns = 0
        self._lost_at_restart = ""  # why the drive is not enabled after a bus restart (see resume_frames)

    # ------------------------------------------------------------------ configure (SDO, canopen)
    def configure(self, bus: can.BusABC, timeout: float) -> None:
        """Check and set the drive by SDO (see the module docstring); the bus is lent for the call.

        Raises
        ------
        BackendError
            Naming the object that is wrong and what to do; a drive that does not answer SDO is
            a :class:`~sea_control.hardware.errors.DeviceTimeout` with the hint.
        """
        cfg = self.config
        with sdo_session(
            bus,
            cfg.node_id,
            cfg.eds or default_eds(),
            timeout,
            self.name,
            self.hint(),
            "the drive refused an object: compare its EDS with the one in can.cia402.eds",
        ) as node:
            try:
                node.network.send_message(0x000, bytes((NmtCommand.ENTER_PRE_OPERATIONAL, cfg.node_id)))
                self._configure_node(node)
            finally:  # answers to an earlier session's quick stop, dropped (canopen_sdo)
                self.counts["drive.sdo_stale_answers"] += dropped_answers(node)

    def _configure_node(self, node: Any) -> None:
        cfg, sdo = self.config, node.sdo
        device_type = sdo[0x1000].raw
        _expect(
            device_type & 0xFFFF == 402,
            "1000h device type",
            f"0x{device_type:08X} is not a CiA 402 drive",
            "check can.cia402.node_id: another device answers on it",
        )
        sdo[0x6060].raw = CST_MODE
        mode = sdo[0x6061].raw
        _expect(
            mode == CST_MODE,
            "6061h modes of operation display",
            f"{mode} after writing {CST_MODE} (CST)",
            "the drive does not support cyclic synchronous torque (6502h bit 9)",
        )
        increments, revolutions = sdo[0x608F][1].raw, sdo[0x608F][2].raw
        counts = increments / revolutions if revolutions else 0.0
        _expect(
            counts == cfg.counts_per_revolution,
            "608Fh position encoder resolution",
            f"{increments}/{revolutions} increments per revolution, config says {cfg.counts_per_revolution}",
            "set can.cia402.counts_per_revolution to the drive's (a mismatch rescales every position)",
        )
        rated = sdo[0x6076].raw
        _expect(
            rated == cfg.rated_torque_mnm,
            "6076h motor rated torque",
            f"{rated} mN·m, config says {cfg.rated_torque_mnm}",
            "set can.cia402.rated_torque_mnm to the drive's (a mismatch rescales every torque)",
        )
        unit = int(sdo[0x60A9].raw)
        per_unit = velocity_unit_of(unit)
        told = cfg.velocity_unit_rad_s
        told_code = velocity_unit_code(told)
        _expect(
            per_unit is not None and math.isclose(per_unit, told, rel_tol=1e-6),
            "60A9h SI unit velocity",
            f"{describe_velocity_unit(unit)}"
            + (f" = {per_unit:.6g} rad/s per unit" if per_unit is not None else "")
            + f", config says velocity_unit_rad_s = {told:.6g} rad/s per unit"
            + (f" ({describe_velocity_unit(told_code)})" if told_code is not None else ""),
            "set can.cia402.velocity_unit_rad_s to the drive's unit, or 60A9h on the drive (EPOS4: "
            f"0x{SI_UNIT_MILLI_RPM:08X}, 0.001 rpm); a mismatch rescales every velocity, and the "
            "velocity limit (limits.velocity) with it",
        )
        self.max_torque_permille = int(sdo[0x6072].raw)
        self.t_max = self.max_torque_permille * self._lsb
        self.t_min = -self.t_max
        consumer = cfg.master_node_id << 16 | cfg.heartbeat_consumer_ms
        sdo[0x1016][1].raw = consumer
        _expect(
            sdo[0x1016][1].raw == consumer,
            "1016h consumer heartbeat time",
            "did not keep the value written",
            "the drive must supervise the driver's heartbeat, or a dead driver leaves its torque on",
        )
        sdo[0x1017].raw = cfg.drive_heartbeat_ms
        sdo[0x6007].raw = 1  # abort connection (heartbeat lost): fault, whose reaction takes the torque off
        for maps, number, entries, cob in (
            (node.rpdo, 1, RPDO1, self._rpdo_id),
            (node.tpdo, 1, TPDO1, tpdo1_cob_id(cfg.node_id)),
            (node.tpdo, 2, TPDO2, tpdo2_cob_id(cfg.node_id)),
        ):
            self._map_pdo(maps[number], entries, cob)

    @staticmethod
    def _map_pdo(pdo: Any, entries: tuple[PdoEntry, ...], cob_id: int) -> None:
        """Write one PDO's mapping (synchronous, transmission type 1) and read it back."""
        pdo.clear()
        for e in entries:
            pdo.add_variable(e.index, e.subindex, e.bits)
        pdo.cob_id, pdo.trans_type, pdo.enabled = cob_id, 1, True
        pdo.save()
        pdo.read()
        got = tuple(PdoEntry(v.index, v.subindex, v.length) for v in pdo.map)
        _expect(
            got == entries and pdo.trans_type == 1 and pdo.cob_id == cob_id,
            f"PDO 0x{cob_id:03X} mapping",
            f"read back {[f'{e.mapping:08X}' for e in got]}, transmission type {pdo.trans_type}",
            "the drive did not take the mapping: it may need pre-operational, or a fixed mapping",
        )

    # ------------------------------------------------------------------ lifecycle
    def start_frames(self) -> list[can.Message]:
        self._cw = int(Controlword.DISABLE_VOLTAGE)
        node = self.config.node_id
        return [nmt_message(NmtCommand.START_REMOTE_NODE, node), self._rpdo(0), self._sync]

    def enable_steps(self) -> Iterator[Step]:
        if self.state in _FAULT_STATES:
            yield from self._reach(Controlword.FAULT_RESET, (State402.SWITCH_ON_DISABLED,))
        if self.state is State402.QUICK_STOP_ACTIVE:
            yield from self._reach(Controlword.DISABLE_VOLTAGE, (State402.SWITCH_ON_DISABLED,))
        for command, state in _ENABLE_PATH:
            yield from self._reach(command, (state,))
        self.enabled = True

    def disable_steps(self) -> Iterator[Step]:
        self.enabled = False
        yield from self._reach(
            Controlword.SHUTDOWN, (State402.READY_TO_SWITCH_ON, State402.SWITCH_ON_DISABLED, *_FAULT_STATES)
        )

    def _reach(self, command: Controlword, states: tuple[State402, ...]) -> Iterator[Step]:
        """Send ``command`` every tick until the statusword shows one of ``states``, for ``timeout`` at most.

        A drive may take several cycles (its power stage); a lost answer is just another cycle.
        """
        what = command.name.lower().replace("_", " ")
        self._cw = int(command)
        deadline = time.perf_counter() + self._timeout
        heard = self._answers
        while True:
            yield Step(
                [*self._heartbeat_due(), self._rpdo(0), self._sync],
                self.answers_per_tick,
                sync=True,
                what=what,
            )
            if self.state in states and self._answers > heard:
                return
            if time.perf_counter() > deadline:
                break
        if self._answers == heard:
            raise DeviceTimeout(
                self.name, f"no answer to {what} within {self._timeout * 1e3:g} ms", self.hint()
            )
        raise DriveFault(
            self.name,
            f"{what}: the drive answers but is {self.state.value} (statusword 0x{self.statusword:04X}) "
            f"after {self._timeout * 1e3:g} ms (open_timeout_s), not "
            f"{' or '.join(s.value for s in states)}{self._emcy_text()}",
            "the drive refuses the transition: check its enable inputs (STO) and power stage supply, read "
            "its error code (603Fh) in its tool; clear the cause, then configure again",
        )

    def stop_frames(self, urgent: bool) -> list[can.Message]:
        self.enabled = False
        self._cw = int(Controlword.DISABLE_VOLTAGE)
        node = self.config.node_id
        quick_stop = struct.pack("<BHBH2x", _SDO_DOWNLOAD_2, 0x6040, 0, Controlword.QUICK_STOP)
        return [make_message(0x600 + node, quick_stop), self._rpdo(0)]

    def resume_frames(self) -> list[can.Message]:
        """After a bus restart while enabled: none if the drive is still in operation enabled.

        If it is not, it lost operation enabled while the bus was off: most often its heartbeat consumer
        faulted it (1016h: a bus-off longer than ``heartbeat_consumer_ms``, EMCY 0x8130), which is what a
        SocketCAN restart after ``restart-ms`` (100 ms) leads to. A restart does not re-enable it: a fault
        reset belongs to activate, and a drive left in switched on would take the next RPDO's torque
        without a zero-torque tick. The following ticks send zero torque and "disable voltage", and
        :meth:`fault` says why, so the backend trips on its next tick with a DriveFault.
        """
        if self.state is State402.OPERATION_ENABLED:
            return []
        self.enabled = False
        self._cw = int(Controlword.DISABLE_VOLTAGE)
        cause = ""
        if self.last_emcy is not None and self.last_emcy.code == EMCY_HEARTBEAT:
            ms = self.config.heartbeat_consumer_ms
            cause = f": its heartbeat consumer (1016h, {ms} ms) faulted it while the bus was off"
        self._lost_at_restart = (
            f"not in operation enabled after the bus restart: {self.state.value} (statusword "
            f"0x{self.statusword:04X}){self._emcy_text()}{cause}; a bus restart does not re-enable a "
            "CiA 402 drive"
        )
        return []

    # ------------------------------------------------------------------ the tick
    def tick_frames(self, sync: can.Message, torque: float, enabled: bool) -> list[can.Message]:
        """The heartbeat when ``heartbeat_period_ms`` has passed (wall clock, sent from the loop only: a loop
        that stops ticking stops it), RPDO1, SYNC."""
        # The heartbeat first: a drive that checks its consumer on every frame must see it before the
        # SYNC that may take it into a supervised state after a pause of the loop.
        return [
            *self._heartbeat_due(),
            self._rpdo(round(torque / self._lsb) if enabled and self.enabled else 0),
            sync,
        ]

    def _heartbeat_due(self) -> list[can.Message]:
        """The driver's heartbeat if ``heartbeat_period_ms`` has passed since the last one."""
        now = time.perf_counter()
        if now < self._next_heartbeat:
            return []
        self._next_heartbeat = now + self._heartbeat_period
        self.counts["drive.heartbeats_sent"] += 1
        return [self._heartbeat]

    def _rpdo(self, torque_permille: int) -> can.Message:
        cw = int(Controlword.ENABLE_OPERATION) if self.enabled else self._cw
        limit = self.max_torque_permille
        return make_message(self._rpdo_id, encode_rpdo1(cw, min(max(torque_permille, -limit), limit)))

    def decode(self, ident: int, data: bytes) -> bool | None:
        kind = self._ids.get(ident)
        if kind is None:
            return None
        if kind == "tpdo1":
            statusword, position, torque = decode_tpdo1(data)
            state_of(statusword)  # a bit pattern that is no state is a malformed frame
            self._got["tpdo1"] = (statusword, position, torque)
            return True
        if kind == "tpdo2":
            self._got["tpdo2"] = (decode_tpdo2(data),)
            return True
        if kind == "emcy":
            self.last_emcy = decode_emcy(data)
            self.counts["drive.emcy"] += 1
            log.warning("%s: %s", self.name, self.last_emcy)
        elif kind == "heartbeat" and len(data) == 1:
            try:
                self.nmt_state = NmtState(data[0] & 0x7F).name.lower()
            except ValueError:
                self.nmt_state = f"0x{data[0]:02X}"
        elif kind == "sdo":
            self.counts["drive.sdo_acks"] += 1
        return False

    def discard(self) -> None:
        self._got = {}

    def accept(self) -> bool:
        """Take the tick's TPDO1 and TPDO2 (both needed), unwrapping the INTEGER32 position."""
        got, self._got = self._got, {}
        if "tpdo1" not in got or "tpdo2" not in got:
            return False
        statusword, raw, _ = got["tpdo1"]
        if self._last_raw is not None:
            step = raw - self._last_raw
            if step > 2**31:
                self._turns -= 1
            elif step < -(2**31):
                self._turns += 1
        self._last_raw = raw
        self.statusword, self.state = statusword, state_of(statusword)
        self._answers += 1
        self.position = (raw + self._turns * 2**32) * self.config.position_lsb
        self.velocity = got["tpdo2"][0] * self.config.velocity_unit_rad_s
        return True

    def fault(self) -> str:
        if self._lost_at_restart:
            return self._lost_at_restart
        if self.state in _FAULT_STATES:
            return f"reports {self.state.value} (statusword 0x{self.statusword:04X}){self._emcy_text()}"
        if self.enabled and self.state is not State402.OPERATION_ENABLED:
            return (
                f"left operation enabled: {self.state.value} (statusword 0x{self.statusword:04X})"
                f"{self._emcy_text()}"
            )
        return ""

    def _emcy_text(self) -> str:
        return f", last {self.last_emcy}" if self.last_emcy is not None else ""

    def hint(self) -> str:
        node = self.config.node_id
        return (
            f"check that the drive is powered, CANopen node id {node} (TPDO1 0x{tpdo1_cob_id(node):03X}, "
            f"SDO 0x{0x600 + node:03X}), the bitrate and the termination, and that its EDS matches "
            "can.cia402.eds"
        )

    def own_timeout(self) -> tuple[float, str]:
        ms = self.config.heartbeat_consumer_ms
        return ms * 1e-3, f"its heartbeat consumer (1016h, {ms} ms, set and read back by SDO) faults it"

    def health(self) -> dict[str, int | float | str]:
        return {
            **self.counts,
            "drive.state": self.state.value,
            "drive.statusword": f"0x{self.statusword:04X}",
            "drive.nmt_state": self.nmt_state,
            "drive.last_emcy": str(self.last_emcy or ""),
            "drive.heartbeat_consumer_ms": self.config.heartbeat_consumer_ms,
        }


def _expect(ok: bool, what: str, found: str, hint: str) -> None:
    if not ok:
        raise BackendError(f"CiA 402 drive {what}: {found}", hint)
