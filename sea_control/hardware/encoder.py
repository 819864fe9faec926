"""What an encoder must do in the CAN backend's tick: one abstract class, one adapter per profile.

The counterpart of :mod:`~sea_control.hardware.drive` for the sensor: the backend owns the bus,
the tick and the fault policy; an :class:`Encoder` owns its frames, which received frames are its
answers, and what a reading means (scaling, unwrapping, plausibility). Adapter:
:class:`~sea_control.hardware.cia406_encoder.Cia406Encoder` (CANopen CiA 406; its twin device
:class:`~sea_control.hardware.twin_cia406.Cia406TwinEncoder`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import can

__all__ = ["Encoder"]


class Encoder(ABC):
    """An encoder on the bus, as the backend's tick sees it.

    Subclasses set :attr:`name`, :attr:`reply_ids` (the ids it answers on) and :attr:`rx_dlcs`
    (its answers of a tick, for the bus budget).
    """

    name: str
    reply_ids: tuple[int, ...]
    rx_dlcs: tuple[int, ...]

    def __init__(self) -> None:
        self.position = 0.0
        """The accepted reading [rad or m], continuous (unwrapped)."""
        self.velocity = 0.0
        """Its rate [rad/s or m/s]: the device's, or differentiated when it sends none."""
        self.counts: dict[str, int] = {}

    @abstractmethod
    def reset(self) -> None:
        """Back to the start-of-open state (the backend calls it in ``open()``)."""

    def configure(self, bus: can.BusABC, timeout: float) -> None:  # noqa: B027 -- an encoder may need nothing
        """Check the encoder's configuration (SDO) once it answers; nothing by default.

        Raises
        ------
        BackendError
            If the encoder is not what the configuration says.
        """

    @abstractmethod
    def start_frames(self) -> list[can.Message]:
        """Frames that make the encoder answer at ``open()`` (and at every SYNC from then on)."""

    @abstractmethod
    def decode(self, ident: int, data: bytes) -> bool | None:
        """Take one received data frame: True for a reading, False for one consumed (a heartbeat),
        None when the id is not the encoder's.

        Raises
        ------
        MalformedFrameError
            For a frame on an encoder id that cannot be decoded.
        """

    @abstractmethod
    def discard(self) -> None:
        """Forget a reading not accepted yet (before a collection, and after draining late frames)."""

    @abstractmethod
    def take_first(self) -> bool:
        """At ``open()``: take the newest reading as the start position without checks; False if none."""

    @abstractmethod
    def accept(self, tick: int, period: float, actuator_position: float) -> str:
        """After a tick's answers: ``"ok"`` (reading taken), ``"lost"`` (none) or ``"jump"`` (rejected)."""

    def fault(self, actuator_position: float) -> str:
        """A fault the readings show (e.g. stuck while the actuator moved); empty when none."""
        return ""

    @abstractmethod
    def hint(self) -> str:
        """What to check when the encoder does not answer."""

    def health(self) -> dict[str, int | float | str]:
        """The encoder's own diagnostics entries (its counters by default)."""
        return dict(self.counts)
