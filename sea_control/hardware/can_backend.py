"""The CAN backend: a drive (MIT mode or CiA 402) and a CiA 406 encoder on a python-can bus.

The backend owns the bus, the tick, the fault policy and the bus health; the drive's
protocol is an adapter (:mod:`~sea_control.hardware.drive`: :class:`MitDrive`,
:class:`Cia402Drive`), chosen by ``drive``. One tick (:meth:`CanBackend.exchange`),
about 420 bits at 1 Mbit/s with the MIT drive:

1. drain frames that arrived since the last tick (late replies, error frames);
2. send the drive's tick frames with SYNC (0x080) among them: MIT sends SYNC, then the
   torque-only command, which the drive answers with its state reply; CiA 402 sends
   RPDO1 (controlword, target torque), then SYNC, which the drive answers with TPDO1
   and TPDO2. At the SYNC the encoder samples and answers with its TPDO;
3. wait up to ``reply_timeout_s`` for all answers, then build the sample.

The sample is the state at the SYNC, before this tick's torque acts (the
torque acts over the next period, as on real hardware), so ``tau_a`` of the
sample is the torque commanded in the previous tick: as the driver asked,
clamped to the drive's MIT range, zero when not enabled. The wire's 12-bit
quantisation is not in it (MIT: one code is 8.8 mN·m on an AK80-9; a commanded zero
is sent as the code nearest zero, 4.4 mN·m off; with ``torque_error_feedback``
each frame carries the previous frame's quantisation error, so the torque on the
wire averages to ``tau_a``. CiA 402: one per mille of the rated torque).

Fault reactions (see :meth:`CanBackend.health` for the counter names):

===============================  ==============================================  =========================
event                            reaction                                        diagnostics entry
===============================  ==============================================  =========================
reply slow but within timeout    none                                            ``latency_max_us.*``
reply missing or late            hold the device's last values                   ``lost.*``, ``late.*``
malformed frame                  drop it; a missing reply then counts as lost    ``malformed.<kind>``
torque beyond the drive's range  clamp to the range edge (MIT range, 6072h)      ``clamped.torque``
NaN/inf torque                   send zero torque instead                        ``rejected.non_finite``
encoder jump > encoder_max_step  reject the sample, hold the last one            ``encoder.jumps``
N ticks lost/rejected in a row   fault: DeviceTimeout / SensorFault              ``last_fault``, ``faults``
encoder stuck (when enabled)     fault: SensorFault                              ``encoder.stuck_ticks``
CiA 402 statusword: fault, or    fault: DriveFault                               ``drive.state``,
left operation enabled                                                           ``drive.last_emcy``
error frame, warning/passive     count, report the state, carry on               ``error_frames``,
                                                                                 ``bus_state``
bus-off, policy ``fault``        fault: BusOffError                              ``bus_off_events``
bus-off, policy ``restart``      zero torque, hold the sample, reopen the bus;   ``recovery_attempts``,
                                 resume when both devices answer; BusOffError    ``recoveries``, ``status``
                                 after ``max_restarts``
===============================  ==============================================  =========================

A reply later than a whole tick period cannot be told from the next tick's
(neither the MIT reply nor a PDO carries a sequence number): it would be taken as
that tick's, one period stale. Replies that arrive between ticks are drained and
counted late.

Every fault sends the drive's stop frames (MIT: zero torque, then "exit motor
mode"; CiA 402: quick stop by SDO) before it is raised, as far as the bus allows.
A bus-off controller cannot send: the drive's own supervision (the MIT firmware's
``CAN_TIMEOUT``, the CiA 402 heartbeat consumer) is then what stops a stale torque,
and the first frames after recovery are zero torque.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from typing import Callable, Iterator, NoReturn

import can

from sea_control.core.types import SeaState

from .backend import Backend, Health, Lifecycle
from .budget import BusBudget, bus_budget, frame_bits
from .bus_health import BusHealthState, state_from_bus_state, state_from_error_frame
from .can_config import SYNC_COB_ID, CanBackendConfig
from .cia402_drive import Cia402Drive
from .cia406_encoder import Cia406Encoder
from .drive import Drive, Step
from .encoder import Encoder
from .errors import (
    BackendFault,
    BusOffError,
    BusOpenError,
    DeviceTimeout,
    DriveFault,
    MalformedFrameError,
    RawValueOutOfRangeError,
    SensorFault,
    UnexpectedIdError,
    WrongLengthError,
)
from .frames import make_message, payload_of
from .mit_drive import MitDrive
from .virtual_bus import open_bus

__all__ = ["CanBackend", "make_drive"]

log = logging.getLogger(__name__)

DRIVE = "drive"
ENCODER = "encoder"
_DEVICES = (DRIVE, ENCODER)
_BITS = tuple(frame_bits(n) for n in range(9))
_SEVERITY = {
    BusHealthState.ACTIVE: 0,
    BusHealthState.WARNING: 1,
    BusHealthState.PASSIVE: 2,
    BusHealthState.BUS_OFF: 3,
}
_MALFORMED_KINDS = ("wrong_length", "unknown_id", "out_of_range", "bad_frame")


def make_drive(config: CanBackendConfig) -> Drive:
    """The drive adapter ``config.drive`` names."""
    if config.drive == "cia402":
        return Cia402Drive(config.cia402, config.open_timeout_s)
    return MitDrive(
        config.motor_id,
        config.mit_reply_id,
        config.mit_reply_dlc,
        config.limits,
        config.bitrate,
        config.torque_error_feedback,
        config.mit_reply_truncated,
        config.mit_model,
        config.drive_can_timeout_s,
    )


class CanBackend(Backend):
    """Backend speaking a drive's protocol (an adapter) and CiA 406 over a python-can bus.

    Thread safety: every public method takes one lock, so the lifecycle thread
    may call :meth:`enable`, :meth:`disable` or :meth:`emergency_stop` while
    the loop thread calls :meth:`exchange`; such a call waits for the tick in
    progress (at most ``reply_timeout_s``).

    Parameters
    ----------
    config
        Bus, devices, timeouts and policies; validated already.
    """

    def __init__(self, config: CanBackendConfig) -> None:
        super().__init__()
        self.config = config
        self.drive = make_drive(config)
        self.encoder: Encoder = Cia406Encoder(
            config.encoder,
            config.encoder_max_step,
            config.encoder_stuck_ticks,
            config.encoder_stuck_motion,
            config.encoder_sdo_check,
        )
        self._names = {DRIVE: self.drive.name, ENCODER: self.encoder.name}
        self.budget: BusBudget = bus_budget(
            (*self.drive.tx_dlcs, 0),
            (*self.drive.rx_dlcs, *self.encoder.rx_dlcs),
            config.bitrate,
            config.rate_hz,
            config.budget_warn_percent,
        )
        self._lock = threading.RLock()
        self._bus: can.BusABC | None = None
        self._sync = make_message(SYNC_COB_ID, b"")
        self._reset_state()

    # ================================================================ state
    def _reset_state(self) -> None:
        """Counters and held values back to their start-of-open values."""
        self._counts: dict[str, int] = dict.fromkeys(
            (
                "ticks",
                "frames_sent",
                "frames_received",
                *(f"lost.{d}" for d in _DEVICES),
                *(f"late.{d}" for d in _DEVICES),
                *(f"malformed.{k}" for k in _MALFORMED_KINDS),
                "clamped.torque",
                "rejected.non_finite",
                "error_frames",
                "bus_off_events",
                "recovery_attempts",
                "recoveries",
                "send_errors",
                "emergency_stops",
                "faults",
            ),
            0,
        )
        self._consecutive = dict.fromkeys(_DEVICES, 0)
        self._miss_reason = dict.fromkeys(_DEVICES, "lost")
        self._latency_max = dict.fromkeys(_DEVICES, 0.0)
        self.drive.reset()
        self.encoder.reset()
        self._pending_torque = 0.0
        self._last_sync = 0.0
        self._fault: BackendFault | None = None
        self._last_fault = ""
        self._frame_state = BusHealthState.ACTIVE
        self._polled_state = BusHealthState.ACTIVE
        self._recovering = False
        self._restart_deadline = 0.0
        self._restarts = 0
        self._tick_frames = self._tick_bits = 0
        self._last_tick_frames = self._last_tick_bits = 0
        self._applied = 0.0
        self._theta_a = 0.0
        self._omega_a = 0.0

    @property
    def velocity_pinned(self) -> bool:
        """The last drive reply's velocity sat at its range edge: the true speed is at or beyond it."""
        return self.drive.velocity_pinned

    # ================================================================ lifecycle
    def open(self) -> None:
        """Open the bus, configure the drive (SDO, CiA 402), start both devices, check they answer, check the
        encoder by SDO (``encoder_sdo_check``).

        The drive is sent its start frames (MIT: "exit motor mode"; CiA 402: NMT start and
        "disable voltage"), safe whatever state a previous run left it in, and must answer; the
        encoder is put through NMT pre-operational -> operational and must send its TPDO, as
        CiA 406 encoders do on entering Operational.

        Raises
        ------
        BusOpenError
            If python-can cannot open the bus.
        DeviceTimeout
            If a device does not answer within ``open_timeout_s`` three times in a
            row; the bus is closed again.
        BackendError
            If the drive's SDO configuration fails (CiA 402); the bus is closed again.
        """
        with self._lock:
            self._require(Lifecycle.CLOSED, action="open")
            self._reset_state()
            warning = self.budget.warning
            (log.warning if warning else log.info)(
                warning
                or f"CAN bus budget: {self.budget.frames_per_tick} frames, "
                f"{self.budget.bits_per_tick} bits per tick, {self.budget.load_percent:.0f} % of "
                f"{self.config.bitrate / 1000:g} kbit/s at {self.config.rate_hz:g} Hz"
            )
            if self.config.reply_timeout_s * 1e6 < self.budget.bus_time_us:
                log.warning(
                    "reply_timeout_s = %g ms is shorter than the tick's %.0f µs on the wire: "
                    "replies will time out",
                    self.config.reply_timeout_s * 1e3,
                    self.budget.bus_time_us,
                )
            self._bus = self._open_bus()
            try:
                self.drive.configure(self._bus, self.config.open_timeout_s)
                self._drain()
                self._start_devices()
                # Once both answer (a silent device is named by the start-up check): the encoder's SDO check.
                self.encoder.configure(self._bus, self.config.open_timeout_s)
                self._drain(late=False)  # the devices' further answers to the start-up check itself
                self._take_drive()
            except BaseException:
                self._shutdown_bus()
                raise
            self._lifecycle = Lifecycle.OPEN

    def _start_devices(self, attempts: int = 3) -> None:
        """Ask each device until it answers, then take their first readings.

        A glitch at start-up must not fail configure.
        """
        drive_ok = encoder_ok = False
        for _ in range(attempts):
            if not encoder_ok:
                for frame in self.encoder.start_frames():
                    self._send(frame)
            if not drive_ok:
                for frame in self.drive.start_frames():
                    self._send(frame)
            need = {
                device: n
                for device, n, got in (
                    (DRIVE, self.drive.answers_per_tick, drive_ok),
                    (ENCODER, 1, encoder_ok),
                )
                if not got
            }
            missing = self._collect(need, self.config.open_timeout_s, time.perf_counter())
            drive_ok = drive_ok or (DRIVE not in missing and self.drive.accept())
            encoder_ok = encoder_ok or (ENCODER not in missing and self.encoder.take_first())
            if drive_ok and encoder_ok:
                return
        device = DRIVE if not drive_ok else ENCODER
        raise self._not_answering(
            device, f"the start-up check (NMT start, the drive's start frames; {attempts} tries)"
        )

    def _run_steps(
        self, steps: Iterator[Step], on_missing: Callable[[Step], None], attempts: int = 3
    ) -> None:
        """Send each step of a drive's sequence and collect its answers.

        A step with a SYNC is one tick (paced at the period, answers within ``reply_timeout_s``); its
        sequence decides what a lost answer means. Any other step is sent ``attempts`` times at most
        (it is idempotent: a lost answer must not fail activate), then ``on_missing``.
        """
        cfg = self.config
        for step in steps:
            for _ in range(1 if step.sync else attempts):
                if step.sync:  # keep SYNC at the tick period: a CST drive expects it there
                    time.sleep(max(self._last_sync + cfg.period - time.perf_counter(), 0.0))
                    self._last_sync = time.perf_counter()
                for frame in step.frames:
                    self._send(frame)
                need = {DRIVE: step.answers, **({ENCODER: 1} if step.sync else {})}
                missing = self._collect(
                    need, cfg.reply_timeout_s if step.sync else cfg.open_timeout_s, time.perf_counter()
                )
                answered = DRIVE not in missing and self.drive.accept()
                if answered:
                    break
            if not answered and not step.sync:
                on_missing(step)
            self._take_drive()

    def enable(self) -> None:
        """Command zero torque and enable the drive (MIT: enter motor mode; CiA 402: its state machine).

        Raises
        ------
        DeviceTimeout
            If the drive does not answer; its stop frames were sent, the backend stays open.
        DriveFault
            If a CiA 402 drive does not reach operation enabled; likewise.
        """
        with self._lock:
            self._require(Lifecycle.OPEN, Lifecycle.ENABLED, action="enable")
            if self._lifecycle is Lifecycle.ENABLED:
                return
            self._pending_torque = 0.0

            def missing(step: Step) -> None:
                self._safe_stop()
                raise self._not_answering(DRIVE, step.what)

            try:
                self._run_steps(self.drive.enable_steps(), missing)
            except BackendFault:
                self._safe_stop()
                raise
            self._applied = self._pending_torque
            self._lifecycle = Lifecycle.ENABLED

    def disable(self) -> None:
        """Command zero torque and disable the drive (MIT: exit motor mode; CiA 402: shutdown); answered.

        Raises
        ------
        DeviceTimeout
            If the drive does not answer (the frames were sent; the backend is open either way).
        DriveFault
            If a CiA 402 drive keeps its power stage on.
        """
        with self._lock:
            if self._lifecycle is Lifecycle.FAULTED:
                return  # the fault already sent zero torque and exit motor mode
            self._require(Lifecycle.OPEN, Lifecycle.ENABLED, action="disable")
            self._lifecycle = Lifecycle.OPEN
            self._pending_torque = 0.0
            self._applied = 0.0

            def missing(step: Step) -> None:
                raise self._not_answering(DRIVE, step.what)

            self._run_steps(self.drive.disable_steps(), missing)

    def emergency_stop(self) -> None:
        """Send the drive's stop frames at once, torque-off first (MIT: "exit motor mode"; CiA 402: quick
        stop by SDO); no waiting. Stays open."""
        with self._lock:
            self._counts["emergency_stops"] += 1
            if self._bus is not None:
                self._pending_torque = 0.0
                for frame in self.drive.stop_frames(urgent=True):
                    self._send(frame)
            self._applied = 0.0
            if self._lifecycle is Lifecycle.ENABLED:
                self._lifecycle = Lifecycle.OPEN
            log.warning("emergency stop: stop frames sent to %s", self._names[DRIVE])

    def close(self) -> None:
        """Zero torque and exit motor mode (best effort, no waiting), then shut the bus down; idempotent.

        A latched fault is cleared: ``open()`` may follow.
        """
        with self._lock:
            if self._bus is not None:
                self._safe_stop()
                self._shutdown_bus()
            self._fault = None
            self._recovering = False
            self._lifecycle = Lifecycle.CLOSED

    # ================================================================ the tick
    def exchange(self, tau: float) -> SeaState:
        """One tick: SYNC and a torque command out, the encoder's TPDO and the drive's reply in.

        Parameters
        ----------
        tau
            Actuator torque [N·m or N] to apply over the next period; ignored
            (zero sent) unless enabled, and while recovering from bus-off.

        Returns
        -------
        SeaState
            The sample at this tick's SYNC: time ``ticks / rate_hz``, the
            drive's position and velocity (times ``transmission``), the encoder's
            load position (or θA minus its deflection), τA applied over the
            period just ended and τL = K(θA − θL). A device that did not answer
            contributes its last values.

        Raises
        ------
        BackendFault
            On a fault (see the module table), after zero torque and exit
            motor mode were sent; raised again on every call until :meth:`close`.
        BackendError
            If the backend is closed.
        """
        with self._lock:
            if self._fault is not None:
                raise self._fault
            self._require(Lifecycle.OPEN, Lifecycle.ENABLED, action="exchange")
            counts = self._counts
            counts["ticks"] += 1
            tick = counts["ticks"]
            self._tick_frames = self._tick_bits = 0
            self._drain()
            enabled = self._lifecycle is Lifecycle.ENABLED and not self._recovering
            sent_at = self._last_sync = time.perf_counter()
            for frame in self.drive.tick_frames(self._sync, self._clamped(tau if enabled else 0.0), enabled):
                self._send(frame)
            missing = self._collect(
                {DRIVE: self.drive.answers_per_tick, ENCODER: 1}, self.config.reply_timeout_s, sent_at
            )
            self.drive.end_tick()
            answered = DRIVE not in missing and self.drive.accept()
            if answered:
                self._take_drive()
                self._consecutive[DRIVE] = 0
            else:
                self._miss(DRIVE, "lost")
            reading = (
                self.encoder.accept(tick, self.config.period, self._theta_a)
                if ENCODER not in missing
                else "lost"
            )
            if reading == "ok":
                self._consecutive[ENCODER] = 0
            else:
                self._miss(ENCODER, reading)
            self._poll_bus_state(tick)
            self._check_faults(answered and ENCODER not in missing)
            state = self._sample(tick)
            self._applied = self._pending_torque if self._lifecycle is Lifecycle.ENABLED else 0.0
            self._last_tick_frames, self._last_tick_bits = self._tick_frames, self._tick_bits
            return state

    def _sample(self, tick: int) -> SeaState:
        """Build the SeaState from the held values."""
        cfg = self.config
        theta_a, omega_a = self._theta_a, self._omega_a
        reading, rate = self.encoder.position, self.encoder.velocity
        if cfg.encoder_measures == "deflection":
            theta_l, omega_l = theta_a - reading, omega_a - rate
        else:
            theta_l, omega_l = reading, rate
        return SeaState(
            tick * cfg.period,
            theta_a,
            omega_a,
            theta_l,
            omega_l,
            self._applied,
            cfg.stiffness * (theta_a - theta_l),
        )

    # ================================================================ frames out
    def _clamped(self, tau: float) -> float:
        """Motor torque for actuator torque ``tau``, clamped to the drive's range.

        The clamped torque is recorded as the one to report.
        """
        if not math.isfinite(tau):
            self._counts["rejected.non_finite"] += 1
            tau = 0.0
        drive, ratio = self.drive, self.config.transmission
        wanted = min(max(tau * ratio, drive.t_min), drive.t_max)
        if tau * ratio != wanted:
            self._counts["clamped.torque"] += 1
        self._pending_torque = wanted / ratio
        return wanted

    def _send(self, msg: can.Message) -> None:
        """Send one frame; a failure is counted (the missing replies then count as lost)."""
        assert self._bus is not None
        try:
            self._bus.send(msg, timeout=self.config.reply_timeout_s)
        except (can.CanError, OSError) as err:
            self._counts["send_errors"] += 1
            log.debug("send failed: %s", err)
            return
        self._counts["frames_sent"] += 1
        self._tick_frames += 1
        self._tick_bits += _BITS[msg.dlc]

    def _safe_stop(self) -> None:
        """The drive's stop frames (zero torque, torque off), without waiting (their answers are consumed)."""
        self._pending_torque = 0.0
        for frame in self.drive.stop_frames(urgent=False):
            self._send(frame)
        self._applied = 0.0

    # ================================================================ frames in
    def _drain(self, late: bool = True) -> None:
        """Handle the frames received so far: error frames, heartbeats, late replies (counted if ``late``)."""
        assert self._bus is not None
        while (msg := self._bus.recv(0.0)) is not None:
            device = self._dispatch(msg, 0.0)
            if device is not None and late:
                self._counts[f"late.{device}"] += 1
        self.drive.discard()
        self.encoder.discard()

    def _collect(self, need: dict[str, int], timeout: float, sent_at: float) -> list[str]:
        """Receive until each device in ``need`` answered that many times or ``timeout`` passed.

        Stops early when the controller goes bus-off meanwhile. Returns the
        devices still missing; the newest answers are in the adapters.
        """
        assert self._bus is not None
        self.drive.discard()
        self.encoder.discard()
        want = dict(need)
        clock = time.perf_counter
        deadline = clock() + timeout
        was_off = self._frame_state is BusHealthState.BUS_OFF
        while want:
            # Past the deadline, still take what is already queued: a stall of this
            # process must not turn answers that did arrive into losses.
            msg = self._bus.recv(max(deadline - clock(), 0.0))
            if msg is None:
                break
            device = self._dispatch(msg, sent_at)
            if not was_off and self._frame_state is BusHealthState.BUS_OFF:
                break  # just went bus-off: nothing more will arrive this tick
            if device in want:
                want[device] -= 1
                if not want[device]:
                    del want[device]
        return list(want)

    def _dispatch(self, msg: can.Message, sent_at: float) -> str | None:
        """Classify one received frame; return the device whose valid answer it is, if any.

        A drive reply that answers a frame sent without waiting (emergency
        stop, fault stop) is consumed as an acknowledgement and returns ``None``.
        """
        counts = self._counts
        counts["frames_received"] += 1
        self._tick_frames += 1
        if msg.is_error_frame:
            counts["error_frames"] += 1
            state = state_from_error_frame(msg)
            if state is not None:
                self._set_frame_state(state)
            return None
        self._tick_bits += _BITS[min(msg.dlc, 8)]
        try:
            device = self._decode(msg)
        except WrongLengthError:
            device, kind = None, "wrong_length"
        except RawValueOutOfRangeError:
            device, kind = None, "out_of_range"
        except UnexpectedIdError:
            device, kind = None, "unknown_id"
        except MalformedFrameError:
            device, kind = None, "bad_frame"
        else:
            kind = ""
        if kind:
            counts[f"malformed.{kind}"] += 1
        elif device is not None and sent_at:
            latency = time.perf_counter() - sent_at
            if latency > self._latency_max[device]:
                self._latency_max[device] = latency
        return device

    def _decode(self, msg: can.Message) -> str | None:
        """Decode a data frame (into the drive or encoder adapter); return whose answer it is.

        Raises
        ------
        MalformedFrameError, UnexpectedIdError
            Via the codecs; ``WrongLengthError`` for a DLC the frame's protocol never uses.
        """
        data = payload_of(msg)
        ident = msg.arbitration_id
        answer = self.drive.decode(ident, data)
        if answer is not None:
            return DRIVE if answer else None
        reading = self.encoder.decode(ident, data)
        if reading is not None:
            return ENCODER if reading else None
        raise UnexpectedIdError("arbitration id", ident, (*self.drive.reply_ids, *self.encoder.reply_ids))

    # ================================================================ samples
    def _take_drive(self) -> None:
        """The drive adapter's newest position and velocity, at the actuator (times ``transmission``)."""
        ratio = self.config.transmission
        self._theta_a = ratio * self.drive.position
        self._omega_a = ratio * self.drive.velocity

    def _miss(self, device: str, reason: str) -> None:
        """A device gave nothing usable this tick: count it toward the consecutive-loss fault."""
        if reason == "lost":
            self._counts[f"lost.{device}"] += 1
        self._consecutive[device] += 1
        self._miss_reason[device] = reason

    # ================================================================ bus state and faults
    def _set_frame_state(self, state: BusHealthState) -> None:
        """Take the controller state an error frame announced; count entries into bus-off."""
        if state is BusHealthState.BUS_OFF and self._frame_state is not BusHealthState.BUS_OFF:
            self._counts["bus_off_events"] += 1
            log.error("CAN controller reports bus-off")
        self._frame_state = state

    def _poll_bus_state(self, tick: int) -> None:
        """Read python-can's ``bus.state`` every ``state_poll_ticks`` ticks (interfaces that report it)."""
        every = self.config.state_poll_ticks
        if not every or tick % every or self._bus is None:
            return
        polled = state_from_bus_state(self._bus.state)
        if polled is BusHealthState.BUS_OFF and self._polled_state is not BusHealthState.BUS_OFF:
            self._counts["bus_off_events"] += 1
        self._polled_state = polled

    @property
    def bus_state(self) -> BusHealthState:
        """The worse of what error frames and ``bus.state`` report."""
        a, b = self._frame_state, self._polled_state
        return a if _SEVERITY[a] >= _SEVERITY[b] else b

    def _check_faults(self, all_answered: bool) -> None:
        """End of tick: bus-off policy, recovery progress, consecutive losses, stuck encoder."""
        cfg = self.config
        if self._recovering:
            if all_answered:
                self._finish_restart()
            elif time.monotonic() > self._restart_deadline:
                self._restart_or_fault("the devices did not answer after the restart")
            return
        reported = self.drive.fault()
        if reported:
            self._trip(
                DriveFault(
                    self._names[DRIVE],
                    reported,
                    "the drive took its torque off by itself: read its error code (603Fh) and EMCY, clear "
                    "the cause, then configure again (a fault reset is part of activate)",
                )
            )
        if self.bus_state is BusHealthState.BUS_OFF:
            if cfg.bus_off_policy == "fault":
                self._trip(
                    BusOffError(
                        "CAN controller went bus-off",
                        "check termination, wiring and that every node uses the same bitrate; "
                        "close() and open() to recover, or set bus_off_policy: restart",
                    )
                )
            self._restart_or_fault("bus-off")
            return
        for device in _DEVICES:
            n = self._consecutive[device]
            if n < cfg.max_consecutive_losses:
                continue
            if self._miss_reason[device] == "jump":
                self._trip(
                    SensorFault(
                        self._names[device],
                        f"reading jumped by more than encoder_max_step = {cfg.encoder_max_step:g} "
                        f"for {n} ticks in a row",
                        "an encoder glitch or a lost count: check the encoder's cable and shield, "
                        "then re-home",
                    )
                )
            self._trip(
                DeviceTimeout(
                    self._names[device],
                    f"no valid answer for {n} ticks in a row "
                    f"(reply timeout {cfg.reply_timeout_s * 1e3:g} ms)",
                    "check power, wiring and ids; rising late.* counts mean the reply timeout is too short",
                )
            )
        stuck = self.encoder.fault(self._theta_a)
        if stuck:
            self._trip(
                SensorFault(
                    self._names[ENCODER],
                    stuck,
                    "the encoder answers but does not measure: check its mounting and its firmware state",
                )
            )

    def _restart_or_fault(self, why: str) -> None:
        """Start a bus restart (policy ``restart``) or fault when none is left."""
        cfg = self.config
        if self._restarts >= cfg.max_restarts:
            self._trip(
                BusOffError(
                    f"CAN bus did not recover ({why}) after {self._restarts} restart(s)",
                    "check termination, wiring and bitrates; close() and open() to try again",
                )
            )
        self._restarts += 1
        self._counts["recovery_attempts"] += 1
        self._recovering = True
        self._applied = 0.0
        self._restart_deadline = time.monotonic() + cfg.restart_timeout_s
        log.warning(
            "CAN %s: restarting the bus (attempt %d of %d), zero torque",
            why,
            self._restarts,
            cfg.max_restarts,
        )
        self._shutdown_bus()
        try:
            self._bus = self._open_bus()
        except BusOpenError as err:
            self._trip(BusOffError(f"bus restart failed: {err.message}", err.hint))

    def _finish_restart(self) -> None:
        """Both devices answer again: bus active, the drive re-enabled (resume frames) if it was enabled."""
        self._recovering = False
        self._frame_state = self._polled_state = BusHealthState.ACTIVE
        self._consecutive = dict.fromkeys(_DEVICES, 0)
        self._counts["recoveries"] += 1
        if self._lifecycle is Lifecycle.ENABLED:
            for frame in self.drive.resume_frames():
                self._send(frame)
        log.warning("CAN bus recovered after %d restart(s)", self._restarts)

    def _trip(self, fault: BackendFault) -> NoReturn:
        """Latch ``fault``, send the drive's stop frames, and raise."""
        self._fault = fault
        self._last_fault = str(fault)
        self._counts["faults"] += 1
        self._recovering = False
        if self._bus is not None:
            self._safe_stop()
        self._lifecycle = Lifecycle.FAULTED
        log.error("FAULT: %s", fault)
        raise fault

    def _not_answering(self, device: str, what: str) -> DeviceTimeout:
        """The DeviceTimeout for ``device`` not answering ``what``, with what to check."""
        cfg = self.config
        if device == DRIVE:
            hint = self.drive.hint()
        else:
            hint = self.encoder.hint()
        return DeviceTimeout(
            self._names[device],
            f"no answer to {what} within {cfg.open_timeout_s * 1e3:g} ms on {cfg.interface}:{cfg.channel}",
            hint,
        )

    # ================================================================ the bus
    def _open_bus(self) -> can.BusABC:
        """A python-can bus from the config, or a BusOpenError that says what to check."""
        cfg = self.config
        try:
            return open_bus(cfg.interface, cfg.channel, cfg.bitrate, **cfg.bus_kwargs)
        except (can.CanError, OSError, ImportError, ValueError, NotImplementedError) as err:
            raise BusOpenError(
                f"cannot open the {cfg.interface!r} bus on channel {cfg.channel!r} "
                f"at {cfg.bitrate} bit/s: {err}",
                "check the interface name, channel and bus_options (socketcan: `ip link show`; "
                "the link must be up with this bitrate; socketcand: the server, e.g. `sea twin`, "
                "listens on host:port), that the adapter is plugged in and its driver installed",
            ) from err

    def _shutdown_bus(self) -> None:
        """Release the bus (the interface's resources); idempotent."""
        if self._bus is not None:
            try:
                self._bus.shutdown()
            finally:
                self._bus = None

    # ================================================================ diagnostics
    def health(self) -> Health:
        """Counters, states and the bus budget, as flat diagnostics entries.

        Keys: ``drive`` (the protocol), ``lifecycle``, ``status`` (``ok``, ``recovering: ...`` or
        ``fault: ...``), ``ticks``, ``frames_sent``, ``frames_received``,
        ``lost.drive``/``lost.encoder``, ``consecutive_lost.*``, ``late.*``,
        ``latency_max_us.*``, ``malformed.wrong_length``/``unknown_id``/
        ``out_of_range``/``bad_frame``, ``clamped.torque``,
        ``rejected.non_finite``, ``encoder.jumps``, ``encoder.stuck_ticks``,
        ``encoder.nmt_state``, ``error_frames``, ``bus_state`` (active,
        warning, passive, bus-off), ``bus_off_events``, ``recovery_attempts``,
        ``recoveries``, ``send_errors``, ``emergency_stops``, ``faults``,
        ``last_fault``, ``budget.*`` (see :meth:`BusBudget.as_health`) and the
        measured ``load.frames_last_tick``, ``load.bits_last_tick`` (worst-case
        length of the data frames the last tick carried), ``load.percent_last_tick``; then the drive
        adapter's own (MIT: ``saturated.velocity``/``torque``, replies at a range edge; CiA 402:
        ``drive.state``, ``drive.statusword``, ``drive.last_emcy``, ``drive.emcy``, ``drive.nmt_state``,
        ``drive.heartbeats_sent``, ``drive.heartbeat_consumer_ms``, ``drive.sdo_acks``,
        ``drive.sdo_stale_answers``: answers to an earlier request that configure dropped).
        """
        with self._lock:
            cfg = self.config
            if self._fault is not None:
                status = f"fault: {self._last_fault}"
            elif self._recovering:
                status = f"recovering: bus restart {self._restarts} of {cfg.max_restarts}"
            else:
                status = "ok"
            out: Health = {
                "backend": "can",
                "interface": cfg.interface,
                "channel": cfg.channel,
                "bitrate": cfg.bitrate,
                "drive": cfg.drive,
                "lifecycle": self._lifecycle.value,
                "status": status,
                **self._counts,
                **self.drive.health(),
                **{f"consecutive_lost.{d}": self._consecutive[d] for d in _DEVICES},
                **{f"latency_max_us.{d}": round(self._latency_max[d] * 1e6, 1) for d in _DEVICES},
                **self.encoder.health(),
                "bus_state": self.bus_state.value,
                "last_fault": self._last_fault,
                **self.budget.as_health(),
                "load.frames_last_tick": self._last_tick_frames,
                "load.bits_last_tick": self._last_tick_bits,
                "load.percent_last_tick": round(100.0 * self._last_tick_bits * cfg.rate_hz / cfg.bitrate, 3),
            }
            return out
