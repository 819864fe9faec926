"""Small helpers to build diagnostic_msgs statuses from plain values."""

from __future__ import annotations

from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from rclpy.publisher import Publisher

__all__ = ["key_values", "prefixed", "status", "publish_statuses"]


def key_values(**values: Any) -> list[KeyValue]:
    """DiagnosticStatus values: floats with 6 significant digits, the rest as ``str()``."""
    return [KeyValue(key=k, value=f"{v:.6g}" if isinstance(v, float) else str(v)) for k, v in values.items()]


def prefixed(prefix: str, values: dict[str, float]) -> dict[str, float]:
    """``{"p50": 1}`` -> ``{"<prefix>_p50": 1}``."""
    return {f"{prefix}_{k}": v for k, v in values.items()}


def status(name: str, level: bytes, message: str, **values: Any) -> DiagnosticStatus:
    """One DiagnosticStatus with its key/values."""
    return DiagnosticStatus(name=name, level=level, message=message, values=key_values(**values))


def publish_statuses(node: Node, publisher: Publisher, *statuses: DiagnosticStatus) -> None:
    """Publish ``statuses`` as one DiagnosticArray stamped with the node's clock."""
    arr = DiagnosticArray(status=list(statuses))
    arr.header.stamp = node.get_clock().now().to_msg()
    publisher.publish(arr)
