"""When a driver parameter may change (:mod:`sea_control.nodes.driver_params`), without ROS."""

from __future__ import annotations

import math

import pytest

from sea_control.nodes.driver_params import READ_AT_START, SAFETY_BOUNDS, refusal

BACKENDS = ("twin", "plant", "can")


@pytest.mark.parametrize("name", SAFETY_BOUNDS)
def test_a_safety_bound_tightens_in_any_state_and_loosens_only_unconfigured(name) -> None:
    assert refusal(name, 0.05, 0.01, True, BACKENDS) is None
    assert "loosening" in refusal(name, 0.05, 0.1, True, BACKENDS)
    assert refusal(name, 0.05, 0.1, False, BACKENDS) is None


def test_configure_time_parameters_are_refused_once_configured_with_the_way_out() -> None:
    assert refusal("plant.inertia", 0.5, 0.6, False, BACKENDS) is None
    reason = refusal("plant.inertia", 0.5, 0.6, True, BACKENDS)
    assert "read at configure" in reason and "cleanup" in reason


@pytest.mark.parametrize("name", READ_AT_START)
def test_start_time_parameters_are_always_refused(name) -> None:
    assert "read at start" in refusal(name, 1, 2, False, BACKENDS)


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_values_are_refused_everywhere(value) -> None:
    assert "not a finite number" in refusal("load.motion.amplitude", 0.01, value, False, BACKENDS)
    assert "not a finite number" in refusal("limits.torque", 50.0, value, True, BACKENDS)


def test_backend_must_name_one() -> None:
    assert "not one of twin, plant, can" in refusal("backend", "twin", "canbus", False, BACKENDS)
    assert refusal("backend", "twin", "plant", False, BACKENDS) is None
