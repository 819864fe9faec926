"""Live impedance gain changes are bumpless (issue: stiffness 2150 <-> 1075 at 100x/s gave 15.9 N steps
per tick)."""

from __future__ import annotations

import math

import pytest

from sea_control.core.impedance import ImpedanceConfig, ImpedanceController
from sea_control.core.types import SeaState

DT = 1e-3


def run(changes: dict[int, dict], n: int = 3000) -> list[float]:
    """τL,d per tick with the configured reconfigure() calls at the given ticks (iPC off: Z_d as set)."""
    law = ImpedanceController(ImpedanceConfig(ipc_enabled=False), DT)
    out = []
    for k in range(n):
        if k in changes:
            law.reconfigure(changes[k])
        t = k * DT
        th = -0.0085 * (0.5 - 0.5 * math.cos(math.pi * t))  # up to 8.5 mm, like the moved load
        out.append(
            law.step(SeaState(t, th, 0.0, th, -0.0085 * 0.5 * math.pi * math.sin(math.pi * t), 0.0, 0.0))
        )
    return out


def test_alternating_stiffness_changes_do_not_step_the_setpoint() -> None:
    changes = {
        k: {"stiffness": 1075.0 if (k // 10) % 2 else 2150.0} for k in range(1000, 3000, 10)
    }  # 100 changes/s
    tau = run(changes)
    steps = [abs(b - a) for a, b in zip(tau, tau[1:])]
    # Unchanged, tau_L,d moves by K_d * dθ ~ 2150 * 27 um = 0.06 N per tick; a jump of the whole
    # change would be ~1075 N/m * 8.5 mm = 9 N.
    assert max(steps[1000:]) < 0.5, f"largest step {max(steps[1000:]):.2f} N per tick"


def test_the_new_gains_are_reached_and_stay_between_old_and_new() -> None:
    law = ImpedanceController(ImpedanceConfig(ipc_enabled=False), DT)
    state = SeaState(0.0, 0.0, 0.0, -0.005, 0.0, 0.0, 0.0)
    law.step(state)
    law.reconfigure({"stiffness": 1000.0, "damping": 5.0})
    seen = []
    for k in range(1, 2000):
        law.step(SeaState(k * DT, 0.0, 0.0, -0.005, 0.0, 0.0, 0.0))
        seen.append((law.k_rendered, law.b_rendered))
    assert all(1000.0 <= k <= 2150.0 and 0.0 <= b <= 5.0 for k, b in seen)
    assert seen[49][0] == pytest.approx(1000.0 + 1150.0 / math.e, rel=0.02)  # one 50 ms time constant
    assert seen[-1] == (1000.0, 5.0)  # settles exactly
    assert law.tau_ld == pytest.approx(1000.0 * 0.005)


def test_reference_is_not_a_scalar_parameter_field() -> None:
    """A scalar default made the node declare a stray ROS parameter ``reference`` (ros2 param dump
    crashed)."""
    import dataclasses

    field = next(f for f in dataclasses.fields(ImpedanceConfig) if f.name == "reference")
    assert field.default is dataclasses.MISSING and ImpedanceConfig().reference == 0.0
