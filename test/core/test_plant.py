"""The plant of Eq. (1)/(5): statics, exact linear response, saturation, friction, encoders."""

import math

import numpy as np
import pytest

from sea_control.core.config import from_mapping
from sea_control.core.errors import ConfigError
from sea_control.core.loads import make_load
from sea_control.core.plant import PlantParams, SeaPlant


def test_static_deflection_is_torque_over_stiffness():
    plant = SeaPlant(PlantParams(), make_load({"type": "fixed"}))
    for _ in range(3000):
        plant.step(10.0)
    assert plant.x[0] == pytest.approx(10.0 / 1075.0, rel=1e-6)
    assert plant.measure().tau_l == pytest.approx(10.0, rel=1e-6)


def test_free_response_matches_the_analytic_solution():
    """Underdamped J θ'' + B θ' + K θ = 0 from θ(0) = θ0, against the closed form."""
    p = PlantParams(inertia=0.5, damping=10.0, stiffness=1075.0)
    plant = SeaPlant(p, make_load({"type": "fixed"}), substeps=1)
    plant.reset(theta_a=0.01)
    sigma = p.damping / (2 * p.inertia)
    wd = math.sqrt(p.stiffness / p.inertia - sigma**2)
    for k in range(1, 201):
        plant.step(0.0)
        t = k * 1e-3
        exact = 0.01 * math.exp(-sigma * t) * (math.cos(wd * t) + sigma / wd * math.sin(wd * t))
        assert plant.x[0] == pytest.approx(exact, abs=1e-12)


def test_actuator_torque_saturates_and_nan_is_zero():
    plant = SeaPlant(PlantParams(torque_limit=5.0))
    plant.step(1e6)
    assert plant.tau_applied == 5.0
    plant.step(float("nan"))
    assert plant.tau_applied == 0.0


def test_coulomb_friction_is_asymmetric_and_dissipative():
    p = PlantParams(mu_pos=2.0, mu_neg=0.5, friction_velocity=1e-3)
    plant = SeaPlant(p, make_load({"type": "fixed"}))
    plant.reset(omega_a=0.5)
    energy0 = 0.5 * p.inertia * 0.5**2
    for _ in range(2000):
        plant.step(0.0)
    th, om = plant.x[0], plant.x[1]
    assert 0.5 * p.inertia * om**2 + 0.5 * p.stiffness * th**2 < 0.5 * energy0
    # A 1 N push moves the actuator less forwards (mu_pos = 2 N) than backwards (mu_neg = 0.5 N).
    fwd, back = SeaPlant(p), SeaPlant(p)
    for _ in range(50):
        fwd.step(1.0)
        back.step(-1.0)
    assert abs(fwd.x[0]) < 0.5 * abs(back.x[0])


def test_encoders_quantise_positions():
    plant = SeaPlant(PlantParams(resolution_a=1e-4, resolution_l=1e-4))
    plant.reset(theta_a=0.012345)
    s = plant.measure()
    assert s.theta_a == pytest.approx(0.0123, abs=1e-12)


def test_motion_load_follows_its_signal():
    load = make_load({"type": "motion", "motion": {"type": "sine", "amplitude": 0.01, "frequency": 1.0}})
    plant = SeaPlant(PlantParams(), load)
    plant.tabulate_load(1.0)
    for _ in range(250):
        plant.step(0.0)
    s = plant.measure()
    assert s.theta_l == pytest.approx(0.01 * math.sin(2 * math.pi * 0.25), abs=1e-12)
    assert s.omega_l == pytest.approx(0.02 * math.pi * math.cos(2 * math.pi * 0.25), abs=1e-9)


def test_human_load_is_pushed_by_the_spring():
    load = make_load({"type": "human", "mass": 2.0, "damping": 20.0, "stiffness": 100.0})
    plant = SeaPlant(PlantParams(), load)
    for _ in range(5000):
        plant.step(5.0)
    # Statics: the human spring carries the actuator torque.
    assert plant.x[2] == pytest.approx(5.0 / 100.0, rel=1e-3)


@pytest.mark.parametrize(
    "field, value",
    [
        ("inertia", -0.5),
        ("stiffness", 0.0),
        ("mu_pos", -1.0),
        ("torque_limit", 0.0),
        ("resolution_a", float("nan")),
    ],
)
def test_bad_plant_parameters_name_the_field(field, value):
    with pytest.raises(ConfigError) as err:
        from_mapping(PlantParams, {field: value}, prefix="plant")
    assert err.value.field == f"plant.{field}"


def test_multisine_is_flat_and_scaled():
    from sea_control.core.signals import Multisine

    m = Multisine(amplitude=0.005, f_min=0.1, f_max=8.0)
    t = np.arange(0, 10.0, 1e-3)
    x = m.values(t)
    assert np.max(np.abs(x)) == pytest.approx(0.005, rel=0.02)
    spec = np.abs(np.fft.rfft(x))
    freqs = np.fft.rfftfreq(t.size, 1e-3)
    lines = spec[(freqs > 0.05) & (freqs < 8.05)]
    lines = lines[lines > 0.1 * lines.max()]
    assert len(lines) == 80 and lines.max() / lines.min() < 1.01


def test_deflection_encoder_and_velocity_quanta_like_the_can_twin():
    """θL is θA (7.6 µm quanta) minus the deflection (1 µm quanta); velocities in 0.49 mm/s steps."""
    p = PlantParams(resolution_a=7.6e-6, resolution_deflection=1e-6, resolution_velocity=4.9e-4)
    plant = SeaPlant(p, make_load({"type": "fixed"}))
    plant.x = [1.23456e-3, 0.0123, 0.0, 0.0]
    s = plant.measure()
    assert s.theta_a == pytest.approx(round(1.23456e-3 / 7.6e-6) * 7.6e-6, abs=1e-15)
    assert s.theta_a - s.theta_l == pytest.approx(round(1.23456e-3 / 1e-6) * 1e-6, abs=1e-15)
    assert s.tau_l == pytest.approx(1075.0 * round(1.23456e-3 / 1e-6) * 1e-6, rel=1e-9)
    assert s.omega_a == pytest.approx(round(0.0123 / 4.9e-4) * 4.9e-4, abs=1e-15)
