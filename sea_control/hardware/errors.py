"""Errors of the hardware layer: codec errors (counted, survived) and backend faults (acted on).

Two families, both :class:`~sea_control.core.errors.SeaError`:

- :class:`CanProtocolError`: one frame could not be encoded or decoded. A
  receive loop catches that one class, bumps a counter keyed by the subclass,
  drops the frame and carries on. Input mistakes on the sending side also
  derive from :class:`ValueError`.
- :class:`BackendError`: the device backend cannot do what was asked (the bus
  does not open, a device does not answer, the bus went off). Each carries a
  plain-language ``hint`` saying what to check. :class:`BackendFault` and its
  subclasses are raised by ``exchange()`` after the backend has already
  commanded zero torque and exit from motor mode: the driver goes to its error
  state, and ``close()`` then ``open()`` recover.
"""

from __future__ import annotations

from sea_control.core.errors import SeaError

__all__ = [
    "CanProtocolError",
    "MalformedFrameError",
    "WrongLengthError",
    "RawValueOutOfRangeError",
    "UnexpectedIdError",
    "NonFiniteValueError",
    "ValueOutOfRangeError",
    "ReservedFrameError",
    "BackendError",
    "BusOpenError",
    "BackendFault",
    "DeviceFault",
    "DeviceTimeout",
    "BusOffError",
    "DriveFault",
    "SensorFault",
]


class CanProtocolError(SeaError):
    """Base class of every CAN encoding or decoding failure."""


class MalformedFrameError(CanProtocolError):
    """A received frame cannot be decoded: wrong DLC, wrong frame type, bad content.

    Parameters
    ----------
    reason
        What is wrong with the frame.
    data
        The payload that was rejected, kept for logging.
    """

    def __init__(self, reason: str, data: bytes | None = None) -> None:
        self.reason = reason
        self.data = data
        shown = f" (data={data.hex(' ')})" if data is not None else ""
        super().__init__(f"{reason}{shown}")


class RawValueOutOfRangeError(MalformedFrameError):
    """A field decoded to a raw value the device cannot produce, e.g. past its measuring range."""


class UnexpectedIdError(CanProtocolError):
    """A frame carries an identifier (COB-ID or motor id) this decoder does not expect.

    Parameters
    ----------
    what
        Which identifier, e.g. ``"COB-ID"`` or ``"motor id"``.
    received
        The identifier found in the frame.
    expected
        The identifier(s) that would have been accepted.
    """

    def __init__(self, what: str, received: int, expected: tuple[int, ...]) -> None:
        self.what = what
        self.received = received
        self.expected = expected
        wanted = ", ".join(f"0x{e:03X}" for e in expected)
        super().__init__(f"unexpected {what} 0x{received:03X} (expected {wanted})")


class NonFiniteValueError(CanProtocolError, ValueError):
    """A value to encode is NaN or infinite; it must never reach a device.

    Parameters
    ----------
    field
        Name of the offending field, e.g. ``"torque"``.
    value
        The rejected value.
    """

    def __init__(self, field: str, value: float) -> None:
        self.field = field
        self.value = value
        super().__init__(f"{field}: refusing to encode non-finite value {value!r}")


class ValueOutOfRangeError(CanProtocolError, ValueError):
    """A value to encode does not fit its wire field and clamping it would be wrong (a measurement)."""


class ReservedFrameError(CanProtocolError):
    """An encoded command would equal a reserved special frame (e.g. "set zero") and is refused."""


class BackendError(SeaError):
    """Base class of every device-backend failure.

    Parameters
    ----------
    message
        What went wrong.
    hint
        What to check or do about it, in words a user can act on.
    """

    def __init__(self, message: str, hint: str = "") -> None:
        self.message = message
        self.hint = hint
        super().__init__(f"{message}; {hint}" if hint else message)


class BusOpenError(BackendError):
    """python-can could not open the bus (unknown interface, missing channel, no driver)."""


class BackendFault(BackendError):
    """A fault that stops torque control.

    When ``exchange()``, ``enable()`` or ``disable()`` raise it, a zero-torque
    command and "exit motor mode" have already been sent, as far as the bus allows.
    """


class DeviceFault(BackendFault):
    """A fault of one device: its name leads the message.

    Parameters
    ----------
    device
        Which device, e.g. ``"drive (MIT motor id 1)"``.
    message, hint
        As :class:`BackendError`.
    """

    def __init__(self, device: str, message: str, hint: str = "") -> None:
        self.device = device
        super().__init__(f"{device}: {message}", hint)


class DeviceTimeout(DeviceFault):
    """A device did not answer: at ``open()``, ``enable()``/``disable()``, or for N consecutive ticks."""


class BusOffError(BackendFault):
    """The CAN controller went bus-off and the recovery policy gave up (or is ``fault``)."""


class SensorFault(DeviceFault):
    """A device answers but its data is implausible: a stuck or jumping encoder."""


class DriveFault(DeviceFault):
    """The drive reports a fault of its own (CiA 402: statusword fault bit, EMCY, left operation enabled)."""


class WrongLengthError(MalformedFrameError):
    """A frame on a known id with a length its protocol never uses (counted as ``malformed.wrong_length``)."""

    def __init__(self, what: str, data: bytes) -> None:
        super().__init__(f"{what} with {len(data)} bytes", data)
