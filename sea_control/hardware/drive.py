"""What a motor drive must do in the CAN backend's tick: one abstract class, one adapter per protocol.

:class:`~sea_control.hardware.can_backend.CanBackend` owns the bus, the tick's timing,
the fault policy and the bus health; a :class:`Drive` owns its protocol: the frames of a
tick, of enabling and of stopping, which received frames are its answers and what they
mean. Adding a drive protocol is one adapter module, one simulated device for the twin (a
:class:`~sea_control.hardware.twin_device.TwinDrive`, as :mod:`~sea_control.hardware.twin_mit`
and :mod:`~sea_control.hardware.twin_cia402`) and a config. The encoder's counterpart is
:mod:`~sea_control.hardware.encoder`. Adapters:
:class:`~sea_control.hardware.mit_drive.MitDrive` (MIT mode: mini-cheetah, CubeMars AK)
and :class:`~sea_control.hardware.cia402_drive.Cia402Drive` (CANopen CiA 402, cyclic
synchronous torque).

Units: a drive speaks motor units (rad, rad/s, N·m at the motor shaft); the backend applies
the transmission.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Iterator

import can

__all__ = ["Step", "Drive"]


@dataclass(frozen=True)
class Step:
    """Frames to send, then how many answers of the drive to wait for.

    ``sync``: the frames carry a SYNC, so the step is sent one tick period after the last SYNC and
    the encoder's answer is collected too.
    """

    frames: list[can.Message]
    answers: int
    sync: bool = False
    what: str = ""


class Drive(ABC):
    """A drive on the bus, as the backend's tick sees it.

    Subclasses set :attr:`name`, :attr:`label` (the drive in the diagnostics' ``hardware_id``, e.g.
    ``MIT AK80-9 id 1``), :attr:`reply_ids` (the ids it answers on), :attr:`answers_per_tick`,
    :attr:`tx_dlcs` and :attr:`rx_dlcs` (the tick's frames besides SYNC, for the bus budget) and
    :attr:`t_min`/:attr:`t_max` (the torque range the wire carries, motor N·m).
    """

    name: str
    label: str
    reply_ids: tuple[int, ...]
    answers_per_tick: int
    tx_dlcs: tuple[int, ...]
    rx_dlcs: tuple[int, ...]
    t_min: float
    t_max: float

    def __init__(self) -> None:
        self.position = 0.0
        """Motor position of the newest answer [rad], continuous (unwrapped)."""
        self.velocity = 0.0
        """Motor velocity of the newest answer [rad/s]."""
        self.velocity_pinned = False
        """The newest reply's velocity sat at its range edge: the true speed is unknown (at or beyond it)."""
        self.counts: dict[str, int] = {}

    # ------------------------------------------------------------------ lifecycle
    def reset(self) -> None:
        """Back to the start-of-open state (the backend calls it in ``open()``)."""
        self.position = self.velocity = 0.0
        self.velocity_pinned = False

    def configure(self, bus: can.BusABC, timeout: float) -> None:  # noqa: B027 -- most drives need nothing
        """Check and set the drive's configuration before the tick runs (SDO); nothing by default.

        Raises
        ------
        BackendError
            If the drive's configuration is not what this adapter needs.
        """

    @abstractmethod
    def start_frames(self) -> list[can.Message]:
        """Frames that put the drive in a safe, answering state at ``open()``.

        The drive then answers ``answers_per_tick`` times.
        """

    @abstractmethod
    def enable_steps(self) -> Iterator[Step]:
        """The steps of enabling torque at zero command; raises a BackendFault when the drive refuses."""

    @abstractmethod
    def disable_steps(self) -> Iterator[Step]:
        """The steps of disabling torque; raises a BackendFault when the drive does not follow."""

    @abstractmethod
    def stop_frames(self, urgent: bool) -> list[can.Message]:
        """Zero torque and torque off, sent without waiting (``urgent``: the torque-off frame first)."""

    def resume_frames(self) -> list[can.Message]:
        """Frames that restore torque after a bus restart while enabled; none by default."""
        return []

    # ------------------------------------------------------------------ the tick
    @abstractmethod
    def tick_frames(self, sync: can.Message, torque: float, enabled: bool) -> list[can.Message]:
        """The tick's frames in order, SYNC included, commanding motor ``torque`` (within the range)."""

    @abstractmethod
    def decode(self, ident: int, data: bytes) -> bool | None:
        """Take one received data frame: True for an answer of this tick, False for one consumed
        (an acknowledgement, a heartbeat, an EMCY), None when the id is not the drive's.

        Raises
        ------
        MalformedFrameError
            For a frame on a drive id that cannot be decoded.
        """

    @abstractmethod
    def accept(self) -> bool:
        """After a tick's answers: take the newest into :attr:`position` and :attr:`velocity`.

        False if none arrived.
        """

    @abstractmethod
    def discard(self) -> None:
        """Forget answers not accepted yet (before a collection, and after draining late frames)."""

    def end_tick(self) -> None:  # noqa: B027 -- a drive without per-tick bookkeeping
        """After each tick's collection (e.g. forget acknowledgements still expected)."""

    def fault(self) -> str:
        """A fault the drive reports of its own (empty when none): the backend trips on it."""
        return ""

    @property
    def measurable_speed(self) -> float:
        """Largest motor speed the answers can report [rad/s]."""
        return float("inf")

    @abstractmethod
    def hint(self) -> str:
        """What to check when the drive does not answer."""

    def own_timeout(self) -> tuple[float, str]:
        """How the drive stops by itself when the driver's frames stop (the driver dies or freezes).

        ``(timeout [s], how it is known)``; a timeout of 0: the driver knows of none, and warns.
        """
        return 0.0, "unknown"

    def health(self) -> dict[str, int | float | str]:
        """The drive's own diagnostics entries (its counters by default)."""
        return dict(self.counts)
