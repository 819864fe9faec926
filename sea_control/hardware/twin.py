"""The simulated SEA on the bus: a drive (MIT mode or CiA 402) and a CiA 406 encoder answering real frames.

The twin opens its own python-can bus on the backend's channel (normally the
``virtual`` interface) and answers exactly the frames a real setup answers,
so the backend runs the same code against it as against hardware. Each device
is a :class:`~sea_control.hardware.twin_device.TwinDevice` of its own module;
the twin runs the plant, the bus and its thread, the injected faults and the
scheduled bus events, and routes each frame to the devices:

- MIT drive (``drive: mit``): :class:`~sea_control.hardware.twin_mit.MitTwinDrive`
  (motor mode, the latched command, a state reply to every frame, the CAN watchdog).
- CiA 402 drive (``drive: cia402``): :class:`~sea_control.hardware.twin_cia402.Cia402TwinDrive`
  (state machine, CST torque at SYNC, SDO server from the EDS, heartbeat consumer).
- encoder: :class:`~sea_control.hardware.twin_cia406.Cia406TwinEncoder` (NMT, a TPDO
  per SYNC while Operational, SDO server holding its configuration).
- the plant: each SYNC is one tick of the driver's clock. The twin steps the
  core plant one period under the torque held since the last SYNC, then the
  encoder samples; the drive's reply to the command that follows reports the
  same instant. Lockstep by default: the plant advances only when the driver
  ticks. Given a ``clock`` (the driver's ``wall_time``), a SYNC steps every period of
  wall time since the previous one (:class:`~sea_control.hardware.wall_periods.WallPeriods`),
  under the held torque, as a real drive and load move on through a driver overrun.

Two ways to receive. *Synchronous* (the default, ``virtual`` interface only):
the twin's bus hands every frame sent on the channel straight to the twin, in
the sender's thread, so an answer is in the backend's queue before ``send()``
returns: deterministic, no thread hand-off, immune to a busy process starving
a thread of the GIL (a ROS node with its executor threads does). It replaces
the twin bus's receive queue in python-can's ``virtual`` channel table, which
python-can 4.x keeps as a list of ``queue.Queue`` per channel. *Threaded*
(``synchronous=False``, any interface): a thread receives like a separate
device would; answers then take a thread wake-up, ~0.1-0.3 ms, and now and
then several ms on a loaded machine. Either way a small thread sends delayed
frames when due, ends bus-off periods and runs the devices' time-driven work
(the MIT drive's CAN watchdog, the CiA 402 drive's heartbeats).

Positions go on the wire as the devices would send them: quantised to the
encoder's counts and the MIT fixed-point fields, the MIT position wrapped into
±P_MAX, an unsigned encoder count wrapped into its measuring range.

Faults are injected by :class:`TwinFaults` (at start or later with
:meth:`SeaTwin.set_faults`): dropped, delayed or corrupted replies, a silent
device, a stuck or jumping encoder, error-passive and bus-off periods, and a
fault of the CiA 402 drive.
"""

from __future__ import annotations

import heapq
import logging
import random
import threading
import time
from dataclasses import dataclass
from functools import partial
from types import TracebackType
from typing import TYPE_CHECKING, Callable, Self

import can

from sea_control.core.config import require, require_finite
from sea_control.core.params import check_ranges, param
from sea_control.core.plant import SeaPlant

from .bus_health import CAN_ERR_BUSOFF, CAN_ERR_CRTL, CAN_ERR_RESTARTED, CRTL_ACTIVE, error_frame
from .can_config import SYNC_COB_ID, CanBackendConfig
from .cia406 import NMT_COB_ID, NmtState
from .errors import CanProtocolError
from .frames import make_message, payload_of
from .mit_protocol import MitCommand
from .twin_cia402 import Cia402TwinDrive
from .twin_cia406 import Cia406TwinEncoder
from .twin_device import TwinDevice, TwinDrive
from .twin_mit import ZERO_COMMAND, MitTwinDrive
from .virtual_bus import deliver_in_senders_thread, open_bus
from .wall_periods import WallPeriods

if TYPE_CHECKING:
    from canopen import LocalNode

__all__ = ["CORRUPT_KINDS", "TwinFaults", "SeaTwin", "Running"]

log = logging.getLogger(__name__)

CORRUPT_KINDS = ("wrong_length", "unknown_id")
"""How :attr:`TwinFaults.corrupt_rate` spoils a reply: truncated, or from an id nobody expects."""

_IDLE_POLL_S = 0.005
_CRTL_TX_PASSIVE = 0x20


@dataclass(frozen=True)
class TwinFaults:
    """Faults the twin injects; the default injects none. Each field's description is its reference
    (the driver declares them as ``twin.*`` parameters from it)."""

    seed: int = param(0, "Seed of the generator behind every fault rate (reproducible runs)", 0, 2**31 - 1)
    drop_drive: float = param(0.0, "Probability that one reply of the drive is not sent", 0.0, 1.0)
    drop_encoder: float = param(0.0, "Probability that one TPDO of the encoder is not sent", 0.0, 1.0)
    silent_drive: bool = param(
        False, "The drive obeys commands but never transmits (broken transmitter, wrong reply id)"
    )
    silent_encoder: bool = param(False, "The encoder never transmits its TPDO")
    delay_drive_s: float = param(0.0, "Every reply of the drive is sent this late [s]", 0.0, 10.0)
    delay_encoder_s: float = param(0.0, "Every TPDO of the encoder is sent this late [s]", 0.0, 10.0)
    corrupt_rate: float = param(
        0.0, "Probability that a reply is replaced by a corrupted one of corrupt_kind", 0.0, 1.0
    )
    corrupt_kind: str = param(
        "wrong_length",
        "wrong_length (truncated payload) or unknown_id (drive: wrong "
        "motor id byte; encoder: another node's TPDO COB-ID)",
    )
    encoder_stuck: bool = param(False, "The encoder repeats its last TPDO whatever the position")
    encoder_jump_counts: int = param(0, "A glitched TPDO is off by this many counts", -(2**31), 2**31 - 1)
    encoder_jump_rate: float = param(
        0.0, "Probability that a TPDO is glitched by encoder_jump_counts", 0.0, 1.0
    )
    error_passive_at: int = param(0, "At this SYNC (1-based; 0: never) report error-passive", 0, 2**31 - 1)
    error_passive_for: int = param(10, "... and error-active again this many SYNCs later", 0, 2**31 - 1)
    bus_off_at: int = param(
        0,
        "At this SYNC (0: never) go bus-off: report it and ignore every frame (no plant "
        "steps) for bus_off_s, then report a restart (SocketCAN's restart-ms) and answer "
        "again",
        0,
        2**31 - 1,
    )
    bus_off_s: float = param(0.05, "How long a bus-off lasts [s]", 0.0, 60.0)
    drive_fault_at: int = param(
        0,
        "At this SYNC (0: never) the CiA 402 drive faults by itself (EMCY 0x2310, "
        "fault reaction, zero torque); drive cia402 only",
        0,
        2**31 - 1,
    )

    def __post_init__(self) -> None:
        for name in ("drop_drive", "drop_encoder", "corrupt_rate", "encoder_jump_rate"):
            value = getattr(self, name)
            require_finite(value, name, nonneg=True)
            require(value <= 1.0, name, f"is a probability, got {value!r}")
        for name in ("delay_drive_s", "delay_encoder_s", "bus_off_s"):
            require_finite(getattr(self, name), name, nonneg=True)
        require(
            self.corrupt_kind in CORRUPT_KINDS, "corrupt_kind", f"must be one of {', '.join(CORRUPT_KINDS)}"
        )
        for name in (
            "error_passive_at",
            "error_passive_for",
            "bus_off_at",
            "encoder_jump_counts",
            "drive_fault_at",
        ):
            value = getattr(self, name)
            require(
                isinstance(value, int) and not isinstance(value, bool),
                name,
                f"must be an integer, got {value!r}",
            )
        check_ranges(self)


class Running:
    """``with x:`` runs ``x.start()`` and, whatever happens, ``x.stop()`` (the twin and its servers)."""

    def start(self) -> Self:
        raise NotImplementedError

    def stop(self) -> None:
        raise NotImplementedError

    def __enter__(self) -> Self:
        return self.start()

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.stop()


class SeaTwin(Running):
    """A simulated drive (MIT mode or CiA 402) and CiA 406 encoder on a python-can bus, the core plant behind.

    Parameters
    ----------
    plant
        The SEA and its load; stepped one period per SYNC, or by ``clock``.
    config
        The backend's configuration: the twin answers on the same channel,
        ids, ranges, encoder layout and transmission.
    faults
        Faults to inject from the start.
    drive_can_timeout_s
        The MIT drive's CAN watchdog [s]: in motor mode, a command older than this
        is replaced by zero torque (kp = kd = 0), as the reference firmware's
        ``CAN_TIMEOUT`` does. 0 (the firmware default) turns it off; None
        (default) takes ``config.drive_can_timeout_s``, what the driver states.
    synchronous
        Answer in the sender's thread (``virtual`` interface only; see the
        module docstring) rather than from a receiving thread.
    clock
        Monotonic seconds: step the plant by the wall time between SYNCs (made-up periods
        counted in :attr:`periods`). None (default): one period per SYNC.

    Examples
    --------
    >>> twin = SeaTwin(plant, config).start()       # doctest: +SKIP
    >>> backend = CanBackend(config); backend.open()  # doctest: +SKIP
    """

    def __init__(
        self,
        plant: SeaPlant,
        config: CanBackendConfig,
        faults: TwinFaults | None = None,
        drive_can_timeout_s: float | None = None,
        synchronous: bool = True,
        clock: Callable[[], float] | None = None,
    ) -> None:
        if drive_can_timeout_s is None:
            drive_can_timeout_s = config.drive_can_timeout_s
        require_finite(drive_can_timeout_s, "drive_can_timeout_s", nonneg=True)
        require(
            not synchronous or config.interface == "virtual",
            "synchronous",
            f"needs the 'virtual' interface, not {config.interface!r}; use synchronous=False",
        )
        self.plant = plant
        self.drive_can_timeout_s = drive_can_timeout_s
        self.synchronous = synchronous
        self.config = config
        names = (
            "received",
            "sent",
            "syncs",
            "dropped",
            "delayed",
            "corrupted",
            "malformed",
            "ignored_bus_off",
        )
        self.counts: dict[str, int] = dict.fromkeys((*names, "can_timeouts", "errors"), 0)
        self.periods = WallPeriods(config.period, clock)
        """The plant periods each SYNC steps; ``periods.extra`` / ``periods.dropped`` count what wall
        time added or left out."""
        self.last_error = ""
        self.cpu_seconds = 0.0  # CPU time spent answering frames (see _receive)
        self._bus: can.BusABC | None = None
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._kick = threading.Event()
        self._lock = threading.RLock()
        self._pending: list[tuple[float, int, can.Message]] = []
        self._seq = 0
        self._bus_off_until = 0.0
        self._last_activity = time.perf_counter()
        # A silent device's transmitter is broken: its SDO answers are lost too.
        self.encoder = Cia406TwinEncoder(
            config.encoder,
            self._transmitter("encoder"),
            self._transmit,  # the boot-up heartbeat, even from a silent encoder
            partial(self._reply, "encoder"),
            self._encoder_reading,
        )
        """The simulated CiA 406 encoder."""
        self._drive = self._make_drive()
        self.cia402 = self._drive if isinstance(self._drive, Cia402TwinDrive) else None
        """The simulated CiA 402 drive (``drive: cia402``), else None."""
        self.mit = self._drive if isinstance(self._drive, MitTwinDrive) else None
        """The simulated MIT drive (``drive: mit``), else None."""
        self._devices: tuple[TwinDevice, ...] = (self.encoder, self._drive)
        self.set_faults(faults or TwinFaults())

    def _make_drive(self) -> TwinDrive:
        """The simulated drive ``config.drive`` names."""
        transmit, reply = self._transmitter("drive"), partial(self._reply, "drive")
        if self.config.drive == "cia402":
            return Cia402TwinDrive(self.config, transmit, reply, self._motor_state)
        return MitTwinDrive(self.config, reply, self._motor_state, self.drive_can_timeout_s, self.counts)

    # ================================================================ control
    def set_faults(self, faults: TwinFaults) -> None:
        """Replace the injected faults; their SYNC schedule and random generator restart."""
        self.faults = faults
        self._rng = random.Random(faults.seed)
        self._fault_syncs = 0
        self.encoder.stuck = faults.encoder_stuck

    def start(self) -> Self:
        """Open the twin's bus and start answering in a background thread."""
        if self._thread is not None:
            return self
        self.periods.reset()
        cfg = self.config
        self._bus = open_bus(cfg.interface, cfg.channel, cfg.bitrate)
        if self.synchronous:
            deliver_in_senders_thread(self._bus, self._receive, takes_original=True)
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name=f"sea_twin[{cfg.channel}]", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop answering and close the twin's bus; idempotent."""
        self._stop.set()
        self._kick.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None
        if self._bus is not None:
            self._bus.shutdown()
            self._bus = None

    def settle(self, quiet_s: float = 0.01, timeout: float = 2.0) -> bool:
        """Wait until the twin has been idle for ``quiet_s`` with nothing scheduled; False on timeout.

        For tests: after the backend's last frame, the twin's state (motor
        mode, torque) reflects every frame it was sent.
        """
        time.sleep(quiet_s)  # frames sent just before the call reach the thread meanwhile
        end = time.perf_counter() + timeout
        while time.perf_counter() < end:
            if not self._pending and time.perf_counter() - self._last_activity > quiet_s:
                return True
            time.sleep(quiet_s / 4)
        return False

    # ================================================================ the devices' state
    @property
    def motor_torque(self) -> float:
        """Torque the drive applies now [N·m] (MIT: zero outside motor mode, clamped to the model's range)."""
        return self._drive.torque

    @property
    def motor_position(self) -> float:
        """Drive output position as the drive sees it [rad] (MIT: less the zero offset), before wrapping."""
        return self._motor_state()[0] - self.zero_offset

    @property
    def motor_mode(self) -> bool:
        """Whether the MIT drive is in motor mode (a CiA 402 drive: False, see :attr:`cia402`)."""
        return self.mit is not None and self.mit.motor_mode

    @property
    def command(self) -> MitCommand:
        """The MIT drive's latched command (a CiA 402 drive: the zero command)."""
        return ZERO_COMMAND if self.mit is None else self.mit.command

    @property
    def zero_offset(self) -> float:
        """The MIT drive's zero ("set zero position") [rad]; 0 for a CiA 402 drive."""
        return 0.0 if self.mit is None else self.mit.zero_offset

    @property
    def last_command_at(self) -> float | None:
        """``time.perf_counter()`` of the MIT drive's last command frame (None: none yet, or CiA 402)."""
        return None if self.mit is None else self.mit.last_command_at

    @property
    def last_can_timeout_at(self) -> float | None:
        """``time.perf_counter()`` of the MIT drive's last CAN timeout (None: none yet, or CiA 402)."""
        return None if self.mit is None else self.mit.last_can_timeout_at

    @property
    def nmt_state(self) -> NmtState:
        """The encoder's NMT state."""
        return self.encoder.nmt_state

    @property
    def encoder_sdo(self) -> LocalNode:
        """The encoder's SDO server (a canopen LocalNode): its object dictionary as the encoder holds it."""
        return self.encoder.node

    @property
    def bus_off(self) -> bool:
        """Whether the twin is in an injected bus-off period."""
        return self._bus_off_until > 0.0

    # ================================================================ the plant, as the devices sense it
    def _motor_state(self) -> tuple[float, float]:
        """Motor (position [rad], velocity [rad/s]) now, for the drive's answers."""
        ratio = self.config.transmission
        return self.plant.x[0] / ratio, self.plant.x[1] / ratio

    def _encoder_reading(self) -> tuple[float, float]:
        """What the encoder senses now, (position, velocity), with an injected glitch (``encoder_jump_*``)."""
        cfg, enc, faults = self.config, self.config.encoder, self.faults
        s = self.plant.measure()
        if cfg.encoder_measures == "deflection":
            position, velocity = s.theta_a - s.theta_l, s.omega_a - s.omega_l
        else:
            position, velocity = s.theta_l, s.omega_l
        if faults.encoder_jump_rate and self._rng.random() < faults.encoder_jump_rate:
            position += enc.direction * faults.encoder_jump_counts * enc.position_lsb
        return position, velocity

    # ================================================================ receiving and the thread
    def _receive(self, msg: can.Message) -> None:
        """Handle one frame sent on the channel (in the sender's thread when synchronous).

        The CPU time it takes is added to :attr:`cpu_seconds`: synchronous, the
        simulated devices run in the driver's loop thread, and benchmarks report
        the driver's CPU with and without them.
        """
        start = time.thread_time()
        try:
            self._answer(msg)
        finally:
            self.cpu_seconds += time.thread_time() - start

    def _answer(self, msg: can.Message) -> None:
        with self._lock:
            now = time.perf_counter()
            self._last_activity = now
            self.counts["received"] += 1
            self._service(now)
            if self._bus_off_until:
                self.counts["ignored_bus_off"] += 1
                return
            try:
                self._handle(msg)
            except Exception as err:  # a twin bug must show, not break the sender or the thread
                self.counts["errors"] += 1
                self.last_error = repr(err)
                log.exception("twin failed on %s", msg)

    def _service(self, now: float) -> None:
        """Time-driven work: end a bus-off period, the devices' (watchdogs, heartbeats), frames now due."""
        if self._bus_off_until and now >= self._bus_off_until:
            self._bus_off_until = 0.0
            self._transmit(error_frame(CAN_ERR_RESTARTED))
        for device in self._devices:
            device.service(now)
        while self._pending and self._pending[0][0] <= now:
            self._transmit(heapq.heappop(self._pending)[2])

    def _next_wait(self) -> float:
        """How long the thread may sleep before :meth:`_service` has work."""
        now = time.perf_counter()
        wait = _IDLE_POLL_S
        if self._pending:
            wait = min(wait, self._pending[0][0] - now)
        if self._bus_off_until:
            wait = min(wait, self._bus_off_until - now)
        return max(wait, 0.0)

    def _run(self) -> None:
        """The twin's thread: receive (unless synchronous) and do the time-driven work."""
        assert self._bus is not None
        bus = self._bus
        while not self._stop.is_set():
            wait = self._next_wait()
            if self.synchronous:
                self._kick.wait(wait)
                self._kick.clear()
            else:
                msg = bus.recv(wait)
                if msg is not None:
                    self._receive(msg)
            with self._lock:
                self._service(time.perf_counter())

    def _handle(self, msg: can.Message) -> None:
        """Route one received frame: SYNC to the clock, NMT to every device, any other to its device."""
        if msg.is_error_frame or msg.is_extended_id or msg.is_remote_frame:
            return
        ident = msg.arbitration_id
        try:
            data = payload_of(msg)
        except CanProtocolError:
            self.counts["malformed"] += 1
            return
        if ident == SYNC_COB_ID:
            self._on_sync()
        elif ident == NMT_COB_ID:
            for device in self._devices:
                device.handle(ident, data)
        else:
            for device in self._devices:
                if device.handle(ident, data):
                    break

    def _on_sync(self) -> None:
        """One tick of the driver's clock: scheduled bus events, the plant periods due, the answers."""
        self.counts["syncs"] += 1
        self._fault_syncs += 1
        self._scheduled_bus_events()
        if self._bus_off_until:
            return
        torque = self._drive.torque / self.config.transmission
        for _ in range(self.periods.due()):
            self.plant.step(torque)
        at = self.faults.drive_fault_at
        if at and self._fault_syncs == at:
            self._drive.inject_fault()
        self._drive.on_sync()
        self.encoder.on_sync()

    def _scheduled_bus_events(self) -> None:
        """Error-passive and bus-off periods due at this SYNC (counted since :meth:`set_faults`)."""
        f, n = self.faults, self._fault_syncs
        if f.error_passive_at and n == f.error_passive_at:
            self._transmit(error_frame(CAN_ERR_CRTL, _CRTL_TX_PASSIVE))
        if f.error_passive_at and n == f.error_passive_at + f.error_passive_for:
            self._transmit(error_frame(CAN_ERR_CRTL, CRTL_ACTIVE))
        if f.bus_off_at and n == f.bus_off_at:
            self._transmit(error_frame(CAN_ERR_BUSOFF))
            self._pending.clear()
            self._bus_off_until = time.perf_counter() + f.bus_off_s
            self._kick.set()
            log.info("twin: bus-off for %g s", f.bus_off_s)

    # ================================================================ transmitting, with faults
    def _reply(self, device: str, msg: can.Message) -> None:
        """Send a device's reply through the fault filters: silent, dropped, corrupted, delayed."""
        f = self.faults
        drive = device == "drive"
        if f.silent_drive if drive else f.silent_encoder:
            return
        drop = f.drop_drive if drive else f.drop_encoder
        if drop and self._rng.random() < drop:
            self.counts["dropped"] += 1
            return
        if f.corrupt_rate and self._rng.random() < f.corrupt_rate:
            self.counts["corrupted"] += 1
            msg = self._corrupted(msg, drive)
        delay = f.delay_drive_s if drive else f.delay_encoder_s
        if delay:
            self.counts["delayed"] += 1
            self._seq += 1
            heapq.heappush(self._pending, (time.perf_counter() + delay, self._seq, msg))
            self._kick.set()
            return
        self._transmit(msg)

    def _corrupted(self, msg: can.Message, drive: bool) -> can.Message:
        """A spoilt copy of a reply, of the configured ``corrupt_kind``."""
        if self.faults.corrupt_kind == "wrong_length":
            return make_message(msg.arbitration_id, bytes(msg.data)[:-1])
        return (self._drive if drive else self.encoder).misaddressed(msg)

    def _transmitter(self, device: str) -> Callable[[can.Message], None]:
        """Send for ``device`` now, unless it is injected silent."""

        def send(msg: can.Message) -> None:
            if not (self.faults.silent_drive if device == "drive" else self.faults.silent_encoder):
                self._transmit(msg)

        return send

    def _transmit(self, msg: can.Message) -> None:
        """Put a frame on the bus now; a send error is counted, never raised in the thread."""
        if self._bus is None:
            return
        try:
            self._bus.send(msg)
        except can.CanError as err:
            self.counts["errors"] += 1
            self.last_error = repr(err)
            return
        self.counts["sent"] += 1
