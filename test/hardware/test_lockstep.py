"""The scenario run through the driver's CAN path against the twin (sea_control.hardware.lockstep)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import yaml

from sea_control.analysis.experiments import adaptation_summary
from sea_control.core.errors import ConfigError
from sea_control.core.plant import PlantParams, SeaPlant
from sea_control.core.scenario import load_scenarios, scenario_from_mapping, scenario_from_params_file
from sea_control.core.simulator import simulate
from sea_control.hardware.lockstep import simulate_scenario, twin_backend, twin_config

CONFIG = Path(__file__).resolve().parents[2] / "config" / "sea_linear_mrac_ipc.yaml"
ROTARY = Path(__file__).resolve().parents[2] / "config" / "sea_rotary_knee.yaml"
LINEAR = {
    "mit_model": "AK80-9",
    "transmission": 0.02,
    "encoder_measures": "deflection",
    "encoder": {"node_id": 2, "counts_per_metre": 1e6, "signed": True},
}


def test_a_command_acts_on_the_sample_after_next_as_with_the_driver_delay_of_one_tick() -> None:
    """Impulse: the command computed from sample 5 shows first in sample 7 through the twin, as on
    the core plant with command_delay 1 (the driver applies an answer at the next exchange)."""
    params = PlantParams(inertia=0.5, damping=10.0, stiffness=1075.0, torque_limit=100.0)
    plant = SeaPlant(params, None, 1e-3)
    readings = []
    with twin_backend(plant, twin_config(LINEAR, 1075.0, 1000.0)) as backend:
        u = 0.0
        for k in range(10):
            readings.append(backend.exchange(u).theta_a)
            u = 50.0 if k == 5 else 0.0
    moved = [
        k for k in range(1, 10) if abs(readings[k] - readings[k - 1]) > 2e-5
    ]  # well above one 7.6 um code
    assert moved and moved[0] == 7, readings


def test_the_shipped_mrac_config_keeps_its_estimates_through_the_twin() -> None:
    """config/sea_linear_mrac_ipc.yaml through the CAN path, 20 s: B̂ and K̂ stay near the plant's."""
    sc = load_scenarios(CONFIG, duration=20.0)["sea_linear_mrac_ipc"]
    assert sc.backend == "twin"
    r = simulate_scenario(sc)
    b, k = r["ctrl.b_hat"], r["ctrl.k_hat"]
    assert b.min() > 8.0 and b.max() < 12.0, (b.min(), b.max())
    assert np.all(np.abs(k / 1075.0 - 1.0) < 0.03), (k.min(), k.max())
    assert r.meta["can"]["lost.drive"] == 0 and r.meta["can"]["clamped.torque"] == 0


def test_the_rotary_mrac_block_switched_live_keeps_its_estimates_through_the_twin() -> None:
    """config/sea_rotary_knee.yaml with its mrac block (as after `controller mrac` set live), 20 s
    through the AK10-9 wire: no estimate on a projection bound, command far from limits.torque.
    Table I's Q = 1e6 I made the gradient nearly all velocity error (a coarse code on this wire) and
    burst it: 87 % of samples on a bound, 435 N m (docs/mrac_robustness.md)."""
    raw = yaml.safe_load(ROTARY.read_text())
    raw["/**/sea_torque_controller"]["ros__parameters"]["controller"] = "mrac"
    sc = scenario_from_mapping(scenario_from_params_file(raw, "sea_rotary_knee", 20.0), "sea_rotary_knee")
    assert sc.backend == "twin" and sc.controller_name == "mrac"
    r = simulate_scenario(sc)
    limit = raw["/**/sea_driver"]["ros__parameters"]["limits"]["torque"]
    assert adaptation_summary(r)["bound_fraction"] == 0.0
    assert np.max(np.abs(r["command"])) < 0.25 * limit, np.max(np.abs(r["command"]))
    k = r["ctrl.k_hat"]
    assert np.all(np.abs(k / 200.0 - 1.0) < 0.03), (k.min(), k.max())


SWEEP = Path(__file__).resolve().parents[2] / "config" / "scenarios" / "robustness_mrac.yaml"


@pytest.mark.parametrize(("resolution", "holds"), [(0.44, True), (0.0, False)])
def test_the_torque_code_in_the_dead_zone_stops_b_hat_walking_on_the_fixed_load(
    resolution: float, holds: bool
) -> None:
    """The sweep's fixed_twin_d1 (the live path, fixed load, 10 N sine), 30 s: with the 0.44 N MIT
    torque code in the dead zone (shipped) B̂ stays within 2 % of 10; without it, the quantisation
    error the loop correlates with the regressor walks B̂ to 5.7 within 30 s."""
    sc = load_scenarios(SWEEP, duration=30.0)["robustness_mrac/fixed_twin_d1"]
    assert sc.controller_params["torque_resolution"] == 0.44  # as the shipped live config
    sc = dataclasses.replace(sc, controller_params={**sc.controller_params, "torque_resolution": resolution})
    b = simulate_scenario(sc)["ctrl.b_hat"]
    assert bool(b.min() > 9.8) is holds and bool(b.min() < 7.0) is not holds, (b.min(), b.max())


def test_the_wire_bias_alone_drives_b_hat_down_as_seen_live() -> None:
    """With both wire corrections off (truncated torque, replies read at the code's lower edge)
    the same run reproduces the live drift: B̂ from 10 to below 0 N s/m within 20 s."""
    sc = load_scenarios(CONFIG, duration=20.0)["sea_linear_mrac_ipc"]
    sc = dataclasses.replace(sc, can={**sc.can, "torque_error_feedback": False, "mit_reply_truncated": False})
    assert simulate_scenario(sc)["ctrl.b_hat"][-1] < 0.0


def test_plant_scenarios_run_as_before() -> None:
    sc = scenario_from_mapping({"duration": 0.5, "controller": {"type": "pi"}, "setpoint": 1.0})
    assert sc.backend == "plant"
    np.testing.assert_array_equal(simulate_scenario(sc)["command"], simulate(sc)["command"])


def test_a_twin_scenario_needs_a_command_delay_and_a_valid_can_block() -> None:
    with pytest.raises(ConfigError, match="command_delay"):
        scenario_from_mapping(
            {"duration": 1.0, "controller": {"type": "pi"}, "backend": "twin", "command_delay": 0}
        )
    with pytest.raises(ConfigError, match="backend"):
        scenario_from_mapping({"duration": 1.0, "controller": {"type": "pi"}, "backend": "hardware"})
    sc = scenario_from_mapping(
        {"duration": 0.01, "controller": {"type": "pi"}, "backend": "twin", "can": {"mit_modle": "AK80-9"}}
    )
    with pytest.raises(ConfigError, match="can.mit_modle"):
        simulate_scenario(sc)
