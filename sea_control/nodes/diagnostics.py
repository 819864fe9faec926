"""Small helpers to build ``/diagnostics`` statuses from plain values and publish them as CDR bytes.

rclpy would build a message object per key/value and serialise the tree in the
publishing thread: for the driver's report (four statuses, ~110 key/values)
~1.1 ms of its executor thread live, holding the GIL the 1 kHz loop waits for
(docs/performance.md, "Diagnostics as bytes"). :class:`Status` and :class:`Pair`
have the fields of ``DiagnosticStatus`` and ``KeyValue``, and
:func:`encode_statuses` writes the standard ``DiagnosticArray`` with the exact
encoder the recorder and ``sea sim`` use (:func:`sea_control.cdr.encode_diagnostic_array`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple

from rclpy.node import Node
from rclpy.publisher import Publisher

from sea_control.cdr import encode_diagnostic_array

__all__ = ["Pair", "Status", "encode_statuses", "key_values", "prefixed", "status", "publish_statuses"]


class Pair(NamedTuple):
    """One ``diagnostic_msgs/KeyValue``."""

    key: str
    value: str


class Status(NamedTuple):
    """One ``diagnostic_msgs/DiagnosticStatus``; ``level`` is its byte (``DiagnosticStatus.OK``, ...)."""

    level: bytes
    name: str
    message: str
    hardware_id: str
    values: tuple[Pair, ...]


def key_values(**values: Any) -> tuple[Pair, ...]:
    """DiagnosticStatus values: floats with 6 significant digits, the rest as ``str()``."""
    return tuple(Pair(k, f"{v:.6g}" if isinstance(v, float) else str(v)) for k, v in values.items())


def prefixed(prefix: str, values: dict[str, float]) -> dict[str, float]:
    """``{"p50": 1}`` -> ``{"<prefix>_p50": 1}``."""
    return {f"{prefix}_{k}": v for k, v in values.items()}


def status(name: str, level: bytes, message: str, hardware_id: str = "", /, **values: Any) -> Status:
    """One DiagnosticStatus with its key/values (any key, even ``name``: the fields are positional)."""
    return Status(level, name, message, hardware_id, key_values(**values))


def encode_statuses(stamp_ns: int, statuses: Sequence[Status]) -> bytes:
    """The CDR of one DiagnosticArray stamped ``stamp_ns`` holding ``statuses``."""
    return encode_diagnostic_array(
        stamp_ns, [(s.level[0], s.name, s.message, s.hardware_id, s.values) for s in statuses]
    )


def publish_statuses(node: Node, publisher: Publisher, *statuses: Status) -> None:
    """Publish ``statuses`` as one DiagnosticArray stamped with the node's clock: CDR bytes, one
    ``publish_raw``, no message objects."""
    publisher.publish(encode_statuses(node.get_clock().now().nanoseconds, statuses))
