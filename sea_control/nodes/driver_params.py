"""When a driver parameter may change: live, at the next configure, or not at all.

The driver reads most parameters at configure; a ``ros2 param set`` that
reports success and changes nothing would mislead the person at the
actuator. So (docs/safety.md, "Parameters"):

- ``limits.*`` and ``watchdog_timeout`` are *safety bounds*: tightening one
  applies at the next tick in any state; loosening one is refused while the
  driver is configured (clean up first, so configure checks it again, e.g.
  the speed limit against what the drive can report).
- parameters read at start (``command_source``, ``diagnostics_period``,
  ``realtime.executor_priority``, ``joint_prefix``) are refused once the node runs;
- every other parameter is read at configure: accepted while
  *unconfigured*, refused with that reason once configured.
- a non-finite number is refused everywhere, and ``backend`` must name one.
"""

from __future__ import annotations

import math
from typing import Any

__all__ = ["SAFETY_BOUNDS", "READ_AT_START", "WATCHDOG_MAX_S", "refusal"]

SAFETY_BOUNDS = ("limits.torque", "limits.deflection", "limits.velocity", "watchdog_timeout")
READ_AT_START = ("command_source", "diagnostics_period", "realtime.executor_priority", "joint_prefix")
WATCHDOG_MAX_S = 0.5
"""Upper bound of ``watchdog_timeout``: the longest a frozen controller's last torque can stay applied."""


def refusal(name: str, old: Any, new: Any, configured: bool, backends: tuple[str, ...]) -> str | None:
    """The reason to refuse setting ``name`` from ``old`` to ``new`` (None: accept it)."""
    if isinstance(new, float) and not math.isfinite(new):
        return f"{name}: {new!r} is not a finite number"
    if name == "backend" and new not in backends:
        return f"backend: {new!r} is not one of {', '.join(backends)}"
    if name in READ_AT_START:
        return f"{name} is read at start: restart the driver to change it"
    if not configured:
        return None
    if name in SAFETY_BOUNDS:
        if new <= old:
            return None
        return (
            f"{name}: loosening a safety bound ({old:g} -> {new:g}) is refused while the driver is "
            "configured; tightening applies at once (cleanup, set, configure to loosen it)"
        )
    return f"{name} is read at configure: cleanup, set it, configure again (the driver is configured)"
