"""The MIT-mode drive adapter (mini-cheetah / bgkatz firmware, CubeMars AK): torque-only commands.

A tick is SYNC, then an 8-byte command with p = v = kp = kd = 0 and the torque; the drive
answers every frame with its 6- or 8-byte state reply (no sequence number). Special frames
enter and exit motor mode. The 12-bit torque field is coarse (one code is 8.8 mN·m on an
AK80-9); with ``torque_error_feedback`` each frame carries the previous frame's
quantisation error (first-order error feedback), so the mean torque on the wire is the
command. The firmware truncates its replies; with ``mit_reply_truncated`` each reading is
taken at the middle of its code. Codec: :mod:`~sea_control.hardware.mit_protocol`.
"""

from __future__ import annotations

from typing import Iterator

import can

from .drive import Drive, Step
from .errors import WrongLengthError
from .mit_protocol import (
    REPLY_DLCS,
    MitCommand,
    MitLimits,
    MitReply,
    MitSpecial,
    command_message,
    command_torque,
    decode_reply,
    encode_command,
    special_message,
)

__all__ = ["MitDrive"]


class MitDrive(Drive):
    """An MIT-mode drive: motor ``motor_id``, replies on ``reply_id``, ranges ``limits``.

    Parameters
    ----------
    motor_id, reply_id, reply_dlc
        Command arbitration id (and byte 0 of the replies), reply id, reply length (6 or 8).
    limits
        The model's fixed-point ranges.
    bitrate
        The bus's bitrate [bit/s], for :meth:`hint`.
    torque_error_feedback, reply_truncated
        See the module docstring.
    model
        The model's name (``AK80-9``), for :attr:`label`.
    can_timeout_s
        The CAN timeout set in the drive, as the config states it (the protocol cannot read it).
    """

    def __init__(
        self,
        motor_id: int,
        reply_id: int,
        reply_dlc: int,
        limits: MitLimits,
        bitrate: int,
        torque_error_feedback: bool = True,
        reply_truncated: bool = True,
        model: str = "",
        can_timeout_s: float = 0.0,
    ) -> None:
        super().__init__()
        self.motor_id, self.reply_id, self.limits, self.bitrate = motor_id, reply_id, limits, bitrate
        self.name = f"drive (MIT motor id {motor_id})"
        self.label = f"MIT {model} id {motor_id}" if model else f"MIT id {motor_id}"
        self._can_timeout_s = can_timeout_s
        self.model = model
        self.reply_ids = (reply_id,)
        self.answers_per_tick = 1
        self.tx_dlcs, self.rx_dlcs = (8,), (reply_dlc,)
        self.t_min, self.t_max = limits.t_min, limits.t_max
        self._feedback = torque_error_feedback
        self._span = limits.p_max - limits.p_min
        self._half_codes = (
            (0.5 * limits.step("position"), 0.5 * limits.step("velocity")) if reply_truncated else (0.0, 0.0)
        )
        self.reset()

    def reset(self) -> None:
        super().reset()
        self.counts = {"saturated.velocity": 0, "saturated.torque": 0}
        self._acks = 0  # replies still due to frames sent without waiting (stop frames)
        self._reply: MitReply | None = None
        self._residual = 0.0  # N·m not yet sent (torque_error_feedback)
        self._last_wrapped: float | None = None
        self._turns = 0

    # ------------------------------------------------------------------ lifecycle
    def start_frames(self) -> list[can.Message]:
        return [special_message(self.motor_id, MitSpecial.EXIT_MOTOR_MODE)]

    def enable_steps(self) -> Iterator[Step]:
        yield Step(
            [self._command(0.0), special_message(self.motor_id, MitSpecial.ENTER_MOTOR_MODE)],
            2,
            what="enter motor mode",
        )

    def disable_steps(self) -> Iterator[Step]:
        yield Step(
            [self._command(0.0), special_message(self.motor_id, MitSpecial.EXIT_MOTOR_MODE)],
            2,
            what="exit motor mode",
        )

    def stop_frames(self, urgent: bool) -> list[can.Message]:
        exit_mode = special_message(self.motor_id, MitSpecial.EXIT_MOTOR_MODE)
        frames = [exit_mode, self._command(0.0)] if urgent else [self._command(0.0), exit_mode]
        self._acks += 2
        return frames

    def resume_frames(self) -> list[can.Message]:
        self._acks += 1
        return [special_message(self.motor_id, MitSpecial.ENTER_MOTOR_MODE)]

    # ------------------------------------------------------------------ the tick
    def tick_frames(self, sync: can.Message, torque: float, enabled: bool) -> list[can.Message]:
        return [sync, self._command(torque)]

    def _command(self, torque: float) -> can.Message:
        """Torque-only command; with error feedback the residual stays within one 12-bit code and is
        dropped at a zero command and at the clamp."""
        sent = torque + self._residual if self._feedback and torque != 0.0 else torque
        encoded = encode_command(MitCommand(0.0, 0.0, 0.0, 0.0, sent), self.limits)
        on_wire = command_torque(encoded.data, self.limits)
        self._residual = sent - on_wire if torque != 0.0 and not encoded.clamped else 0.0
        return command_message(self.motor_id, encoded)

    def decode(self, ident: int, data: bytes) -> bool | None:
        if ident != self.reply_id:
            return None
        if len(data) not in REPLY_DLCS:
            raise WrongLengthError("MIT reply", data)
        reply = decode_reply(data, self.limits, self.motor_id)
        if self._acks:
            self._acks -= 1
            return False
        self._reply = reply
        return True

    def accept(self) -> bool:
        """Take the newest reply's position (unwrapped across the ±P_MAX wrap) and velocity."""
        reply, self._reply = self._reply, None
        if reply is None:
            return False
        lim = self.limits
        p = reply.position
        if self._last_wrapped is not None:
            step = p - self._last_wrapped
            if step > 0.5 * self._span:
                self._turns -= 1
            elif step < -0.5 * self._span:
                self._turns += 1
        self._last_wrapped = p
        # The firmware truncates (float_to_uint): a reading is the lower edge of its code's
        # interval, on average half a code low; read it at the middle (mit_reply_truncated).
        half_p, half_v = self._half_codes
        self.position = p + self._turns * self._span + half_p
        self.velocity = reply.velocity + half_v
        self.velocity_pinned = reply.velocity <= lim.v_min or reply.velocity >= lim.v_max
        if self.velocity_pinned:
            self.counts["saturated.velocity"] += 1
        if reply.torque <= lim.t_min or reply.torque >= lim.t_max:
            self.counts["saturated.torque"] += 1
        return True

    def discard(self) -> None:
        self._reply = None

    def end_tick(self) -> None:
        self._acks = 0

    @property
    def measurable_speed(self) -> float:
        return min(-self.limits.v_min, self.limits.v_max)

    def hint(self) -> str:
        return (
            f"check that the drive is powered, that motor_id {self.motor_id} is its CAN id and "
            f"mit_reply_id 0x{self.reply_id:03X} its master id, the bitrate ({self.bitrate} bit/s) "
            "and the 120 ohm termination at both ends"
        )

    def own_timeout(self) -> tuple[float, str]:
        return (
            self._can_timeout_s,
            "as stated by can.drive_can_timeout_s; the MIT protocol cannot read it back",
        )
