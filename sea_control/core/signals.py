"""Time signals used as torque setpoints and as prescribed load motions.

Every signal evaluates at a scalar time (live nodes) and, vectorised, at an
array of times (the offline simulator tabulates a whole run at once).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, Mapping, Protocol

import numpy as np

from .config import build, require

__all__ = [
    "Signal",
    "Constant",
    "Sine",
    "OffsetCosine",
    "Multisine",
    "Square",
    "make_signal",
    "layered_signal_spec",
]


class Signal(Protocol):
    """A smooth signal s(t) with its time derivative."""

    def value(self, t: float) -> float: ...
    def rate(self, t: float) -> float: ...
    def values(self, t: np.ndarray) -> np.ndarray: ...
    def rates(self, t: np.ndarray) -> np.ndarray: ...


@dataclass(frozen=True)
class Constant:
    """s(t) = level."""

    level: float = 0.0

    def value(self, t: float) -> float:
        return self.level

    def rate(self, t: float) -> float:
        return 0.0

    def values(self, t: np.ndarray) -> np.ndarray:
        return np.asarray(np.full(np.shape(t), self.level), dtype=float)

    def rates(self, t: np.ndarray) -> np.ndarray:
        return np.asarray(np.zeros(np.shape(t)), dtype=float)


@dataclass(frozen=True)
class Sine:
    """s(t) = offset + amplitude·sin(2π·frequency·t + phase)."""

    amplitude: float
    frequency: float
    offset: float = 0.0
    phase: float = 0.0

    def __post_init__(self) -> None:
        require(self.frequency >= 0.0, "frequency", "must be >= 0 Hz")

    def value(self, t: float) -> float:
        return self.offset + self.amplitude * math.sin(2 * math.pi * self.frequency * t + self.phase)

    def rate(self, t: float) -> float:
        w = 2 * math.pi * self.frequency
        return self.amplitude * w * math.cos(w * t + self.phase)

    def values(self, t: np.ndarray) -> np.ndarray:
        return np.asarray(
            self.offset + self.amplitude * np.sin(2 * np.pi * self.frequency * t + self.phase), dtype=float
        )

    def rates(self, t: np.ndarray) -> np.ndarray:
        w = 2 * np.pi * self.frequency
        return np.asarray(self.amplitude * w * np.cos(w * t + self.phase), dtype=float)


@dataclass(frozen=True)
class Square:
    """s(t) = offset + amplitude·sign(sin(2π·frequency·t)): steps between offset ± amplitude.

    The first step (from 0 to offset + amplitude) is at t = 0; the rate is 0 between steps
    (a step has no finite rate). For step tests of the setpoint path.
    """

    amplitude: float
    frequency: float
    offset: float = 0.0

    def __post_init__(self) -> None:
        require(self.frequency > 0.0, "frequency", "must be > 0 Hz")

    def value(self, t: float) -> float:
        return self.offset + (self.amplitude if (t * self.frequency) % 1.0 < 0.5 else -self.amplitude)

    def rate(self, t: float) -> float:
        return 0.0

    def values(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        return np.asarray(
            self.offset + np.where(np.mod(t * self.frequency, 1.0) < 0.5, self.amplitude, -self.amplitude),
            dtype=float,
        )

    def rates(self, t: np.ndarray) -> np.ndarray:
        return np.asarray(np.zeros(np.shape(t)), dtype=float)


@dataclass(frozen=True)
class OffsetCosine:
    """s(t) = offset + amplitude·cos(2π·frequency·t) (Sec. IV-C: 4.25 mm about −4.25 mm, 0.5 Hz).

    The paper's load starts at rest at the spring's neutral position; a cosine with
    offset −amplitude does that (s(0) = 0 when ``offset == -amplitude``).
    """

    amplitude: float
    frequency: float
    offset: float = 0.0

    def value(self, t: float) -> float:
        return self.offset + self.amplitude * math.cos(2 * math.pi * self.frequency * t)

    def rate(self, t: float) -> float:
        w = 2 * math.pi * self.frequency
        return -self.amplitude * w * math.sin(w * t)

    def values(self, t: np.ndarray) -> np.ndarray:
        return np.asarray(self.offset + self.amplitude * np.cos(2 * np.pi * self.frequency * t), dtype=float)

    def rates(self, t: np.ndarray) -> np.ndarray:
        w = 2 * np.pi * self.frequency
        return np.asarray(-self.amplitude * w * np.sin(w * t), dtype=float)


@dataclass(frozen=True)
class Multisine:
    """Schroeder multisine with a flat spectrum on [f_min, f_max] (Sec. IV-D).

    Components sit on the grid k·f_min; Schroeder phases φ_k = −π k(k−1)/N keep the
    crest factor low, and the sum is scaled so max |s(t)| over one period equals
    ``amplitude`` (Schroeder 1970, "Synthesis of low-peak-factor signals").
    """

    amplitude: float
    f_min: float = 0.1
    f_max: float = 8.0
    _freqs: np.ndarray = field(init=False, repr=False, compare=False)
    _phases: np.ndarray = field(init=False, repr=False, compare=False)
    _gain: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        require(0.0 < self.f_min < self.f_max, "f_min", "need 0 < f_min < f_max")
        n = int(round(self.f_max / self.f_min))
        k = np.arange(1, n + 1)
        freqs = k * self.f_min
        phases = -np.pi * k * (k - 1) / n
        period = 1.0 / self.f_min
        grid = np.linspace(0.0, period, 20 * n * 8, endpoint=False)
        peak = np.max(np.abs(np.cos(2 * np.pi * np.outer(grid, freqs) + phases).sum(axis=1)))
        object.__setattr__(self, "_freqs", freqs)
        object.__setattr__(self, "_phases", phases)
        object.__setattr__(self, "_gain", self.amplitude / peak)

    def value(self, t: float) -> float:
        return float(self.values(np.asarray([t]))[0])

    def rate(self, t: float) -> float:
        return float(self.rates(np.asarray([t]))[0])

    def values(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        arg = 2 * np.pi * np.multiply.outer(t, self._freqs) + self._phases
        return np.asarray(self._gain * np.cos(arg).sum(axis=-1), dtype=float)

    def rates(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        w = 2 * np.pi * self._freqs
        arg = 2 * np.pi * np.multiply.outer(t, self._freqs) + self._phases
        return np.asarray(-self._gain * (w * np.sin(arg)).sum(axis=-1), dtype=float)


_SIGNALS: dict[str, type] = {
    "constant": Constant,
    "sine": Sine,
    "offset_cosine": OffsetCosine,
    "multisine": Multisine,
    "square": Square,
}


def layered_signal_spec(spec: Mapping[str, Any] | float | int) -> Mapping[str, Any] | float | int:
    """Drop keys that belong only to another signal type, left over from a layered params file.

    ROS merges params files per parameter, so ``type: sine`` over a file with ``level`` (a
    ``constant``) keeps both; keys that belong to no signal type stay, so :func:`make_signal` still
    reports typos.
    """
    if not isinstance(spec, Mapping) or spec.get("type") not in _SIGNALS:
        return spec
    own = {f.name for f in dataclasses.fields(_SIGNALS[spec["type"]])}
    others = {f.name for cls in _SIGNALS.values() for f in dataclasses.fields(cls)} - own
    return {k: v for k, v in spec.items() if k not in others}


def make_signal(spec: Mapping[str, Any] | float | int) -> Signal:
    """Build a signal from ``{"type": "sine", "amplitude": ..., ...}`` or a plain number."""
    if isinstance(spec, (int, float)):
        return Constant(float(spec))
    signal: Signal = build(_SIGNALS, spec, "signal")
    return signal
