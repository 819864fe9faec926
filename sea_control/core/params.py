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

__all__ = ["param", "check_ranges"]


def param(default: Any, description: str, lo: float = -math.inf, hi: float = math.inf) -> Any:
    """A dataclass field with a description and an inclusive range [lo, hi]."""
    return dataclasses.field(default=default, metadata={"description": description, "min": lo, "max": hi})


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
