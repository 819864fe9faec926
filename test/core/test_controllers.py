"""Torque controllers: tracking, validation, bumpless reconfiguration and switching."""

import numpy as np
import pytest

from sea_control.core.controllers import CONTROLLERS, make_controller
from sea_control.core.errors import ConfigError
from sea_control.core.scenario import scenario_from_mapping
from sea_control.core.simulator import build_plant, simulate

SINE = {"type": "sine", "amplitude": 10.0, "frequency": 0.5}


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_each_controller_tracks_a_torque_sine(name):
    r = simulate(scenario_from_mapping({"duration": 6.0, "controller": {"type": name}, "setpoint": SINE}))
    err = (r["tau_l"] - r["tau_ld"])[2000:]
    # 10 N amplitude; the 10 Hz reference model alone lags by ~0.1 rad at 0.5 Hz (~1 N).
    assert np.sqrt(np.mean(err**2)) < 1.0
    assert np.max(np.abs(r["tau_l"])) == pytest.approx(10.0, rel=0.05)


def test_mrac_control_law_matches_eq7_with_true_parameters():
    """With φ = φ*, Eq. (7) cancels the plant: τA = J ωn²(θAd − θA) − 2Jζωn θ̇A + B θ̇A + K θA − K θL."""
    from sea_control.core.types import SeaState

    c = make_controller("mrac", {"gamma": 0.0})
    s = SeaState(0.0, 0.002, 0.03, 0.001, 0.0, 0.0, 1075.0 * 0.001)
    tau = c.step(s, 5.0)
    j, b, k, wn, z = 0.5, 10.0, 1075.0, c.config.omega_n, 1.0
    th_ad = 5.0 / k + 0.001
    expected = j * wn**2 * (th_ad - 0.002) - 2 * j * z * wn * 0.03 + b * 0.03 + k * 0.002 - k * 0.001
    assert tau == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize(
    "name, params, field",
    [
        ("mrac", {"j_hat0": -0.5}, "j_hat0"),
        ("mrac", {"q_position": -1.0}, "q_position"),
        ("mrac", {"j_min": 2.0, "j_max": 1.0}, "j_min"),
        ("mrac", {"gamma": float("inf")}, "gamma"),
        ("dob", {"kp": -1.0}, "kp"),
        ("dob", {"k_hat": "stiff"}, "k_hat"),
        ("pi", {"kp_torqe": 1.0}, "kp_torqe"),
    ],
)
def test_invalid_configs_raise_naming_the_field(name, params, field):
    with pytest.raises(ConfigError) as err:
        make_controller(name, params)
    assert err.value.field == field
    assert err.value.reason


def test_unknown_controller_is_refused():
    with pytest.raises(ConfigError, match="unknown controller 'lqr'"):
        make_controller("lqr")


def _run_with_change(name, change, steps=3000, at=1500):
    sc = scenario_from_mapping({"duration": 1.0, "controller": {"type": name}, "setpoint": SINE})
    plant = build_plant(sc)
    c = make_controller(name, {})
    out, pending = [], 0.0
    for k in range(steps):
        s = plant.measure()
        if k == at:
            c.reconfigure(change)
        u = c.step(s, 10.0 * np.sin(np.pi * k * 1e-3))
        out.append(u)
        plant.step(pending)
        pending = u
    return np.array(out), c


@pytest.mark.parametrize(
    "name, change",
    [
        ("mrac", {"omega_n": 40.0, "gamma": 2e4}),
        ("mrac", {"robust": "e_mod", "leakage_e": 0.1, "command_delay": 3}),
        ("dob", {"kp": 300.0, "k_hat": 1500.0}),
        ("pi", {"kp_velocity": 300.0}),
    ],
)
def test_valid_reconfigure_is_bumpless(name, change):
    u, c = _run_with_change(name, change)
    steps = np.abs(np.diff(u))
    typical = np.percentile(steps[:1500], 99)
    assert steps[1499] <= 2 * typical + 1e-9  # no jump at the switch
    for k, v in change.items():
        assert getattr(c.config, k) == v


def test_mrac_keeps_adapted_estimates_across_reconfigure():
    c = make_controller("mrac", {"j_hat0": 1.0})
    _, c = _run_with_change("mrac", {"gamma": 1e4}, steps=1600, at=1599)
    before = c.estimates()
    c.reconfigure({"omega_n": 50.0})
    after = c.estimates()
    assert after == pytest.approx(before, rel=1e-9, abs=1e-9)


def test_rejected_reconfigure_changes_nothing():
    c = make_controller("mrac")
    config, phi = c.config, list(c.phi)
    with pytest.raises(ConfigError):
        c.reconfigure({"q_velocity": 0.0})
    with pytest.raises(ConfigError):
        c.reconfigure({"k_hat0": 1e12})
    assert c.config is config and c.phi == phi


def test_switching_controllers_is_bumpless():
    sc = scenario_from_mapping({"duration": 1.0, "controller": {"type": "pi"}})
    plant = build_plant(sc)
    c = make_controller("pi")
    us = []
    for k in range(2000):
        s = plant.measure()
        if k == 1000:
            new = make_controller("mrac")
            new.continue_from(c.last_command, s)
            c = new
        u = c.step(s, 10.0 * np.sin(np.pi * k * 1e-3))
        us.append(u)
        plant.step(u)
    steps = np.abs(np.diff(us))
    assert steps[999] <= 2 * np.percentile(steps[:999], 99) + 1e-9


def test_mrac_p_solves_the_lyapunov_equation():
    from sea_control.core.controllers import MracConfig
    from sea_control.core.reference_model import ReferenceModel

    cfg = MracConfig(q_position=1e6, q_velocity=1e3)
    p = cfg.lyapunov_p()
    am = ReferenceModel(cfg.omega_n, cfg.zeta, 1e-3).am
    assert am.T @ p + p @ am == pytest.approx(-np.diag([1e6, 1e3]), rel=1e-9, abs=1e-6)
    assert np.all(np.linalg.eigvalsh(p) > 0)


def test_dob_estimates_the_load_disturbance_and_rejects_it():
    """A load held at θL = 2 mm pushes with Kθ_L; the DOB's d̂ converges to it and τL to the setpoint 0."""
    sc = scenario_from_mapping(
        {"duration": 2.0, "controller": {"type": "dob"}, "load": {"type": "fixed", "position": 0.002}}
    )
    r = simulate(sc)
    assert r["ctrl.disturbance"][-1] == pytest.approx(1075.0 * 0.002, rel=0.02)
    assert abs(r["tau_l"][-1]) < 0.05


def test_reference_model_is_the_exact_discretisation_of_eq6():
    from scipy.signal import lsim

    from sea_control.core.reference_model import ReferenceModel

    m = ReferenceModel(2 * np.pi * 10, 1.0, 1e-3)
    t = np.arange(0, 0.2, 1e-3)
    u = np.sin(2 * np.pi * 3 * t)
    ours = []
    for uk in u:
        ours.append(m.position)
        m.advance(uk)
    _, y, _ = lsim((m.am, m.bm.reshape(2, 1), np.array([[1.0, 0.0]]), np.zeros((1, 1))), u, t, interp=False)
    assert np.array(ours) == pytest.approx(y, abs=1e-12)


def test_mrac_estimates_stay_in_their_physical_ranges_under_unmodelled_dynamics():
    """A 3-tick loop delay and 30 % repeated samples (unmodelled, Eq. 20) must not drive K_hat, B_hat out
    of range."""
    from sea_control.core.loads import make_load
    from sea_control.core.plant import PlantParams, SeaPlant

    plant = SeaPlant(PlantParams(), make_load(None))
    c = make_controller(
        "mrac", {"gamma": 1e6, "k_min": 500.0, "k_max": 2000.0, "b_min": -20.0, "b_max": 40.0}
    )
    rng = np.random.default_rng(3)
    queue = [0.0, 0.0, 0.0]
    ks, bs = [], []
    for k in range(8000):
        s = plant.measure()
        sp = 5.0 if (k // 1000) % 2 == 0 else -3.0
        for _ in range(1 + int(rng.random() < 0.3)):
            u = c.step(s, sp)
        queue.append(u)
        plant.step(queue.pop(0))
        _, b, kk, _, _ = c.estimates()
        ks.append(kk)
        bs.append(b)
    assert 500.0 - 1e-6 <= min(ks) and max(ks) <= 2000.0 + 1e-6
    assert -20.0 - 1e-6 <= min(bs) and max(bs) <= 40.0 + 1e-6


@pytest.mark.parametrize("name", ["mrac", "dob"])
def test_model_telemetry_is_of_the_same_sample(name):
    """theta_am is θA,m[k] of the state's sample k, not the model advanced to k+1."""
    from sea_control.core.types import SeaState

    c = make_controller(name)
    c.continue_from(0.0, SeaState(0.0, 0.001, 0.0, 0.0, 0.0, 0.0, 1.075))
    before = (c.model.position, c.model.velocity)
    c.step(SeaState(0.0, 0.001, 0.0, 0.0, 0.0, 0.0, 1.075), 8.0)
    tel = c.telemetry()
    assert (tel["theta_am"], tel["omega_am"]) == before
    assert c.model.position != before[0]  # the model did advance
    if name == "mrac":
        assert tel["error_position"] == pytest.approx(0.001 - tel["theta_am"])
