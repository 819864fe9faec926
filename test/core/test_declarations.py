"""One way to declare configuration: every field a user can set is a ``param()`` with a description."""

from __future__ import annotations

import dataclasses
import math

import pytest

from sea_control.core.controllers.dob import DobConfig
from sea_control.core.controllers.mrac import MracConfig
from sea_control.core.controllers.pi import PiConfig
from sea_control.core.impedance import ImpedanceConfig
from sea_control.core.loads import FixedLoad, HumanLoad, MotionLoad, ServoLoad
from sea_control.core.params import check_ranges
from sea_control.core.plant import PlantParams
from sea_control.hardware.can_config import CanBackendConfig
from sea_control.hardware.cia402 import Cia402Config
from sea_control.hardware.cia406 import Cia406Config
from sea_control.hardware.twin import TwinFaults

CONFIGS = [
    MracConfig,
    DobConfig,
    PiConfig,
    ImpedanceConfig,
    PlantParams,
    FixedLoad,
    MotionLoad,
    HumanLoad,
    ServoLoad,
    CanBackendConfig,
    Cia402Config,
    Cia406Config,
    TwinFaults,
]


def _declared(cls: type) -> list[dataclasses.Field]:  # type: ignore[type-arg]
    """The fields of ``cls`` but its nested configs (each is a class of CONFIGS, checked on its own)."""
    nested = [
        f.name
        for f in dataclasses.fields(cls)
        if f.default_factory is not dataclasses.MISSING and dataclasses.is_dataclass(f.default_factory())
    ]
    assert all(type(getattr(_instance(cls), n)) in CONFIGS for n in nested), nested
    return [f for f in dataclasses.fields(cls) if f.name not in nested]


def _required(cls: type) -> dict[str, float]:
    return {
        f.name: 1
        for f in dataclasses.fields(cls)
        if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
    }


def _instance(cls: type) -> object:
    return cls(**_required(cls))


@pytest.mark.parametrize("cls", CONFIGS, ids=lambda c: c.__name__)
def test_every_field_is_declared_with_a_description_and_a_range(cls: type) -> None:
    undeclared = [f.name for f in _declared(cls) if "description" not in f.metadata]
    assert not undeclared, f"{cls.__name__}: fields without param(): {undeclared}"
    for f in _declared(cls):
        assert f.metadata["description"].strip(), f"{cls.__name__}.{f.name}: empty description"
        default = f.default
        if isinstance(default, (int, float)) and not isinstance(default, bool):
            lo, hi = f.metadata["min"], f.metadata["max"]
            assert lo <= default <= hi, f"{cls.__name__}.{f.name}: default {default} outside [{lo}, {hi}]"


VALID: dict[type, dict[str, object]] = {
    Cia402Config: {},
    Cia406Config: {"node_id": 2, "counts_per_revolution": 16384.0},
    TwinFaults: {},
}
"""A valid instance of each hardware config that declares bounded numbers."""


@pytest.mark.parametrize("cls", list(VALID), ids=lambda c: c.__name__)
def test_a_hardware_config_refuses_a_value_outside_its_declared_range(cls: type) -> None:
    """The core enforces the declared ranges, not only the ROS descriptors (a params file's value)."""
    cls(**VALID[cls])
    bounded = [
        f
        for f in _declared(cls)
        if isinstance(f.default, (int, float))
        and not isinstance(f.default, bool)
        and f.metadata["max"] < math.inf
    ]
    assert bounded, f"{cls.__name__} declares no bounded number"
    for f in bounded:
        beyond = f.metadata["max"] * 2 + 1
        with pytest.raises(ValueError, match=f.name):
            cls(**{**VALID[cls], f.name: type(f.default)(beyond)})


def test_a_load_out_of_its_declared_range_is_refused_with_the_field_named() -> None:
    with pytest.raises(ValueError, match=r"mass: 0.0 is outside the allowed range"):
        HumanLoad(mass=0.0)
    with pytest.raises(ValueError, match="damping"):
        ServoLoad(mass=1.0, stiffness=100.0, damping=-1.0)
    check_ranges(HumanLoad(mass=2.0, damping=1.0))  # the declared ranges admit a plausible limb
