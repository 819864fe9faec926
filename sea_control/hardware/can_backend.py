"""The CAN backend: an MIT-mode drive and a CiA 406 encoder on a python-can bus.

One tick (:meth:`CanBackend.exchange`), about 420 bits at 1 Mbit/s:

1. drain frames that arrived since the last tick (late replies, error frames);
2. send SYNC (0x080): the encoder samples and answers with its TPDO;
3. send the MIT command to the drive, torque only (p = v = kp = kd = 0);
   the drive answers with its 6- or 8-byte state reply;
4. wait up to ``reply_timeout_s`` for both answers, then build the sample.

The sample is the state at the SYNC, before this tick's torque acts (the
torque acts over the next period, as on real hardware), so ``tau_a`` of the
sample is the torque commanded in the previous tick: as the driver asked,
clamped to the drive's MIT range, zero when not enabled. The wire's 12-bit
quantisation is not in it (one code is 8.8 mN·m on an AK80-9; a commanded zero
is sent as the code nearest zero, 4.4 mN·m off). With
``torque_error_feedback`` (default) each frame carries the previous frame's
quantisation error, so the torque on the wire averages to ``tau_a``.

Fault reactions (see :meth:`CanBackend.health` for the counter names):

===============================  ==============================================  =========================
event                            reaction                                        diagnostics entry
===============================  ==============================================  =========================
reply slow but within timeout    none                                            ``latency_max_us.*``
reply missing or late            hold the device's last values                   ``lost.*``, ``late.*``
malformed frame                  drop it; a missing reply then counts as lost    ``malformed.<kind>``
torque beyond the MIT range      clamp to the range edge                         ``clamped.torque``
NaN/inf torque                   send zero torque instead                        ``rejected.non_finite``
encoder jump > encoder_max_step  reject the sample, hold the last one            ``encoder.jumps``
N ticks lost/rejected in a row   fault: DeviceTimeout / SensorFault              ``last_fault``, ``faults``
encoder stuck (when enabled)     fault: SensorFault                              ``encoder.stuck_ticks``
error frame, warning/passive     count, report the state, carry on               ``error_frames``, ``bus_state``
bus-off, policy ``fault``        fault: BusOffError                              ``bus_off_events``
bus-off, policy ``restart``      zero torque, hold the sample, reopen the bus;   ``recovery_attempts``,
                                 resume when both devices answer; BusOffError    ``recoveries``, ``status``
                                 after ``max_restarts``
===============================  ==============================================  =========================

A reply later than a whole tick period cannot be told from the next tick's
(the MIT reply carries no sequence number): it would be taken as that tick's,
one period stale. Replies that arrive between ticks are drained and counted late.

Every fault sends a zero-torque command and then "exit motor mode" before it
is raised, as far as the bus allows. A bus-off controller cannot send: the
drive's own CAN timeout (bgkatz firmware ``CAN_TIMEOUT``; set it) is then what
stops a stale torque, and the first frames after recovery are zero torque.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from typing import NoReturn

import can

from sea_control.core.types import SeaState

from .backend import Backend, Health, Lifecycle
from .budget import BusBudget, bus_budget, frame_bits
from .bus_health import BusHealthState, state_from_bus_state, state_from_error_frame
from .can_config import SYNC_COB_ID, CanBackendConfig
from .cia406 import EncoderSample, NmtCommand, decode_heartbeat, decode_tpdo, heartbeat_cob_id, nmt_message
from .errors import (
    BackendFault,
    BusOffError,
    BusOpenError,
    DeviceTimeout,
    MalformedFrameError,
    RawValueOutOfRangeError,
    SensorFault,
    UnexpectedIdError,
)
from .frames import make_message, payload_of
from .mit_protocol import (
    REPLY_DLCS,
    MitCommand,
    MitReply,
    MitSpecial,
    command_message,
    decode_command,
    decode_reply,
    encode_command,
    special_message,
)

__all__ = ["CanBackend"]

log = logging.getLogger(__name__)

DRIVE = "drive"
ENCODER = "encoder"
_DEVICES = (DRIVE, ENCODER)
_BITS = tuple(frame_bits(n) for n in range(9))
_SEVERITY = {BusHealthState.ACTIVE: 0, BusHealthState.WARNING: 1, BusHealthState.PASSIVE: 2, BusHealthState.BUS_OFF: 3}
_MALFORMED_KINDS = ("wrong_length", "unknown_id", "out_of_range", "bad_frame")


class _WrongLength(MalformedFrameError):
    """A frame on a known id with a length its protocol never uses (counted as ``malformed.wrong_length``)."""

    def __init__(self, what: str, data: bytes) -> None:
        super().__init__(f"{what} with {len(data)} bytes", data)


class CanBackend(Backend):
    """Backend speaking the MIT drive protocol and CiA 406 over a python-can bus.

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
        self._limits = config.limits
        self._encoder = config.encoder
        self._tpdo_id = config.tpdo_id
        self._heartbeat_id = heartbeat_cob_id(config.encoder.node_id)
        self._span = self._limits.p_max - self._limits.p_min
        enc = config.encoder
        self._enc_span = 0.0 if enc.signed else (enc.measuring_range or 1 << 32) * enc.position_lsb
        self._names = {
            DRIVE: f"drive (MIT motor id {config.motor_id})",
            ENCODER: f"encoder (CANopen node {config.encoder.node_id})",
        }
        self.budget: BusBudget = bus_budget(
            (8, 0),
            (config.mit_reply_dlc, config.encoder.dlc),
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
                "saturated.velocity",
                "saturated.torque",
                "rejected.non_finite",
                "encoder.jumps",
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
        self._acks_expected = 0
        self._reply: MitReply | None = None
        self._tpdo: EncoderSample | None = None
        self._pending_torque = 0.0
        self._torque_residual = 0.0  # N·m at the motor not yet sent (torque_error_feedback)
        self._reply_half_codes = (
            (0.5 * self._limits.step("position"), 0.5 * self._limits.step("velocity")) if self.config.mit_reply_truncated else (0.0, 0.0)
        )
        self._fault: BackendFault | None = None
        self._last_fault = ""
        self._frame_state = BusHealthState.ACTIVE
        self._polled_state = BusHealthState.ACTIVE
        self._recovering = False
        self._restart_deadline = 0.0
        self._restarts = 0
        self._nmt_state = "unknown"
        self._tick_frames = self._tick_bits = 0
        self._last_tick_frames = self._last_tick_bits = 0
        self._applied = 0.0
        self._theta_a = 0.0
        self._omega_a = 0.0
        self.velocity_pinned = False
        """The last drive reply's velocity sat at the MIT range edge: the true speed is unknown (at or beyond it)."""
        self._last_wrapped: float | None = None
        self._turns = 0
        self._enc_pos = 0.0
        self._enc_vel = 0.0
        self._enc_tick = 0
        self._enc_turns = 0
        self._stuck_raw: int | None = None
        self._stuck_ticks = 0
        self._stuck_from = 0.0

    # ================================================================ lifecycle
    def open(self) -> None:
        """Open the bus, start the encoder (NMT), check both devices answer, log the budget.

        The drive is sent "exit motor mode" (safe whatever state a previous run
        left it in) and must reply; the encoder is put through NMT
        pre-operational -> operational and must send its TPDO, as CiA 406
        encoders do on entering Operational.

        Raises
        ------
        BusOpenError
            If python-can cannot open the bus.
        DeviceTimeout
            If a device does not answer within ``open_timeout_s`` three times in a
            row; the bus is closed again.
        """
        with self._lock:
            self._require(Lifecycle.CLOSED, action="open")
            self._reset_state()
            warning = self.budget.warning
            (log.warning if warning else log.info)(
                warning
                or f"CAN bus budget: {self.budget.frames_per_tick} frames, {self.budget.bits_per_tick} bits per tick, "
                f"{self.budget.load_percent:.0f} % of {self.config.bitrate / 1000:g} kbit/s at {self.config.rate_hz:g} Hz"
            )
            if self.config.reply_timeout_s * 1e6 < self.budget.bus_time_us:
                log.warning(
                    "reply_timeout_s = %g ms is shorter than the tick's %.0f µs on the wire: replies will time out",
                    self.config.reply_timeout_s * 1e3,
                    self.budget.bus_time_us,
                )
            self._bus = self._open_bus()
            try:
                self._drain()
                reply, tpdo = self._start_devices()
                self._accept_drive(reply)
                self._enc_pos, self._enc_vel = tpdo.position, tpdo.velocity or 0.0
            except BaseException:
                self._shutdown_bus()
                raise
            self._lifecycle = Lifecycle.OPEN

    def _start_devices(self, attempts: int = 3) -> tuple[MitReply, EncoderSample]:
        """Ask each device until it answers (a glitch at start-up must not fail configure)."""
        reply: MitReply | None = None
        tpdo: EncoderSample | None = None
        node = self._encoder.node_id
        for _ in range(attempts):
            if tpdo is None:
                self._send(nmt_message(NmtCommand.ENTER_PRE_OPERATIONAL, node))
                self._send(nmt_message(NmtCommand.START_REMOTE_NODE, node))
            if reply is None:
                self._send(special_message(self.config.motor_id, MitSpecial.EXIT_MOTOR_MODE))
            need = {device: 1 for device, got in ((DRIVE, reply), (ENCODER, tpdo)) if got is None}
            self._collect(need, self.config.open_timeout_s, time.perf_counter())
            reply, tpdo = reply or self._reply, tpdo or self._tpdo
            if reply is not None and tpdo is not None:
                return reply, tpdo
        device = DRIVE if reply is None else ENCODER
        raise self._not_answering(device, f"the start-up check (NMT start, exit motor mode; {attempts} tries)")

    def enable(self) -> None:
        """Command zero torque, then enter motor mode; both must be answered.

        Raises
        ------
        DeviceTimeout
            If the drive does not answer; zero torque and exit were sent, the backend stays open.
        """
        with self._lock:
            self._require(Lifecycle.OPEN, Lifecycle.ENABLED, action="enable")
            if self._lifecycle is Lifecycle.ENABLED:
                return
            self._send(self._command_frame(0.0))
            self._send(special_message(self.config.motor_id, MitSpecial.ENTER_MOTOR_MODE))
            if self._collect({DRIVE: 2}, self.config.open_timeout_s, time.perf_counter()) or self._reply is None:
                self._safe_stop()
                raise self._not_answering(DRIVE, "enter motor mode")
            self._accept_drive(self._reply)
            self._applied = self._pending_torque
            self._lifecycle = Lifecycle.ENABLED

    def disable(self) -> None:
        """Command zero torque, then exit motor mode; both must be answered.

        Raises
        ------
        DeviceTimeout
            If the drive does not answer (the frames were sent; the backend is open either way).
        """
        with self._lock:
            if self._lifecycle is Lifecycle.FAULTED:
                return  # the fault already sent zero torque and exit motor mode
            self._require(Lifecycle.OPEN, Lifecycle.ENABLED, action="disable")
            self._lifecycle = Lifecycle.OPEN
            self._send(self._command_frame(0.0))
            self._send(special_message(self.config.motor_id, MitSpecial.EXIT_MOTOR_MODE))
            self._applied = 0.0
            if self._collect({DRIVE: 2}, self.config.open_timeout_s, time.perf_counter()) or self._reply is None:
                raise self._not_answering(DRIVE, "exit motor mode")
            self._accept_drive(self._reply)

    def emergency_stop(self) -> None:
        """Send "exit motor mode" at once, then a zero-torque command; no waiting. Stays open."""
        with self._lock:
            self._counts["emergency_stops"] += 1
            if self._bus is not None:
                self._send(special_message(self.config.motor_id, MitSpecial.EXIT_MOTOR_MODE))
                self._send(self._command_frame(0.0))
                self._acks_expected += 2
            self._applied = 0.0
            if self._lifecycle is Lifecycle.ENABLED:
                self._lifecycle = Lifecycle.OPEN
            log.warning("emergency stop: exit motor mode sent to %s", self._names[DRIVE])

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
            sent_at = time.perf_counter()
            self._send(self._sync)
            self._send(self._command_frame(tau if enabled else 0.0))
            self._collect({DRIVE: 1, ENCODER: 1}, self.config.reply_timeout_s, sent_at)
            self._acks_expected = 0
            reply, sample = self._reply, self._tpdo
            if reply is not None:
                self._accept_drive(reply)
                self._consecutive[DRIVE] = 0
            else:
                self._miss(DRIVE, "lost")
            if sample is not None:
                self._accept_encoder(sample, tick)
            else:
                self._miss(ENCODER, "lost")
            self._poll_bus_state(tick)
            self._check_faults(reply is not None and sample is not None)
            state = self._sample(tick)
            self._applied = self._pending_torque if self._lifecycle is Lifecycle.ENABLED else 0.0
            self._last_tick_frames, self._last_tick_bits = self._tick_frames, self._tick_bits
            return state

    def _sample(self, tick: int) -> SeaState:
        """Build the SeaState from the held values."""
        cfg = self.config
        theta_a, omega_a = self._theta_a, self._omega_a
        if cfg.encoder_measures == "deflection":
            theta_l, omega_l = theta_a - self._enc_pos, omega_a - self._enc_vel
        else:
            theta_l, omega_l = self._enc_pos, self._enc_vel
        return SeaState(
            tick * cfg.period, theta_a, omega_a, theta_l, omega_l, self._applied, cfg.stiffness * (theta_a - theta_l)
        )

    # ================================================================ frames out
    def _command_frame(self, tau: float) -> can.Message:
        """Torque-only MIT command for actuator torque ``tau``; records it, clamped, as the torque to report."""
        if not math.isfinite(tau):
            self._counts["rejected.non_finite"] += 1
            tau = 0.0
        lim, ratio = self._limits, self.config.transmission
        wanted = min(max(tau * ratio, lim.t_min), lim.t_max)
        if tau * ratio != wanted:
            self._counts["clamped.torque"] += 1
        # First-order error feedback (CanBackendConfig.torque_error_feedback): the residual
        # stays within one 12-bit code; it is dropped at a zero command and at the clamp.
        sent = wanted + self._torque_residual if self.config.torque_error_feedback and wanted != 0.0 else wanted
        encoded = encode_command(MitCommand(0.0, 0.0, 0.0, 0.0, sent), lim)
        on_wire = decode_command(encoded.data, lim).torque
        self._torque_residual = sent - on_wire if wanted != 0.0 and not encoded.clamped else 0.0
        self._pending_torque = wanted / ratio
        return command_message(self.config.motor_id, encoded)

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
        """Zero torque, then exit motor mode, without waiting (their replies are drained as acks)."""
        self._send(self._command_frame(0.0))
        self._send(special_message(self.config.motor_id, MitSpecial.EXIT_MOTOR_MODE))
        self._acks_expected += 2
        self._applied = 0.0

    # ================================================================ frames in
    def _drain(self) -> None:
        """Handle every frame already received: error frames, heartbeats, and late replies (counted)."""
        assert self._bus is not None
        while (msg := self._bus.recv(0.0)) is not None:
            device = self._dispatch(msg, 0.0)
            if device is not None:
                self._counts[f"late.{device}"] += 1
        self._reply = self._tpdo = None

    def _collect(self, need: dict[str, int], timeout: float, sent_at: float) -> list[str]:
        """Receive until each device in ``need`` answered that many times or ``timeout`` passed.

        Stops early when the controller goes bus-off meanwhile. Returns the
        devices still missing; the newest answers are in ``self._reply`` and ``self._tpdo``.
        """
        assert self._bus is not None
        self._reply = self._tpdo = None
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
        except _WrongLength:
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
        """Decode a data frame into ``self._reply``/``self._tpdo``; return whose answer it is.

        Raises
        ------
        MalformedFrameError, UnexpectedIdError
            Via the codecs; ``_WrongLength`` for a DLC the frame's protocol never uses.
        """
        data = payload_of(msg)
        ident = msg.arbitration_id
        if ident == self.config.mit_reply_id:
            if len(data) not in REPLY_DLCS:
                raise _WrongLength("MIT reply", data)
            reply = decode_reply(data, self._limits, self.config.motor_id)
            if self._acks_expected:
                self._acks_expected -= 1
                return None
            self._reply = reply
            return DRIVE
        if ident == self._tpdo_id:
            if len(data) != self._encoder.dlc:
                raise _WrongLength("TPDO", data)
            self._tpdo = decode_tpdo(data, self._encoder)
            return ENCODER
        if ident == self._heartbeat_id:
            if len(data) != 1:
                raise _WrongLength("heartbeat", data)
            self._nmt_state = decode_heartbeat(data).name.lower()
            return None
        raise UnexpectedIdError("arbitration id", ident, (self.config.mit_reply_id, self._tpdo_id, self._heartbeat_id))

    # ================================================================ samples
    def _accept_drive(self, reply: MitReply) -> None:
        """Take the drive's position (unwrapped across the ±P_MAX wrap) and velocity."""
        lim = self._limits
        p = reply.position
        if self._last_wrapped is not None:
            step = p - self._last_wrapped
            if step > 0.5 * self._span:
                self._turns -= 1
            elif step < -0.5 * self._span:
                self._turns += 1
        self._last_wrapped = p
        ratio = self.config.transmission
        # The firmware truncates (float_to_uint): a reading is the lower edge of its code's
        # interval, on average half a code low; read it at the middle (mit_reply_truncated).
        half_p, half_v = self._reply_half_codes
        self._theta_a = ratio * (p + self._turns * self._span + half_p)
        self._omega_a = ratio * (reply.velocity + half_v)
        self.velocity_pinned = reply.velocity <= lim.v_min or reply.velocity >= lim.v_max
        if self.velocity_pinned:
            self._counts["saturated.velocity"] += 1
        if reply.torque <= lim.t_min or reply.torque >= lim.t_max:
            self._counts["saturated.torque"] += 1

    def _accept_encoder(self, sample: EncoderSample, tick: int) -> None:
        """Take an encoder sample unless it jumped; differentiate it when the TPDO has no speed.

        An unsigned count that rolls over its measuring range (a single-turn
        encoder passing its zero) is unwrapped, like the MIT position.
        """
        cfg = self.config
        turns, span = self._enc_turns, self._enc_span
        position = sample.position + turns * span
        if span and abs(position - self._enc_pos) > 0.5 * span:  # the count rolled over its range
            turns += 1 if position < self._enc_pos else -1
            position = sample.position + turns * span
        if abs(position - self._enc_pos) > cfg.encoder_max_step:
            self._counts["encoder.jumps"] += 1
            self._miss(ENCODER, "jump")
            return
        self._consecutive[ENCODER] = 0
        self._enc_turns = turns
        if sample.velocity is not None:
            self._enc_vel = sample.velocity
        elif self._enc_tick:
            self._enc_vel = (position - self._enc_pos) / ((tick - self._enc_tick) * cfg.period)
        self._enc_pos = position
        self._enc_tick = tick
        if cfg.encoder_stuck_ticks:
            if sample.raw_position != self._stuck_raw:
                self._stuck_raw, self._stuck_ticks, self._stuck_from = sample.raw_position, 0, self._theta_a
            else:
                self._stuck_ticks += 1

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
                        f"reading jumped by more than encoder_max_step = {cfg.encoder_max_step:g} for {n} ticks in a row",
                        "an encoder glitch or a lost count: check the encoder's cable and shield, then re-home",
                    )
                )
            self._trip(
                DeviceTimeout(
                    self._names[device],
                    f"no valid answer for {n} ticks in a row (reply timeout {cfg.reply_timeout_s * 1e3:g} ms)",
                    "check power, wiring and ids; rising late.* counts mean the reply timeout is too short",
                )
            )
        if cfg.encoder_stuck_ticks and self._stuck_ticks >= cfg.encoder_stuck_ticks:
            moved = abs(self._theta_a - self._stuck_from)
            if moved > cfg.encoder_stuck_motion:
                self._trip(
                    SensorFault(
                        self._names[ENCODER],
                        f"stuck: the same count for {self._stuck_ticks} ticks while the actuator moved {moved:.3g}",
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
        log.warning("CAN %s: restarting the bus (attempt %d of %d), zero torque", why, self._restarts, cfg.max_restarts)
        self._shutdown_bus()
        try:
            self._bus = self._open_bus()
        except BusOpenError as err:
            self._trip(BusOffError(f"bus restart failed: {err.message}", err.hint))

    def _finish_restart(self) -> None:
        """Both devices answer again: bus active, motor mode restored if it was enabled."""
        self._recovering = False
        self._frame_state = self._polled_state = BusHealthState.ACTIVE
        self._consecutive = dict.fromkeys(_DEVICES, 0)
        self._counts["recoveries"] += 1
        if self._lifecycle is Lifecycle.ENABLED:
            self._send(special_message(self.config.motor_id, MitSpecial.ENTER_MOTOR_MODE))
            self._acks_expected += 1
        log.warning("CAN bus recovered after %d restart(s)", self._restarts)

    def _trip(self, fault: BackendFault) -> NoReturn:
        """Latch ``fault``, zero the torque, exit motor mode, and raise."""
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
            hint = (
                f"check that the drive is powered, that motor_id {cfg.motor_id} is its CAN id and "
                f"mit_reply_id 0x{cfg.mit_reply_id:03X} its master id, the bitrate ({cfg.bitrate} bit/s) "
                "and the 120 ohm termination at both ends"
            )
        else:
            hint = (
                f"check that the encoder is powered, node id {self._encoder.node_id}, the bitrate, and that "
                f"TPDO{self._encoder.tpdo} maps 6004h ({self._encoder.dlc} bytes) with synchronous transmission"
            )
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
            return can.Bus(interface=cfg.interface, channel=cfg.channel, bitrate=cfg.bitrate, **cfg.bus_kwargs)
        except (can.CanError, OSError, ImportError, ValueError, NotImplementedError) as err:
            raise BusOpenError(
                f"cannot open the {cfg.interface!r} bus on channel {cfg.channel!r} at {cfg.bitrate} bit/s: {err}",
                "check the interface name, channel and bus_options (socketcan: `ip link show`; the link must "
                "be up with this bitrate; socketcand: the server, e.g. `sea twin`, listens on host:port), that "
                "the adapter is plugged in and its driver installed",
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

        Keys: ``lifecycle``, ``status`` (``ok``, ``recovering: ...`` or
        ``fault: ...``), ``ticks``, ``frames_sent``, ``frames_received``,
        ``lost.drive``/``lost.encoder``, ``consecutive_lost.*``, ``late.*``,
        ``latency_max_us.*``, ``malformed.wrong_length``/``unknown_id``/
        ``out_of_range``/``bad_frame``, ``clamped.torque``,
        ``saturated.velocity``/``torque`` (replies at a range edge),
        ``rejected.non_finite``, ``encoder.jumps``, ``encoder.stuck_ticks``,
        ``encoder.nmt_state``, ``error_frames``, ``bus_state`` (active,
        warning, passive, bus-off), ``bus_off_events``, ``recovery_attempts``,
        ``recoveries``, ``send_errors``, ``emergency_stops``, ``faults``,
        ``last_fault``, ``budget.*`` (see :meth:`BusBudget.as_health`) and the
        measured ``load.frames_last_tick``, ``load.bits_last_tick`` (worst-case
        length of the data frames the last tick carried), ``load.percent_last_tick``.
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
                "lifecycle": self._lifecycle.value,
                "status": status,
                **self._counts,
                **{f"consecutive_lost.{d}": self._consecutive[d] for d in _DEVICES},
                **{f"latency_max_us.{d}": round(self._latency_max[d] * 1e6, 1) for d in _DEVICES},
                "encoder.stuck_ticks": self._stuck_ticks,
                "encoder.nmt_state": self._nmt_state,
                "bus_state": self.bus_state.value,
                "last_fault": self._last_fault,
                **self.budget.as_health(),
                "load.frames_last_tick": self._last_tick_frames,
                "load.bits_last_tick": self._last_tick_bits,
                "load.percent_last_tick": round(100.0 * self._last_tick_bits * cfg.rate_hz / cfg.bitrate, 3),
            }
            return out
