"""Declared, documented, range-checked config fields.

Every tunable of a controller is a dataclass field made with :func:`param`, so one
declaration gives the default, the description and the range to the core's
validation and to the ROS parameter descriptors (``ros2 param describe``).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from .errors import ConfigError

__all__ = ["param", "check_ranges", "unset_value"]

_NO_UNSET = object()


def param(
    default: Any, description: str, lo: float = -math.inf, hi: float = math.inf, unset: Any = _NO_UNSET
) -> Any:
    """A dataclass field with a description and an inclusive range [lo, hi].

    ``default`` may be ``dataclasses.MISSING`` (a required field). ``unset`` is the plain value
    that stands for ``None`` where one cannot be written (a ROS parameter has no None): e.g. 0.
    """
    metadata: dict[str, Any] = {"description": description, "min": lo, "max": hi}
    if unset is not _NO_UNSET:
        metadata["unset"] = unset
    return dataclasses.field(default=default, metadata=metadata)


def unset_value(field: dataclasses.Field[Any]) -> Any:
    """The plain value that means None for ``field`` (its ``param(unset=...)``), or None."""
    return field.metadata.get("unset")


def check_ranges(obj: Any) -> None:
    """Raise ConfigError for the first numeric field outside its declared range or not finite."""
    for f in dataclasses.fields(obj):
        if "description" not in f.metadata:
            continue
        v = getattr(obj, f.name)
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            continue
        if not math.isfinite(v):
            raise ConfigError(f.name, f"must be finite, got {v!r}")
        lo, hi = f.metadata["min"], f.metadata["max"]
        if not lo <= v <= hi:
            raise ConfigError(f.name, f"{v!r} is outside the allowed range [{lo:g}, {hi:g}]")
