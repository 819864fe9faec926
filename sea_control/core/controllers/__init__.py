"""Torque controllers with one interface: MRAC (Sec. II-A), DOB (ref. [10]) and cascaded PI."""

from __future__ import annotations

from typing import Any, Mapping

from ..errors import ConfigError
from .base import BUMPLESS_TIME_CONSTANT, TorqueController
from .dob import Dob, DobConfig
from .hold import SubstitutionDetector
from .mrac import Mrac, MracConfig
from .pi import CascadedPi, PiConfig

__all__ = [
    "TorqueController",
    "BUMPLESS_TIME_CONSTANT",
    "Mrac",
    "MracConfig",
    "Dob",
    "DobConfig",
    "CascadedPi",
    "PiConfig",
    "SubstitutionDetector",
    "CONTROLLERS",
    "CONTROLLER_CONFIGS",
    "make_controller",
]

CONTROLLERS: dict[str, type[TorqueController[Any]]] = {"mrac": Mrac, "dob": Dob, "pi": CascadedPi}
CONTROLLER_CONFIGS: dict[str, type] = {name: cls.config_type for name, cls in CONTROLLERS.items()}


def make_controller(
    name: str, params: Mapping[str, Any] | None = None, dt: float = 1e-3
) -> TorqueController[Any]:
    """Build the controller called ``name`` ('mrac', 'dob' or 'pi') from a parameter mapping."""
    if name not in CONTROLLERS:
        raise ConfigError("controller", f"unknown controller {name!r} (choose from {', '.join(CONTROLLERS)})")
    return CONTROLLERS[name].from_params(params, dt)
