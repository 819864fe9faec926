"""Rate limit on the desired load torque τL,d before it reaches a torque controller.

A step in τL,d is a step in θA,d = K⁻¹τL,d + θL (Sec. II-A), which the MRAC's
M θA,d term (Eq. 7) and the DOB's feedforward pass at once into the command
(M/K = J ωn²/K ≈ 1.8 on the linear test bed): a 20 N step asked for ~37 N more
in one tick and, with the loop's delay, overshot to the motor clamp. Ramping
τL,d at a bounded rate keeps the reference model's acceleration, and so the
inertial part of the command, bounded (see docs/controller_safety.md).
"""

from __future__ import annotations

import math

__all__ = ["SlewLimiter"]


class SlewLimiter:
    """Output follows the input with |dy/dt| <= ``rate``, over the time actually elapsed."""

    def __init__(self, rate: float, value: float = 0.0) -> None:
        self.rate = rate
        self.value = value
        self.limited = False  # the last update was rate limited

    def reset(self, value: float) -> None:
        """Continue from ``value`` (e.g. the torque actually applied) without a ramp."""
        self.value = value
        self.limited = False

    def update(self, target: float, elapsed: float) -> float:
        """Move toward ``target`` by at most ``rate * elapsed``; return the new output."""
        if not math.isfinite(target):
            raise ValueError(f"target {target!r} is not finite")
        step = self.rate * max(0.0, elapsed)
        delta = target - self.value
        self.limited = abs(delta) > step
        self.value = target if not self.limited else self.value + math.copysign(step, delta)
        return self.value
