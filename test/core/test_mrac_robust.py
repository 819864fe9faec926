"""Robust adaptation of the MRAC (``robust``): Eq. (17) kept exactly for ``none``; drift stopped otherwise."""

import dataclasses
import math

import numpy as np
import pytest

from sea_control.core.controllers import MracConfig, make_controller
from sea_control.core.errors import ConfigError
from sea_control.core.scenario import scenario_from_mapping
from sea_control.core.simulator import simulate
from sea_control.core.types import SeaState

K = 1075.0
CAN_TWIN = {"resolution_a": 7.6e-6, "resolution_deflection": 1e-6, "resolution_velocity": 4.9e-4}
NOISE = {"noise_a": 1e-6, "noise_l": 1e-6, "noise_velocity": 1e-3, "seed": 1}
MOVING = {
    "type": "motion",
    "motion": {"type": "offset_cosine", "amplitude": 0.00425, "frequency": 0.5, "offset": -0.00425},
}
IPC = {"stiffness": 2 * K, "stiffness_star": 0.1 * K, "e_lower": 0.001, "e_upper": 0.05, "ipc_enabled": True}
BOUNDS = {
    "j_hat": (0.05, 5.0),
    "b_hat": (-50.0, 200.0),
    "k_hat": (100.0, 10000.0),
    "mu1_hat": (0.0, 50.0),
    "mu2_hat": (0.0, 50.0),
}


def _state(th_a, om_a, th_l=0.0):
    return SeaState(0.0, th_a, om_a, th_l, 0.0, 0.0, K * (th_a - th_l))


def test_none_is_eq17_exactly():
    """One step of robust: none is φ ← Π[φ − dt Γ w B̂ᵀPe] with w and e of the same sample (Eq. 17)."""
    c = make_controller("mrac", {"robust": "none"})
    cfg = c.config
    p = cfg.lyapunov_p()
    phi0 = list(c.phi)
    c.model.set_state(0.001, 0.01)
    s = _state(0.002, 0.03, 0.0005)
    c.step(s, 5.0)
    th_ad = 5.0 / K + 0.0005
    f1 = math.tanh(0.03 / cfg.friction_velocity)
    w = [0.0005 - 0.002, -0.03, th_ad - 0.0005, f1, 0.0]
    bhat = 1.0 / cfg.j_hat0
    sval = bhat * (p[1, 0] * (0.002 - 0.001) + p[1, 1] * (0.03 - 0.01))
    gains = [cfg.gamma * g for g in (cfg.gain_l1, cfg.gain_l2, cfg.gain_m, cfg.gain_mu, cfg.gain_mu)]
    expected = [ph - 1e-3 * g * wi * sval for ph, g, wi in zip(phi0, gains, w)]
    expected[3] = max(expected[3], 0.0)  # projection: μ̂ ≥ 0
    expected[4] = max(expected[4], 0.0)
    assert c.phi == pytest.approx(expected, rel=1e-12, abs=1e-12)


def test_none_ignores_the_robust_fields():
    base = {"type": "mrac", "robust": "none", "j_hat0": 1.0, "k_hat0": 1612.5}
    odd = {**base, "leakage": 5.0, "dead_zone_sigmas": 100.0, "command_delay": 7, "sensor_velocity_rms": 0.1}
    sp = {"type": "sine", "amplitude": 10.0, "frequency": 0.5}
    a = simulate(scenario_from_mapping({"duration": 2.0, "controller": base, "setpoint": sp}))
    b = simulate(scenario_from_mapping({"duration": 2.0, "controller": odd, "setpoint": sp}))
    assert np.array_equal(a["command"], b["command"])


def test_dead_zone_stops_adaptation_on_errors_the_sensors_cannot_resolve():
    c = make_controller("mrac", {"robust": "sigma", "command_delay": 0, "leakage": 0.0})
    p = c.config.lyapunov_p()
    s0 = (
        c.config.dead_zone_sigmas
        * (1 / c.config.j_hat0)
        * math.hypot(p[1, 0] * c.config.sensor_position_rms, p[1, 1] * c.config.sensor_velocity_rms)
    )
    assert c._s0 == pytest.approx(s0)
    phi0 = list(c.phi)
    v_small = 0.9 * s0 / ((1 / c.config.j_hat0) * p[1, 1])  # s just inside the dead zone
    for _ in range(5):
        c.model.set_state(0.0, 0.0)
        c.step(_state(0.0, v_small), 0.0)
    assert c.phi == phi0
    for _ in range(3):
        c.model.set_state(0.0, 0.0)
        c.step(_state(0.0, 3 * v_small), 0.0)
    assert c.phi != phi0


def test_leakage_pulls_estimates_back_to_the_initial_ones():
    """σ-modification: with no error, φ − φ0 decays at the leakage rate."""
    c = make_controller("mrac", {"robust": "sigma", "leakage": 1.0, "command_delay": 0})
    j, b, k, mu1, mu2 = c.estimates()
    c.phi = c._phi_from(j, b + 20.0, k, mu1, mu2)
    for _ in range(1000):  # 1 s at rest, model at rest: s = 0
        c.step(_state(0.0, 0.0), 0.0)
    b_after = c.estimates()[1]
    assert b_after - b == pytest.approx(20.0 * math.exp(-1.0), rel=0.01)


def test_bad_robust_mode_is_refused_naming_the_field():
    with pytest.raises(ConfigError) as err:
        make_controller("mrac", {"robust": "sigmoid"})
    assert err.value.field == "robust" and "none, sigma, e_mod" in err.value.reason
    with pytest.raises(ConfigError) as err:
        make_controller("mrac", {"command_delay": 11})
    assert err.value.field == "command_delay"


def test_robust_fields_are_declared_parameters():
    fields = {f.name: f for f in dataclasses.fields(MracConfig)}
    for name in (
        "robust",
        "command_delay",
        "leakage",
        "leakage_e",
        "dead_zone_sigmas",
        "sensor_position_rms",
        "sensor_velocity_rms",
        "torque_resolution",
    ):
        assert fields[name].metadata["description"]
    assert fields["robust"].default == "sigma" and isinstance(fields["command_delay"].default, int)


def test_switching_the_law_live_keeps_estimates():
    """Bumplessness of the command is test_controllers.test_valid_reconfigure_is_bumpless[mrac-robust]."""
    c2 = make_controller("mrac", {"robust": "none"})
    for _ in range(200):
        c2.step(_state(0.001, 0.02), 3.0)
    before = c2.estimates()
    c2.reconfigure({"robust": "sigma"})
    assert c2.estimates() == before


def _live_loop_run(robust, sensors, delay, duration, **gains):
    plant = {"inertia": 0.5, "damping": 10.0, "stiffness": K, "torque_limit": 100.0, **sensors}
    return simulate(
        scenario_from_mapping(
            {
                "duration": duration,
                "command_delay": delay,
                "plant": plant,
                "load": MOVING,
                "impedance": IPC,
                "controller": {"type": "mrac", "robust": robust, **gains},
            }
        )
    )


def _on_bound(r):
    return any(
        np.any(
            np.isclose(r[f"ctrl.{k}"], lo, rtol=0, atol=1e-9)
            | np.isclose(r[f"ctrl.{k}"], hi, rtol=0, atol=1e-9)
        )
        for k, (lo, hi) in BOUNDS.items()
        if k in ("j_hat", "b_hat", "k_hat")
    )


def test_paper_law_drifts_to_a_bound_on_the_live_loop_the_robust_law_does_not():
    """3 ticks of delay + CAN-twin quantisation, moving load with iPC, 40 s (issue 9: unstable at 23 s).

    Both with the former gains (g_L1 = g_M = 1), so that the law alone makes the difference.
    """
    old_gains = {"gain_l1": 1.0, "gain_m": 1.0}
    paper = _live_loop_run("none", CAN_TWIN, 3, 40.0, **old_gains)
    assert _on_bound(paper)  # the failure the robust law exists for
    for gains in (old_gains, {}):  # and with the shipped gains
        robust = _live_loop_run("sigma", CAN_TWIN, 3, 40.0, **gains)
        assert not _on_bound(robust)
        assert np.max(np.abs(robust["command"])) < 0.5 * 100.0
        assert robust["imp.energy"].min() >= -IPC["e_lower"]
        assert abs(robust["ctrl.b_hat"][-1] - 10.0) < 5.0 and abs(robust["ctrl.k_hat"][-1] - K) < 0.1 * K


def test_velocity_noise_does_not_bias_the_damping_estimate():
    """1 mm/s velocity noise, no delay: Eq. (17) walks B̂ down; with the dead zone sized from that noise it
    does not."""
    sp = {"type": "sine", "amplitude": 10.0, "frequency": 0.5}
    plant = {"inertia": 0.5, "damping": 10.0, "stiffness": K, **NOISE}
    runs = {
        robust: simulate(
            scenario_from_mapping(
                {
                    "duration": 20.0,
                    "command_delay": 0,
                    "plant": plant,
                    "setpoint": sp,
                    "controller": {
                        "type": "mrac",
                        "robust": robust,
                        "command_delay": 0,
                        "sensor_position_rms": 1e-6,
                        "sensor_velocity_rms": 1e-3,
                    },
                }
            )
        )
        for robust in ("none", "sigma")
    }
    drift = {k: r["ctrl.b_hat"][-1] - 10.0 for k, r in runs.items()}
    assert drift["none"] < -3.0, drift  # walks down steadily
    assert abs(drift["sigma"]) < 0.5, drift


def _shipped_mrac(**changes):
    """The mrac block of config/sea_linear_mrac_ipc.yaml, with ``changes``."""
    import yaml

    from sea_control.paths import config_dir

    raw = yaml.safe_load((config_dir() / "sea_linear_mrac_ipc.yaml").read_text())
    return {"type": "mrac", **raw["/**/sea_torque_controller"]["ros__parameters"]["mrac"], **changes}


@pytest.mark.parametrize(
    "normalize_torque, bursts", [(10.0, False), (0.0, True)], ids=["normalised", "plain-gradient"]
)
def test_setpoint_steps_of_the_whole_limit_stay_off_the_clamp_with_normalised_adaptation(
    normalize_torque, bursts
):
    """±40 N steps (setpoint_limit) ramped at 500 N/s on the fixed load, 1 tick of delay: with the
    shipped normalisation the command stays within 5 % of the step; with the plain gradient the
    adaptation speed grows with |w|² (16x from 10 N to 40 N) and the estimates burst (command at
    the 60 N clamp, estimates on their bounds) - Ioannou & Sun 1996, Sec. 8.5.3."""
    sc = scenario_from_mapping(
        {
            "duration": 8.0,
            "command_delay": 1,
            "setpoint_rate_limit": 500.0,
            "plant": {"inertia": 0.5, "damping": 10.0, "stiffness": K, "torque_limit": 60.0},
            "setpoint": {"type": "square", "amplitude": 40.0, "frequency": 0.25},
            "controller": _shipped_mrac(normalize_torque=normalize_torque),
        }
    )
    r = simulate(sc)
    peak = float(np.abs(r["command"]).max())
    if bursts:
        assert peak > 60.0 and r["ctrl.b_hat"].min() <= BOUNDS["b_hat"][0] + 1e-9, peak
    else:
        assert peak < 42.0 and np.abs(r["tau_l"]).max() < 42.0, peak
        for name, (lo, hi) in BOUNDS.items():  # B̂ moves (to ~3 N s/m here), no estimate reaches a bound
            assert lo < r[f"ctrl.{name}"].min() or name.startswith("mu"), name
            assert r[f"ctrl.{name}"].max() < hi, name
