"""The slew limit on τL,d: what it does, and that it keeps setpoint steps of the linear test bed off the
clamp."""

from __future__ import annotations

import math

import pytest

from sea_control.core.controllers import make_controller
from sea_control.core.loads import FixedLoad
from sea_control.core.plant import PlantParams, SeaPlant
from sea_control.core.setpoint import SlewLimiter

CLAMP = 60.0  # limits.torque of the linear configs [N]
LIMIT = 40.0  # setpoint_limit of the linear configs [N]
RATE = 500.0  # setpoint_rate_limit of the linear configs [N/s]
DOB = {"j_hat": 0.5, "b_hat": 10.0, "k_hat": 1075.0}


def test_ramps_at_the_rate_over_the_elapsed_time_and_reaches_the_target() -> None:
    s = SlewLimiter(500.0)
    assert s.update(40.0, 1e-3) == pytest.approx(0.5) and s.limited
    assert s.update(40.0, 4e-3) == pytest.approx(2.5)  # a late sample: the interval actually elapsed
    assert s.update(-1.0, 1e-3) == pytest.approx(2.0)
    assert s.update(1.9, 1e-3) == 1.9 and not s.limited
    s.reset(10.0)
    assert s.value == 10.0 and s.update(10.0, 0.0) == 10.0
    with pytest.raises(ValueError, match="not finite"):
        s.update(math.nan, 1e-3)


def peak_command(
    name: str, gains: dict, rate: float | None, start: float, end: float, delay: int
) -> tuple[float, int]:
    """Largest |command| and ticks beyond the clamp after a setpoint step, command applied ``delay`` ticks
    late."""
    plant = SeaPlant(PlantParams(torque_limit=1e9), FixedLoad(), 1e-3, 4)
    plant.reset()
    ctrl = make_controller(name, gains, 1e-3)
    slew = SlewLimiter(rate or 1e12, start)
    queue = [0.0] * delay
    peak, clamped = 0.0, 0
    for k in range(2500):
        u = ctrl.step(s := plant.measure(), slew.update(start if k < 1000 else end, 1e-3))
        if k >= 1000:
            peak, clamped = max(peak, abs(u)), clamped + (abs(u) > CLAMP)
        queue.append(max(-CLAMP, min(CLAMP, u)))
        plant.step(queue.pop(0))
        assert math.isfinite(s.tau_l)
    return peak, clamped


@pytest.mark.parametrize("name, gains", [("dob", DOB), ("pi", {})], ids=["dob", "pi"])
@pytest.mark.parametrize("start", [0.0, -LIMIT], ids=["zero-to-limit", "minus-to-plus-limit"])
@pytest.mark.parametrize("delay", [1, 2])
def test_steps_inside_the_limit_stay_off_the_clamp_with_the_rate_limit(name, gains, start, delay) -> None:
    peak, clamped = peak_command(name, gains, RATE, start, LIMIT, delay)
    assert clamped == 0 and peak < 0.8 * CLAMP, f"{name}: peak command {peak:.1f} N, {clamped} ticks clamped"


@pytest.mark.parametrize("name, gains", [("dob", DOB), ("pi", {})], ids=["dob", "pi"])
def test_without_the_rate_limit_the_same_step_hits_the_clamp(name, gains) -> None:
    """The check above can fail: the unlimited step of setpoint_limit drives the command past the clamp."""
    peak, clamped = peak_command(name, gains, None, 0.0, LIMIT, 1)
    assert clamped > 0 and peak > CLAMP
