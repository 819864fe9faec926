"""What the spring's output side is attached to (the SEA's environment).

Four kinds, as in the paper's experiments: a fixed output (Sec. IV-A/B), an ideal
motion source (velocity source), a position-servoed second actuator (the rig of
Sec. IV-C/D), and a passive human model (mass-spring-damper pushed by a force).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Mapping

from .config import build, require
from .params import check_ranges, param
from .signals import Constant, Signal, make_signal

__all__ = ["FixedLoad", "MotionLoad", "HumanLoad", "ServoLoad", "Load", "make_load", "layered_load_spec"]


@dataclass(frozen=True)
class FixedLoad:
    """Spring output clamped to ground: θL = 0."""

    position: float = param(0.0, "Where the output is held, theta_L [rad or m]", -1e3, 1e3)

    kinematic = True

    def motion(self) -> Signal:
        return Constant(self.position)


@dataclass(frozen=True)
class MotionLoad:
    """Prescribed load motion θL(t) from an ideal velocity source.

    ``motion`` is a signal spec (see :func:`sea_control.core.signals.make_signal`).
    """

    motion_spec: Mapping[str, Any] | float = param(0.0, "theta_L(t): a signal spec (key ``motion``)")

    kinematic = True

    def motion(self) -> Signal:
        return make_signal(self.motion_spec)


@dataclass(frozen=True)
class HumanLoad:
    """Passive human limb model: m θ̈L = τL − b θ̇L − k θL + f_h(t)."""

    mass: float = param(dataclasses.MISSING, "Limb mass m [kg or kg m^2]", 1e-9, math.inf)
    damping: float = param(0.0, "Limb damping b [N s/m or N m s/rad]", 0.0, math.inf)
    stiffness: float = param(0.0, "Limb stiffness k [N/m or N m/rad]", 0.0, math.inf)
    force_spec: Mapping[str, Any] | float = param(
        0.0, "The person's force f_h(t): a signal spec (key ``force``)"
    )

    kinematic = False

    def __post_init__(self) -> None:
        check_ranges(self)

    def force(self) -> Signal:
        return make_signal(self.force_spec)


@dataclass(frozen=True)
class _ServoForce:
    """f(t) = k θr(t) + b θ̇r(t): the drive force of a PD position servo."""

    stiffness: float
    damping: float
    motion: Signal

    def value(self, t: float) -> float:
        return self.stiffness * self.motion.value(t) + self.damping * self.motion.rate(t)

    def values(self, t):  # type: ignore[no-untyped-def]
        return self.stiffness * self.motion.values(t) + self.damping * self.motion.rates(t)


@dataclass(frozen=True)
class ServoLoad:
    """A second actuator that position-servoes the load along θr(t) (Sec. IV-C/D test rig).

    m θ̈L = τL + k(θr − θL) + b(θ̇r − θ̇L): unlike an ideal velocity source it
    yields to the SEA's force, so the load path varies between trials as in
    Table II's x_L normalised error.
    """

    mass: float = param(dataclasses.MISSING, "Load mass m [kg or kg m^2]", 1e-9, math.inf)
    stiffness: float = param(dataclasses.MISSING, "Servo stiffness k [N/m or N m/rad]", 1e-9, math.inf)
    damping: float = param(dataclasses.MISSING, "Servo damping b [N s/m or N m s/rad]", 0.0, math.inf)
    motion_spec: Mapping[str, Any] | float = param(
        0.0, "The servo's reference theta_r(t): a signal spec (key ``motion``)"
    )

    kinematic = False

    def __post_init__(self) -> None:
        check_ranges(self)

    def force(self) -> _ServoForce:
        return _ServoForce(self.stiffness, self.damping, make_signal(self.motion_spec))


Load = FixedLoad | MotionLoad | HumanLoad | ServoLoad


_LOAD_KEYS = {"fixed": {"position"}, "motion": {"motion"}, "human": {"mass", "damping", "stiffness", "force"}}


def layered_load_spec(spec: Mapping[str, Any] | None) -> dict[str, Any] | None:
    """Drop keys that belong to another load type, left over from a layered params file.

    ROS merges params files per parameter, so ``load.type: fixed`` over a file
    with ``load.motion`` keeps both; keys that belong to no load type stay, so
    :func:`make_load` still reports typos.
    """
    if not spec or spec.get("type") not in _LOAD_KEYS:
        return dict(spec) if spec else None
    others = set().union(*_LOAD_KEYS.values()) - _LOAD_KEYS[spec["type"]]
    return {k: v for k, v in spec.items() if k not in others}


def make_load(spec: Mapping[str, Any] | None) -> Load:
    """Build a load from ``{"type": "fixed" | "motion" | "human", ...}``."""
    if spec is None:
        return FixedLoad()
    spec = dict(spec)
    # YAML-friendly names for the signal sub-specs.
    if spec.get("type") in ("motion", "servo") and "motion" in spec:
        spec["motion_spec"] = spec.pop("motion")
    if spec.get("type") == "human" and "force" in spec:
        spec["force_spec"] = spec.pop("force")
    load: Load = build(
        {"fixed": FixedLoad, "motion": MotionLoad, "human": HumanLoad, "servo": ServoLoad}, spec, "load"
    )
    if isinstance(load, MotionLoad):
        require(isinstance(load.motion_spec, (int, float, Mapping)), "load.motion", "must be a signal")
        load.motion()  # validate the signal now, not at the first step
    if isinstance(load, (HumanLoad, ServoLoad)):
        load.force()
    return load
