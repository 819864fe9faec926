"""The passivity observer and the iPC under late and missing samples (issue 10 item 9).

Closed loop offline on the Table II baseline (cascaded PI, Z_d = 2K, Z_d* = 0.1K, E_L = 1 mJ,
load moved by the offset cosine). The impedance law sees only some samples: at each tick a blind
spell of 1..100 ticks starts with probability 4 % (a badly degraded loop); meanwhile the torque
controller keeps the last τL,d and, after its setpoint_timeout of 0.1 s, uses 0, as the node
does. The true E_P is integrated from every tick. Before, with the law integrating over the
gaps as if nothing had happened and rendering Z_d as usual, E_P fell to -1.2 mJ, below -E_L;
with the conservative integral and Z_d* after a degraded interval it stays above -E_L.
"""

from __future__ import annotations

import math
import random

import pytest
import yaml

from sea_control.core.controllers import make_controller
from sea_control.core.impedance import ImpedanceConfig, ImpedanceController, PassivityObserver, ipc_blend
from sea_control.core.loads import make_load
from sea_control.core.plant import PlantParams, SeaPlant
from sea_control.core.scenario import params_file_nodes
from sea_control.core.types import SeaState
from sea_control.paths import config_dir

E_LOWER = 0.001


def true_energy_minimum(law_params: dict, seed: int, seconds: float = 20.0) -> tuple[float, int]:
    """Minimum of the true E_P over the run, and the degraded intervals the law counted."""
    files = ("sea_linear_mrac_ipc.yaml", "linear/table2_baseline.yaml")  # the test bed, then the override
    nodes = params_file_nodes(*(yaml.safe_load((config_dir() / f).read_text()) for f in files))
    drv, ctl = nodes["sea_driver"], nodes["sea_torque_controller"]
    imp = {k: v for k, v in nodes["sea_impedance"].items() if k != "realtime"}
    plant = SeaPlant(PlantParams(**drv["plant"]), make_load(drv["load"]), 1e-3, 4)
    plant.reset()
    controller = make_controller("pi", ctl["pi"], 1e-3)
    law = ImpedanceController(ImpedanceConfig.from_params({**imp, **law_params}), 1e-3)
    true = PassivityObserver(0.0)
    rng = random.Random(seed)
    pending, tau_ld, blind, age, lowest = 0.0, 0.0, 0, 0, 0.0
    for _ in range(int(seconds / 1e-3)):
        s = plant.measure()
        if blind:
            blind -= 1
        elif rng.random() < 0.04:
            blind = rng.randint(1, 100)
        if blind:
            age += 1
        else:
            tau_ld, age = law.step(s), 0
        lowest = min(lowest, true.update(s.tau_l, s.theta_l))  # τ' = τL: the reference is 0
        u = controller.step(s, tau_ld if age <= 100 else 0.0)
        plant.step(pending)
        pending = u
    return lowest, law.degraded_intervals


@pytest.mark.parametrize("seed", [1, 2])
def test_ipc_holds_its_bound_when_samples_are_late_or_missing(seed) -> None:
    lowest, degraded = true_energy_minimum({}, seed)
    assert degraded > 100
    assert lowest >= -E_LOWER, f"true E_P fell to {lowest * 1e3:.2f} mJ"


@pytest.mark.parametrize("seed", [1, 2])
def test_without_the_timing_accounting_the_same_run_breaks_the_bound(seed) -> None:
    """The check above can fail: with the accounting off (no interval counts as degraded)."""
    lowest, degraded = true_energy_minimum({"degraded_interval": 10.0}, seed)
    assert degraded == 0 and lowest < -E_LOWER


def test_conservative_integral_bounds_an_unseen_interval_from_below() -> None:
    """Over a gap the path is unseen; for a monotone τ' the worse end torque bounds ∫τ'dθ."""
    path = [(0.001 * i, 1075.0 * (0.001 * i) ** 0.5 * 0.1) for i in range(11)]  # θ, τ' concave in θ
    exact = PassivityObserver()
    for th, tau in path:
        exact.update(tau, th)
    trapezoid, conservative = PassivityObserver(), PassivityObserver()
    for obs, flag in ((trapezoid, False), (conservative, True)):
        obs.update(path[0][1], path[0][0])
        obs.update(path[-1][1], path[-1][0], conservative=flag)  # only the ends seen
    assert trapezoid.energy > exact.energy  # the plain trapezoid over the gap over-reports E_P
    assert conservative.energy <= exact.energy


def test_elapsed_time_comes_from_the_sample_stamps() -> None:
    law = ImpedanceController(
        ImpedanceConfig(e_initial=0.1, degraded_interval=0.0035, degraded_hold=0.5), 1e-3
    )  # E_P > E_U: f = 0
    for t in (0.0, 0.001, 0.002, 0.003):
        law.step(SeaState(t, 0.0, 0.0, -0.001, 0.0, 0.0, 0.0))
    assert law.degraded_intervals == 0 and law.f < 1.0
    law.step(SeaState(0.010, 0.0, 0.0, -0.001, 0.0, 0.0, 0.0))  # 7 ms: samples missing
    assert law.degraded_intervals == 1 and law.f == 1.0
    law.step(SeaState(0.600, 0.0, 0.0, -0.001, 0.0, 0.0, 0.0))  # held Z_d* for 0.5 s ... a late one again
    law.step(SeaState(0.601, 0.0, 0.0, -0.001, 0.0, 0.0, 0.0))
    assert law.degraded_intervals == 2


@pytest.mark.parametrize("ipc_enabled, release", [(True, 0.2), (True, 0.05), (True, 0.0), (False, 0.2)])
def test_leaving_the_degraded_hold_ramps_back_and_stays_at_least_as_passive_as_eq30(
    ipc_enabled, release
) -> None:
    """After the hold, f returns to Eq. (30)'s value with the time constant ``degraded_release``.

    The load is held still at θL = 4 mm (so E_P does not change and Eq. (30)'s f stays put, ~0.6),
    the reference is 0, so τL,d = −K'_d θL: without the ramp (``degraded_release: 0``) the release
    steps τL,d by (K_d − K_d*)(1 − f) θL ≈ 3.3 N in one sample, which the live MRAC adapted on.
    """
    law = ImpedanceController(
        ImpedanceConfig(e_initial=0.02, ipc_enabled=ipc_enabled, degraded_release=release), 1e-3
    )
    theta_l, dt = 0.004, 1e-3
    taus, fs, targets = [], [], []
    for k in range(4000):
        t = 0.100 * (k >= 100) + dt * k  # one 100-ms gap at sample 100: degraded, then the 0.5-s hold
        taus.append(law.step(SeaState(t, 0.0, 0.0, theta_l, 0.0, 0.0, 0.0)))
        fs.append(law.f)
        targets.append(ipc_blend(law.energy, law.config.e_lower, law.config.e_upper) if ipc_enabled else 0.0)
    if not ipc_enabled:  # off renders Z_d regardless: no hold, no ramp
        assert fs == [0.0] * len(fs)
        return
    target = targets[-1]
    assert 0.5 < target < 0.7 and fs[100] == 1.0 and fs[599] == 1.0  # the hold, and Eq. (30)'s f
    assert all(f >= g - 1e-12 for f, g in zip(fs, targets))  # never less passive than Eq. (30)
    release_at = 600  # the first sample after the 0.5-s hold
    full_step = (law.config.stiffness - law.config.stiffness_star) * (1.0 - target) * theta_l
    largest = max(abs(b - a) for a, b in zip(taus[release_at - 1 :], taus[release_at:]))
    if release == 0.0:  # Eq. (30) at once: the step of before
        assert fs[release_at] == targets[release_at] and largest == pytest.approx(full_step, rel=1e-6)
        return
    assert largest < 1.05 * (1.0 - math.exp(-dt / release)) * full_step, (largest, full_step)
    for k in range(release_at, len(fs)):  # a first-order approach with that time constant, from above
        bound = (1.0 - target) * math.exp(-(k - release_at + 1) * dt / release)
        assert fs[k] - targets[k] <= bound + 1e-9, (k, fs[k], targets[k])
    assert abs(fs[-1] - target) < 1e-6
