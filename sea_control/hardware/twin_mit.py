"""The twin's MIT-mode drive: motor mode, the latched command, its state replies and its CAN watchdog.

It answers what :class:`~sea_control.hardware.mit_drive.MitDrive` sends, as the reference firmware
does: every frame on ``motor_id`` is answered with a state reply on ``mit_reply_id``; the special
frames enter/exit motor mode or set the zero; an 8-byte command is latched, and in motor mode the
drive applies τ = kp(p − θ) + kd(v − θ̇) + τff, clamped to the model's torque range; outside motor
mode it applies zero torque. The reply's position is wrapped into ±P_MAX as the firmware sends it.
The CAN watchdog (``CAN_TIMEOUT``): in motor mode, a command older than the timeout is replaced by
zero torque (kp = kd = 0). Codec: :mod:`~sea_control.hardware.mit_protocol`.
"""

from __future__ import annotations

import logging
import time
from typing import Callable

import can

from .can_config import CanBackendConfig
from .frames import make_message
from .mit_protocol import (
    COMMAND_DLC,
    MitCommand,
    MitReply,
    MitSpecial,
    decode_command,
    encode_reply,
    special_kind,
)
from .twin_device import TwinDrive

__all__ = ["MitTwinDrive", "ZERO_COMMAND"]

log = logging.getLogger(__name__)

ZERO_COMMAND = MitCommand(0.0, 0.0, 0.0, 0.0, 0.0)
"""The command a drive holds before the first one and after its CAN timeout: no torque, kp = kd = 0."""


class MitTwinDrive(TwinDrive):
    """A simulated MIT-mode drive on the twin's bus.

    Parameters
    ----------
    config
        The backend's configuration (``motor_id``, ``mit_reply_id``, ``mit_reply_dlc``, the model's ranges).
    reply
        Sends a state reply through the twin's fault filters (drop, delay, corrupt, silent).
    motor_state
        Returns the motor's (position [rad], velocity [rad/s]) now, before the zero offset.
    can_timeout_s
        The CAN watchdog [s]; 0 (the firmware default) turns it off.
    counts
        The twin's counters: the watchdog adds to ``can_timeouts``.
    """

    def __init__(
        self,
        config: CanBackendConfig,
        reply: Callable[[can.Message], None],
        motor_state: Callable[[], tuple[float, float]],
        can_timeout_s: float,
        counts: dict[str, int],
    ) -> None:
        self.motor_id, self.reply_id = config.motor_id, config.mit_reply_id
        self.limits = config.limits
        self.can_timeout_s = can_timeout_s
        self._reply, self._motor_state, self._counts = reply, motor_state, counts
        self._reply_8 = config.mit_reply_dlc == 8
        self.motor_mode = False
        self.command = ZERO_COMMAND
        self.zero_offset = 0.0
        self.last_command_at: float | None = None
        """``time.perf_counter()`` of the last command frame (None: none yet)."""
        self.last_can_timeout_at: float | None = None
        """``time.perf_counter()`` of the last CAN timeout (None: none yet)."""

    # ------------------------------------------------------------------ what it applies
    @property
    def position(self) -> float:
        """Output position as the firmware sees it [rad], before wrapping."""
        return self._motor_state()[0] - self.zero_offset

    @property
    def torque(self) -> float:
        """Motor torque applied now [N·m]: zero outside motor mode, clamped to the model's range."""
        if not self.motor_mode:
            return 0.0
        c = self.command
        omega = self._motor_state()[1]
        tau = c.kp * (c.position - self.position) + c.kd * (c.velocity - omega) + c.torque
        return min(max(tau, self.limits.t_min), self.limits.t_max)

    # ------------------------------------------------------------------ frames in
    def handle(self, ident: int, data: bytes) -> bool:
        """Take a frame on ``motor_id``: obey it, then reply (the firmware answers every frame)."""
        if ident != self.motor_id:
            return False
        self._on_frame(data)
        return True

    def _on_frame(self, data: bytes) -> None:
        """Obey a special frame or latch a command, then reply."""
        special = special_kind(data)
        if special is MitSpecial.ENTER_MOTOR_MODE:
            self.motor_mode = True
        elif special is MitSpecial.EXIT_MOTOR_MODE:
            self.motor_mode = False
        elif special is MitSpecial.SET_ZERO_POSITION:
            self.zero_offset += self.position
        elif len(data) == COMMAND_DLC:
            self.command = decode_command(data, self.limits)
            self.last_command_at = time.perf_counter()
        self._reply(self._state_reply())

    def _state_reply(self) -> can.Message:
        """The drive's state reply: position wrapped into ±P_MAX as the firmware sends it."""
        lim = self.limits
        position = (self.position - lim.p_min) % (lim.p_max - lim.p_min) + lim.p_min
        velocity = self._motor_state()[1]
        extras = (65, 0) if self._reply_8 else (None, None)  # 25 °C in CubeMars' +40 encoding, no error
        reply = MitReply(self.motor_id, position, velocity, self.torque, *extras)
        return make_message(self.reply_id, encode_reply(reply, lim).data)

    def on_sync(self) -> None:
        """Nothing: the drive answers its commands, not SYNC."""

    def misaddressed(self, msg: can.Message) -> can.Message:
        """The reply with another motor's id in byte 0."""
        data = bytes(msg.data)
        return make_message(msg.arbitration_id, bytes((self.motor_id % 127 + 1,)) + data[1:])

    # ------------------------------------------------------------------ the clock
    def service(self, now: float) -> None:
        """The CAN watchdog: no command for ``can_timeout_s`` in motor mode -> zero torque."""
        timeout = self.can_timeout_s
        last = self.last_command_at  # set with every non-zero command
        if (
            timeout
            and self.motor_mode
            and last is not None
            and self.command != ZERO_COMMAND
            and now - last > timeout
        ):
            self.command = ZERO_COMMAND
            self._counts["can_timeouts"] += 1
            self.last_can_timeout_at = now
            log.info("twin: drive CAN timeout (%g s without a command): zero torque", timeout)
